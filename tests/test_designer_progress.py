"""LightDesigner(progress=...): the mesh preparation reported through the designer."""

from __future__ import annotations

import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk import PreparedMesh

from .conftest import mesh_path

#: The stages PreparedMesh reports for one mesh file, in order (model/mesh.py).
MESH_STAGES = ["reading", "triangulating", "cleaning", "edges", "orienting", "normals", "k_v"]


def _recorder():
    reports: list[tuple[str, float]] = []
    return reports, lambda stage, fraction: reports.append((stage, fraction))


def test_a_designer_on_a_real_mesh_reports_the_preparation():
    reports, progress = _recorder()
    d = cv.LightDesigner(mesh_path("pelvis_left_vhf.ply"), progress=progress)
    stages = [stage for stage, _ in reports]
    fractions = [fraction for _, fraction in reports]
    assert reports[0] == ("reading", 0.0) and reports[-1] == ("done", 1.0)
    assert [s for s in stages if s in MESH_STAGES] == MESH_STAGES
    assert fractions == sorted(fractions)
    assert d.prepared.n_faces == 29792  # the designer holds the mesh it reported on
    n = len(reports)
    d.intensities()
    _ = d.paint(range(50))
    assert len(reports) == n  # only the preparation reports; the model and strokes do not


def test_a_scene_reports_each_part_and_again_when_it_is_read_again():
    p = pv.Plotter(off_screen=True)
    try:
        p.add_mesh(pv.Sphere(), smooth_shading=True)
        p.add_mesh(pv.Cube(center=(2, 0, 0)), smooth_shading=True)
        reports, progress = _recorder()
        d = cv.LightDesigner(p, progress=progress)
        assert [s for s, _ in reports].count("reading") == 2  # one per part
        assert reports[-1] == ("done", 1.0)
        reports.clear()
        assert d.refresh_scene()
        assert reports[0] == ("reading", 0.0) and reports[-1] == ("done", 1.0)
    finally:
        p.close()


@pytest.mark.parametrize("progress", [42, "print", [print]])
def test_a_progress_that_cannot_be_called_is_refused_by_name(progress):
    prepared = PreparedMesh(pv.Sphere())
    for mesh in (pv.Sphere(), prepared):  # also when nothing is left to prepare
        with pytest.raises(cv.InvalidArgumentError, match="progress must be a callable"):
            cv.LightDesigner(mesh, progress=progress)


def test_a_progress_that_raises_stops_the_designer():
    class Cancel(Exception):
        pass

    def cancel_at_orienting(stage, fraction):
        if stage == "orienting":
            raise Cancel

    with pytest.raises(Cancel):
        cv.LightDesigner(pv.Sphere(), progress=cancel_at_orienting)
