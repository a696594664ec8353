"""glTF export: the rig as KHR_lights_punctual, read back by VTK's own importer.

The pixel comparisons are VTK against VTK: the design as the plotter shows it, and the file
as ``pv.Plotter().import_gltf`` shows it, from the same camera.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.data import frog_skeleton
from crayon_vtk.errors import ExportError, InvalidArgumentError
from crayon_vtk.exchange.gltf import NODE_SCALE, export_gltf, inner_cone, rotation_to

from .conftest import mesh_path

WINDOW = (240, 240)


def _screenshot(plotter, camera) -> np.ndarray:
    plotter.ren_win.SetMultiSamples(0)
    plotter.set_background("black")
    plotter.camera_position = camera
    return plotter.screenshot(return_img=True).astype(float)


def _original(designer):
    """(image, camera position, pv.Camera) of the design as ``add_to`` shows it."""
    p = pv.Plotter(off_screen=True, window_size=WINDOW)
    designer.add_to(p)
    p.camera_position = "iso"
    camera = p.camera_position
    image = _screenshot(p, camera)
    return image, camera, p


def _imported(path, camera, *, phong: bool):
    """VTK's render of the file; ``phong`` puts the file's own Phong levels back.

    VTK's importer shades glTF materials physically based (PBR, sRGB-encoded); ``phong``
    gives each imported actor the ambient/diffuse the file's material extras name and each
    light the VTK intensity its extras name, so only the light mapping (position,
    direction, cone, exponent, colour) stays as VTK's importer read it.
    """
    document = json.loads(path.read_text())
    q = pv.Plotter(off_screen=True, window_size=WINDOW, lighting="none")
    q.import_gltf(str(path))
    if phong:
        extras = document["materials"][0]["extras"]
        for actor in q.renderer.GetActors():
            prop = actor.GetProperty()
            prop.SetInterpolationToPhong()
            prop.SetAmbient(extras["vtk_ambient"])
            prop.SetDiffuse(extras["vtk_diffuse"])
            prop.SetSpecular(0.0)
            prop.BackfaceCullingOff()
        entries = document["extensions"]["KHR_lights_punctual"]["lights"]
        lights = list(q.renderer.lights)
        assert len(lights) == len(entries)
        for light, entry in zip(lights, entries):
            light.SetIntensity(entry["extras"]["vtk_intensity"])
    image = _screenshot(q, camera)
    q.close()
    return image


def _difference(a, b) -> np.ndarray:
    """Per-pixel worst channel difference in 1/255 over the pixels either render covers."""
    covered = (a.sum(-1) > 0) | (b.sum(-1) > 0)
    return np.abs(a - b).max(-1)[covered]


def _round_trip(designer, path, *, phong: bool = True) -> np.ndarray:
    image, camera, p = _original(designer)
    export_gltf(designer, path, camera=p.camera)
    p.close()
    return _difference(image, _imported(path, camera, phong=phong))


def _hard_rig(designer, n: int) -> list:
    """``n`` exponent-1 spots around the default light, aimed at the model's centre."""
    base = designer.default_light()
    center = np.asarray(designer.prepared.center)
    offset = np.subtract(base.position, center)
    rigs = []
    for k in range(n):
        angle = 2 * math.pi * k / 3
        c, s = math.cos(angle), math.sin(angle)
        rotated = np.array(
            [c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], offset[2]]
        )
        rigs.append(
            base.replace(
                position=center + rotated, exponent=1.0, cone_angle=40.0, intensity=0.6 / n**0.5
            )
        )
    return rigs


@pytest.fixture(scope="module")
def bunny():
    return pv.read(mesh_path("stanford_bunny.ply"))


@pytest.mark.parametrize("n", [1, 3])
def test_round_trip_real_mesh_within_4_of_255(bunny, tmp_path, gl_context, n):
    d = cv.LightDesigner(bunny, spots="hard")
    d.lights = _hard_rig(d, n)
    diff = _round_trip(d, tmp_path / "bunny.gltf")
    print(f"bunny, {n} spot(s): median {np.median(diff):.1f}/255, p90 {np.percentile(diff, 90)}")
    assert np.median(diff) <= 4.0
    assert np.percentile(diff, 90) <= 8.0


def test_round_trip_frog_within_4_of_255(tmp_path, gl_context):
    d = cv.LightDesigner(frog_skeleton(), spots="hard")
    d.lights = _hard_rig(d, 2)
    diff = _round_trip(d, tmp_path / "frog.gltf")
    print(f"frog, 2 spots: median {np.median(diff):.1f}/255")
    assert np.median(diff) <= 4.0


def test_cone_exponent_mapping_error(bunny, tmp_path, gl_context):
    """The mapping's error by cone and exponent (VTK's importer reads no exponent)."""
    d = cv.LightDesigner(bunny, spots="hard")
    base = _hard_rig(d, 1)[0]
    rows = {}
    for cone in (25.0, 45.0, 70.0):
        for exponent in (1.0, 2.0, 8.0):
            d.lights = [base.replace(cone_angle=cone, exponent=exponent)]
            diff = _round_trip(d, tmp_path / "cone.gltf")
            rows[cone, exponent] = (float(np.median(diff)), float(diff.max()))
    for (cone, exponent), (median, worst) in rows.items():
        print(f"cone {cone:4.0f} exponent {exponent:3.0f}: median {median:5.1f} worst {worst:5.0f}")
    assert all(rows[c, 1.0][0] <= 1.0 for c in (25.0, 45.0, 70.0))
    # the exponent the importer drops shows, and grows with the exponent
    assert all(rows[c, 2.0][0] <= 6.0 for c in (25.0, 45.0, 70.0))
    assert all(rows[c, 8.0][0] > rows[c, 2.0][0] for c in (25.0, 45.0, 70.0))


def test_round_trip_through_vtk_pbr_is_measured(bunny, tmp_path, gl_context):
    """Without the Phong levels put back: VTK's PBR import, sRGB curve against Phong's line."""
    d = cv.LightDesigner(bunny, spots="hard")
    d.lights = _hard_rig(d, 1)
    diff = _round_trip(d, tmp_path / "pbr.gltf", phong=False)
    print(f"bunny through VTK's PBR import: median {np.median(diff):.1f}/255")
    assert np.median(diff) <= 20.0


def test_lights_document(bunny, tmp_path):
    d = cv.LightDesigner(bunny, spots="hard")
    d.lights = _hard_rig(d, 3)
    path = export_gltf(d, tmp_path / "rig.gltf")
    doc = json.loads(path.read_text())
    assert "KHR_lights_punctual" in doc["extensionsUsed"]
    lights = doc["extensions"]["KHR_lights_punctual"]["lights"]
    assert [entry["type"] for entry in lights] == ["spot"] * 3
    roots = doc["scenes"][doc["scene"]]["nodes"]
    carriers = [i for i, n in enumerate(doc["nodes"]) if "extensions" in n]
    assert set(carriers) <= set(roots) and len(carriers) == 3
    for i, spot in zip(carriers, d.lights):
        node = doc["nodes"][i]
        np.testing.assert_allclose(node["translation"], spot.position)
        x, y, z, w = node["rotation"]
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        np.testing.assert_allclose(rot @ [0.0, 0.0, -1.0], spot.direction, atol=1e-12)
        cone = lights[carriers.index(i)]["spot"]
        assert cone["outerConeAngle"] == pytest.approx(math.radians(spot.cone_angle))
        assert 0.0 <= cone["innerConeAngle"] < cone["outerConeAngle"]
    assert doc["materials"][0]["doubleSided"] is True


def test_importer_puts_the_light_where_it_was_designed(bunny, tmp_path):
    """VTK's importer places a light at its node's (0, 0, 1): the node's scale cancels that."""
    d = cv.LightDesigner(bunny, spots="hard")
    d.lights = _hard_rig(d, 2)
    path = export_gltf(d, tmp_path / "where.gltf")
    q = pv.Plotter(off_screen=True, lighting="none")
    q.import_gltf(str(path))
    got = sorted(tuple(light.GetTransformedPosition()) for light in q.renderer.lights)
    want = sorted(spot.position for spot in d.lights)
    throw = max(np.linalg.norm(np.subtract(s.focal_point, s.position)) for s in d.lights)
    np.testing.assert_allclose(got, want, atol=2 * NODE_SCALE * throw)
    for light in q.renderer.lights:
        assert light.GetConeAngle() == pytest.approx(40.0)
    q.close()


def test_fixed_lights_exported_where_the_camera_puts_them(bunny, tmp_path):
    """A scene's light kit: camera lights frozen for the designer's camera, as directionals."""
    p = pv.Plotter(off_screen=True)
    p.add_mesh(bunny, smooth_shading=True)
    p.camera_position = "xy"
    d = cv.LightDesigner(p)
    kinds = [f.kind for f in d.fixed_lights]
    path = export_gltf(d, tmp_path / "kit.gltf")
    doc = json.loads(path.read_text())
    lights = doc["extensions"]["KHR_lights_punctual"]["lights"]
    assert len(lights) == len(kinds) + len(d.lights)
    camera = p.renderer.GetActiveCamera()
    carriers = [n for n in doc["nodes"] if "extensions" in n]
    for fixed, entry, node in zip(d.fixed_lights, lights, carriers):
        world = fixed.in_world(camera)
        assert entry["type"] == ("directional" if not world.positional else "spot")
        np.testing.assert_allclose(node["translation"], world.position, atol=1e-9)
    p.close()


def test_subtractive_rig_refused_by_name(bunny, tmp_path):
    d = cv.LightDesigner(bunny)
    key = d.lights[0]
    d.lights = [key, key.replace(intensity=-0.3)]
    with pytest.raises(ExportError, match=r"glTF cannot carry subtractive.*light 2 \(-0.3\)"):
        export_gltf(d, tmp_path / "sink.gltf")
    assert not (tmp_path / "sink.gltf").exists()


@pytest.mark.parametrize("path", ["rig.glb", "rig.json", 7])
def test_bad_path_refused(tmp_path, path):
    d = cv.LightDesigner(pv.Sphere())
    target = tmp_path / path if isinstance(path, str) else path
    with pytest.raises(InvalidArgumentError, match="path must"):
        export_gltf(d, target)


def test_not_a_designer_refused(tmp_path):
    with pytest.raises(InvalidArgumentError, match="designer must be a LightDesigner"):
        export_gltf(pv.Sphere(), tmp_path / "x.gltf")


def test_inner_cone_follows_the_exponent():
    outer = math.radians(40.0)
    inners = [inner_cone(outer, e) for e in (1.0, 4.0, 16.0)]
    assert inners[0] > inners[1] > inners[2] >= 0.0
    np.testing.assert_allclose(
        np.asarray(rotation_to((1.0, 0.0, 0.0))) ** 2 @ np.ones(4), 1.0, rtol=1e-12
    )
