"""The light file's JSON Schema: it validates every file the project writes, and the loader
refuses what it refuses, each naming the field.

The schema checks need ``jsonschema`` (the [test] extra); the loader's checks run without it.
"""

from __future__ import annotations

import copy
import json

import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.errors import LightFileError
from crayon_vtk.exchange.light_file import (
    MAX_LIGHTS,
    SCHEMA_FILE,
    VERSION,
    _parse_fixed,
    light_schema,
    lights_to_json,
    parse_lights,
)
from crayon_vtk.model.scene_lights import FixedLight

HAS_SWITCH = "on" in cv.Spotlight.__dataclass_fields__


@pytest.fixture(scope="module")
def validator():
    jsonschema = pytest.importorskip("jsonschema")
    schema = light_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _rig():
    soft = cv.Spotlight.soft(position=(2, 1, 3), focal_point=(0, 0, 0), cone_angle=40.0)
    rig = [
        soft,
        cv.Spotlight(position=(-3, 0.5, 1), intensity=0.3, cone_angle=25.0),  # hard
        soft.replace(intensity=-0.4, color=(1.0, 0.5, 0.25), attenuation=(1.0, 0.1, 0.01)),
        cv.Spotlight(position=(0, 4, 0), intensity=1.5, cone_angle=180.0, exponent=0.0),
    ]
    if HAS_SWITCH:
        rig.append(soft.replace(on=False, specular_color=(0.1, 0.2, 0.3), shadow_attenuation=0.4))
    return rig


def _files_the_project_writes(tmp_path):
    """(label, text) of lights files from every writer: designers, save_lights, the limits."""
    out = []
    p = pv.Plotter(off_screen=True)
    try:
        p.add_mesh(pv.Sphere(), smooth_shading=True)
        d = cv.LightDesigner(p, material={"specular": 0.4, "specular_power": 60.0})
        d.lights = _rig()
        out.append(("plotter designer with fixed lights", d.save(tmp_path / "scene.json")))
    finally:
        p.close()
    for spots in ("soft", "hard"):
        d = cv.LightDesigner(pv.Sphere(), spots=spots)
        out.append((f"default {spots} spot", d.save(tmp_path / f"{spots}.json")))
    many = [cv.Spotlight(position=(1, 0, i + 1)) for i in range(MAX_LIGHTS)]
    fixed = [FixedLight("scene", (0.0, 1.0, 0.0), (0.0, 0.0, 0.0), False, 0.5, (1, 1, 1))]
    path = cv.save_lights(tmp_path / "many.json", many, cv.Material(), fixed_lights=fixed)
    out.append(("64 lights, a directional fixed light, a material", path))
    out.append(("no material", cv.save_lights(tmp_path / "bare.json", _rig())))
    return [(label, path.read_text()) for label, path in out]


def test_the_schema_is_versioned_like_the_file():
    schema = light_schema()
    assert SCHEMA_FILE.is_file() and schema["$schema"].endswith("/draft/2020-12/schema")
    assert schema["properties"]["version"]["const"] == VERSION
    assert schema["$id"].endswith(f":{VERSION}") and f"version {VERSION}" in schema["title"]
    assert schema["properties"]["lights"]["maxItems"] == MAX_LIGHTS


def test_every_file_the_project_writes_validates(validator, tmp_path):
    files = _files_the_project_writes(tmp_path)
    for label, text in files:
        errors = [e.message for e in validator.iter_errors(json.loads(text))]
        assert errors == [], label
    # the optional fields are there to be checked
    scene = json.loads(files[0][1])
    assert scene["fixed_lights"] and scene["material"]["specular"] == 0.4
    assert any(light["intensity"] < 0 for light in scene["lights"])
    if HAS_SWITCH:
        assert {"on", "specular_color", "shadow_attenuation"} <= set(scene["lights"][-1])


GOOD = json.loads(
    lights_to_json(
        [cv.Spotlight(position=(0, 0, 3))],
        cv.Material(),
        {
            "fixed_lights": [
                FixedLight("headlight", (0, 0, 1), (0, 0, 0), False, 0.5, (1, 1, 1)).to_dict()
            ]
        },
    )
)


def _bad(where: str, key: str, value):
    """GOOD with ``key`` of ``where`` (top, light, fixed, material) set to ``value``."""
    doc = copy.deepcopy(GOOD)
    target = {
        "top": doc,
        "light": doc["lights"][0],
        "fixed": doc["fixed_lights"][0],
        "material": doc["material"],
    }[where]
    if value is _DROP:
        del target[key]
    else:
        target[key] = value
    return json.dumps(doc)


_DROP = object()
#: (where, key, value, the field both must name): files both the schema and the loader refuse.
BAD = [
    ("light", "position", ["1", "0", "0"], "position"),  # numbers as strings
    ("light", "focal_point", [True, 0, 0], "focal_point"),  # a boolean is not a number
    ("light", "color", [1, 1], "color"),
    ("light", "intensity", "0.5", "intensity"),
    ("light", "cone_angle", 0, "cone_angle"),
    ("light", "exponent", 200.0, "exponent"),
    ("light", "attenuation", [0, 0, 0], "attenuation"),
    ("light", "cone_angle", _DROP, "cone_angle"),
    ("light", "colour", [1, 1, 1], "colour"),
    ("light", "name", 42, "name"),
    ("light", "name", "x" * 201, "name"),
    ("fixed", "kind", "moon", "kind"),
    ("fixed", "positional", 1, "positional"),
    ("fixed", "intensity", None, "intensity"),
    ("fixed", "position", _DROP, "position"),
    ("material", "ambient", -0.1, "ambient"),
    ("material", "specular_power", 2000, "specular_power"),
    ("material", "shine", 1.0, "shine"),
    ("top", "camera", {}, "camera"),
]
if HAS_SWITCH:
    BAD += [
        ("light", "on", "yes", "on"),
        ("light", "shadow_attenuation", 1.5, "shadow_attenuation"),
        ("light", "specular_color", [2, 0, 0], "specular_color"),
    ]


def _load(text: str) -> None:
    """Everything the loaders check: :func:`parse_lights` and the fixed lights."""
    parse_lights(text)
    _parse_fixed(text, "<string>")


@pytest.mark.parametrize("where,key,value,field", BAD, ids=[f"{b[0]}-{b[1]}" for b in BAD])
def test_the_loader_refuses_a_bad_field_by_name(where, key, value, field):
    with pytest.raises(LightFileError, match=field):
        _load(_bad(where, key, value))


@pytest.mark.parametrize("where,key,value,field", BAD, ids=[f"{b[0]}-{b[1]}" for b in BAD])
def test_the_schema_refuses_what_the_loader_refuses(validator, where, key, value, field):
    errors = list(validator.iter_errors(json.loads(_bad(where, key, value))))
    assert errors, "the schema took a file the loader refuses"
    # the field is in the error's path (a bad value) or its message (a missing or extra key)
    named = [e for e in errors if field in e.absolute_path or field in e.message]
    assert named, [e.message for e in errors]


def test_a_name_per_light_is_accepted_and_ignored(validator):
    text = _bad("light", "name", "key light")
    text = json.dumps({**json.loads(text), "$schema": str(SCHEMA_FILE)})
    assert list(validator.iter_errors(json.loads(text))) == []
    (light,) = parse_lights(text)
    assert light == cv.Spotlight(position=(0, 0, 3))  # no name on the Spotlight
    named_fixed = _bad("fixed", "name", "kit headlight")
    assert [f.kind for f in _parse_fixed(named_fixed, "<string>")] == ["headlight"]
    assert "name" not in json.loads(lights_to_json([light]))["lights"][0]


def test_a_huge_bad_value_is_named_briefly():
    with pytest.raises(LightFileError) as info:
        parse_lights(_bad("light", "position", ["x" * 100000, 0, 0]))
    assert "position" in str(info.value) and len(str(info.value)) < 300
