"""The positional spotlight that crayon-vtk designs, and its exact mapping to ``vtkLight``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InvalidLightError

#: Rec. 709 luminance weights of linear RGB: the grey level the model and the strokes use.
LUMINANCE_WEIGHTS = (0.2126, 0.7152, 0.0722)


def luminance(rgb):
    """Rec. 709 luminance of ``(..., 3)`` RGB; a float for one colour.

    Examples
    --------
    >>> from crayon_vtk.model.spotlight import luminance
    >>> luminance((1.0, 1.0, 1.0)), luminance((0.0, 1.0, 0.0))
    (1.0, 0.7152)
    """
    y = np.asarray(rgb, dtype=float) @ np.asarray(LUMINANCE_WEIGHTS)
    return float(y) if np.ndim(y) == 0 else y


#: Largest intensity a light may carry (the solver's barrier keeps designed lights in [0, 1]).
MAX_INTENSITY = 100.0
#: Largest Phong exponent of the spot fall-off (VTK clamps vtkLight's exponent to [0, 128]).
MAX_EXPONENT = 128.0
#: A soft spot's fall-off at its cone edge, ``cos(cone)**exponent``: with intensity <= 1 and
#: diffuse + specular <= 2 the step at the edge stays below 2/255, invisible in 8 bits.
SOFT_EDGE = 1.0 / 255.0
#: Narrowest soft cone: below it the exponent would exceed MAX_EXPONENT.
MIN_SOFT_CONE_DEG = math.degrees(math.acos(SOFT_EDGE ** (1.0 / MAX_EXPONENT)))


def soft_exponent(cone_deg: float) -> float:
    """The spot exponent that fades a cone of half-angle ``cone_deg`` out before its edge.

    ``cos(cone)**e == SOFT_EDGE``, so VTK's hard cut-off at the cone falls where the light
    has already faded to 1/255: the edge is invisible. Clipped to ``MAX_EXPONENT`` below
    :data:`MIN_SOFT_CONE_DEG` (about 16.7 degrees).

    Examples
    --------
    >>> from crayon_vtk.model.spotlight import soft_exponent, SOFT_EDGE
    >>> import math
    >>> e = soft_exponent(60.0)
    >>> round(e, 2), math.isclose(math.cos(math.radians(60.0)) ** e, SOFT_EDGE)
    (7.99, True)
    """
    c = math.cos(math.radians(min(cone_deg, 90.0)))
    if c <= 0.0:
        return 0.0
    if cone_deg <= MIN_SOFT_CONE_DEG:
        return MAX_EXPONENT
    return math.log(SOFT_EDGE) / math.log(c)


def soft_exponent_slope(cone_deg: float) -> float:
    """d(soft_exponent)/d(cone) per radian of half-angle (0 where the exponent is clipped)."""
    c = math.cos(math.radians(min(cone_deg, 90.0)))
    if c <= 0.0 or cone_deg <= MIN_SOFT_CONE_DEG:
        return 0.0
    t = math.tan(math.radians(cone_deg))
    return math.log(SOFT_EDGE) * t / math.log(c) ** 2


def _vec3(value, name: str) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidLightError(f"{name} must be three numbers, got {value!r}") from exc
    if arr.shape != (3,):
        raise InvalidLightError(f"{name} must be three numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidLightError(f"{name} must be finite, got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _number(value, name: str, low: float, high: float, *, open_low: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidLightError(f"{name} must be a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:
        raise InvalidLightError(f"{name} is too large: {value!r}") from None
    if not math.isfinite(value):
        raise InvalidLightError(f"{name} must be finite, got {value}")
    if value < low or value > high or (open_low and value == low):
        bracket = "(" if open_low else "["
        raise InvalidLightError(f"{name} must lie in {bracket}{low}, {high}], got {value}")
    return value


def _switch(value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidLightError(f"on must be True or False, got {value!r}")
    return bool(value)


def _specular(value, color: tuple) -> tuple | None:
    """The specular colour, None where it is the diffuse ``color`` (so equality is exact)."""
    if value is None:
        return None
    rgb = _vec3(value, "specular_color")
    if min(rgb) < 0 or max(rgb) > 1:
        raise InvalidLightError(f"specular_color components must lie in [0, 1], got {rgb}")
    return None if rgb == color else rgb


def optional_fields(light) -> dict:
    """The switch, specular colour and shadow attenuation of ``light`` that differ from VTK's
    defaults, as JSON-ready fields (files of lights without them stay as they were).

    Parameters
    ----------
    light : Spotlight or FixedLight
        A light with ``on``, ``specular_color`` and ``shadow_attenuation``.

    Returns
    -------
    dict
        Some of ``{"on": False, "specular_color": [r, g, b], "shadow_attenuation": a}``.
    """
    out: dict = {}
    if not light.on:
        out["on"] = False
    if light.specular_color is not None:
        out["specular_color"] = list(light.specular_color)
    if light.shadow_attenuation != 1.0:
        out["shadow_attenuation"] = light.shadow_attenuation
    return out


@dataclass(frozen=True)
class Spotlight:
    """A positional VTK spotlight (scene light).

    Parameters
    ----------
    position, focal_point : (3,) float
        World coordinates; the light points from ``position`` towards ``focal_point``.
    intensity : float
        VTK light intensity (one value for diffuse and specular, see :class:`Material`).
        Negative is a subtractive light: VTK renders it as a local darkening (its colour
        term is ``DiffuseColor * Intensity``, summed before the clamp at 0 and 1).
    cone_angle : float
        Half-angle of the cone in degrees. VTK applies the spot test for angles <= 90 and
        treats larger angles as an omnidirectional positional light.
    exponent : float
        Spot fall-off exponent, ``cos(angle)**exponent`` inside the cone.
    attenuation : (3,) float
        Distance attenuation ``1 / (c0 + c1 d + c2 d**2)``; ``(1, 0, 0)`` is none.
    color : (3,) float
        Diffuse colour of the light. The grey-scale model uses its luminance
        (:func:`luminance`); the colour model (:meth:`LightDesigner.colors`) all of it.
    on : bool, default: True
        VTK's switch. An off light adds nothing to the picture, so it adds nothing to the
        model (:attr:`gray` is 0); :meth:`to_vtk` keeps it off.
    specular_color : (3,) float or None, default: None
        The light's specular colour, None for the diffuse ``color``. Kept for a round trip
        only: VTK's shader lights the highlight with ``color * intensity`` too (its
        ``lightColor`` uniform), so the model ignores it as VTK does.
    shadow_attenuation : float, default: 1.0
        VTK's ``ShadowAttenuation`` in [0, 1] (a C float, stored at its precision): the share
        of the light a shadow blocks. The
        shadow model (:class:`~crayon_vtk.model.shadow_map.ShadowMaps`) reads it from
        :meth:`to_vtk`'s light.

    Examples
    --------
    >>> from crayon_vtk import Spotlight
    >>> s = Spotlight(position=(0, 0, 5), focal_point=(0, 0, 0), cone_angle=20)
    >>> light = s.to_vtk()
    >>> light.GetConeAngle()
    20.0
    >>> Spotlight.from_vtk(light) == s
    True
    """

    position: tuple = (0.0, 0.0, 1.0)
    focal_point: tuple = (0.0, 0.0, 0.0)
    intensity: float = 0.5
    cone_angle: float = 30.0
    exponent: float = 1.0
    attenuation: tuple = (1.0, 0.0, 0.0)
    color: tuple = field(default=(1.0, 1.0, 1.0))
    on: bool = True
    specular_color: tuple | None = None
    shadow_attenuation: float = 1.0

    def __post_init__(self):
        pos = _vec3(self.position, "position")
        focal = _vec3(self.focal_point, "focal_point")
        if pos == focal:
            raise InvalidLightError("position and focal_point coincide: the light has no direction")
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "focal_point", focal)
        object.__setattr__(
            self, "intensity", _number(self.intensity, "intensity", -MAX_INTENSITY, MAX_INTENSITY)
        )
        object.__setattr__(
            self, "cone_angle", _number(self.cone_angle, "cone_angle", 0.0, 180.0, open_low=True)
        )
        object.__setattr__(self, "exponent", _number(self.exponent, "exponent", 0.0, MAX_EXPONENT))
        att = _vec3(self.attenuation, "attenuation")
        if min(att) < 0 or sum(att) <= 0:
            raise InvalidLightError(f"attenuation must be >= 0 and not all zero, got {att}")
        object.__setattr__(self, "attenuation", att)
        color = _vec3(self.color, "color")
        if min(color) < 0 or max(color) > 1:
            raise InvalidLightError(f"color components must lie in [0, 1], got {color}")
        object.__setattr__(self, "color", color)
        object.__setattr__(self, "on", _switch(self.on))
        object.__setattr__(self, "specular_color", _specular(self.specular_color, color))
        shadow = _number(self.shadow_attenuation, "shadow_attenuation", 0.0, 1.0)
        # vtkLight keeps it as a C float: stored so, from_vtk(to_vtk(s)) == s holds
        object.__setattr__(self, "shadow_attenuation", float(np.float32(shadow)))

    # -- derived -------------------------------------------------------------------------
    @property
    def direction(self) -> np.ndarray:
        """(3,) float unit vector from the position towards the focal point."""
        d = np.subtract(self.focal_point, self.position)
        return d / np.linalg.norm(d)

    @property
    def is_spot(self) -> bool:
        """Whether VTK applies the cone test (cone angle <= 90 degrees)."""
        return self.cone_angle <= 90.0

    @property
    def is_subtractive(self) -> bool:
        """Whether the light darkens where it shines (negative intensity)."""
        return self.intensity < 0.0

    @property
    def is_soft(self) -> bool:
        """Whether this is a soft spot: its exponent is :func:`soft_exponent` of its cone.

        The solver then keeps the two tied, and no cone edge shows on the model.
        """
        return self.is_spot and math.isclose(
            self.exponent, soft_exponent(self.cone_angle), rel_tol=1e-9, abs_tol=1e-12
        )

    @property
    def exponent_slope(self) -> float:
        """The exponent's derivative by the cone, per radian (0 unless a soft spot).

        :func:`soft_exponent_slope` for a soft spot, else 0.
        """
        return soft_exponent_slope(self.cone_angle) if self.is_soft else 0.0

    @classmethod
    def soft(cls, **fields) -> Spotlight:
        """A soft spot: ``exponent`` set from ``cone_angle`` by :func:`soft_exponent`.

        Parameters
        ----------
        **fields
            :class:`Spotlight`'s fields but ``exponent``.

        Returns
        -------
        Spotlight
            The soft spot.

        Examples
        --------
        >>> from crayon_vtk import Spotlight
        >>> s = Spotlight.soft(position=(0, 0, 5), cone_angle=45.0)
        >>> s.is_soft, round(s.exponent, 2)
        (True, 15.99)
        """
        cone = fields.get("cone_angle", cls.cone_angle)
        return cls(**{**fields, "exponent": soft_exponent(float(cone))})

    @property
    def has_attenuation(self) -> bool:
        """Whether the light fades with distance (attenuation other than ``(1, 0, 0)``)."""
        return self.attenuation != (1.0, 0.0, 0.0)

    @property
    def gray(self) -> float:
        """Intensity times the colour's luminance: the grey-scale strength the model uses.

        0 for a light that is off (VTK skips it).
        """
        return self.intensity * luminance(self.color) if self.on else 0.0

    def replace(self, **changes) -> Spotlight:
        """A copy with some fields changed (validated again).

        Parameters
        ----------
        **changes
            Fields and their new values.

        Returns
        -------
        Spotlight
            The copy.
        """
        return replace(self, **changes)

    # -- VTK -----------------------------------------------------------------------------
    def to_vtk(self):
        """A ``pv.Light`` (a ``vtkLight``): scene light, positional, with these parameters.

        Returns
        -------
        pyvista.Light
            A new light, in world coordinates (no transform matrix), switched as :attr:`on`.
        """
        import pyvista as pv

        light = pv.Light(
            position=self.position,
            focal_point=self.focal_point,
            light_type="scene light",
            intensity=self.intensity,
            positional=True,
            cone_angle=self.cone_angle,
            exponent=self.exponent,
            attenuation_values=self.attenuation,
        )
        # not color=: pv.Light rounds it to 8 bits, and from_vtk must be the exact inverse
        light.SetDiffuseColor(*self.color)
        light.SetSpecularColor(*(self.specular_color or self.color))
        light.SetShadowAttenuation(self.shadow_attenuation)
        light.SetSwitch(self.on)
        return light

    @classmethod
    def from_vtk(cls, light) -> Spotlight:
        """The exact inverse of :meth:`to_vtk`; any positional ``vtkLight`` where VTK renders it.

        VTK lights with the light's position and focal point multiplied by its transform
        matrix (``GetTransformedPosition``; a glTF node's matrix, one set by hand): so does
        this light. It also keeps the switch, both colours and the shadow attenuation. A
        camera light's matrix is the one its renderer gave it at the last render.

        Parameters
        ----------
        light : vtkLight
            A positional light (``pyvista.Light`` included).

        Returns
        -------
        Spotlight
            Its parameters.

        Raises
        ------
        InvalidLightError
            If the light is not positional (a directional light has no position to design).
        """
        if not hasattr(light, "GetPositional"):
            raise InvalidLightError(f"expected a vtkLight, got {type(light).__name__}")
        if not light.GetPositional():
            raise InvalidLightError(
                "only positional lights can be designed; this vtkLight is directional"
            )
        return cls(
            position=light.GetTransformedPosition(),
            focal_point=light.GetTransformedFocalPoint(),
            intensity=light.GetIntensity(),
            cone_angle=light.GetConeAngle(),
            exponent=light.GetExponent(),
            attenuation=light.GetAttenuationValues(),
            color=light.GetDiffuseColor(),
            on=bool(light.GetSwitch()),
            specular_color=light.GetSpecularColor(),
            shadow_attenuation=light.GetShadowAttenuation(),
        )

    # -- JSON ----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The fields as a JSON-ready dict (``Spotlight(**d)`` reads it back).

        Returns
        -------
        dict
            Lists for the vectors, floats for the rest; ``on``, ``specular_color`` and
            ``shadow_attenuation`` only where they differ from their defaults.
        """
        out = {
            "position": list(self.position),
            "focal_point": list(self.focal_point),
            "intensity": self.intensity,
            "cone_angle": self.cone_angle,
            "exponent": self.exponent,
            "attenuation": list(self.attenuation),
            "color": list(self.color),
        }
        return {**out, **optional_fields(self)}


#: Spot styles: ``"soft"`` spots fade out before their cone edge (the default); ``"hard"``
#: spots keep exponent 1 and VTK's hard cut-off (the paper's look, theatrical).
SPOT_STYLES = ("soft", "hard")
#: Intensity of the default light: 0.1 ambient + 0.9 diffuse * 0.8 = 0.82 at normal
#: incidence, so an unpainted model keeps headroom below VTK's clamp at 1.
DEFAULT_INTENSITY = 0.8


def soft_cone(spread_deg: float, keep: float = 0.5) -> float:
    """Half-angle of the soft cone whose fall-off is ``keep`` at ``spread_deg`` off its axis.

    Examples
    --------
    >>> import math
    >>> from crayon_vtk.model.spotlight import soft_cone, soft_exponent
    >>> cone = soft_cone(20.0, keep=0.5)
    >>> round(math.cos(math.radians(20.0)) ** soft_exponent(cone), 3)
    0.5
    """
    spread = math.radians(min(max(spread_deg, 1e-3), 89.0))
    # cos(spread)^e = keep with e = ln(SOFT_EDGE) / ln(cos(cone))
    cos_cone = math.cos(spread) ** (math.log(SOFT_EDGE) / math.log(keep))
    cone = math.degrees(math.acos(cos_cone))
    return float(min(max(cone, MIN_SOFT_CONE_DEG), 89.0))


def default_spotlight(center, radius: float, *, spots: str = "soft") -> Spotlight:
    """The default lighting: one spotlight on the sphere of lights aimed at the centre.

    It sits on the sphere of lights (radius = bounding-box diagonal ``radius``) up and to the
    front-right of the model and lights the whole bounding sphere (half-diagonal
    ``radius / 2``, seen at a half-angle of 30 degrees). A soft spot keeps 75% of its axis
    intensity at 30 degrees and fades out before its edge; a hard one covers the sphere
    with a 25% margin. Its intensity :data:`DEFAULT_INTENSITY` leaves headroom below the clamp.

    Examples
    --------
    >>> from crayon_vtk.model.spotlight import default_spotlight
    >>> s = default_spotlight((0, 0, 0), 2.0)
    >>> s.is_soft, round(s.cone_angle, 1), s.intensity
    (True, 86.4, 0.8)
    """
    center = np.asarray(center, dtype=float)
    offset = np.array([1.0, 0.5, 1.2])  # from the side of pyvista's default iso camera
    offset /= np.linalg.norm(offset)
    position = center + radius * offset
    # The model fits in a sphere of radius radius/2 at distance radius: half-angle asin(1/2).
    spread = math.degrees(math.asin(0.5))
    fields = dict(position=position, focal_point=center, intensity=DEFAULT_INTENSITY)
    if spots == "soft":
        return Spotlight.soft(**fields, cone_angle=soft_cone(spread, keep=0.75))
    return Spotlight(**fields, cone_angle=spread * 1.25)
