"""VTK's shadow-map factor, modelled: crayon_vtk.model.shadow_map against
``enable_shadows()`` pixels."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.model.pixel_probe import read_vertex_pixels
from crayon_vtk.model.render import mesh_actor, set_scene_lights
from crayon_vtk.model.shading import Effects, Frame, LightArrays, shade
from crayon_vtk.model.shadow_map import ShadowMaps, ShadowTerm, creates_shadow, prop_bounds

W = 600
MATERIAL = cv.Material(ambient=0.1, diffuse=0.7, specular=0.2, specular_power=15)
#: a vertex counts as shadowed when a shadow takes more than this share of its lights' light
SHADOWED = 0.15
#: strongly lit: the shadow-blind model is above this grey level
STRONG = 0.5
#: a shadow edge: some factor within two rings differs by more than this
EDGE_STEP = 0.2

# name: (parts as (mesh, offset[, scale]), light directions from the centre, view direction)
SCENES = {
    "pelvis, one spot": (
        [("pelvis_left_vhf.ply", (0, 0, 0))],
        [(0.387, 0.72, -0.576)],
        (0.834, 0.375, -0.406),
    ),
    "sacrum, two spots": (
        [("sacrum_vhf.ply", (0, 0, 0))],
        [(-0.917, 0.378, 0.127), (0.346, -0.101, -0.933)],
        (-0.498, 0.733, -0.464),
    ),
    "sacrum shadows pelvis": (
        [("pelvis_left_vhf.ply", (0, 0, 0)), ("sacrum_vhf.ply", (0.13, 0, 0))],
        [(0.967, -0.045, -0.252)],
        (0.759, -0.592, -0.27),
    ),
    # in millimetres the light actors no longer dominate the scene box: harder shadows
    "sacrum shadows pelvis, mm": (
        [("pelvis_left_vhf.ply", (0, 0, 0), 1000.0), ("sacrum_vhf.ply", (130, 0, 0), 1000.0)],
        [(0.967, -0.045, -0.252)],
        (0.759, -0.592, -0.27),
    ),
}


def _rings(values, edges, rings=2):
    """Max and min of ``values`` (n,) over each vertex's ``rings``-ring."""
    hi, lo = values.copy(), values.copy()
    for _ in range(rings):
        h, low = hi.copy(), lo.copy()
        for a, b in ((edges[:, 0], edges[:, 1]), (edges[:, 1], edges[:, 0])):
            np.maximum.at(h, a, hi[b])
            np.minimum.at(low, a, lo[b])
        hi, lo = h, low
    return hi, lo


def _scene_mesh(load, parts) -> pv.PolyData:
    """The parts merged: ``(name, offset)`` or ``(name, offset, scale)``, scaled first."""
    meshes = []
    for name, offset, *scale in parts:
        mesh = load(name)
        mesh.points *= scale[0] if scale else 1.0
        meshes.append(mesh.translate(offset))
    scene = meshes[0]
    for other in meshes[1:]:
        scene = scene.merge(other)
    return scene


def compare(
    scene: pv.PolyData, light_dirs, view, *, hidden: pv.PolyData | None = None, **options
) -> dict:
    """Render ``scene`` with VTK's shadows on and compare the model at the visible vertices.

    ``hidden``: a mesh added as an invisible actor; it casts nothing but its bounds count in
    the baker's scene box (the model gets them from :func:`prop_bounds`). ``naive_p90`` is
    then the error of a model that leaves them out. ``options`` go to :class:`ShadowMaps`.
    """
    d = cv.LightDesigner(scene, material=MATERIAL)
    pm = d.prepared
    c, r = pm.center, pm.diagonal
    lights = [
        cv.Spotlight(
            position=c + 0.9 * r * np.asarray(u) / np.linalg.norm(u),
            focal_point=c,
            cone_angle=50.0,
            intensity=1.0 / np.sqrt(len(light_dirs)),
        )
        for u in light_dirs
    ]
    view = np.asarray(view) / np.linalg.norm(view)
    up = np.cross(view, [0.0, 0.0, 1.0] if abs(view[2]) < 0.9 else [1.0, 0.0, 0.0])
    p = pv.Plotter(off_screen=True, window_size=(W, W))
    try:
        p.ren_win.SetMultiSamples(0)
        p.disable_anti_aliasing()
        p.add_actor(mesh_actor(d.mesh, MATERIAL))
        if hidden is not None:
            ghost = mesh_actor(hidden, MATERIAL)
            ghost.SetVisibility(False)
            p.add_actor(ghost, reset_camera=False)
        set_scene_lights(p, lights)
        p.camera.position = c + 2.5 * r * view
        p.camera.focal_point = c
        p.camera.up = up
        p.reset_camera()
        p.enable_shadows()
        eye = np.asarray(p.camera.position)
        vp = read_vertex_pixels(p, pm.points, pm.normals, eye, pm.faces)
        window = p.ren_win.GetClassName()
        background = p.renderer.GetBackground()[0]
        options = {"background": background, "bounds": prop_bounds(p.renderer), **options}
        maps = ShadowMaps(d.mesh, **options)
    finally:
        p.close()
    S = maps.factors(lights, pm.points)
    maps.close()
    naive = ShadowMaps(d.mesh, background=background)
    S_naive = naive.factors(lights, pm.points) if hidden is not None else S
    naive.close()
    X, arrays = d.frame.to_local(pm.points), LightArrays.from_spotlights(lights, d.frame)
    effects = Effects.for_scene(lights, MATERIAL)

    def model(shadow):
        c = shade(
            X,
            pm.normals,
            arrays,
            MATERIAL,
            eye=d.frame.to_local(eye),
            effects=effects,
            shadow=shadow,
        )
        return np.clip(c, 0.0, 1.0)

    lit, blind, dark, lit_naive = model(S), model(None), model(np.zeros_like(S)), model(S_naive)
    # silhouettes (a back-facing incident triangle, two rings around it): pixels mix surfaces
    a, b, e = (pm.points[pm.faces[:, i]] for i in range(3))
    back = np.einsum("ij,ij->i", np.cross(b - a, e - a), eye - a) <= 0
    near_silhouette = np.zeros(len(pm.points))
    near_silhouette[pm.faces[back].ravel()] = 1.0
    keep = vp.visible & (_rings(near_silhouette, pm.edges)[0] == 0)
    hi, lo = _rings(S.min(axis=1), pm.edges)
    strong = keep & (blind > STRONG) & (hi - lo <= EDGE_STEP)
    threshold = blind - SHADOWED * (blind - dark)
    vtk_shadowed, model_shadowed = vp.value < threshold, lit < threshold
    err, blind_err, naive_err = (np.abs(vp.value - m)[keep] * 255 for m in (lit, blind, lit_naive))
    return {
        "window": window,
        "visible": int(keep.sum()),
        "strong": int(strong.sum()),
        "vtk_shadowed": float(vtk_shadowed[strong].mean()),
        "agreement": float(np.mean(vtk_shadowed[strong] == model_shadowed[strong])),
        "blind_agreement": float(np.mean(~vtk_shadowed[strong])),
        "median": float(np.median(err)),
        "p90": float(np.percentile(err, 90)),
        "blind_p90": float(np.percentile(blind_err, 90)),
        "naive_p90": float(np.percentile(naive_err, 90)),
        "in_range": bool(np.all((S >= 0) & (S <= 1))),
    }


def assert_matches_vtk(stats: dict, name: str) -> None:
    assert stats["strong"] >= 80, f"{name}: only {stats['strong']} strongly lit vertices"
    assert stats["in_range"]
    assert stats["agreement"] >= 0.95, f"{name}: {stats}"
    assert stats["median"] <= 2.0, f"{name}: {stats}"
    assert stats["p90"] <= 8.0, f"{name}: {stats}"
    # the scene must exercise shadows: VTK darkens strongly lit vertices the blind model lights
    assert stats["vtk_shadowed"] >= 0.03, f"{name}: {stats}"
    assert stats["blind_p90"] > stats["p90"] + 0.5, f"{name}: {stats}"


@pytest.mark.gl
@pytest.mark.parametrize("name", list(SCENES))
def test_model_predicts_vtk_shadowed_pixels(gl_context, real_mesh, name):
    parts, light_dirs, view = SCENES[name]
    stats = compare(_scene_mesh(real_mesh, parts), light_dirs, view)
    assert_matches_vtk(stats, name)


@pytest.mark.gl
def test_hidden_props_count_in_the_scene_box(gl_context, real_mesh):
    """The baker fits its cameras to every prop's bounds, visible or not: prop_bounds."""
    parts, light_dirs, view = SCENES["sacrum shadows pelvis"]
    far_away = pv.Sphere(radius=0.05, center=(0.0, 0.0, 8.0))
    stats = compare(_scene_mesh(real_mesh, parts), light_dirs, view, hidden=far_away)
    assert_matches_vtk(stats, "with a hidden actor")
    assert stats["naive_p90"] > stats["p90"] + 2.0, stats


def _kit_model(mesh, lights, camera, shadow, material):
    """Grey level of a diffuse-only mesh under directional lights (pyvista's light kit)."""
    from vtkmodules.vtkRenderingCore import vtkLight

    rgb = np.full((mesh.n_points, 3), material.ambient)
    normals = mesh.point_data["Normals"]
    for j, light in enumerate(lights):
        placed = vtkLight()
        placed.DeepCopy(light)
        if placed.LightTypeIsCameraLight():
            placed.SetTransformMatrix(camera.GetCameraLightTransformMatrix())
        a = np.subtract(placed.GetTransformedFocalPoint(), placed.GetTransformedPosition())
        df = np.maximum(0.0, -(normals @ (a / np.linalg.norm(a))))
        colour = np.asarray(placed.GetDiffuseColor()) * placed.GetIntensity()
        rgb += material.diffuse * (df * shadow[:, j])[:, None] * colour
    return np.clip(rgb, 0.0, 1.0).mean(axis=1)


@pytest.mark.gl
def test_light_kit_directional_lights_cast_vtk_shadows(gl_context, real_mesh, plotter):
    """pyvista's default lights: 4 directional camera lights get orthographic maps."""
    d = cv.LightDesigner(real_mesh("sacrum_vhf.ply"))
    mesh = d.mesh
    material = cv.Material(ambient=0.05, diffuse=0.9, specular=0.0, specular_power=1)
    plotter.window_size = (W, W)
    plotter.add_actor(mesh_actor(mesh, material))
    plotter.camera_position = "iso"
    plotter.reset_camera()
    plotter.enable_shadows()
    lights = list(plotter.renderer.lights)
    assert [creates_shadow(light) for light in lights] == [False, True, True, True, True]
    vp = read_vertex_pixels(
        plotter, mesh.points, mesh.point_data["Normals"], plotter.camera.position
    )
    maps = ShadowMaps(mesh, background=plotter.renderer.GetBackground()[0])
    S = maps.factors(lights, mesh.points, camera=plotter.camera)
    cams = maps.light_cameras(lights, camera=plotter.camera)
    assert cams[0] is None and all(c.parallel for c in cams[1:])
    assert np.all(S[:, 0] == 1.0)
    err = np.abs(vp.value - _kit_model(mesh, lights, plotter.camera, S, material))[vp.visible]
    blind = np.ones_like(S)
    blind_err = np.abs(vp.value - _kit_model(mesh, lights, plotter.camera, blind, material))
    err, blind_err = err * 255, blind_err[vp.visible] * 255
    assert vp.visible.sum() > 500
    assert np.median(err) <= 2.0 and np.percentile(err, 90) <= 8.0, np.percentile(err, [50, 90])
    assert np.percentile(blind_err, 90) > 3 * np.percentile(err, 90) + 1.0


@pytest.mark.gl
def test_wide_cones_and_the_headlight_cast_no_shadow(gl_context, real_mesh, plotter):
    """VTK bakes no map for a positional light with a cone of 90 degrees or more."""
    d = cv.LightDesigner(real_mesh("pelvis_left_vhf.ply"), material=MATERIAL)
    c, r = d.prepared.center, d.prepared.diagonal
    wide = [
        cv.Spotlight(position=c + r * np.array([0.9, 0.4, -0.2]), focal_point=c, cone_angle=a)
        for a in (90.0, 120.0)
    ]
    maps = ShadowMaps(d.mesh)
    assert not any(creates_shadow(s) for s in wide)
    assert np.all(maps.factors(wide, d.mesh.points) == 1.0)
    assert maps.bakes == 0
    headlight = pv.Light(light_type="headlight")
    assert np.all(maps.factors([headlight], d.mesh.points) == 1.0)
    # and VTK's pixels under such a light do not change when shadows are turned on
    plotter.add_actor(mesh_actor(d.mesh, MATERIAL))
    set_scene_lights(plotter, wide[:1])
    plotter.camera_position = "iso"
    plotter.reset_camera()
    before = plotter.screenshot(return_img=True)
    plotter.enable_shadows()
    after = plotter.screenshot(return_img=True)
    assert np.array_equal(before, after)


@pytest.mark.gl
def test_factors_are_bounded_finite_and_deterministic(gl_context, real_mesh):
    mesh = cv.LightDesigner(real_mesh("pelvis_left_vhf.ply")).mesh
    c, r = np.asarray(mesh.center), mesh.length
    lights = [
        cv.Spotlight(position=c + r * np.asarray(u), focal_point=c, cone_angle=a)
        for u, a in (((0.8, 0.3, -0.4), 30.0), ((-0.2, 0.9, 0.5), 60.0), ((0, 0, 1.0), 89.0))
    ]
    maps = ShadowMaps(mesh)
    first = maps.factors(lights, mesh.points)
    second = maps.factors(lights, mesh.points)
    assert first.shape == (mesh.n_points, 3)
    assert np.all(np.isfinite(first)) and first.min() >= 0.0 and first.max() <= 1.0
    assert np.array_equal(first, second)
    cam = maps.light_cameras(lights)[0]  # the sparse look-up reads the same texels
    full = maps.sample(cam, maps.bake(cam), mesh.points)
    assert np.array_equal(maps.bake_and_sample(cam, mesh.points), full)
    assert np.array_equal(full, first[:, 0])
    assert first.min() < 0.5 and np.mean(first < 0.9) > 0.05  # it shadows something
    # the light's shadow attenuation a: 1 - a + a * factor
    half = lights[0].to_vtk()
    half.SetShadowAttenuation(0.5)
    assert np.allclose(
        maps.factors([half] + lights[1:], mesh.points)[:, 0], 0.5 + 0.5 * first[:, 0]
    )


@pytest.mark.gl
def test_shadow_term_reuses_unmoved_lights_and_rebakes_moved_ones(gl_context, real_mesh):
    d = cv.LightDesigner(real_mesh("pelvis_left_vhf.ply"))
    mesh, frame = d.mesh, d.frame
    c, r = d.prepared.center, d.prepared.diagonal
    lights = [
        cv.Spotlight(position=c + r * np.asarray(u), focal_point=c, cone_angle=40.0)
        for u in ((0.8, 0.3, -0.4), (-0.2, 0.9, 0.5))
    ]
    points = mesh.points[::7]
    # with pyvista's light actors the scene box, and so every map, follows every light:
    # this scene's box is the mesh's alone so that one light's move leaves the other's map
    maps = ShadowMaps(mesh, light_actors=False)
    term = ShadowTerm(maps, points, frame)
    rig = LightArrays.from_spotlights(lights, frame)
    first = term.factors(rig)
    assert (term.bakes, term.reuses) == (2, 0)
    assert np.allclose(first, maps.factors(lights, points), atol=1e-6)
    assert np.array_equal(term.factors(rig), first) and term.bakes == 2
    # a line-search step inside the tolerance reuses; a real move rebakes that light only
    step = LightArrays.from_spotlights(lights, frame)
    step.position = step.position + 2e-4
    assert np.array_equal(term.factors(step), first) and term.bakes == 2
    moved = [lights[0].replace(position=tuple(np.add(lights[0].position, 0.05 * r))), lights[1]]
    again = term.factors(LightArrays.from_spotlights(moved, frame))
    assert term.bakes == 3 and np.array_equal(again[:, 1], first[:, 1])
    assert np.allclose(again, maps.factors(moved, points), atol=1e-6)
    assert np.abs(again[:, 0] - first[:, 0]).max() > 0.05  # the moved light's shadow moved
    # a cone change beyond 0.1 degree rebakes too; a light that casts none never bakes
    coned = LightArrays.from_spotlights([lights[0].replace(cone_angle=41.0)], frame)
    term.factors(coned)
    assert term.bakes == 4
    term.factors(LightArrays.from_spotlights([lights[0].replace(cone_angle=95.0)], frame))
    assert term.bakes == 4


def test_bad_input_raises_named_errors():
    from vtkmodules.vtkRenderingCore import vtkLight

    with pytest.raises(cv.CrayonError):
        ShadowMaps(pv.ImageData(dimensions=(2, 2, 2)))
    with pytest.raises(cv.CrayonError):
        ShadowMaps(pv.Sphere(), resolution=0)
    with pytest.raises(cv.CrayonError):
        ShadowTerm(
            ShadowMaps(pv.Sphere()),
            np.zeros((1, 3)),
            Frame(np.zeros(3), 1.0),
            shadow_attenuation=2.0,
        )
    camera_light = vtkLight()
    camera_light.SetLightTypeToCameraLight()
    with pytest.raises(cv.CrayonError, match="camera"):
        ShadowMaps(pv.Sphere()).light_cameras([camera_light])
    with pytest.raises(cv.CrayonError):
        ShadowMaps(pv.Sphere()).light_cameras(["not a light"])


@pytest.mark.gl
def test_matches_vtk_under_osmesa_in_a_child_process(gl_context, real_mesh):
    """The same model-vs-pixel comparison with VTK's OSMesa window (software GL)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path_ = os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))
    real_mesh("pelvis_left_vhf.ply")  # skip (fail under CI=true) without the meshes
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkOSOpenGLRenderWindow", PYTHONPATH=path_)
    proc = subprocess.run(
        [sys.executable, __file__, "--child", "sacrum shadows pelvis"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    stats = json.loads(proc.stdout.strip().splitlines()[-1])
    assert stats["window"] == "vtkOSOpenGLRenderWindow"
    assert_matches_vtk(stats, "OSMesa")


def _child_main(name: str) -> None:
    from tests.conftest import mesh_path

    parts, light_dirs, view = SCENES[name]
    stats = compare(_scene_mesh(lambda n: pv.read(mesh_path(n)), parts), light_dirs, view)
    print(json.dumps(stats))


if __name__ == "__main__" and sys.argv[1:2] == ["--child"]:
    pv.OFF_SCREEN = True
    _child_main(sys.argv[2])
