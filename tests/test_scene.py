"""Lighting the user's own scene: several actors, their colours, scalars, transforms, lights."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import pyvista as pv
from scipy.spatial.transform import Rotation

import crayon_vtk as cv
from crayon_vtk.model.pixel_probe import read_vertex_pixels
from crayon_vtk.model.scene import SceneWarning, UnsupportedSceneError, read_scene
from crayon_vtk.model.spotlight import luminance
from crayon_vtk.solve.target import MIN_ALBEDO, build_target

from .conftest import assert_backends_agree, mesh_path

W = 800
#: The whole scene is in view (triangles of 2-3 px): neighbouring depths differ more than
#: in the zoomed single-mesh checks, so the visibility test is looser.
DEPTH_TOLERANCE = 1e-3


def _plotter():
    p = pv.Plotter(off_screen=True, window_size=(W, W))
    p.ren_win.SetMultiSamples(0)
    p.disable_anti_aliasing()
    return p


def _read(name: str) -> pv.PolyData:
    return pv.read(mesh_path(name))


def three_actor_scene():
    """Pelvis by a scalar through viridis with specular, femur in ivory with specular, sacrum
    moved and rotated by a user matrix; pyvista's default light kit."""
    p = _plotter()
    pelvis = _read("pelvis_left_vhf.ply")
    pelvis["height"] = pelvis.points[:, 2]
    femur = _read("femur_left_vhf.ply")
    sacrum = _read("sacrum_vhf.ply")
    actors = [
        p.add_mesh(
            pelvis,
            scalars="height",
            cmap="viridis",
            specular=0.4,
            specular_power=15,
            smooth_shading=True,
            show_scalar_bar=False,
        ),
        p.add_mesh(femur, color="ivory", specular=0.5, specular_power=30, smooth_shading=True),
        p.add_mesh(sacrum, color="lightsteelblue", smooth_shading=True),
    ]
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_euler("z", 25, degrees=True).as_matrix()
    matrix[:3, 3] = [0.12, 0.0, -0.02]
    actors[2].user_matrix = matrix
    p.camera_position = "xz"
    p.camera.azimuth = 30
    p.camera.elevation = 15
    p.reset_camera()
    p.render()
    return p, actors


def _snapshot(actor):
    """What the user set on an actor: property, scalar mapping, transform."""
    prop, mapper = actor.GetProperty(), actor.GetMapper()
    lut = mapper.GetLookupTable()
    table = np.array([lut.GetTableValue(i) for i in range(lut.GetNumberOfTableValues())])
    return dict(
        color=prop.GetDiffuseColor(),
        ambient=prop.GetAmbient(),
        diffuse=prop.GetDiffuse(),
        specular=prop.GetSpecular(),
        power=prop.GetSpecularPower(),
        interpolation=prop.GetInterpolation(),
        scalars=mapper.GetScalarVisibility(),
        scalar_range=mapper.GetScalarRange(),
        lut_range=lut.GetRange(),
        table=table.tobytes(),
        before_map=mapper.GetInterpolateScalarsBeforeMapping(),
        matrix=tuple(actor.GetMatrix().GetElement(i, j) for i in range(4) for j in range(4)),
        input=mapper.GetInput(),
        points=np.asarray(pv.wrap(mapper.GetInput()).points).tobytes(),
    )


def _count_mesh_actors(p) -> int:
    """Actors that draw a dataset (not the hidden light actors pyvista adds per spotlight)."""
    from vtkmodules.vtkRenderingCore import vtkActor

    return sum(isinstance(a, vtkActor) for a in p.renderer.actors.values())


def _vertex_pixels(p, d):
    pm = d.prepared
    return read_vertex_pixels(
        p,
        pm.points,
        pm.normals,
        np.asarray(p.camera.position),
        pm.faces,
        depth_tolerance=DEPTH_TOLERANCE,
    )


def _rgb_error(d, p, pixels):
    seen = pixels.interior
    model = d.colors(camera=p.camera)
    return np.abs(model[seen] - pixels.rgb[seen]) * 255.0, seen


def _patch(d, seen, part, fraction=0.04):
    pm = d.prepared
    candidates = np.flatnonzero(seen & (pm.part == part))
    centre = pm.points[candidates[len(candidates) // 2]]
    near = np.linalg.norm(pm.points - centre, axis=1) < fraction * pm.diagonal
    return np.flatnonzero(near & (pm.part == part))


@pytest.fixture(scope="module")
def solved_scene():
    """The three-actor scene before and after a bright stroke on the femur and a dark one
    on the pelvis (read from VTK's pixels)."""
    p, actors = three_actor_scene()
    before = [_snapshot(a) for a in actors]
    n_actors = _count_mesh_actors(p)
    d = cv.LightDesigner(p)
    enabled = [_snapshot(a) for a in actors]
    pixels0 = _vertex_pixels(p, d)
    error0, seen0 = _rgb_error(d, p, pixels0)
    bright = _patch(d, pixels0.interior, part=1)
    dark = _patch(d, pixels0.interior, part=0)
    d.paint(bright, pen="bright")
    d.paint(dark, pen="dark")
    result = d.solve()
    d.add_to(p)
    pixels1 = _vertex_pixels(p, d)
    error1, seen1 = _rgb_error(d, p, pixels1)
    out = dict(
        plotter=p,
        actors=actors,
        designer=d,
        result=result,
        before=before,
        enabled=enabled,
        solved=[_snapshot(a) for a in actors],
        n_actors=(n_actors, _count_mesh_actors(p)),
        errors=(error0, error1),
        seen=(seen0, seen1),
        pixels=(pixels0, pixels1),
        strokes=dict(bright=bright, dark=dark),
    )
    yield out
    p.close()


def test_scene_parts_and_part_array(solved_scene):
    d = solved_scene["designer"]
    parts = d.mesh["crayon_part"]
    assert parts.shape == (d.mesh.n_points,)
    assert sorted(set(parts.tolist())) == [0, 1, 2]
    assert len(d.part_names) == 3
    # the sacrum's vertices are where its user matrix put them
    sacrum = d.prepared.points[parts == 2]
    assert sacrum[:, 0].min() > 0.05


@pytest.mark.parametrize("when", [0, 1], ids=["before solve", "after solve"])
def test_model_matches_vtk_rgb(solved_scene, when):
    error = solved_scene["errors"][when]
    seen = solved_scene["seen"][when]
    part = solved_scene["designer"].prepared.part
    assert seen.sum() > 1000
    assert all(np.count_nonzero(seen & (part == k)) > 100 for k in range(3))
    assert np.median(error) <= 1.5
    assert np.percentile(error, 90) <= 4.0


def test_strokes_on_two_actors_met_on_vtk_pixels(solved_scene):
    res = solved_scene["result"]
    assert res.accepted
    before, after = (luminance(px.rgb) for px in solved_scene["pixels"])
    seen = solved_scene["seen"][0] & solved_scene["seen"][1]
    for pen, sign in (("bright", 1.0), ("dark", -1.0)):
        ids = solved_scene["strokes"][pen]
        ids = ids[seen[ids]]
        assert len(ids) >= 20
        moved = sign * (after[ids] - before[ids])
        assert np.mean(moved >= 0.05) >= 0.8, pen


def test_user_actors_untouched(solved_scene):
    before = solved_scene["before"]
    assert solved_scene["enabled"] == before
    assert solved_scene["solved"] == before
    n_before, n_after = solved_scene["n_actors"]
    assert n_after == n_before  # no duplicate mesh actor
    p, actors = solved_scene["plotter"], solved_scene["actors"]
    assert all(a in p.renderer.actors.values() for a in actors)


def test_camera_lights_fixed_in_the_scene_after_a_solve(solved_scene):
    d, p = solved_scene["designer"], solved_scene["plotter"]
    assert len(d.fixed_lights) == 5
    assert {f.kind for f in d.fixed_lights} == {"scene"}
    lights = list(p.renderer.lights)
    assert all(light.is_scene_light for light in lights)
    assert len(lights) == 5 + len(d.lights)
    # world-fixed: another camera leaves them where they are
    other = pv.Camera()
    other.position = (1.0, 2.0, 3.0)
    assert [f.in_world(other) for f in d.fixed_lights] == d.fixed_lights


def test_save_keeps_the_fixed_lights(solved_scene, tmp_path):
    from crayon_vtk.exchange.light_file import load_fixed_lights

    d = solved_scene["designer"]
    path = d.save(tmp_path / "rig.json")
    assert cv.load_lights(path) == d.lights
    assert load_fixed_lights(path) == d.fixed_lights
    (tmp_path / "bad.json").write_text(
        path.read_text().replace('"kind": "scene"', '"kind": "moon"', 1)
    )
    with pytest.raises(cv.LightFileError, match="fixed light 0"):
        load_fixed_lights(tmp_path / "bad.json")


def test_a_reloaded_scene_rig_looks_as_saved_from_another_view(solved_scene, tmp_path):
    """load() brings back the kept lights where the solve fixed them: a fresh session of the
    same scene, seen from another camera, renders what the saved session renders there (with
    the lights alone, its light kit followed the new camera: 66/255 apart in the audit)."""
    d, p = solved_scene["designer"], solved_scene["plotter"]
    path = d.save(tmp_path / "rig.json")
    p2, _ = three_actor_scene()
    try:
        p2.camera.azimuth = 70  # the light kit follows this camera; the saved rig does not
        d2 = cv.LightDesigner(p2)
        assert {f.kind for f in d2.fixed_lights} == {"headlight", "camera"}
        d2.load(path)
        assert d2.lights == d.lights and d2.fixed_lights == d.fixed_lights
        d2.add_to(p2)
        saved_camera = p.camera.copy()
        p.camera = p2.camera.copy()
        try:
            p.render()
            p2.render()
            diff = np.abs(p.screenshot().astype(int) - p2.screenshot().astype(int))
        finally:
            p.camera = saved_camera
            p.render()
        assert np.percentile(diff, 99) <= 2 and diff.mean() < 0.2
        assert np.allclose(d2.colors(camera=p2.camera), d.colors(camera=p2.camera), atol=1e-9)
    finally:
        p2.close()


def test_light_kit_is_the_starting_rig():
    p = _plotter()
    p.add_mesh(_read("sacrum_vhf.ply"), color="white", smooth_shading=True)
    d = cv.LightDesigner(p)
    assert d.lights == []
    assert [f.kind for f in d.fixed_lights] == ["headlight"] + ["camera"] * 4
    # the light kit follows the camera: moving the camera changes the model
    p.camera_position = "xy"
    front = d.intensities()
    p.camera_position = "yz"
    side = d.intensities()
    assert np.abs(front - side).max() > 0.1
    p.close()


def test_white_scene_luminance_equals_the_grey_model():
    p = _plotter()
    mesh = pv.Sphere(theta_resolution=40, phi_resolution=40).compute_normals()
    actor = p.add_mesh(mesh, color="white", ambient=0.1, diffuse=0.9, smooth_shading=True)
    actor.prop.specular = 0.0
    spot = cv.Spotlight(position=(0, 0, 2), focal_point=(0, 0, 0), cone_angle=40, intensity=0.7)
    p.remove_all_lights()
    p.add_light(spot.to_vtk())
    scene = cv.LightDesigner(p)
    # the same prepared surface (pyvista's normals) as a single mesh in a white material
    single = cv.LightDesigner(
        scene.prepared, lights=[spot], material=dict(ambient=0.1, diffuse=0.9)
    )
    assert scene.lights == [spot] and scene.fixed_lights == []
    np.testing.assert_allclose(scene.intensities(), single.intensities(), atol=1e-12)
    grey = np.clip(scene.intensities(), 0, 1)
    np.testing.assert_allclose(scene.colors(), np.repeat(grey[:, None], 3, axis=1), atol=1e-9)
    p.close()


def test_multiblock_and_list_give_one_part_each():
    blocks = pv.MultiBlock({"a": pv.Sphere(), "b": pv.Cube(center=(2, 0, 0))})
    d = cv.LightDesigner(blocks)
    assert d.part_names == ["a", "b"]
    assert np.bincount(d.mesh["crayon_part"]).tolist() == [
        np.count_nonzero(d.prepared.part == 0),
        np.count_nonzero(d.prepared.part == 1),
    ]
    assert len(d.lights) == 1  # no lights of their own: the default light
    listed = cv.LightDesigner([pv.Sphere(), pv.Cube(center=(2, 0, 0))])
    assert sorted(set(listed.mesh["crayon_part"].tolist())) == [0, 1]


def test_stroke_hits_the_first_surface_across_parts():
    p = _plotter()
    p.add_mesh(pv.Sphere(center=(0, 0, 0), radius=0.5), color="white", smooth_shading=True)
    p.add_mesh(pv.Sphere(center=(0, 0, 2), radius=0.5), color="tan", smooth_shading=True)
    p.camera_position = [(0, 0, 10), (0, 0, 0), (0, 1, 0)]
    p.render()
    d = cv.LightDesigner(p)
    ids = d.stroke([[395, 400], [405, 400]], camera=p.camera, window_size=(W, W))
    parts = set(d.mesh["crayon_part"][ids].tolist())
    front = int(np.argmax([d.prepared.points[d.prepared.part == k, 2].max() for k in (0, 1)]))
    assert parts == {front}
    p.close()


def test_dark_coloured_region_asks_for_what_its_colour_shows():
    pm = cv.PreparedMesh(pv.Sphere())
    ids = np.arange(10)
    current = np.full(pm.n_points, 0.5)
    strokes = [cv.strokes.stroke_from_ids(ids, "bright", 1.0, pm.n_points)]
    albedo = np.ones(pm.n_points)
    albedo[:5] = 0.5
    albedo[5:10] = 0.05
    white = build_target(current, strokes, pm, falloff=0.0)
    tinted = build_target(current, strokes, pm, falloff=0.0, albedo=albedo)
    np.testing.assert_allclose(tinted.requested[:5], 0.5 * white.requested[:5])
    np.testing.assert_allclose(tinted.requested[5:10], MIN_ALBEDO * white.requested[5:10])


def test_target_falls_off_over_the_painted_part_only():
    """A stroke on one actor raises the target of its own neighbours, not of the plate
    beside it (the scene demo's plate washed out under a stroke on the skeleton)."""
    sphere = pv.Sphere(center=(0, 0, 0.55), radius=0.5, theta_resolution=40)
    plate = pv.Plane(center=(0, 0, 0), i_resolution=40, j_resolution=40)
    pm = cv.PreparedMesh.from_parts([sphere, plate])
    on_sphere = np.flatnonzero(pm.part == 0)
    low = on_sphere[np.argsort(pm.points[on_sphere, 2])[:5]]  # the sphere's lowest vertices
    current = np.full(pm.n_points, 0.5)
    strokes = [cv.strokes.stroke_from_ids(low, "bright", 1.0, pm.n_points)]
    field = build_target(current, strokes, pm, falloff=0.1)
    radius = 0.1 * pm.diagonal
    near = np.linalg.norm(pm.points[:, None] - pm.points[low][None], axis=2).min(1) < radius
    near[low] = False
    assert np.count_nonzero(near & (pm.part == 1)) > 10  # the plate is within the radius
    assert np.all(field.target[near & (pm.part == 1)] == 0.5)
    raised = field.target[near & (pm.part == 0)] > 0.5
    assert raised.mean() > 0.9  # the sphere's own neighbours still fall off


def test_exposure_cap_is_where_a_colour_channel_clips():
    """VTK clamps each channel: the over-exposure penalty starts where a coloured vertex's
    brightest channel reaches 1 (below a luminance of 1), and at 1 on a white one."""
    from crayon_vtk.model.appearance import Appearance
    from crayon_vtk.solve.problem import build_problem

    d = cv.LightDesigner(pv.Sphere())
    d.paint(range(10), pen="bright")
    n = d.prepared.n_points
    white = Appearance.uniform(cv.Material(), n)
    red = dataclasses.replace(white, diffuse=np.tile([0.9, 0.2, 0.2], (n, 1)))
    caps = {}
    for name, material in (("white", white), ("red", red)):
        sp = build_problem(
            d.prepared,
            d.frame,
            strokes=d.pending_strokes,
            current=np.full(n, 0.3),
            material=material,
            eye=d.eye,
            effects=d.effects(),
            options=cv.SolveOptions(),
            rng=np.random.default_rng(0),
        )
        caps[name] = sp.backend_problem.exposure_cap[sp.n_hits :]
    d.close()
    np.testing.assert_allclose(caps["white"], 1.0)
    # red clips at x = 0.9 / 0.9: luminance 0.1 + 0.9 * 0.2126 + 0.2 * (0.7152 + 0.0722)
    np.testing.assert_allclose(caps["red"], 0.1 + 0.9 * 0.2126 + 0.2 * 0.7874)


def _add_volume(p):
    grid = pv.ImageData(dimensions=(4, 4, 4))
    grid["v"] = np.arange(64, dtype=float)
    p.add_volume(grid)


@pytest.mark.parametrize(
    "setup, match",
    [
        (lambda p: p.add_mesh(pv.Sphere(), opacity=0.5), "translucent"),
        (lambda p: p.add_mesh(pv.Sphere(), pbr=True), "physically based"),
        (
            lambda p: p.add_mesh(
                pv.Sphere().texture_map_to_plane(),
                texture=pv.Texture(np.zeros((4, 4, 3), np.uint8)),
            ),
            "texture",
        ),
        (_add_volume, "volume"),
    ],
    ids=["translucent", "pbr", "texture", "volume"],
)
def test_unmodellable_scenes_raise_named_errors(setup, match):
    p = _plotter()
    p.add_mesh(pv.Cube(center=(3, 0, 0)), smooth_shading=True)
    setup(p)
    with pytest.raises(UnsupportedSceneError, match=match):
        cv.LightDesigner(p)
    assert issubclass(UnsupportedSceneError, cv.CrayonError)
    p.close()


def test_flat_shaded_actor_is_reported():
    p = _plotter()
    p.add_mesh(pv.Sphere())  # pyvista's default: flat
    with pytest.warns(SceneWarning, match="smooth_shading=True"):
        scene = read_scene(p)
    assert not scene.parts[0].smooth
    p.close()


def test_empty_scene_and_bad_source_raise():
    p = _plotter()
    with pytest.raises(UnsupportedSceneError, match="no visible surface"):
        cv.LightDesigner(p)
    p.close()
    with pytest.raises(cv.CrayonError):
        cv.LightDesigner([object()])


def test_plotter_crayon_enable_without_mesh_keeps_the_scene():
    p = _plotter()
    actor = p.add_mesh(
        pv.Sphere(theta_resolution=40, phi_resolution=40), color="tan", smooth_shading=True
    )
    p.render()
    lights_before = list(p.renderer.lights)
    user_actors = {k for k in p.renderer.actors if not k.startswith("crayon-")}
    d = p.crayon.enable()
    assert p.crayon.actor is None
    assert d.scene is not None and d.scene.parts[0].actor is actor
    d.paint(np.arange(0, 80), pen="bright")
    p.crayon.solve()
    assert actor.prop.color == pv.Color("tan")
    assert len(p.renderer.lights) == 5 + len(d.lights)
    p.crayon.disable()
    assert list(p.renderer.lights) == lights_before
    assert {k for k in p.renderer.actors if not k.startswith("crayon-")} == user_actors
    assert actor in p.renderer.actors.values()
    p.close()


@pytest.mark.gl
def test_the_gpu_pass_models_the_scene_s_colours(solved_scene):
    """The scene's problem (per-vertex colours, the light kit in the base term) on the GPU
    pass: numpy's value, intensities and gradient; and a GPU solve of the same strokes."""
    from crayon_vtk.model.shading import LightArrays
    from crayon_vtk.solve.backends.gpu import GpuBackend

    d = solved_scene["designer"]
    problem = d._backend_obj.problem
    rig = LightArrays.from_spotlights(d.lights, d.frame)
    # a converged solve leaves cone edges on vertices (f has its kinks there): within 1e-5
    # in cosine float32 cannot decide the hard cut, so those vertices weigh 0 here
    to = problem.points[:, None, :] - rig.position[None, :, :]
    cd = np.einsum("nmk,mk->nm", to / np.linalg.norm(to, axis=2, keepdims=True), rig.direction)
    edge = np.any((np.abs(cd - np.cos(rig.cone)) < 1e-5) & rig.is_spot, axis=1)
    assert edge.mean() < 0.01
    problem = dataclasses.replace(problem, weights=np.where(edge, 0.0, problem.weights))
    gpu = GpuBackend()
    try:
        assert_backends_agree(gpu, problem, rig, grad_rel=1e-3)
    finally:
        gpu.close()
    p, _ = three_actor_scene()
    try:
        g = cv.LightDesigner(p, backend="gpu")
        g.paint(solved_scene["strokes"]["bright"], pen="bright")
        g.paint(solved_scene["strokes"]["dark"], pen="dark")
        res = g.solve()
        assert res.backend == "gpu" and res.accepted
        assert min(res.compliance["bright"], res.compliance["dark"]) >= 0.8
        g.close()
    finally:
        p.close()
