"""The designed scene and its rig as glTF 2.0, the lights as ``KHR_lights_punctual``.

VTK's ``vtkGLTFExporter`` writes the geometry (meshes, normals, colours, the camera) of a
plotter that shows what :meth:`LightDesigner.add_to` shows; this module adds the rig and
makes the materials say what VTK's Phong shading does. How each quantity is mapped, and why
(the measure is VTK's own render after ``pv.Plotter().import_gltf``):

* position and direction: one node per light, its translation the light's position and its
  rotation taking the node's -Z onto the light's direction (the spec's convention), with a
  small uniform scale (lights ignore a node's scale, says the spec). VTK's importer places a
  light at the node's (0, 0, 1), not at its origin; the scale brings that point to
  :data:`NODE_SCALE` of the light's throw away from the origin, so VTK renders the light
  where the spec (and crayon) put it.
* cone: ``outerConeAngle`` is VTK's hard cut-off (its cone half-angle; VTK's importer reads
  it back exactly). ``innerConeAngle`` is where the spec's smooth fall-off best follows
  VTK's ``cos**exponent`` inside the cone (:func:`inner_cone`). VTK's importer reads no
  exponent (it keeps vtkLight's 1), so a spot of exponent ``e != 1`` comes back harder.
  A cone wider than 90 degrees (VTK's omnidirectional positional light) is a ``point``
  light, a directional light a ``directional`` one.
* intensity and materials: VTK's importer renders glTF materials physically based (PBR:
  Lambert ``albedo / pi``, linear light encoded to sRGB by ``** (1 / 2.2)``), crayon's
  scene is Phong (``ambient + diffuse * I * cos``, linear in the light). The intensity
  scale ``k`` and the emissive level ``e`` (VTK's ambient term as glTF emission) minimise
  the difference of the two over the scene's own lit values (:func:`fit_pbr`); the
  residual is the curvature of the sRGB curve against a line, measured in
  ``tests/test_gltf.py``.
* attenuation: none (``(1, 0, 0)``) writes no ``range``; VTK's importer reads a range as
  the quadratic attenuation ``1 / (1 + d**2 / (0.01 range**2))``, so an attenuated light gets
  the range whose attenuation best matches its own over the scene's distances
  (:func:`light_range`).

Fixed lights (camera lights, the headlight, directional lights) are exported in the world
where the designer's camera puts them. Subtractive lights are refused
(:func:`crayon_vtk.exchange.portable.physical_lights`).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from ..errors import ExportError, InvalidArgumentError
from ..files.safe_io import atomic_write
from ..model.scene_lights import FixedLight
from .portable import physical_lights

#: VTK's importer puts a light at its node's (0, 0, 1): the node's scale, as a fraction of
#: the light's throw (position to focal point), shrinks that offset to this.
NODE_SCALE = 1e-4
#: VTK's importer turns a glTF range into attenuation ``1 / (1 + d**2 / (RANGE_LEVEL r**2))``.
RANGE_LEVEL = 0.01
#: The gamma of VTK's PBR shader (its albedo is ``baseColor ** 2.2``, its output ``** 1/2.2``).
GAMMA = 2.2
#: The ambient irradiance VTK's PBR shader adds without image-based lighting.
PBR_IRRADIANCE = 0.03
#: The share of Lambert's diffuse VTK's PBR keeps at normal incidence: ``1 - F0``.
PBR_DIFFUSE_SHARE = 0.96
_EXTENSION = "KHR_lights_punctual"


def export_gltf(designer, path, *, camera=None) -> Path:
    """Write the designer's scene and rig as glTF 2.0 with ``KHR_lights_punctual``.

    Parameters
    ----------
    designer : LightDesigner
        The design: its mesh (or scene) and material, its spotlights and fixed lights.
    path : str or os.PathLike
        A ``.gltf`` file (JSON with the buffers inline), replaced atomically.
    camera : pyvista.Camera or vtkCamera, optional
        The view written as the file's camera and where camera lights are frozen; the
        designer's :meth:`~LightDesigner.camera`, else the plotter's default view.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    ExportError
        A subtractive light (glTF has no negative intensity), or a scene VTK wrote nothing
        of.
    InvalidArgumentError
        ``designer`` is not a design, or ``path`` is not a ``.gltf`` path.
    """
    target = _checked_path(path)
    _check_designer(designer)
    spots = physical_lights(designer.lights, fmt="glTF")
    document, camera = _scene_document(designer, camera)
    add_lights(document, _world_lights(designer, spots, camera), _lit_points(designer))
    data = json.dumps(document, allow_nan=False).encode()
    return atomic_write(target, data)


def _checked_path(path) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidArgumentError(f"path must be a str or os.PathLike, got {path!r}")
    target = Path(os.fspath(path))
    if target.suffix.lower() != ".gltf":
        raise InvalidArgumentError(f"path must end in .gltf (JSON glTF), got {str(target)!r}")
    return target


def _check_designer(designer) -> None:
    for name in ("lights", "fixed_lights", "material", "add_to", "camera", "intensities"):
        if not hasattr(designer, name):
            raise InvalidArgumentError(
                f"designer must be a LightDesigner (no {name!r}), got {type(designer).__name__}"
            )


# -- geometry: VTK's exporter ---------------------------------------------------------------
def _scene_document(designer, camera) -> tuple[dict, object]:
    """The glTF document VTK writes for a plotter showing the design, and its camera."""
    import pyvista as pv

    plotter = pv.Plotter(off_screen=True)
    try:
        designer.add_to(plotter)
        camera = _view_camera(designer, camera)
        if camera is not None:
            plotter.renderer.GetActiveCamera().DeepCopy(camera)
            plotter.renderer.ResetCameraClippingRange()
        document = _vtk_document(plotter)
        _phong_materials(document, _exported_properties(plotter))
        return document, plotter.renderer.GetActiveCamera()
    finally:
        plotter.close()


def _view_camera(designer, camera):
    """A ``vtkCamera`` from ``camera`` (pv.Camera, vtkCamera), else the designer's."""
    camera = designer.camera() if camera is None else camera
    inner = getattr(camera, "camera", None)  # a plotter
    camera = inner if hasattr(inner, "GetPosition") else camera
    if camera is not None and not hasattr(camera, "GetCameraLightTransformMatrix"):
        raise InvalidArgumentError(f"camera must be a vtkCamera, got {type(camera).__name__}")
    return camera


def _exported_props(plotter):
    """The actors ``vtkGLTFExporter`` writes, in its order (visible, with cells)."""
    props = plotter.renderer.GetViewProps()
    for i in range(props.GetNumberOfItems()):
        prop = props.GetItemAsObject(i)
        mapper = getattr(prop, "GetMapper", lambda: None)()
        if not prop.GetVisibility() or mapper is None or mapper.GetInput() is None:
            continue
        if mapper.GetInput().GetNumberOfCells() > 0:
            yield prop


def _exported_properties(plotter) -> list:
    """The ``vtkProperty`` of each mesh the exporter writes, in the order of its materials."""
    return [actor.GetProperty() for actor in _exported_props(plotter)]


def _vtk_document(plotter) -> dict:
    """``vtkGLTFExporter``'s JSON, with each mesh's point normals.

    The exporter writes normals only from an array named ``NORMAL``; the meshes' active
    normals are renamed for the write and named back after it.
    """
    from vtkmodules.vtkIOExport import vtkGLTFExporter

    exporter = vtkGLTFExporter()
    exporter.SetRenderWindow(plotter.render_window)
    exporter.SetInlineData(True)
    exporter.SetSaveNormal(True)
    renamed = []
    try:
        for actor in _exported_props(plotter):
            normals = actor.GetMapper().GetInput().GetPointData().GetNormals()
            if normals is not None and normals.GetName() != "NORMAL":
                renamed.append((normals, normals.GetName()))
                normals.SetName("NORMAL")
        text = exporter.WriteToString()
    finally:
        for normals, name in renamed:
            normals.SetName(name)
    document = json.loads(text)
    if not document.get("meshes"):
        raise ExportError("glTF: VTK's exporter wrote no mesh (nothing visible in the scene)")
    return document


def _phong_materials(document: dict, properties: list) -> None:
    """Write VTK's Phong properties as the glTF materials VTK's importer renders alike.

    Base colour: the diffuse colour; not metallic (VTK's exporter writes the specular
    coefficient as metalness); both sides lit, as VTK lights them. The emission is set by
    :func:`add_lights`, which knows the light.
    """
    materials = document.get("materials", [])
    for material, prop in zip(materials, properties):
        pbr = material.setdefault("pbrMetallicRoughness", {})
        pbr["baseColorFactor"] = [*map(float, prop.GetDiffuseColor()), float(prop.GetOpacity())]
        pbr["metallicFactor"] = 0.0
        material["doubleSided"] = True
        material["extras"] = {
            "vtk_ambient": float(prop.GetAmbient()),
            "vtk_diffuse": float(prop.GetDiffuse()),
        }


# -- lights ---------------------------------------------------------------------------------
def _world_lights(designer, spots, camera) -> list:
    """The fixed lights where ``camera`` puts them, then the designed spotlights."""
    fixed = [f.in_world(camera) for f in designer.fixed_lights]
    # a switched-off light lights nothing in VTK: glTF has no switch, so it is left out
    return [light for light in (*fixed, *spots) if getattr(light, "on", True)]


def _lit_points(designer) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) the model's vertices and (n, 3) their normals: where the fits are measured."""
    mesh = designer.mesh
    normals = mesh.point_data.get("Normals")
    if normals is None:
        normals = mesh.compute_normals(cell_normals=False)["Normals"]
    return np.asarray(mesh.points, dtype=float), np.asarray(normals, dtype=float)


def add_lights(document: dict, lights, surface) -> dict:
    """Add ``lights`` to a glTF ``document`` as ``KHR_lights_punctual`` lights and nodes.

    Parameters
    ----------
    document : dict
        A glTF 2.0 document (changed in place).
    lights : sequence of Spotlight or FixedLight
        World lights of non-negative intensity (fixed lights placed by ``in_world``).
    surface : tuple of (n, 3) float
        The lit vertices and their unit normals (the intensity, emission and range fits use
        them).

    Returns
    -------
    dict
        ``document``.
    """
    lights = list(lights)
    points, normals = surface
    levels = [_material_levels(m) for m in document.get("materials", [])]
    ambient, diffuse = levels[0] if levels else (0.0, 1.0)
    lit = _lit_values(lights, points, normals)
    scale, emission = fit_pbr(ambient, diffuse, lit)
    for material, (a, _d) in zip(document.get("materials", []), levels):
        base = material["pbrMetallicRoughness"]["baseColorFactor"][:3]
        level = emission if a == ambient else fit_pbr(a, _d, lit)[1]
        material["emissiveFactor"] = [float(level * c**GAMMA) for c in base]
    entries = document.setdefault("extensions", {}).setdefault(_EXTENSION, {})
    entries = entries.setdefault("lights", [])
    scene = document["scenes"][document.get("scene", 0)]
    for light in lights:
        entries.append(light_entry(light, scale, points))
        document.setdefault("nodes", []).append(light_node(light, len(entries) - 1))
        scene.setdefault("nodes", []).append(len(document["nodes"]) - 1)
    used = document.setdefault("extensionsUsed", [])
    if _EXTENSION not in used:
        used.append(_EXTENSION)
    return document


def _material_levels(material: dict) -> tuple[float, float]:
    extras = material.get("extras", {})
    return float(extras.get("vtk_ambient", 0.0)), float(extras.get("vtk_diffuse", 1.0))


def _lit_values(lights, points, normals) -> np.ndarray:
    """(n,) the light each vertex gets, ``sum I * cos * spot * attenuation`` (VTK's diffuse)."""
    points = np.asarray(points, dtype=float)
    total = np.zeros(len(points))
    for light in lights:
        if _is_directional(light):
            towards = np.broadcast_to(-_direction(light), points.shape)
        else:
            towards = np.asarray(light.position) - points
            towards = towards / np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-300)
        cos = np.clip(np.einsum("ij,ij->i", normals, towards), 0.0, 1.0)
        total += light.intensity * cos * _spot_falloff(light, points)
    return total


def _spot_falloff(light, points: np.ndarray) -> np.ndarray:
    """(n,) VTK's cone and attenuation factor of ``light`` at ``points`` (1 if directional)."""
    if _is_directional(light):
        return np.ones(len(points))
    to_points = points - np.asarray(light.position)
    dist = np.linalg.norm(to_points, axis=1)
    c0, c1, c2 = light.attenuation
    factor = 1.0 / (c0 + c1 * dist + c2 * dist**2)
    if light.cone_angle < 90.0:
        axis = _direction(light)
        cos = to_points @ axis / np.maximum(dist, 1e-300)
        inside = cos >= math.cos(math.radians(light.cone_angle))
        factor = factor * np.where(inside, np.clip(cos, 0.0, 1.0) ** light.exponent, 0.0)
    return factor


def fit_pbr(ambient: float, diffuse: float, lit) -> tuple[float, float]:
    """The light scale ``k`` and emission ``e`` making VTK's PBR render look like its Phong.

    Phong gives ``ambient + diffuse * x`` for a vertex receiving light ``x`` (intensity
    times cosine times spot); VTK's PBR of a white material gives
    ``(e + 0.03 * 0.96 + 0.96 * k * x / pi) ** (1 / 2.2)``. ``k`` and ``e >= 0`` minimise
    their difference (a robust loss: the measure is the median pixel) over the values ``x``
    the scene's vertices get, clipped where Phong saturates.

    Parameters
    ----------
    ambient, diffuse : float
        The Phong material's coefficients.
    lit : (n,) float
        The light each vertex gets, cosine included (:func:`_lit_values`).

    Returns
    -------
    scale : float
        Multiplies VTK's intensity into glTF's (about pi: Lambert's ``1 / pi``).
    emission : float
        The linear emission per unit of ``baseColor ** 2.2``.
    """
    from scipy.optimize import least_squares

    x = np.asarray(lit, dtype=float).reshape(-1)
    if x.size == 0:
        x = np.linspace(0.0, 1.0, 64)
    x = np.minimum(x, (1.0 - ambient) / max(diffuse, 1e-9))  # Phong saturates there
    target = ambient + diffuse * x
    floor = PBR_IRRADIANCE * PBR_DIFFUSE_SHARE

    def residual(p):
        linear = np.maximum(p[1] + floor + PBR_DIFFUSE_SHARE * p[0] * x / math.pi, 0.0)
        return np.minimum(linear ** (1.0 / GAMMA), 1.0) - target

    start = [math.pi * diffuse, max(ambient**GAMMA - floor, 0.0)]
    # a robust loss: the measure is the median pixel, not the brightest highlight
    fit = least_squares(
        residual, start, bounds=([0.0, 0.0], [np.inf, 1.0]), loss="soft_l1", f_scale=2 / 255
    )
    return float(fit.x[0]), float(fit.x[1])


def light_entry(light, scale: float, points) -> dict:
    """The ``KHR_lights_punctual`` light of one VTK light.

    Parameters
    ----------
    light : Spotlight or FixedLight
        A world light of non-negative intensity.
    scale : float
        VTK's intensity times this is glTF's (:func:`fit_pbr`).
    points : (n, 3) float
        The lit vertices (the range fit of an attenuated light uses them).

    Returns
    -------
    dict
        ``type``, ``color``, ``intensity``, and ``spot`` cone angles (radians) or
        ``range`` where they apply.
    """
    entry: dict = {
        "color": [float(c) for c in light.color],
        "intensity": float(light.intensity * scale),
        # what glTF cannot say, for a reader that wants VTK's light back
        "extras": {"vtk_intensity": float(light.intensity), "vtk_exponent": float(light.exponent)},
    }
    if _is_directional(light):
        entry["type"] = "directional"
        return entry
    if light.cone_angle < 90.0:
        outer = math.radians(light.cone_angle)
        entry["type"] = "spot"
        entry["spot"] = {
            "innerConeAngle": inner_cone(outer, light.exponent),
            "outerConeAngle": outer,
        }
    else:
        entry["type"] = "point"
    if tuple(light.attenuation) != (1.0, 0.0, 0.0):
        entry["range"] = light_range(light.attenuation, light.position, points)
    return entry


def inner_cone(outer: float, exponent: float) -> float:
    """The ``innerConeAngle`` whose spec fall-off best follows ``cos**exponent`` in the cone.

    The spec's spot fades as ``t**2``, ``t = clamp((cos a - cos o) / (cos i - cos o), 0, 1)``;
    VTK's as ``cos(a)**exponent`` up to its cut-off at ``o``. ``i`` minimises their squared
    difference over the cone's solid angle (a grid of 200 inner angles).

    Parameters
    ----------
    outer : float
        The cone half-angle, radians.
    exponent : float
        VTK's spot exponent.

    Returns
    -------
    float
        The inner angle, radians, in ``[0, outer)``.
    """
    angles = np.linspace(0.0, outer, 400)
    weight = np.sin(angles) + 1e-12  # solid angle
    vtk = np.cos(angles) ** exponent
    best, best_err = 0.0, math.inf
    for inner in np.linspace(0.0, outer, 200, endpoint=False):
        span = max(math.cos(inner) - math.cos(outer), 1e-3)
        t = np.clip((np.cos(angles) - math.cos(outer)) / span, 0.0, 1.0)
        err = float(np.sum(weight * (t**2 - vtk) ** 2))
        if err < best_err:
            best, best_err = float(inner), err
    return best


def light_range(attenuation, position, points) -> float:
    """The glTF range whose VTK attenuation best matches ``attenuation`` at ``points``.

    VTK's importer reads a range ``r`` as ``1 / (1 + d**2 / (0.01 r**2))``; ``r`` minimises
    the squared difference to ``1 / (c0 + c1 d + c2 d**2)`` over the distances ``d`` from
    ``position`` to ``points``.

    Parameters
    ----------
    attenuation : (3,) float
        VTK's constant, linear and quadratic attenuation.
    position : (3,) float
        The light.
    points : (n, 3) float
        The lit vertices.

    Returns
    -------
    float
        The range, > 0.
    """
    from scipy.optimize import minimize_scalar

    d = np.linalg.norm(np.asarray(points, dtype=float) - np.asarray(position), axis=1)
    d = d if d.size else np.ones(1)
    c0, c1, c2 = attenuation
    want = 1.0 / (c0 + c1 * d + c2 * d**2)

    def err(log_r):
        r = math.exp(log_r)
        return float(np.sum((1.0 / (1.0 + d**2 / (RANGE_LEVEL * r * r)) - want) ** 2))

    mid = math.log(float(np.median(d)) + 1e-12)
    return math.exp(minimize_scalar(err, bounds=(mid - 12, mid + 12), method="bounded").x)


def _is_directional(light) -> bool:
    return isinstance(light, FixedLight) and not light.positional


def _direction(light) -> np.ndarray:
    d = np.subtract(light.focal_point, light.position)
    n = float(np.linalg.norm(d))
    if n == 0.0:
        raise ExportError("glTF: a light whose position and focal point coincide has no direction")
    return d / n


def light_node(light, index: int) -> dict:
    """The node carrying light ``index``: at the light, its -Z along the light's direction.

    Parameters
    ----------
    light : Spotlight or FixedLight
        A world light.
    index : int
        Its place in ``KHR_lights_punctual.lights``.

    Returns
    -------
    dict
        A glTF node with ``translation``, ``rotation`` (x, y, z, w), ``scale`` and the
        light's extension.
    """
    direction = _direction(light)
    throw = float(np.linalg.norm(np.subtract(light.focal_point, light.position)))
    return {
        "name": f"light {index + 1}",
        "translation": [float(v) for v in light.position],
        "rotation": rotation_to(direction),
        "scale": [NODE_SCALE * throw] * 3,
        "extensions": {_EXTENSION: {"light": index}},
    }


def rotation_to(direction) -> list[float]:
    """The unit quaternion ``[x, y, z, w]`` rotating -Z onto ``direction``.

    Parameters
    ----------
    direction : (3,) float
        A unit vector.

    Returns
    -------
    list of float
        In the order glTF writes a rotation.

    Examples
    --------
    >>> from crayon_vtk.exchange.gltf import rotation_to
    >>> [round(v, 6) + 0.0 for v in rotation_to((0.0, 0.0, -1.0))]
    [0.0, 0.0, 0.0, 1.0]
    >>> [round(v, 6) + 0.0 for v in rotation_to((0.0, 0.0, 1.0))]
    [1.0, 0.0, 0.0, 0.0]
    """
    a = np.array([0.0, 0.0, -1.0])
    b = np.asarray(direction, dtype=float)
    c = float(a @ b)
    if c < -1.0 + 1e-12:  # opposite: half a turn about x
        return [1.0, 0.0, 0.0, 0.0]
    axis = np.cross(a, b)
    s = math.sqrt(2.0 * (1.0 + c))
    q = [*(axis / s), s / 2.0]
    return [float(v) for v in np.asarray(q) / np.linalg.norm(q)]
