"""Spotlight <-> vtkLight, validation, and lights JSON files."""

import json

import numpy as np
import pytest
import pyvista as pv
from vtkmodules.vtkRenderingCore import VTK_LIGHT_TYPE_SCENE_LIGHT, vtkLight

import crayon_vtk as cv
from crayon_vtk import InvalidLightError, LightFileError, Spotlight
from crayon_vtk.exchange.light_file import lights_to_json, parse_lights


def test_to_vtk_is_a_positional_scene_spotlight():
    s = Spotlight(
        position=(1, 2, 3),
        focal_point=(0, 0, 0),
        intensity=0.7,
        cone_angle=22.5,
        exponent=2,
        attenuation=(1, 0.1, 0.01),
        color=(1, 0.9, 0.8),
    )
    light = s.to_vtk()
    assert isinstance(light, pv.Light)
    assert light.GetPositional() and light.GetLightType() == VTK_LIGHT_TYPE_SCENE_LIGHT
    assert light.GetPosition() == (1, 2, 3) and light.GetConeAngle() == 22.5
    assert light.GetIntensity() == 0.7 and light.GetExponent() == 2
    assert light.GetAttenuationValues() == (1, 0.1, 0.01)
    assert Spotlight.from_vtk(light) == s


def test_from_vtk_of_any_positional_vtk_light_is_exact():
    light = vtkLight()
    light.SetPositional(True)
    light.SetPosition(0.1, -3, 7.25)
    light.SetFocalPoint(1, 1, 1)
    light.SetConeAngle(44.0)
    light.SetIntensity(0.33)
    s = Spotlight.from_vtk(light)
    back = s.to_vtk()
    for getter in (
        "GetPosition",
        "GetFocalPoint",
        "GetConeAngle",
        "GetIntensity",
        "GetExponent",
        "GetAttenuationValues",
        "GetDiffuseColor",
    ):
        assert getattr(back, getter)() == getattr(light, getter)()


def test_directional_light_is_refused():
    light = vtkLight()
    light.SetPositional(False)
    with pytest.raises(InvalidLightError, match="directional"):
        Spotlight.from_vtk(light)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        (dict(position=(0, 0, 0), focal_point=(0, 0, 0)), "coincide"),
        (dict(position=(np.nan, 0, 1)), "finite"),
        (dict(intensity=-1e9), "intensity"),
        (dict(intensity=1e9), "intensity"),
        (dict(cone_angle=0), "cone_angle"),
        (dict(cone_angle=200), "cone_angle"),
        (dict(position=(1, 2)), "three numbers"),
        (dict(intensity="bright"), "number"),
        (dict(attenuation=(0, 0, 0)), "attenuation"),
        (dict(color=(2, 0, 0)), "color"),
    ],
)
def test_bad_spotlights_raise(kwargs, message):
    with pytest.raises(InvalidLightError, match=message):
        Spotlight(**kwargs)


def test_default_light_covers_the_model():
    d = cv.LightDesigner(pv.Sphere())
    s = d.lights[0]
    assert np.linalg.norm(np.subtract(s.position, d.prepared.center)) == pytest.approx(
        d.prepared.diagonal
    )
    to_pts = d.prepared.points - np.asarray(s.position)
    cosang = to_pts @ s.direction / np.linalg.norm(to_pts, axis=1)
    assert np.all(cosang >= np.cos(np.radians(s.cone_angle)))


def test_save_load_round_trip(tmp_path):
    d = cv.LightDesigner(pv.Sphere(), material=cv.Material(specular=0.2))
    d.lights = d.lights + [Spotlight(position=(0, 0, 4), focal_point=(0, 0.1, 0), cone_angle=12.3)]
    path = d.save(tmp_path / "rig.json")
    assert cv.load_lights(path) == d.lights
    doc = json.loads(path.read_text())
    assert doc["version"] == 1 and doc["material"]["specular"] == 0.2


GOOD = json.loads(lights_to_json([Spotlight()]))


def variant(**top):
    doc = json.loads(json.dumps(GOOD))
    doc.update(top)
    return json.dumps(doc)


def light_variant(**fields):
    doc = json.loads(json.dumps(GOOD))
    doc["lights"][0].update(fields)
    return json.dumps(doc)


@pytest.mark.parametrize(
    "text,message",
    [
        ("{", "not valid JSON"),
        ("[]", "top level"),
        (json.dumps(GOOD)[:-10], "not valid JSON"),
        (variant(version=2), "unsupported version"),
        (variant(version=True), "unsupported version"),
        (variant(format="other"), "format"),
        (variant(lights={}), "must be a list"),
        (variant(lights=[1]), "must be an object"),
        (light_variant(intensity=1e400), "finite|intensity"),
        (light_variant(intensity=10**400), "too large|intensity"),
        (light_variant(position=[1, 2, "x"]), "position"),
        (light_variant(cone_angle=-5), "cone_angle"),
        (light_variant(evil="payload"), "unknown keys"),
        (
            '{"format": "crayon-vtk-lights", "version": 1, "lights": [{"position": [0,0,NaN], '
            '"focal_point": [0,0,0], "intensity": 1, "cone_angle": 30}]}',
            "non-finite",
        ),
        (variant(lights=[GOOD["lights"][0]] * 65), "limit"),
        ("[" * 100000 + "]" * 100000, "not valid JSON|top level"),
    ],
)
def test_bad_light_files_raise_light_file_error(text, message):
    with pytest.raises(LightFileError, match=message):
        parse_lights(text)


def test_failed_load_changes_nothing(tmp_path):
    d = cv.LightDesigner(pv.Sphere())
    before = d.lights
    bad = tmp_path / "bad.json"
    bad.write_text(light_variant(cone_angle=500))
    with pytest.raises(LightFileError):
        d.lights = cv.load_lights(bad)
    assert d.lights == before
    with pytest.raises(LightFileError, match="cannot read"):
        cv.load_lights(tmp_path / "missing.json")
