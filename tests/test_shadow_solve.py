"""Shadows in the design: the model follows the scene's shadow pass, the solve sees them,
and a scene without shadows pays nothing for them."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.model.pixel_probe import read_vertex_pixels
from crayon_vtk.model.scene import has_shadow_pass
from crayon_vtk.model.spotlight import luminance

from .conftest import assert_backends_agree, mesh_path

W = 600
KEY = np.array([0.967, -0.045, -0.252])  # grazing, from the side the sacrum stands on
VIEW = np.array([0.759, -0.592, -0.27])


def sacrum_beside_pelvis(*, shadows: bool = True):
    """Two actors, the sacrum moved beside the pelvis so that it shadows it under a grazing
    soft spot; VTK's shadow pass on."""
    p = pv.Plotter(off_screen=True, window_size=(W, W))
    p.ren_win.SetMultiSamples(0)
    p.disable_anti_aliasing()
    kw = dict(ambient=0.1, diffuse=0.8, smooth_shading=True)
    p.add_mesh(pv.read(mesh_path("pelvis_left_vhf.ply")), color="white", **kw)
    sacrum = p.add_mesh(pv.read(mesh_path("sacrum_vhf.ply")), color="wheat", **kw)
    sacrum.position = (0.13, 0.0, 0.0)
    box = np.array(p.bounds).reshape(3, 2)
    centre, size = box.mean(axis=1), float(np.linalg.norm(box[:, 1] - box[:, 0]))
    key = KEY / np.linalg.norm(KEY)
    p.remove_all_lights()
    spot = cv.Spotlight.soft(
        position=centre + 0.9 * size * key, focal_point=centre, cone_angle=50.0, intensity=0.9
    )
    p.add_light(spot.to_vtk())
    view = VIEW / np.linalg.norm(VIEW)
    p.camera.position = centre + 2.5 * size * view
    p.camera.focal_point = centre
    p.camera.up = np.cross(view, [0.0, 0.0, 1.0])
    p.reset_camera()
    if shadows:
        p.enable_shadows()
    p.render()
    return p


def _pixels(p, d):
    pm = d.prepared
    return read_vertex_pixels(
        p, pm.points, pm.normals, np.asarray(p.camera.position), pm.faces, depth_tolerance=1e-3
    )


@pytest.fixture(scope="module")
def shadowed_scene():
    p = sacrum_beside_pelvis()
    d = cv.LightDesigner(p)
    pixels = _pixels(p, d)
    aware = d.intensities()
    d.shadows = False
    blind = d.intensities()
    d.shadows = None
    yield p, d, pixels, aware, blind
    p.close()


def test_designer_follows_the_scene_s_shadow_pass(shadowed_scene):
    p, d, *_ = shadowed_scene
    assert has_shadow_pass(p.renderer)
    assert d.shadows and d.effects().shadows
    d.shadows = False
    assert not d.effects().shadows
    d.shadows = None
    assert d.shadows
    with pytest.raises(cv.InvalidArgumentError, match="shadows"):
        d.shadows = "yes"


def test_model_with_shadows_matches_vtk_on_a_two_part_scene(shadowed_scene):
    _, d, pixels, aware, blind = shadowed_scene
    seen = pixels.interior
    part = d.prepared.part
    assert all(np.count_nonzero(seen & (part == k)) > 500 for k in (0, 1))
    vtk = luminance(pixels.rgb)
    error = np.abs(np.clip(aware, 0, 1) - vtk)[seen] * 255
    assert np.median(error) <= 2.0 and np.percentile(error, 90) <= 8.0
    # the sacrum shadows the pelvis: without the maps the model is far off there
    shadowed = seen & (part == 0) & (aware < 0.6 * blind) & (blind > 0.4)
    assert shadowed.sum() > 50
    blind_error = np.abs(np.clip(blind, 0, 1) - vtk)[shadowed] * 255
    assert np.median(blind_error) > 50.0
    assert np.median(np.abs(np.clip(aware, 0, 1) - vtk)[shadowed] * 255) <= 4.0


def test_stroke_in_a_cast_shadow_is_met_on_vtk_s_shadowed_pixels(shadowed_scene):
    _, d0, pixels, aware, blind = shadowed_scene
    pm = d0.prepared
    shadowed = np.flatnonzero(
        pixels.interior & (pm.part == 0) & (aware < 0.6 * blind) & (blind > 0.4)
    )
    centre = np.median(pm.points[shadowed], axis=0)
    ids = shadowed[np.argsort(np.linalg.norm(pm.points[shadowed] - centre, axis=1))][:120]
    before = luminance(pixels.rgb)
    p = sacrum_beside_pelvis()
    try:
        # numpy named: "auto" follows this machine's measurement, near its margin at this size
        d = cv.LightDesigner(p, backend="numpy")
        d.set_dofs(0, position=False, direction=False, cone=False, intensity=False)  # keep it
        d.paint(ids, pen="bright")
        res = d.solve()
        assert res.accepted and res.effects.shadows
        assert res.backend == "numpy"
        term = d._backend_obj.problem.shadows
        assert term.bakes >= 1 and term.reuses >= 1  # the maps followed the lights, cached
        d.add_to(p)
        after = _pixels(p, d)
        ok = ids[after.interior[ids]]
        moved = luminance(after.rgb)[ok] - before[ok]
        assert len(ok) >= 60
        assert np.mean(moved >= 0.05) >= 0.9
        # the model predicted those pixels
        model = np.clip(d.intensities(), 0, 1)
        assert np.median(np.abs(model[ok] - luminance(after.rgb)[ok])) * 255 <= 4.0
    finally:
        p.close()


def test_a_scene_without_shadows_bakes_no_map_and_casts_no_ray(monkeypatch):
    import crayon_vtk.solve.visibility as visibility

    def no_rays(*args, **kwargs):
        raise AssertionError("a shadowless solve cast rays")

    monkeypatch.setattr(visibility, "bin_visibility", no_rays)
    p = sacrum_beside_pelvis(shadows=False)
    try:
        d = cv.LightDesigner(p)
        assert not d.shadows
        d.paint(np.flatnonzero(d.prepared.part == 0)[:80], pen="bright")
        res = d.solve()
        assert res.accepted and not res.effects.shadows
        assert d._shadow_maps is None
        assert d._backend_obj.problem.shadows is None
    finally:
        p.close()


def test_shadows_true_turns_the_plotter_s_shadows_on():
    d = cv.LightDesigner(pv.Sphere(), shadows=True)
    assert d.shadows and d.effects().shadows
    p = pv.Plotter(off_screen=True)
    try:
        d.add_to(p)
        assert has_shadow_pass(p.renderer)
    finally:
        p.close()
    with pytest.raises(cv.InvalidArgumentError, match="shadows"):
        cv.LightDesigner(pv.Sphere(), shadows="auto")


@pytest.mark.gl
def test_the_gpu_pass_sees_the_same_shadows(shadowed_scene):
    """A shadow solve on each backend: on the solve's own problem (its ShadowTerm) the GPU
    pass gives numpy's value, intensities and gradient, and its solve meets the stroke.
    (The two solves may end in different rigs: the staged solve is sensitive to float32
    rounding, benchmarks/results/backends.md.)"""
    from crayon_vtk.model.shading import LightArrays
    from crayon_vtk.solve.backends.gpu import GpuBackend

    _, d0, pixels, aware, blind = shadowed_scene
    pm = d0.prepared
    shadowed = np.flatnonzero(
        pixels.interior & (pm.part == 0) & (aware < 0.6 * blind) & (blind > 0.4)
    )
    mesh = pv.PolyData(pm.points, faces=np.c_[np.full(pm.n_faces, 3), pm.faces])
    results = {}
    for backend in ("numpy", "gpu"):
        d = cv.LightDesigner(mesh, lights=d0.lights, shadows=True, backend=backend, seed=0)
        d.paint(d.prepared.kdtree.query(pm.points[shadowed[:100]] - d.prepared.center)[1])
        res = d.solve()
        assert res.backend == backend and res.effects.shadows and res.accepted
        assert res.compliance["bright"] >= 0.9
        results[backend] = (d, res)
    d, res = results["numpy"]
    problem = d._backend_obj.problem
    assert problem.shadows is not None
    gpu = GpuBackend()
    try:
        for _, solved in results.values():
            rig = LightArrays.from_spotlights(solved.lights, d.frame)
            assert_backends_agree(gpu, problem, rig, grad_rel=1e-2)
    finally:
        gpu.close()
        for designer, _ in results.values():
            designer.close()


def test_plotter_crayon_toggles_shadows():
    p = pv.Plotter(off_screen=True, window_size=(300, 300))
    try:
        d = p.crayon.enable(pv.Sphere(theta_resolution=30, phi_resolution=30))
        assert not d.shadows and not has_shadow_pass(p.renderer)
        p.crayon.set_shadows(True)
        assert d.shadows and has_shadow_pass(p.renderer)
        lit = d.intensities()
        p.crayon.set_shadows(False)
        assert not d.shadows and not has_shadow_pass(p.renderer)
        assert lit.shape == (d.mesh.n_points,)
    finally:
        p.close()


def on_a_plate(model):
    """``model`` on a plate under a grazing soft spot, VTK's shadows on: it casts its
    shadow on the plate (a lattice of them under the frog's ribs and legs)."""
    from crayon_vtk.data import plate_under

    lo, hi = np.asarray(model.bounds).reshape(3, 2).T
    extent = hi - lo
    plate = plate_under(model)

    def build():
        p = pv.Plotter(off_screen=True, window_size=(480, 480))
        p.ren_win.SetMultiSamples(0)
        p.disable_anti_aliasing()
        p.add_mesh(model, color="ivory", ambient=0.1, diffuse=0.8, smooth_shading=True)
        p.add_mesh(plate, color="white", ambient=0.15, diffuse=0.8, smooth_shading=True)
        p.remove_all_lights()
        grazing = np.array([1.0, 0.3, 0.75]) / np.linalg.norm([1.0, 0.3, 0.75])
        key = cv.Spotlight.soft(
            position=(lo + hi) / 2 + 1.2 * np.linalg.norm(extent) * grazing,
            focal_point=(lo + hi) / 2,
            cone_angle=50.0,
            intensity=1.0,
        )
        p.add_light(key.to_vtk())
        p.camera_position = "iso"
        p.camera.azimuth = 200
        p.reset_camera()
        p.camera.zoom(1.3)
        p.enable_shadows()
        p.render()
        return p

    return build


def _frog():
    from crayon_vtk.data import frog_skeleton

    return frog_skeleton(target_faces=20_000)


@pytest.mark.parametrize(
    "model,blind_misses",
    [(_frog, True), (lambda: pv.read(mesh_path("skull_ct_headsq_iso1150.ply")), False)],
    ids=["frog skeleton", "skull"],
)
def test_shadow_aware_beats_shadow_blind_under_the_model(model, blind_misses):
    """A bright stroke on the plate right under the model, where a bone is above every
    vertex: light reaches it only from the sides or through gaps.

    The aware solve meets it and knows what VTK shows. Under the frog the blind solve's
    light lands in the bones' shadow (met 0.84 where it claims 1.0); under the skull the
    converged blind solve finds the side light too (met 1.0; 0.11 with the looser stopping
    test of SolveOptions.tol 3e-6), so there it is only not better."""
    from crayon_vtk.model.raycast import first_hits

    build = on_a_plate(model())
    p = build()
    d = cv.LightDesigner(p)
    pm = d.prepared
    seen = _pixels(p, d).visible
    plate = np.flatnonzero(seen & (pm.part == 1))
    up = np.array([0.0, 0.0, pm.diagonal])
    cells, _ = first_hits(pm.locator, pm.points[plate] + 1e-4 * up, pm.points[plate] + up)
    under = plate[cells >= 0]  # a bone above every one of them
    middle = np.median(pm.points[under], axis=0)
    stroke = under[np.argsort(np.linalg.norm(pm.points[under] - middle, axis=1))][:150]
    before = luminance(read_vertex_pixels(p, pm.points, depth_tolerance=1e-3).rgb)
    p.close()
    met, claimed = {}, {}
    for kind, shadows in (("aware", None), ("blind", False)):
        q = build()
        try:
            dd = cv.LightDesigner(q, shadows=shadows)
            dd.paint(stroke, pen="bright")
            res = dd.solve()
            assert res.accepted and res.effects.shadows == (shadows is None)
            dd.add_to(q)
            q.render()
            after = luminance(read_vertex_pixels(q, pm.points, depth_tolerance=1e-3).rgb)
        finally:
            q.close()
        met[kind] = float(np.mean(after[stroke] - before[stroke] >= 0.05))
        claimed[kind] = res.compliance["bright"]
    assert met["aware"] >= 0.9
    # the aware model knew what VTK would show
    assert abs(claimed["aware"] - met["aware"]) <= 0.05
    if blind_misses:  # the blind one claimed what VTK did not show
        assert met["aware"] >= met["blind"] + 0.05
        assert claimed["blind"] - met["blind"] >= 0.1
    else:
        assert met["aware"] >= met["blind"]


def test_bin_visibility_is_cast_once_per_solve(monkeypatch):
    """The rays of the sphere's visibility do not depend on the rig: every scoring of the
    sphere in one solve (again after each light the greedy stage keeps, and for fill
    lights) reuses them."""
    import crayon_vtk.solve.visibility as visibility

    calls = []
    real = visibility.bin_visibility

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(visibility, "bin_visibility", counted)
    d = cv.LightDesigner(pv.read(mesh_path("pelvis_left_vhf.ply")), seed=0)
    d.set_dofs(0, position=False, direction=False, intensity=False, cone=False)
    pm = d.prepared
    for pen, axis in (("bright", 0), ("dark", 1)):  # two far-apart patches: two new lights
        tip = pm.points[np.argmax(pm.points[:, axis])]
        d.paint(
            np.flatnonzero(np.linalg.norm(pm.points - tip, axis=1) < 0.04 * pm.diagonal), pen=pen
        )
    from crayon_vtk.solve.problem import SolveProblem

    scored = []
    real_score = SolveProblem.score_sphere

    def score(self, *args, **kwargs):
        scored.append(1)
        return real_score(self, *args, **kwargs)

    monkeypatch.setattr(SolveProblem, "score_sphere", score)
    d.solve(visibility="rays")
    assert len(scored) >= 2  # the sphere was scored again within the solve
    assert len(calls) == 1
