"""A pvpython script that recreates a designed rig in ParaView.

ParaView renders through VTK, and its light proxy (``paraview.simple.AddLight``; group
``additional_lights``, class ``vtkPVLight``, a ``vtkLight``) carries a light's switch,
coordinates (``Coords``: ``'Scene'``, ``'Camera'`` or ``'Headlight'``), ``Type``
(``'Positional'`` or ``'Directional'``), ``Position``, ``FocalPoint``, ``Intensity``,
``DiffuseColor`` (VTK's ``SetColor``: ambient, diffuse and specular) and ``ConeAngle``. It has
no exponent, attenuation, specular colour or shadow attenuation: the script sets those on the
VTK light behind the proxy (``GetClientSideObject()``), which pvpython's built-in session
renders.

Subtractive lights are written as they are. The proxy's ``Intensity`` domain starts at 0, but
a domain is a hint for ParaView's panels: a Python setter does not check it
(``vtkSMVectorPropertyTemplate`` has no domain test), and VTK's OpenGL shader sums
``Intensity * colour`` before its clamp, so a negative light darkens in ParaView exactly as in
crayon-vtk's model. Only ParaView's ray tracers (OSPRay, VisRTX) ignore them; the script's
header says which lights are subtractive. The same holds for cones wider than the proxy's
90-degree domain (VTK lights every direction then, as the model does).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from ..errors import ExportError, InvalidArgumentError
from ..files.safe_io import atomic_write
from .light_file import MAX_LIGHTS

#: ParaView's ``Coords`` for each kind of fixed light (:class:`FixedLight`'s ``kind``).
COORDS = {"scene": "Scene", "camera": "Camera", "headlight": "Headlight"}

_HELPER = '''
def vtk_light_terms(light, exponent, attenuation, specular_color, shadow_attenuation):
    """What ParaView's light proxy lacks, set on its VTK light: exponent, attenuation,
    specular colour (after the proxy's colour) and the share of the light a shadow blocks."""
    vtk_light = light.GetClientSideObject()
    vtk_light.SetExponent(exponent)
    vtk_light.SetAttenuationValues(*attenuation)
    vtk_light.SetSpecularColor(*specular_color)
    vtk_light.SetShadowAttenuation(shadow_attenuation)
'''


def _num(value) -> str:
    """A float as Python reads it back bit for bit (``repr``), refused when not finite."""
    value = float(value)
    if not math.isfinite(value):
        raise ExportError(f"a light or material value is not finite ({value})")
    return repr(value)


def _vec(values) -> str:
    """``[x, y, z]`` of :func:`_num`."""
    return "[" + ", ".join(_num(v) for v in values) + "]"


def _light_block(var: str, title: str, fields: dict) -> list[str]:
    """The lines that add one light: a comment, AddLight, its properties, the VTK terms.

    Parameters
    ----------
    var : str
        The script's variable for the light (``light1``).
    title : str
        The comment above the block.
    fields : dict
        ``coords``, ``positional``, ``position`` (3,), ``focal_point`` (3,), ``intensity``,
        ``color`` (3,), ``cone_angle``, ``exponent``, ``attenuation`` (3,), ``on``,
        ``specular_color`` (3,) and ``shadow_attenuation``.

    Returns
    -------
    list of str
        The block's lines.
    """
    lines = [
        f"# {title}",
        f"{var} = AddLight(view=view)",
        f"{var}.Enable = {int(fields['on'])}",
        f"{var}.Coords = {fields['coords']!r}",
        f"{var}.Type = {'Positional' if fields['positional'] else 'Directional'!r}",
    ]
    if fields["coords"] != "Headlight":  # a headlight sits at the camera
        lines += [
            f"{var}.Position = {_vec(fields['position'])}",
            f"{var}.FocalPoint = {_vec(fields['focal_point'])}",
        ]
    lines += [
        f"{var}.Intensity = {_num(fields['intensity'])}",
        f"{var}.DiffuseColor = {_vec(fields['color'])}",
        f"{var}.ConeAngle = {_num(fields['cone_angle'])}",
        f"vtk_light_terms({var}, {_num(fields['exponent'])}, {_vec(fields['attenuation'])},",
        f"                {_vec(fields['specular_color'])}, {_num(fields['shadow_attenuation'])})",
    ]
    return lines


def _vtk_extras(light) -> dict:
    """The switch, specular colour and shadow attenuation of a light (VTK's defaults when the
    light predates them)."""
    specular = getattr(light, "specular_color", None)
    return {
        "on": bool(getattr(light, "on", True)),
        "specular_color": light.color if specular is None else specular,
        "shadow_attenuation": getattr(light, "shadow_attenuation", 1.0),
    }


def _spot_fields(spot) -> dict:
    """A :class:`~crayon_vtk.model.spotlight.Spotlight` as :func:`_light_block`'s fields."""
    return {
        "coords": "Scene",
        "positional": True,
        "position": spot.position,
        "focal_point": spot.focal_point,
        "intensity": spot.intensity,
        "color": spot.color,
        "cone_angle": spot.cone_angle,
        "exponent": spot.exponent,
        "attenuation": spot.attenuation,
        **_vtk_extras(spot),
    }


def _fixed_fields(fixed) -> dict:
    """A :class:`~crayon_vtk.model.scene_lights.FixedLight` as :func:`_light_block`'s fields."""
    if fixed.kind not in COORDS:
        raise ExportError(f"a fixed light of unknown kind {fixed.kind!r}")
    return {
        "coords": COORDS[fixed.kind],
        "positional": bool(fixed.positional),
        "position": fixed.position,
        "focal_point": fixed.focal_point,
        "intensity": fixed.intensity,
        "color": fixed.color,
        "cone_angle": fixed.cone_angle,
        "exponent": fixed.exponent,
        "attenuation": fixed.attenuation,
        **_vtk_extras(fixed),
    }


def _mesh_path(mesh_file) -> str | None:
    """The absolute path of ``mesh_file`` as the script names it, or None."""
    if mesh_file is None:
        return None
    if not isinstance(mesh_file, (str, os.PathLike)):
        raise InvalidArgumentError(
            f"mesh_file must be a path (str or os.PathLike), got {type(mesh_file).__name__}"
        )
    text = os.fspath(mesh_file)
    if not isinstance(text, str) or not text or "\x00" in text:
        raise InvalidArgumentError(f"mesh_file is not a usable path: {mesh_file!r}")
    return str(Path(text).resolve())


def _mesh_lines(mesh: str | None, material) -> list[str]:
    """Open the mesh (or take the active source) and give its display the designer's material."""
    if mesh is not None:
        lines = ["# the mesh the rig was designed for", f"mesh = OpenDataFile({mesh!r})"]
    else:
        lines = ["# no mesh file: the rig lights the active source", "mesh = GetActiveSource()"]
    lines += [
        "if mesh is not None:",
        "    display = Show(mesh, view)",
        "    display.Interpolation = 'Gouraud'",
        "    display.AmbientColor = [1.0, 1.0, 1.0]",
        "    display.DiffuseColor = [1.0, 1.0, 1.0]",
        "    display.SpecularColor = [1.0, 1.0, 1.0]",
        f"    display.Ambient = {_num(material.ambient)}",
        f"    display.Diffuse = {_num(material.diffuse)}",
        f"    display.Specular = {_num(material.specular)}",
        f"    display.SpecularPower = {_num(material.specular_power)}",
    ]
    return lines


def _camera_lines(camera) -> list[str]:
    """Set the view's camera to ``camera`` (a ``vtkCamera`` or ``pv.Camera``), if given."""
    if camera is None:
        return []
    if hasattr(camera, "camera") and hasattr(camera.camera, "GetPosition"):
        camera = camera.camera  # a plotter
    if not hasattr(camera, "GetViewAngle"):
        raise InvalidArgumentError(
            f"camera must be a pv.Camera or vtkCamera, got {type(camera).__name__}"
        )
    return [
        "# the design camera (camera lights and the headlight follow it)",
        f"view.CameraPosition = {_vec(camera.GetPosition())}",
        f"view.CameraFocalPoint = {_vec(camera.GetFocalPoint())}",
        f"view.CameraViewUp = {_vec(camera.GetViewUp())}",
        f"view.CameraViewAngle = {_num(camera.GetViewAngle())}",
        f"view.CameraParallelProjection = {int(bool(camera.GetParallelProjection()))}",
        f"view.CameraParallelScale = {_num(camera.GetParallelScale())}",
    ]


def _header(spots, fixed, mesh: str | None) -> list[str]:
    """The script's opening comment: what it recreates and what ParaView may not show."""
    sinks = [str(i + 1) for i, s in enumerate(spots) if s.intensity < 0]
    wide = [str(i + 1) for i, s in enumerate(spots) if s.cone_angle > 90.0]
    lines = [
        "# A lighting rig designed with crayon-vtk, for ParaView: run it with `pvpython` or",
        "# in ParaView's Python shell (View > Python Shell > Run Script).",
        f"# {len(spots)} designed spotlight(s) and {len(fixed)} fixed light(s), one block each;",
        "# the light kit is off (view.UseLight = 0), so these are all the lights.",
        # repr: a newline in the path must not end the comment
        f"# Mesh: {repr(mesh) if mesh is not None else 'none named; the active source is lit'}.",
        "# Exponent and attenuation are set on each VTK light (the proxy has neither):",
        "# the built-in session renders them, a remote render server does not.",
    ]
    if sinks:
        lines += [
            f"# Subtractive spotlight(s) {', '.join(sinks)} (negative intensity): they darken in",
            "# ParaView's OpenGL rendering as in crayon-vtk; its ray tracers ignore them.",
        ]
    if wide:
        lines += [
            f"# Spotlight(s) {', '.join(wide)}: cones over 90 degrees (past the panel's range);",
            "# VTK lights every direction, as crayon-vtk models them.",
        ]
    return lines


def pvpython_script(designer, *, mesh_file=None, camera=None) -> str:
    """The text of a pvpython script that recreates ``designer``'s rig in ParaView.

    Parameters
    ----------
    designer : LightDesigner
        Its :attr:`lights`, :attr:`fixed_lights` and :attr:`material` are written.
    mesh_file : str or os.PathLike, optional
        The mesh file the script opens (by its absolute path); by default the designer's
        ``mesh_file`` when it has one, else the script lights ParaView's active source.
    camera : pv.Camera or vtkCamera or pv.Plotter, optional
        A camera the script gives the view.

    Returns
    -------
    str
        The script: a header comment, the view without its light kit, the mesh and its
        material, then one block per light (designed spotlights first, then fixed lights).

    Raises
    ------
    ExportError
        More than :data:`~crayon_vtk.exchange.light_file.MAX_LIGHTS` lights of a kind, a
        non-finite value or an unknown kind of fixed light.
    InvalidArgumentError
        A ``mesh_file`` that is not a path, a ``camera`` that is not a camera.
    """
    spots, fixed = list(designer.lights), list(getattr(designer, "fixed_lights", []))
    for count, what in ((len(spots), "spotlights"), (len(fixed), "fixed lights")):
        if count > MAX_LIGHTS:
            raise ExportError(f"{count} {what} exceed the limit of {MAX_LIGHTS}")
    if mesh_file is None:
        mesh_file = getattr(designer, "mesh_file", None)
    mesh = _mesh_path(mesh_file)
    lines = _header(spots, fixed, mesh)
    lines += ["", "from paraview.simple import *", _HELPER]
    lines += ["view = GetActiveViewOrCreate('RenderView')", "view.UseLight = 0", ""]
    lines += _mesh_lines(mesh, designer.material) + [""]
    for i, spot in enumerate(spots):
        kind = "subtractive " if spot.intensity < 0 else ""
        title = f"spotlight {i + 1}: {kind}scene light, cone {spot.cone_angle:.4g} deg"
        lines += _light_block(f"light{i + 1}", title, _spot_fields(spot)) + [""]
    for j, light in enumerate(fixed):
        title = f"fixed light {j + 1}: {light.kind}"
        lines += _light_block(f"fixed{j + 1}", title, _fixed_fields(light)) + [""]
    lines += _camera_lines(camera)
    lines += ["Render(view)", ""]
    return "\n".join(lines)


def export_pvpython(designer, path, *, mesh_file=None, camera=None) -> Path:
    """Write :func:`pvpython_script` of ``designer`` to ``path`` (replaced atomically).

    Parameters
    ----------
    designer : LightDesigner
        The rig's designer.
    path : str or os.PathLike
        The script to write (``rig.py``).
    mesh_file : str or os.PathLike, optional
        The mesh file the script opens (see :func:`pvpython_script`).
    camera : pv.Camera or vtkCamera or pv.Plotter, optional
        A camera the script gives the view.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ExportError
        As :func:`pvpython_script`, and for a path that cannot be written.

    Examples
    --------
    >>> import os, tempfile
    >>> import pyvista as pv, crayon_vtk as cv
    >>> from crayon_vtk.exchange.pvpython import export_pvpython
    >>> d = cv.LightDesigner(pv.Sphere())
    >>> path = export_pvpython(d, os.path.join(tempfile.mkdtemp(), "rig.py"))
    >>> "light1 = AddLight(view=view)" in path.read_text()
    True
    """
    text = pvpython_script(designer, mesh_file=mesh_file, camera=camera)
    try:
        return atomic_write(path, text.encode("utf-8"))
    except OSError as exc:
        raise ExportError(f"{path}: cannot write ({exc.strerror or exc})") from None
