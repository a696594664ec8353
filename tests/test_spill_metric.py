"""The spill metric of ``benchmarks/bench_spill.py`` on rig changes whose answer is known.

A flat plane seen from above, lit by one hard spot; the "after" rigs add a light whose
footprint is known: a narrow spot on the stroke (it lights only the stroke and a ring
inside the 0.2-diagonal neighbourhood: spill 0), a wide light over everything (spill 1),
and a narrow spot on a far disc (spill = the disc's share of the far model). Real VTK
renders; the solver is not run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from benchmarks import bench_spill as bs

#: Plane half-size: a 1 x 1 plane, diagonal sqrt(2).
HALF = 0.5
#: Height of the hard spots' apex over the plane.
HEIGHT = 1.0


@pytest.fixture(scope="module")
def plane():
    """A designer on a finely meshed 1 x 1 plane facing +z, the stroke at its centre, a
    camera looking straight down, and the start rig (one dim hard spot over everything)."""
    mesh = pv.Plane(i_size=1.0, j_size=1.0, i_resolution=80, j_resolution=80).triangulate()
    start = [cv.Spotlight((0, 0, 2.0), (0, 0, 0), intensity=0.3, cone_angle=60.0)]
    d = cv.LightDesigner(mesh, lights=start, backend="numpy")
    pm = d.prepared
    stroke = np.flatnonzero(np.linalg.norm(pm.points[:, :2], axis=1) < 0.06 * pm.diagonal)
    camera = pv.Camera()
    camera.position, camera.focal_point, camera.up = (0, 0, 2.5), (0, 0, 0), (0, 1, 0)
    camera.view_angle = 2 * math.degrees(math.atan(0.75 / 2.5))
    return d, start, stroke, {"top": camera}


def _spot_on(centre, radius: float, intensity: float = 0.5) -> cv.Spotlight:
    """A hard spot straight above ``centre`` (x, y) lighting a disc of ``radius``."""
    x, y = centre
    cone = math.degrees(math.atan(radius / HEIGHT))
    return cv.Spotlight((x, y, HEIGHT), (x, y, 0.0), intensity=intensity, cone_angle=cone)


def _renders(d, start, after, cameras):
    """VTK's pixels of the top view with the ``start`` and the ``after`` rig."""
    view = bs.ViewRender(d, cameras["top"])
    try:
        return view.read(start), view.read(after)
    finally:
        view.close()


def _ring_moved(d, start, after, cameras, inner: float, outer: float) -> float:
    """Share of the seen vertices between ``inner`` and ``outer`` from the centre that moved
    by more than 16/255."""
    before, later = _renders(d, start, after, cameras)
    r = np.linalg.norm(d.prepared.points[:, :2], axis=1)
    ring = before.interior & (r > inner) & (r < outer)
    return float(np.mean(np.abs(later.value[ring] - before.value[ring]) > bs.MOVED))


def test_far_mask_excludes_the_neighbourhood(plane):
    d, _, stroke, _ = plane
    pm = d.prepared
    far = bs.far_mask(pm.points, stroke, pm.diagonal)
    gap = np.min(np.linalg.norm(pm.points[:, None, :] - pm.points[None, stroke], axis=2), axis=1)
    assert np.array_equal(far, gap > bs.FAR * pm.diagonal)
    assert not far[stroke].any()
    # the stroke (radius 0.085) plus 0.2 diagonals (0.283): nothing nearer than 0.283 is far
    r = np.linalg.norm(pm.points[:, :2], axis=1)
    assert not far[r < 0.28].any() and far[r > 0.37].all()


def test_light_on_the_stroke_only_spills_nothing(plane):
    d, start, stroke, cameras = plane
    radius = 0.1 * d.prepared.diagonal  # lights the stroke and an unpainted ring around it
    after = start + [_spot_on((0, 0), radius)]
    got = bs.measure_views(d, start, after, stroke, "bright", cameras)["top"]
    assert got["n_far"] > 2000 and got["n_painted"] > 50
    assert got["spill"] == 0.0 and got["region"] == 0.0 and got["p95"] <= 1.0
    assert got["met"] == 1.0
    # the unpainted ring inside the neighbourhood did change: the far selection left it out
    inner = 0.065 * d.prepared.diagonal
    assert _ring_moved(d, start, after, cameras, inner, 0.9 * radius) > 0.95


def test_light_over_the_whole_model_spills_everywhere(plane):
    d, start, stroke, cameras = plane
    after = start + [cv.Spotlight((0, 0, 2.0), (0, 0, 0), intensity=0.5, cone_angle=60.0)]
    got = bs.measure_views(d, start, after, stroke, "bright", cameras)["top"]
    assert got["spill"] == 1.0 and got["region"] == 1.0
    # 0.9 diffuse x 0.5 x cos (>= 0.94 over the plane) in /255
    assert 0.9 * 0.5 * 0.94 * 255 - 3 < got["p95"] < 0.9 * 0.5 * 255 + 3
    assert got["met"] == 1.0
    dark = bs.measure_views(d, start, after, stroke, "dark", cameras)["top"]
    assert dark["met"] == 0.0 and dark["spill"] == 1.0


def test_far_blotch_is_its_share_of_the_far_model(plane):
    d, start, stroke, cameras = plane
    centre, radius = (0.3, 0.3), 0.1
    after = start + [_spot_on(centre, radius)]
    got = bs.measure_views(d, start, after, stroke, "bright", cameras)["top"]
    pm = d.prepared
    far = bs.far_mask(pm.points, stroke, pm.diagonal)
    seen = _renders(d, start, after, cameras)[0].interior
    disc = np.linalg.norm(pm.points[:, :2] - centre, axis=1) < radius
    expected = (far & disc & seen).sum() / (far & seen).sum()  # uniform vertices: area share
    assert got["spill"] == pytest.approx(expected, rel=0.15)
    assert got["region"] == pytest.approx(got["spill"], rel=0.05)  # one connected blotch
    assert got["region_mean"] > 0.9 * 0.5 * 0.98 * 255 - 5
    assert got["met"] == 0.0  # the stroke itself did not change
