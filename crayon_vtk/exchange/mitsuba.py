"""The rig in Mitsuba 3: a scene dict for ``mitsuba.load_dict`` and a path-traced picture.

VTK's OpenGL shading has no distance fall-off, no shadows and no inter-reflection; a path
tracer has all three. :func:`mitsuba_scene` maps the designer's scene so that, where VTK's
formula holds (a point at the model's distance from each light, unoccluded), both give the
same linear value:

- surface: ``diffuse`` BSDF of albedo ``min(Material.diffuse, 1)`` (the scene's per-vertex
  ``Diffuse * DiffuseColor`` for a scene, as a mesh attribute); with a specular term, a
  Beckmann ``roughplastic`` whose roughness is the Phong exponent's (Walter et al. 2007,
  ``alpha = sqrt(2 / (power + 2))``) and whose specular weight makes the normalised lobe carry
  VTK's ``specular * (R.V)**power`` at normal incidence (an approximation: Fresnel and the
  plastic's coupling change the diffuse part by a few percent);
- ambient: a ``constant`` environment of radiance ``ambient / albedo``, hidden from the camera
  (an open surface reflects ``ambient``, as in VTK; occluded ones less: ambient occlusion);
- each spotlight: a ``spot`` emitter (a ``point`` one for cones over 90 degrees, which VTK
  renders omnidirectional), ``cutoff_angle`` (at most the cone) and ``beam_width`` fitted to
  VTK's ``cos(angle)**exponent`` fall-off (:func:`spot_fit`; Mitsuba's fall-off is 1 inside
  the beam and linear in angle to 0 at the cut-off), and intensity
  ``I * colour * pi * d**2 / (c0 + c1 d + c2 d**2)`` with ``d`` the light's distance to the
  model's centre: the irradiance VTK applies at the model (VTK divides by the attenuation only,
  a physical light by ``d**2``; ``pi`` is the diffuse BRDF's ``1/pi``);
- the camera: a ``perspective`` sensor of VTK's view angle (vertical, unless the camera uses
  a horizontal one) or an ``orthographic`` one of its parallel scale;
- a ``path`` integrator (``max_depth`` 8: shadows and inter-reflection).

VTK writes its linear colour to 8 bits without a transfer curve; :func:`to_vtk_pixels`
does the same to Mitsuba's linear output, so the two pictures compare pixel for pixel.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..errors import EnvironmentUnavailableError, InvalidArgumentError
from .portable import physical_lights

#: the variant chosen when none is set: CPU, no JIT start-up, multithreaded
DEFAULT_VARIANT = "scalar_rgb"
#: largest picture side and sample count accepted (a path-traced render grows with both)
MAX_SIDE = 8192
MAX_SPP = 1 << 16
MAX_DEPTH = 64
#: index of refraction of ``roughplastic`` (its default): normal-incidence Fresnel F0
PLASTIC_IOR = 1.49
_F0 = ((PLASTIC_IOR - 1.0) / (PLASTIC_IOR + 1.0)) ** 2


def _mitsuba():
    """Mitsuba, with a variant set (:data:`DEFAULT_VARIANT` if none was)."""
    try:
        import mitsuba as mi
    except ImportError as exc:
        raise EnvironmentUnavailableError(
            "the Mitsuba export needs the 'mitsuba' package: pip install mitsuba"
        ) from exc
    if mi.variant() is None:
        mi.set_variant(DEFAULT_VARIANT)
    return mi


def _bounded_int(value, name: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidArgumentError(f"{name} must be an integer, got {value!r}")
    if not low <= int(value) <= high:
        raise InvalidArgumentError(f"{name} must lie in [{low}, {high}], got {value}")
    return int(value)


def _window(window_size) -> tuple[int, int]:
    try:
        w, h = window_size
    except (TypeError, ValueError):
        raise InvalidArgumentError(
            f"window_size must be (width, height), got {window_size!r}"
        ) from None
    return _bounded_int(w, "window width", 1, MAX_SIDE), _bounded_int(
        h, "window height", 1, MAX_SIDE
    )


# -- the spot's fall-off -----------------------------------------------------------------------
def mitsuba_falloff(theta, cutoff: float | np.ndarray, beam: float | np.ndarray) -> np.ndarray:
    """Mitsuba's spot fall-off at angles ``theta``.

    1 inside ``beam``, linear in angle down to 0 at ``cutoff``, 0 beyond (read from Mitsuba
    3.9's ``SpotLight::falloff_curve`` and checked against its ``sample_direction``).

    Parameters
    ----------
    theta : array_like of float
        Angles from the spot's axis in radians, any shape.
    cutoff : float or ndarray
        The spot's ``cutoff_angle`` in radians.
    beam : float or ndarray
        The spot's ``beam_width`` in radians.

    Returns
    -------
    ndarray
        The fall-off in [0, 1], the shape of ``theta``.
    """
    theta = np.asarray(theta, dtype=float)
    width = np.maximum(np.asarray(cutoff) - np.asarray(beam), 1e-12)
    ramp = np.clip((cutoff - theta) / width, 0.0, 1.0)
    return np.where(theta < cutoff, ramp, 0.0)


@lru_cache(maxsize=256)
def spot_fit(cone_deg: float, exponent: float) -> tuple[float, float, float]:
    """Mitsuba's ``cutoff_angle`` and ``beam_width`` that best mimic VTK's spot fall-off.

    VTK's is ``cos(angle)**exponent`` up to the cone, 0 beyond; Mitsuba's is 1 inside the beam
    and linear in angle to 0 at the cut-off. Least squares over VTK's cone, weighted by solid
    angle (``sin(angle)``): the light a surface receives, not the angle, is compared. The
    cut-off may lie inside the cone: a soft spot (:func:`~crayon_vtk.model.spotlight.soft_exponent`)
    has faded to 1/255 at its edge: a ramp to the edge fits soft cones of 20-60 degrees with
    rms 0.15-0.18, a cut-off at about 0.7 cone with rms 0.03 (measured).

    Parameters
    ----------
    cone_deg : float
        VTK's cone half-angle (degrees, at most 90).
    exponent : float
        VTK's spot exponent.

    Returns
    -------
    cutoff : float
        Mitsuba's cut-off angle in degrees, in (0, cone].
    beam : float
        The beam width in degrees, in [0, cutoff).
    rms : float
        The fit's root-mean-square error in the fall-off (0..1), solid-angle weighted.

    Examples
    --------
    >>> from crayon_vtk.exchange.mitsuba import spot_fit
    >>> cutoff, beam, rms = spot_fit(30.0, 0.0)  # no fall-off: a hard cone
    >>> round(cutoff, 6), beam > 29.9, rms < 0.01
    (30.0, True, True)
    """
    cone = math.radians(cone_deg)
    theta = ((np.arange(480) + 0.5) * (cone / 480))[:, None, None]  # midpoints: inside
    weight = np.sin(theta)
    target = np.cos(theta) ** exponent
    cutoff = cone * np.linspace(0.05, 1.0, 96)[None, :, None]
    beam = cutoff * np.linspace(0.0, 0.9995, 96)[None, None, :]
    err = mitsuba_falloff(theta, cutoff, beam) - target
    mse = (weight * err**2).sum(axis=0) / weight.sum()
    i, j = np.unravel_index(int(np.argmin(mse)), mse.shape)
    best = (math.degrees(float(cutoff[0, i, 0])), math.degrees(float(beam[0, i, j])))
    return best[0], best[1], float(math.sqrt(mse[i, j]))


# -- scene parts -------------------------------------------------------------------------------
def _look_at(mi, origin, target, up=None):
    origin = np.asarray(origin, dtype=float)
    target = np.asarray(target, dtype=float)
    if up is None:  # any up not along the axis: a spot is round
        axis = (target - origin) / np.linalg.norm(target - origin)
        up = np.eye(3)[int(np.argmin(np.abs(axis)))]
    return mi.ScalarTransform4f().look_at(
        origin=origin.tolist(), target=target.tolist(), up=np.asarray(up, float).tolist()
    )


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(v) for v in value]}


def light_scale(light, center) -> float:
    """Mitsuba intensity per unit of VTK intensity: ``pi d**2 / (c0 + c1 d + c2 d**2)``.

    Parameters
    ----------
    light : Spotlight
        The light.
    center : (3,) float
        The model's centre; ``d`` is the light's distance to it.

    Returns
    -------
    float
        The factor; a surface at distance ``d`` then gets VTK's irradiance.
    """
    d = float(np.linalg.norm(np.subtract(light.position, center)))
    c0, c1, c2 = light.attenuation
    return math.pi * d * d / (c0 + c1 * d + c2 * d * d)


def _emitter(mi, light, center, gain: float = 1.0) -> dict:
    """The Mitsuba emitter dict of one :class:`Spotlight` (``spot``, or ``point`` over 90 deg).

    ``gain`` multiplies the intensity (the part of ``Material.diffuse`` above an albedo of 1).
    """
    power = light.intensity * light_scale(light, center) * gain
    intensity = _rgb(np.asarray(light.color) * power)
    # emitters are sampled in proportion to what VTK would give the model: less noise
    weight = max(light.gray * gain, 1e-6)
    if not light.is_spot:
        return {
            "type": "point",
            "position": list(light.position),
            "intensity": intensity,
            "sampling_weight": weight,
        }
    cutoff, beam, _ = spot_fit(round(light.cone_angle, 6), round(light.exponent, 6))
    return {
        "type": "spot",
        "sampling_weight": weight,
        "to_world": _look_at(mi, light.position, light.focal_point),
        "cutoff_angle": cutoff,
        "beam_width": beam,
        "intensity": intensity,
    }


def _albedo(designer) -> tuple[float, float]:
    """(albedo, gain): the diffuse BSDF's albedo and the factor left for the lights."""
    diffuse = designer.material.diffuse
    albedo = min(diffuse, 1.0)
    return albedo, (diffuse / albedo if albedo > 0 else 1.0)


def _reflectance(designer, albedo: float):
    """The diffuse reflectance: the scene's per-vertex colours, or the material's grey."""
    if designer.appearance is None:
        return _rgb([albedo] * 3)
    return {"type": "mesh_attribute", "name": "vertex_diffuse"}


def _bsdf(designer, albedo: float) -> dict:
    """The surface's BSDF dict: ``diffuse``, or ``roughplastic`` if the material has specular.

    The plastic's lobe is Beckmann with ``alpha = sqrt(2 / (power + 2))``; its specular weight
    ``2 specular / ((power + 2) F0)`` (clipped to 1) makes the normalised lobe's peak carry
    VTK's unnormalised ``specular * (R.V)**power`` at normal incidence.
    """
    material = designer.material
    reflectance = _reflectance(designer, albedo)
    if not material.has_specular:
        return {"type": "diffuse", "reflectance": reflectance}
    n = material.specular_power
    weight = min(1.0, 2.0 * material.specular / ((n + 2.0) * _F0))
    return {
        "type": "roughplastic",
        "distribution": "beckmann",
        "alpha": math.sqrt(2.0 / (n + 2.0)),
        "int_ior": PLASTIC_IOR,
        "diffuse_reflectance": reflectance,
        "specular_reflectance": _rgb([weight] * 3),
    }


def _mesh(mi, designer, surface: dict):
    """The designer's prepared mesh as an in-memory ``mitsuba.Mesh`` with its normals.

    Positions, triangles and the designer's vertex normals (VTK shades with these), and for a
    scene the per-vertex diffuse colour as attribute ``vertex_diffuse``.
    """
    pm = designer.prepared
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(surface)
    out = mi.Mesh("crayon_model", pm.n_points, pm.n_faces, props=props, has_vertex_normals=True)
    params = mi.traverse(out)
    floats, ints = type(params["vertex_positions"]), type(params["faces"])
    params["vertex_positions"] = floats(np.asarray(pm.points, np.float32).ravel())
    params["vertex_normals"] = floats(np.asarray(pm.normals, np.float32).ravel())
    params["faces"] = ints(np.asarray(pm.faces, np.uint32).ravel())
    params.update()
    if designer.appearance is not None:
        colours = np.clip(np.asarray(designer.appearance.diffuse, np.float32), 0.0, 1.0)
        out.add_attribute("vertex_diffuse", 3, floats(colours.ravel()))
    return out


def _ambient(designer, albedo: float) -> float:
    """The environment radiance that makes an open surface reflect VTK's ambient term."""
    if designer.appearance is None:
        ambient, reflect = designer.material.ambient, albedo
    else:
        a = designer.appearance
        ambient, reflect = float(np.mean(a.ambient)), float(np.mean(np.clip(a.diffuse, 0, 1)))
    return ambient / reflect if reflect > 0 else 0.0


def _sensor(mi, camera, window_size, spp: int, seed: int) -> dict:
    """The sensor dict of a ``vtkCamera``: perspective (or orthographic), film and sampler."""
    if not hasattr(camera, "GetViewAngle"):
        raise InvalidArgumentError(
            f"camera must be a pv.Camera or vtkCamera, got {type(camera).__name__}"
        )
    w, h = window_size
    position, focal = np.array(camera.GetPosition()), np.array(camera.GetFocalPoint())
    distance = float(np.linalg.norm(focal - position))
    to_world = _look_at(mi, position, focal, camera.GetViewUp())
    out: dict = {
        "near_clip": distance * 1e-3,
        "far_clip": distance * 1e3,
        "film": {
            "type": "hdrfilm",
            "width": w,
            "height": h,
            "pixel_format": "rgba",
            "rfilter": {"type": "box"},  # VTK's pixels are unfiltered
        },
        "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
    }
    if camera.GetParallelProjection():
        half = camera.GetParallelScale() * w / h  # Mitsuba's x spans [-1, 1]
        out.update(type="orthographic", to_world=to_world @ mi.ScalarTransform4f().scale(half))
    else:
        axis = "x" if camera.GetUseHorizontalViewAngle() else "y"
        out.update(type="perspective", fov=camera.GetViewAngle(), fov_axis=axis, to_world=to_world)
    return out


def mitsuba_scene(
    designer, *, camera, window_size, spp: int = 64, max_depth: int = 8, seed: int = 0
) -> dict:
    """The designer's scene and rig as the dict that ``mitsuba.load_dict`` takes.

    Parameters
    ----------
    designer : LightDesigner
        Its prepared mesh (with normals), material or per-vertex colours and its lights.
    camera : pyvista.Camera or vtkCamera
        The view.
    window_size : (2,) int
        Width and height of the picture in pixels.
    spp : int, default: 64
        Samples per pixel.
    max_depth : int, default: 8
        The path integrator's longest path (2 is direct light only: shadows, no bounce).
    seed : int, default: 0
        The sampler's seed.

    Returns
    -------
    dict
        ``{"type": "scene", ...}``: integrator, sensor, the mesh (an in-memory
        ``mitsuba.Mesh``, so the dict is for the Mitsuba variant set when it was made;
        ``scalar_rgb`` is set if none was), the ambient environment and one emitter per light.

    Raises
    ------
    ExportError
        A subtractive light (negative intensity): design in physical mode.
    InvalidArgumentError
        A bad camera, window size, sample count, depth or seed.
    EnvironmentUnavailableError
        Mitsuba is not installed.

    Examples
    --------
    A subtractive rig is refused before Mitsuba is needed:

    >>> import crayon_vtk as cv, pyvista as pv
    >>> d = cv.LightDesigner(pv.Sphere())
    >>> d.lights = d.lights + [d.lights[0].replace(intensity=-0.2)]
    >>> try:
    ...     mitsuba_scene(d, camera=pv.Camera(), window_size=(32, 32))
    ... except cv.errors.ExportError as exc:
    ...     print(str(exc).split(";")[0])
    Mitsuba cannot carry subtractive lights (negative intensity): light 2 (-0.2)
    """
    lights = physical_lights(designer.lights, fmt="Mitsuba")
    size = _window(window_size)
    spp = _bounded_int(spp, "spp", 1, MAX_SPP)
    max_depth = _bounded_int(max_depth, "max_depth", 1, MAX_DEPTH)
    seed = _bounded_int(seed, "seed", 0, 2**31 - 1)
    mi = _mitsuba()
    albedo, gain = _albedo(designer)
    scene: dict = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": max_depth, "hide_emitters": True},
        "sensor": _sensor(mi, camera, size, spp, seed),
        "model": _mesh(mi, designer, _bsdf(designer, albedo)),
    }
    ambient = _ambient(designer, albedo)
    if ambient > 0:
        scene["ambient"] = {
            "type": "constant",
            "radiance": _rgb([ambient] * 3),
            "sampling_weight": ambient * albedo,  # what an open surface reflects
        }
    center = designer.prepared.center
    for i, light in enumerate(lights):
        if light.intensity > 0 and getattr(light, "on", True):  # an off light sheds none
            scene[f"light_{i + 1}"] = _emitter(mi, light, center, gain)
    return scene


def path_traced(designer, *, camera, window_size, spp: int = 64, seed: int = 0, **options):
    """Path-trace the designer's scene: (h, w, 4) float32 linear RGBA, row 0 at the top.

    Parameters
    ----------
    designer : LightDesigner
        As for :func:`mitsuba_scene`.
    camera : pyvista.Camera or vtkCamera
        The view.
    window_size : (2,) int
        Width and height in pixels.
    spp : int, default: 64
        Samples per pixel.
    seed : int, default: 0
        The sampler's seed.
    **options
        ``max_depth`` of :func:`mitsuba_scene`.

    Returns
    -------
    (h, w, 4) numpy.ndarray of float32
        Linear radiance and coverage (alpha 0 where no surface is seen).
    """
    mi = _mitsuba()
    scene = mi.load_dict(
        mitsuba_scene(
            designer, camera=camera, window_size=window_size, spp=spp, seed=seed, **options
        )
    )
    return np.array(mi.render(scene, seed=seed), dtype=np.float32)


def to_vtk_pixels(image, background=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Linear RGBA (h, w, 4) to (h, w, 3) uint8 as VTK writes colour: clipped, no sRGB curve.

    Parameters
    ----------
    image : (h, w, 4) float array
        :func:`path_traced`'s output.
    background : (3,) float
        Blended in where alpha < 1 (VTK's renderer background).

    Returns
    -------
    (h, w, 3) numpy.ndarray of uint8
        The picture, row 0 at the top, as VTK's screenshot.
    """
    image = np.asarray(image, dtype=float)
    alpha = np.clip(image[..., 3:4], 0.0, 1.0)
    rgb = image[..., :3] + (1.0 - alpha) * np.asarray(background, dtype=float)
    return np.round(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)


__all__ = ["mitsuba_scene", "path_traced", "to_vtk_pixels", "spot_fit", "light_scale"]
