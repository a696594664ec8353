"""Lights read the way VTK renders them: through their transform matrix (a glTF node's, one
set by hand), with their switch, both colours and their shadow attenuation."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
import pyvista as pv
from scipy.spatial.transform import Rotation
from vtkmodules.vtkCommonMath import vtkMatrix4x4
from vtkmodules.vtkRenderingCore import vtkLight

import crayon_vtk as cv
from crayon_vtk.model.pixel_probe import read_vertex_pixels
from crayon_vtk.model.render import set_scene_lights
from crayon_vtk.model.scene_lights import FixedLight, split_lights

W = 400
#: glTF node of the spot: a parent moved up 3, the spot node tilted 20 degrees about y.
PARENT_T = (0.0, 0.0, 3.0)
SPOT_T = (0.5, -0.3, 1.0)
SPOT_TILT_DEG = 20.0
#: A plane or a sphere hides none of itself: the depth test only has to drop silhouettes, and
#: the tight clipping range of a small scene spreads its depth over [0, 1] (about 3e-3 a pixel).
DEPTH = 1e-2


def _plotter() -> pv.Plotter:
    p = pv.Plotter(off_screen=True, window_size=(W, W))
    p.ren_win.SetMultiSamples(0)
    p.disable_anti_aliasing()
    p.set_background("black")
    return p


def _floor() -> pv.PolyData:
    return pv.Plane(i_size=6, j_size=6, i_resolution=30, j_resolution=30).triangulate()


def _gltf_plane_with_spot(path) -> None:
    """A glTF 2.0 file: a 6 x 6 plane (31 x 31 vertices, normals +z) and a KHR_lights_punctual
    spot on a child node (translated and tilted) of a translated node."""
    plane = _floor()
    points = np.asarray(plane.points, np.float32)
    normals = np.tile(np.float32([0, 0, 1]), (len(points), 1))
    faces = plane.faces.reshape(-1, 4)[:, 1:].astype(np.uint16).ravel()
    blob = points.tobytes() + normals.tobytes() + faces.tobytes()
    n_vec = points.nbytes
    views = [(0, n_vec), (n_vec, n_vec), (2 * n_vec, faces.nbytes)]
    quat = Rotation.from_euler("y", SPOT_TILT_DEG, degrees=True).as_quat()  # x, y, z, w
    doc = {
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {
            "KHR_lights_punctual": {
                "lights": [
                    {
                        "type": "spot",
                        "color": [1.0, 0.9, 0.8],
                        "intensity": 0.8,
                        "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.7},
                    }
                ]
            }
        },
        "scene": 0,
        "scenes": [{"nodes": [0, 2]}],
        "nodes": [
            {"name": "rig", "translation": list(PARENT_T), "children": [1]},
            {
                "name": "spot",
                "translation": list(SPOT_T),
                "rotation": quat.tolist(),
                "extensions": {"KHR_lights_punctual": {"light": 0}},
            },
            {"name": "floor", "mesh": 0},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
        "buffers": [
            {
                "byteLength": len(blob),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
            }
        ],
        "bufferViews": [{"buffer": 0, "byteOffset": o, "byteLength": n} for o, n in views],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": len(points),
                "type": "VEC3",
                "min": points.min(axis=0).tolist(),
                "max": points.max(axis=0).tolist(),
            },
            {"bufferView": 1, "componentType": 5126, "count": len(points), "type": "VEC3"},
            {"bufferView": 2, "componentType": 5123, "count": len(faces), "type": "SCALAR"},
        ],
    }
    path.write_text(json.dumps(doc))


def _rgb_error(p, d) -> np.ndarray:
    """|model - VTK| per channel in 1/255 at the interior vertices VTK shows."""
    pm = d.prepared
    eye = np.asarray(p.camera.position)
    pixels = read_vertex_pixels(p, pm.points, pm.normals, eye, pm.faces, depth_tolerance=DEPTH)
    seen = pixels.interior
    assert seen.sum() > 300
    model = d.colors(camera=p.camera)
    return np.abs(model[seen] - pixels.rgb[seen]) * 255.0


def _matrix(rotation_deg: tuple, translation: tuple) -> vtkMatrix4x4:
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", rotation_deg, degrees=True).as_matrix()
    m[:3, 3] = translation
    out = vtkMatrix4x4()
    out.DeepCopy(m.ravel())
    return out


def test_gltf_spot_on_a_node_is_modelled_where_vtk_renders_it(tmp_path):
    path = tmp_path / "spot.gltf"
    _gltf_plane_with_spot(path)
    p = _plotter()
    p.remove_all_lights()
    p.import_gltf(path, set_camera=False)
    for actor in p.renderer.actors.values():
        # the imported floor writes a depth buffer the pixel probe cannot read: the same plane
        # drawn by pyvista stands in for it (the light is the glTF's)
        actor.SetVisibility(False)
    p.add_mesh(_floor(), color="white", smooth_shading=True)
    p.camera_position = [(0, -4, 9), (0, 0, 0), (0, 1, 0)]
    p.reset_camera()
    try:
        (imported,) = list(p.renderer.GetLights())
        assert imported.GetTransformMatrix() is not None
        d = cv.LightDesigner(p)
        (spot,) = d.lights
        # the node's world matrix: parent translation, then the tilted child
        tilt = Rotation.from_euler("y", SPOT_TILT_DEG, degrees=True).as_matrix()
        origin = np.add(PARENT_T, SPOT_T)
        local = np.asarray(imported.GetPosition())
        np.testing.assert_allclose(spot.position, origin + tilt @ local, atol=1e-6)
        np.testing.assert_allclose(spot.direction, tilt @ (0, 0, -1), atol=1e-6)
        assert spot.intensity == pytest.approx(0.8) and spot.cone_angle == pytest.approx(
            np.degrees(0.7)
        )
        error = _rgb_error(p, d)
        assert np.median(error) <= 1.0, np.median(error)
        assert np.percentile(error, 90) <= 2.0
        lit = d.intensities(camera=p.camera)
        assert np.mean(lit > 0.05) > 0.3  # the spot lights much of the floor: not a dark match
    finally:
        p.close()


def test_a_hand_set_transform_matrix_is_modelled():
    """A spotlight and a directional scene light, each through a rotation and translation."""
    p = _plotter()
    p.add_mesh(
        pv.Sphere(theta_resolution=60, phi_resolution=60),
        color="white",
        specular=0.3,
        specular_power=20,
        smooth_shading=True,
    )
    p.remove_all_lights()
    spot = pv.Light(
        position=(0, 0, 1), focal_point=(0, 0, 0), light_type="scene light", positional=True
    )
    spot.cone_angle, spot.intensity = 35.0, 0.7
    spot.SetTransformMatrix(_matrix((30, -20, 10), (0.4, 0.3, 1.5)))
    sun = vtkLight()
    sun.SetLightTypeToSceneLight()
    sun.SetPosition(0, 0, 1)
    sun.SetFocalPoint(0, 0, 0)
    sun.SetIntensity(0.25)
    sun.SetTransformMatrix(_matrix((0, 70, 0), (5, 5, 5)))
    p.add_light(spot)
    p.renderer.AddLight(sun)
    p.camera_position = "xy"
    p.camera.elevation = 20
    try:
        d = cv.LightDesigner(p)
        (designed,) = d.lights
        assert designed.position == pytest.approx(spot.GetTransformedPosition())
        assert designed.focal_point == pytest.approx(spot.GetTransformedFocalPoint())
        (fixed,) = d.fixed_lights
        assert fixed.position == pytest.approx(sun.GetTransformedPosition())
        error = _rgb_error(p, d)
        assert np.median(error) <= 1.0, np.median(error)
        d.add_to(p)  # world-placed copies without matrices render the same
        assert np.median(_rgb_error(p, d)) <= 1.0
    finally:
        p.close()


def test_an_off_light_stays_off():
    mesh = pv.Sphere(theta_resolution=40, phi_resolution=40)
    on = cv.Spotlight(position=(-1, 1, 3), focal_point=(0, 0, 0), cone_angle=40, intensity=0.6)
    off = cv.Spotlight(position=(1, 1, 3), focal_point=(0, 0, 0), cone_angle=40, on=False)
    vtk_off = off.to_vtk()
    assert not vtk_off.GetSwitch() and cv.Spotlight.from_vtk(vtk_off) == off
    # not modelled: the off light changes nothing
    both = cv.LightDesigner(mesh, lights=[on, vtk_off])
    alone = cv.LightDesigner(both.prepared, lights=[on])
    np.testing.assert_array_equal(both.intensities(), alone.intensities())
    assert both.lights[1] == off and not both.lights[1].gray
    # a scene with the off light: kept (not designed), put back off by add_to
    p = _plotter()
    p.add_mesh(mesh, color="white", smooth_shading=True)
    p.remove_all_lights()
    p.add_light(on.to_vtk())
    p.add_light(off.to_vtk())
    try:
        before = p.screenshot(return_img=True).astype(int)
        d = cv.LightDesigner(p)
        assert d.lights == [on]
        assert [f.on for f in d.fixed_lights] == [False]
        d.add_to(p)
        switches = [bool(light.GetSwitch()) for light in p.renderer.lights]
        assert sorted(switches) == [False, True]
        after = p.screenshot(return_img=True).astype(int)
        assert np.abs(after - before).max() == 0
        set_scene_lights(p, [on, off])
        assert [bool(light.GetSwitch()) for light in p.renderer.lights] == [True, False]
    finally:
        p.close()


def test_an_all_off_scene_starts_from_the_default_light():
    """Only off lights in the plotter: the design starts lit, as it did before they were kept."""
    p = _plotter()
    p.add_mesh(pv.Sphere(), smooth_shading=True)
    for light in p.renderer.lights:
        light.switch_off()
    try:
        d = cv.LightDesigner(p)
        assert len(d.lights) == 1 and d.lights[0].on
        assert len(d.fixed_lights) == 5 and not any(f.on for f in d.fixed_lights)
    finally:
        p.close()


def test_round_trip_keeps_switch_colours_and_shadow_attenuation():
    s = cv.Spotlight(
        position=(1, 2, 3),
        focal_point=(0, 0.5, 0),
        intensity=0.4,
        cone_angle=25.0,
        exponent=3.0,
        attenuation=(1, 0.2, 0.05),
        color=(1.0, 0.9, 0.7),
        on=False,
        specular_color=(0.2, 0.4, 1.0),
        shadow_attenuation=0.35,
    )
    light = s.to_vtk()
    assert light.GetSpecularColor() == (0.2, 0.4, 1.0)
    assert light.GetShadowAttenuation() == pytest.approx(0.35) and not light.GetSwitch()
    assert cv.Spotlight.from_vtk(light) == s
    assert cv.Spotlight(**s.to_dict()) == s
    # the defaults stay out of the dict (files of plain lights are as before)
    plain = s.replace(on=True, specular_color=None, shadow_attenuation=1.0)
    assert set(plain.to_dict()) == {
        "position",
        "focal_point",
        "intensity",
        "cone_angle",
        "exponent",
        "attenuation",
        "color",
    }
    assert s.replace(specular_color=s.color).specular_color is None  # one spelling of "same"
    # any vtkLight: from_vtk then to_vtk renders the same light (world-placed)
    vtk = vtkLight()
    vtk.SetPositional(True)
    vtk.SetPosition(0, 0, 1)
    vtk.SetFocalPoint(0, 0, 0)
    vtk.SetSwitch(False)
    vtk.SetSpecularColor(1, 0, 0)
    vtk.SetShadowAttenuation(0.5)
    vtk.SetTransformMatrix(_matrix((10, 0, 0), (0, 0, 3)))
    back = cv.Spotlight.from_vtk(vtk).to_vtk()
    for getter in (
        "GetTransformedPosition",
        "GetTransformedFocalPoint",
        "GetSwitch",
        "GetDiffuseColor",
        "GetSpecularColor",
        "GetShadowAttenuation",
    ):
        assert getattr(back, getter)() == pytest.approx(getattr(vtk, getter)()), getter
    fixed = FixedLight.from_vtk(vtk)
    loaded = {k: tuple(v) if isinstance(v, list) else v for k, v in fixed.to_dict().items()}
    assert FixedLight(**loaded) == fixed  # as light_file reads it back
    assert FixedLight.from_vtk(fixed.to_vtk()) == fixed


def test_specular_colour_kept_and_lit_as_vtk_lights_it():
    """VTK's shader lights the highlight with the diffuse colour: a red specular colour changes
    no pixel, and the model of a scene with it matches VTK."""
    shots, errors = [], []
    for specular in [(1.0, 1.0, 1.0), (1.0, 0.0, 0.0)]:
        p = _plotter()
        p.add_mesh(pv.Sphere(), color="white", specular=0.8, specular_power=20, smooth_shading=True)
        p.remove_all_lights()
        light = cv.Spotlight(position=(1, 1, 3), focal_point=(0, 0, 0), cone_angle=40).to_vtk()
        light.SetSpecularColor(*specular)
        p.add_light(light)
        p.camera_position = "xy"
        try:
            d = cv.LightDesigner(p)
            assert d.lights[0].specular_color == (None if specular == (1, 1, 1) else specular)
            shots.append(p.screenshot(return_img=True).astype(int))
            errors.append(np.median(_rgb_error(p, d)))
        finally:
            p.close()
    assert shots[0].max() > 200 and np.abs(shots[0] - shots[1]).max() == 0
    assert max(errors) <= 1.0


def test_shadow_attenuation_reaches_the_shadow_model():
    from crayon_vtk.model.shadow_map import ShadowMaps

    ground = pv.Plane(i_size=4, j_size=4, i_resolution=20, j_resolution=20)
    scene = ground.merge(pv.Cube(center=(0, 0, 0.6)).triangulate())
    maps = ShadowMaps(scene, resolution=256)
    points = [(0.0, 0.0, 0.0), (1.5, 1.5, 0.0)]
    spot = cv.Spotlight(position=(0.5, 0.5, 3), focal_point=(0, 0, 0), cone_angle=45)
    full = maps.factors([spot], points)
    half = maps.factors([spot.replace(shadow_attenuation=0.5)], points)
    assert full[0, 0] < 0.1 and full[1, 0] == 1.0
    np.testing.assert_allclose(half, 0.5 + 0.5 * full, atol=1e-12)
    maps.close()


def test_split_lights_reads_each_kind_where_vtk_puts_it():
    matrix = _matrix((0, 0, 0), (0, 0, 3))
    scene = cv.Spotlight(position=(0, 0, 1), focal_point=(0, 0, 0)).to_vtk()
    scene.SetTransformMatrix(matrix)
    camera = pv.Light(position=(0, 0, 1), focal_point=(0, 0, 0), light_type="camera light")
    camera.SetTransformMatrix(matrix)  # the renderer replaces a camera light's matrix
    spots, fixed = split_lights([scene, camera])
    assert spots[0].position == (0.0, 0.0, 4.0) and spots[0].focal_point == (0.0, 0.0, 3.0)
    assert fixed[0].kind == "camera" and fixed[0].position == (0.0, 0.0, 1.0)
