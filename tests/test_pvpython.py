"""export_pvpython: the script recreates the rig in ParaView, checked with a stand-in paraview.

ParaView is not installable here, so the generated script runs against a small
``paraview.simple`` that knows the light proxy's Python names as ParaView's rendering.xml
declares them (group ``additional_lights``, labels ``Enable``, ``Coords``, ``Intensity``,
``Type``, ``Position``, ``FocalPoint``, ``DiffuseColor``, ``ConeAngle``, ``Radius``, ``Name``,
with the ``Coords`` and ``Type`` enumerations) and refuses any other name, as ParaView's
proxies do. Every recorded value is compared with the designer's lights.
"""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.errors import ExportError, InvalidArgumentError
from crayon_vtk.exchange.pvpython import export_pvpython, pvpython_script

#: The light proxy's Python names (labels in ParaView's Remoting/Views/Resources/rendering.xml).
LIGHT_NAMES = {"Enable", "Name", "Coords", "Intensity", "Type", "Position", "FocalPoint"}
LIGHT_NAMES |= {"DiffuseColor", "ConeAngle", "Radius"}
ENUMS = {
    "Coords": {"Headlight", "Camera", "Scene", "Ambient"},
    "Type": {"Directional", "Positional"},
}
DISPLAY_NAMES = {"Interpolation", "AmbientColor", "DiffuseColor", "SpecularColor"}
DISPLAY_NAMES |= {"Ambient", "Diffuse", "Specular", "SpecularPower"}
VIEW_NAMES = {"UseLight", "CameraPosition", "CameraFocalPoint", "CameraViewUp"}
VIEW_NAMES |= {"CameraViewAngle", "CameraParallelProjection", "CameraParallelScale"}


class _VtkLight:
    """What ``GetClientSideObject()`` gives: the two setters the script calls."""

    def __init__(self):
        self.exponent = self.attenuation = self.specular = self.shadow = None

    def SetExponent(self, value):
        self.exponent = value

    def SetAttenuationValues(self, a, b, c):
        self.attenuation = (a, b, c)

    def SetSpecularColor(self, r, g, b):
        self.specular = (r, g, b)

    def SetShadowAttenuation(self, value):
        self.shadow = value


class _Proxy:
    """A proxy that takes only its declared property names (ParaView refuses new attributes)."""

    def __init__(self, names, enums=None):
        object.__setattr__(self, "_names", names)
        object.__setattr__(self, "_enums", enums or {})
        object.__setattr__(self, "props", {})

    def __setattr__(self, name, value):
        if name not in self._names:
            raise AttributeError(f"Attribute {name} does not exist on this proxy")
        if name in self._enums and value not in self._enums[name]:
            raise ValueError(f"{value!r} is not a value of {name}")
        self.props[name] = value


class _Light(_Proxy):
    def __init__(self):
        super().__init__(LIGHT_NAMES, ENUMS)
        object.__setattr__(self, "vtk", _VtkLight())

    def GetClientSideObject(self):
        return self.vtk


@pytest.fixture
def paraview(monkeypatch):
    """A stand-in ``paraview.simple`` recording the view, its lights and the shown mesh."""
    record = types.SimpleNamespace(view=_Proxy(VIEW_NAMES), lights=[], opened=[], shown=[])
    simple = types.ModuleType("paraview.simple")

    def AddLight(view=None):
        assert view is record.view
        record.lights.append(_Light())
        return record.lights[-1]

    def OpenDataFile(path):
        record.opened.append(path)
        return ("reader", path)

    def Show(source, view):
        assert view is record.view
        record.shown.append((source, _Proxy(DISPLAY_NAMES)))
        return record.shown[-1][1]

    simple.AddLight = AddLight
    simple.OpenDataFile = OpenDataFile
    simple.Show = Show
    simple.GetActiveViewOrCreate = lambda kind: record.view if kind == "RenderView" else None
    simple.GetActiveSource = lambda: None
    simple.Render = lambda view=None: None
    simple.__all__ = [n for n in vars(simple) if n[0].isupper()]
    package = types.ModuleType("paraview")
    package.simple = simple
    monkeypatch.setitem(sys.modules, "paraview", package)
    monkeypatch.setitem(sys.modules, "paraview.simple", simple)
    return record


def _run(text: str) -> None:
    exec(compile(text, "rig.py", "exec"), {"__name__": "__main__"})


def _rig():
    base = cv.Spotlight.soft(position=(2.0, 1.0, 3.0), focal_point=(0.1, 0.0, -0.2), cone_angle=40)
    return [
        base.replace(intensity=0.7, color=(1.0, 0.9, 0.8)),
        cv.Spotlight(
            position=(-3, 0.5, 1), intensity=0.3, cone_angle=25.0, attenuation=(1, 0.2, 0)
        ),
        base.replace(intensity=-0.35, position=(0.0, -2.0, 2.5)),
        cv.Spotlight(position=(0, 4, 0), intensity=0.2, cone_angle=120.0),
    ]


def _check_light(proxy, coords, positional, light):
    """The recorded proxy carries ``light``'s values exactly (a Spotlight or a FixedLight)."""
    p = proxy.props
    assert p["Enable"] == int(getattr(light, "on", True)) and p["Coords"] == coords
    assert p["Type"] == ("Positional" if positional else "Directional")
    if coords != "Headlight":
        assert tuple(p["Position"]) == light.position
        assert tuple(p["FocalPoint"]) == light.focal_point
    assert p["Intensity"] == light.intensity
    assert tuple(p["DiffuseColor"]) == light.color
    assert p["ConeAngle"] == light.cone_angle
    assert proxy.vtk.exponent == light.exponent
    assert proxy.vtk.attenuation == light.attenuation
    assert proxy.vtk.specular == (getattr(light, "specular_color", None) or light.color)
    assert proxy.vtk.shadow == getattr(light, "shadow_attenuation", 1.0)


def test_script_recreates_every_spotlight_and_the_material(paraview, tmp_path):
    material = cv.Material(ambient=0.15, diffuse=0.8, specular=0.3, specular_power=35.0)
    d = cv.LightDesigner(pv.Sphere(), lights=_rig(), material=material)
    mesh = tmp_path / "it's a\nmesh.vtp"  # a quote and a newline stay inside the literal
    pv.Sphere().save(mesh)
    path = export_pvpython(d, tmp_path / "rig.py", mesh_file=mesh)
    _run(path.read_text())
    assert paraview.view.props["UseLight"] == 0  # ParaView's light kit adds nothing
    assert len(paraview.lights) == len(d.lights) == 4
    for proxy, spot in zip(paraview.lights, d.lights):
        _check_light(proxy, "Scene", True, spot)
    assert paraview.lights[2].props["Intensity"] == -0.35  # subtractive: written as it is
    assert paraview.opened == [str(mesh.resolve())]
    ((source, display),) = paraview.shown
    assert source == ("reader", str(mesh.resolve()))
    assert display.props["Interpolation"] == "Gouraud"
    got = [display.props[k] for k in ("Ambient", "Diffuse", "Specular", "SpecularPower")]
    assert got == [0.15, 0.8, 0.3, 35.0]


def test_script_keeps_the_scene_lights_and_the_camera(paraview, tmp_path):
    p = pv.Plotter(off_screen=True)
    try:
        p.add_mesh(pv.Sphere(), smooth_shading=True)
        p.camera.position = (0.5, -3.0, 1.0)
        d = cv.LightDesigner(p)  # the plotter's light kit: the fixed lights
        d.lights = _rig()[:2]
        _run(pvpython_script(d, camera=p.camera))
        fixed = d.fixed_lights
        assert [f.kind for f in fixed] == ["headlight", "camera", "camera", "camera", "camera"]
        assert len(paraview.lights) == 2 + len(fixed)
        for proxy, spot in zip(paraview.lights, d.lights):
            _check_light(proxy, "Scene", True, spot)
        coords = {"headlight": "Headlight", "camera": "Camera", "scene": "Scene"}
        for proxy, light in zip(paraview.lights[2:], fixed):
            _check_light(proxy, coords[light.kind], light.positional, light)
        view = paraview.view.props
        assert tuple(view["CameraPosition"]) == p.camera.GetPosition()
        assert tuple(view["CameraViewUp"]) == p.camera.GetViewUp()
        assert view["CameraViewAngle"] == p.camera.GetViewAngle()
        assert paraview.opened == [] and paraview.shown == []  # no mesh file: the active source
    finally:
        p.close()


def test_script_is_readable_one_block_per_light():
    d = cv.LightDesigner(pv.Sphere(), lights=_rig())
    text = pvpython_script(d)
    head = text.split("from paraview.simple")[0]
    assert head.startswith("# A lighting rig designed with crayon-vtk")
    assert "Subtractive spotlight(s) 3" in head and "Spotlight(s) 4: cones over 90" in head
    assert [text.count(f"light{i} = AddLight(view=view)") for i in (1, 2, 3, 4)] == [1, 1, 1, 1]
    assert max(len(line) for line in text.splitlines()) <= 100
    compile(text, "rig.py", "exec")  # valid Python whatever the values


def test_bad_arguments_are_refused_by_name(tmp_path):
    d = cv.LightDesigner(pv.Sphere())
    with pytest.raises(InvalidArgumentError, match="mesh_file"):
        pvpython_script(d, mesh_file=3)
    with pytest.raises(InvalidArgumentError, match="camera"):
        pvpython_script(d, camera=object())
    with pytest.raises(ExportError, match="cannot write"):
        export_pvpython(d, tmp_path / "missing" / "rig.py")
    assert not (tmp_path / "missing").exists()
    assert np.isfinite(d.lights[0].intensity)


@pytest.mark.skipif(
    "on" not in cv.Spotlight.__dataclass_fields__, reason="Spotlight without switch fields"
)
def test_switch_specular_colour_and_shadow_attenuation_go_with_the_light(paraview):
    spot = _rig()[0].replace(on=False, specular_color=(0.2, 0.4, 0.6), shadow_attenuation=0.5)
    d = cv.LightDesigner(pv.Sphere(), lights=[spot, _rig()[1]])
    _run(pvpython_script(d))
    off, on = paraview.lights
    assert off.props["Enable"] == 0 and on.props["Enable"] == 1
    assert off.vtk.specular == (0.2, 0.4, 0.6) and on.vtk.specular == tuple(
        on.props["DiffuseColor"]
    )
    assert (off.vtk.shadow, on.vtk.shadow) == (0.5, 1.0)
