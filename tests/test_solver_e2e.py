"""End to end: screen strokes -> solve -> VTK's own offscreen render gets brighter/darker."""

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.errors import SolveWarning
from crayon_vtk.model.camera import world_to_display
from crayon_vtk.model.pixel_probe import read_vertex_pixels
from crayon_vtk.model.render import set_scene_lights

W = 500


def make_view(d):
    p = pv.Plotter(off_screen=True, window_size=(W, W))
    p.ren_win.SetMultiSamples(0)
    d.add_to(p)
    p.camera_position = "iso"
    p.reset_camera()
    return p


def pixels(p, d):
    return read_vertex_pixels(
        p, d.prepared.points, d.prepared.normals, p.camera.position, d.prepared.faces
    )


def screen_stroke_over(d, p, want_bright: bool, rng):
    """A horizontal 50-px polyline over a visible vertex that is dim (for a bright stroke)
    or lit (for a dark one), as a user would drag it."""
    vp = pixels(p, d)
    c = d.intensities(camera=p.camera)
    cand = np.flatnonzero(
        vp.interior
        & (
            (c < np.percentile(c[vp.interior], 30))
            if want_bright
            else (c > np.percentile(c[vp.interior], 75))
        )
    )
    v = int(rng.choice(cand))
    x, y = world_to_display(d.prepared.points[[v]], p.renderer, (W, W))[0, :2]
    return np.c_[np.linspace(x - 25, x + 25, 12), np.full(12, y)]


MESHES = ["pelvis_left_vhf.ply", "skull_ct_headsq_iso1150.ply", "mount_st_helens_dem.ply"]


@pytest.mark.gl
@pytest.mark.parametrize("name", MESHES)
@pytest.mark.parametrize("pen", ["bright", "dark"])
def test_stroke_changes_vtk_render_as_asked(real_mesh, name, pen):
    rng = np.random.default_rng(3)
    d = cv.LightDesigner(real_mesh(name), backend="numpy", seed=1)
    p = make_view(d)
    try:
        xy = screen_stroke_over(d, p, pen == "bright", rng)
        ids = d.stroke(xy, camera=p.camera, window_size=(W, W), pen=pen, radius_px=12)
        before = pixels(p, d)
        res = d.solve()
        assert res.accepted, res.warnings
        set_scene_lights(p, d.lights)
        after = pixels(p, d)
        seen = ids[before.visible[ids] & after.visible[ids]]
        assert len(seen) >= 10
        delta = (after.value - before.value)[seen]
        sign = 1 if pen == "bright" else -1
        # the painted vertices moved the asked way in VTK's pixels, most of them clearly
        assert sign * np.median(delta) > 8 / 255, np.median(delta) * 255
        assert np.mean(sign * delta > 2 / 255) > 0.7
        # far from the stroke, the picture changes little
        dist = np.linalg.norm(d.prepared.points - d.prepared.points[ids].mean(axis=0), axis=1)
        far = before.visible & after.visible & (dist > 0.4 * d.prepared.diagonal)
        if far.sum() > 50:
            assert np.mean(np.abs(after.value - before.value)[far]) < 0.12
    finally:
        p.close()


@pytest.fixture(scope="module")
def pelvis_prepared():
    from tests.conftest import mesh_path

    return cv.PreparedMesh(mesh_path("pelvis_left_vhf.ply"))


def patch(pm, center_vertex, frac=0.05):
    return np.flatnonzero(
        np.linalg.norm(pm.points - pm.points[center_vertex], axis=1) < frac * pm.diagonal
    )


def dim_vertex(d, exclude=None):
    c = d.intensities()
    facing = d.prepared.normals @ (d.eye - d.prepared.center) > 0
    order = np.argsort(np.where(facing, c, np.inf))
    for v in order:
        if (
            exclude is None
            or np.linalg.norm(d.prepared.points[v] - exclude) > 0.35 * d.prepared.diagonal
        ):
            return int(v)


def test_incremental_second_input_keeps_first(pelvis_prepared):
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    c0 = d.intensities()
    a = patch(d.prepared, dim_vertex(d))
    d.paint(a, "bright")
    assert d.solve().accepted
    c1 = d.intensities()
    gain_a = (c1 - c0)[a].mean()
    assert gain_a > 0.1
    b = patch(d.prepared, dim_vertex(d, exclude=d.prepared.points[a].mean(axis=0)))
    d.paint(b, "bright")
    assert d.solve().accepted
    c2 = d.intensities()
    assert (c2 - c1)[b].mean() > 0.05
    assert (c2 - c0)[a].mean() > 0.6 * gain_a  # the first input's effect survives


def test_undo_redo_and_repeat_last(pelvis_prepared):
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    start = d.lights
    assert not d.can_undo and not d.undo()
    ids = patch(d.prepared, dim_vertex(d))
    d.paint(ids, "bright")
    d.solve()
    first = d.lights
    assert first != start
    c1 = d.intensities()[ids].mean()
    res = d.repeat_last()
    assert res.accepted
    assert d.intensities()[ids].mean() >= c1 - 1e-9
    second = d.lights
    assert d.undo() and d.lights == first
    assert d.undo() and d.lights == start
    assert d.redo() and d.lights == first
    assert d.redo() and d.lights == second
    assert not d.redo()


def test_rejected_solve_leaves_everything_as_it_was(pelvis_prepared):
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    # Vertices facing away from every light sit at the ambient floor: darkening them is
    # impossible, so f cannot decrease and the solve must be rejected.
    c = d.intensities()
    floor = np.flatnonzero(np.isclose(c, d.material.ambient))[:40]
    assert len(floor) == 40
    d.paint(floor, "dark")
    before = (d.lights, list(d.pending_strokes), d.can_undo)
    with pytest.warns(SolveWarning):  # the solve reports a miss
        res = d.solve(max_new_lights=0)
    assert not res.accepted and any("did not decrease" in w for w in res.warnings)
    assert (d.lights, list(d.pending_strokes), d.can_undo) == before
    assert res.lights == d.lights


def test_failing_solve_raises_and_restores(pelvis_prepared, monkeypatch):
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    d.paint(patch(d.prepared, dim_vertex(d)), "bright")
    json_before = cv.light_file.lights_to_json(d.lights)
    from crayon_vtk.solve.backends.numpy_backend import NumpyBackend

    def boom(self, *a, **k):
        raise RuntimeError("backend lost its context")

    monkeypatch.setattr(NumpyBackend, "data_terms_and_grad", boom)
    with pytest.raises(RuntimeError, match="context"):
        d.solve()
    assert cv.light_file.lights_to_json(d.lights) == json_before
    assert len(d.pending_strokes) == 1 and not d.can_undo


def test_same_seed_same_lights(pelvis_prepared):
    rigs = []
    for _ in range(2):
        d = cv.LightDesigner(pelvis_prepared, backend="numpy", seed=5)
        d.paint(patch(d.prepared, dim_vertex(d)), "bright")
        d.solve()
        rigs.append(d.lights)
    assert rigs[0] == rigs[1]


def test_conflicting_input_is_reported(pelvis_prepared):
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    ids = patch(d.prepared, dim_vertex(d))
    d.paint(ids, "bright")
    d.paint(ids[: len(ids) // 2], "dark")
    with pytest.warns(SolveWarning):  # the solve reports a miss
        res = d.solve()
    assert any("both bright and dark" in w for w in res.warnings)


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_both_methods_reach_threshold(pelvis_prepared, method):
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    # a retraced stroke: f starts at 0.254, above T_f, so only the solve can bring it below
    d.paint(patch(d.prepared, dim_vertex(d)), "bright", strength=2.0)
    res = d.solve(method=method)
    threshold = cv.solver.SolveOptions().threshold
    assert res.history[0] > threshold, res.history
    assert res.success and res.objective < threshold, (res.objective, res.compliance)
    assert res.objective < 0.5 * res.history[0]  # measured 0.085 (fast), 0.029 (paper)
    assert res.compliance["bright"] >= 0.8
    assert res.added >= 1  # moving the one existing light alone does not get there
    # f never increases across accepted stages (pruning may add at most 1e-6)
    assert np.all(np.diff(res.history) <= 1e-6), res.history


def test_dofs_disabled_are_not_moved(pelvis_prepared):
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    d.set_dofs(0, position=False)
    d.paint(patch(d.prepared, dim_vertex(d)), "bright")
    start = d.lights[0]
    with pytest.warns(SolveWarning):  # the solve reports a miss
        d.solve(max_new_lights=0)
    assert d.lights[0].position == start.position
    with pytest.raises(cv.InvalidArgumentError):
        d.set_dofs(0, wobble=True)


def test_merge_to_max_lights(pelvis_prepared):
    ids = patch(pelvis_prepared, dim_vertex(cv.LightDesigner(pelvis_prepared, backend="numpy")))
    free = cv.LightDesigner(pelvis_prepared, backend="numpy")
    c0 = free.intensities()[ids].mean()
    free.paint(ids, "bright")
    assert len(free.solve().lights) >= 2  # without the cap the solve needs more than one light
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    d.paint(ids, "bright")
    with pytest.warns(SolveWarning):  # the solve reports a miss
        res = d.solve(max_lights=1)
    assert len(d.lights) == 1 and res.removed >= 1
    assert any(w.startswith(f"merged {len(free.lights)} lights into 1") for w in res.warnings)
    # the merged light still brightens the stroke
    assert d.intensities()[ids].mean() > c0 + 0.15  # measured 0.36 -> 0.60 (uncapped: 0.63)


def test_repeat_last_keeps_the_users_pending_strokes(pelvis_prepared):
    d = cv.LightDesigner(pelvis_prepared, backend="numpy")
    d.paint(patch(d.prepared, dim_vertex(d)), "bright")
    d.solve()
    d.paint([1, 2, 3], "dark")  # a new, unsolved input
    pending = [(s.pen, s.ids.tolist()) for s in d.pending_strokes]
    d.repeat_last()
    assert [(s.pen, s.ids.tolist()) for s in d.pending_strokes] == pending
