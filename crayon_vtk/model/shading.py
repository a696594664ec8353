"""Forward lighting model: VTK's OpenGL2 per-fragment formula, per vertex, with derivatives.

For a vertex x with unit normal N seen from eye E, each positional light j contributes
(read from VTK's OpenGL2 polydata shader and checked against its pixels to 0.5/255)::

    L   = (x - p_j) / |x - p_j|             d = |x - p_j|
    att = 1 / (c0 + c1 d + c2 d^2)          (only when attenuation is not (1, 0, 0))
    att *= [L.a_j >= cos psi_j] (L.a_j)^e   (only for spotlights, psi_j <= 90 deg)
    df  = max(0, att (N . -L))
    sf  = sign(df) att max(1e-5, reflect(L, N) . normalize(E - x))^power

    c = ambient + diffuse * sum_j I_j df_j + specular * sum_j I_j sf_j     (unclamped)

Only the terms a scene calls for are computed (:class:`Effects`). The hard spot cut-off has
no useful derivative; ``softness > 0`` replaces it by a smoothstep of that width (in cosine
units) so gradient-based solvers can see across the cone edge. ``softness = 0`` is VTK exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .appearance import Appearance
from .material import Material
from .spotlight import luminance

_SPEC_FLOOR = 1e-5  # VTK's max(1e-5, R.V) before the power


@dataclass(frozen=True)
class Effects:
    """Which terms of the lighting formula are simulated.

    Parameters
    ----------
    specular : bool, default: True
        The Phong highlight.
    cone : bool, default: True
        The spotlights' cone falloff.
    attenuation : bool, default: True
        Distance attenuation.
    shadows : bool, default: False
        Shadow rays (VTK's default pipeline renders none).

    Examples
    --------
    >>> from crayon_vtk import Effects, Material, Spotlight
    >>> Effects.for_scene([Spotlight(cone_angle=120)], Material()).cone
    False
    """

    specular: bool = True
    cone: bool = True
    attenuation: bool = True
    #: Shadows are not rendered by VTK's default pipeline, so no shadow rays are cast.
    shadows: bool = False

    @classmethod
    def for_scene(cls, lights, material: Material | Appearance) -> Effects:
        """The effects a rig of ``lights`` on ``material`` shows (the others cost nothing).

        Parameters
        ----------
        lights : iterable of Spotlight
            The rig.
        material : Material or Appearance
            The surface's coefficients (uniform, or per vertex for a scene).

        Returns
        -------
        Effects
            Specular if the material has a highlight, cone and attenuation if a light has.
        """
        lights = list(lights)
        return cls(
            specular=material.has_specular and bool(lights),
            cone=any(s.is_spot for s in lights),
            attenuation=any(s.has_attenuation for s in lights),
        )

    @classmethod
    def full(cls) -> Effects:
        """Every effect VTK renders: specular, cone and attenuation (no shadows).

        Returns
        -------
        Effects
            The full set.
        """
        return cls(True, True, True)

    def names(self) -> list[str]:
        """Names of the simulated effects, e.g. ``['diffuse', 'cone']``.

        Returns
        -------
        list of str
            ``"diffuse"`` first, then those switched on.
        """
        on = ["diffuse"]
        on += [
            name for name in ("specular", "cone", "attenuation", "shadows") if getattr(self, name)
        ]
        return on


@dataclass(frozen=True)
class Frame:
    """Normalised coordinates ``(x - origin) / scale`` used inside the numerics.

    Working relative to the bounding-box centre and in units of its diagonal keeps the same
    tolerances and steps meaningful for meshes in metres, millimetres or at a 1e6 offset.
    """

    origin: np.ndarray
    scale: float

    def to_local(self, xyz) -> np.ndarray:
        return (np.asarray(xyz, dtype=float) - self.origin) / self.scale

    def to_world(self, xyz) -> np.ndarray:
        return np.asarray(xyz, dtype=float) * self.scale + self.origin


@dataclass
class LightArrays:
    """Stacked parameters of ``m`` lights in a :class:`Frame`.

    Attributes
    ----------
    position : (m, 3) float
    direction : (m, 3) float, unit (used as given: the model does not renormalise it)
    intensity : (m,) float, grey intensity (intensity times the colour's luminance)
    cone : (m,) float, half-angle in radians
    exponent : (m,) float
    attenuation : (m, 3) float, in frame units
    is_spot : (m,) bool, whether the cone test applies (cone <= 90 degrees)
    exponent_slope : (m,) float, optional
        d(exponent)/d(cone) for soft spots, whose exponent follows the cone
        (:func:`crayon_vtk.model.spotlight.soft_exponent`); 0 (the default) for a fixed exponent.
    chroma : (m, 3) float, optional
        Each light's colour divided by its luminance (ones, the default, for white). Only a
        coloured surface (:class:`~crayon_vtk.model.appearance.Appearance`) tells colours apart.
    """

    position: np.ndarray
    direction: np.ndarray
    intensity: np.ndarray
    cone: np.ndarray
    exponent: np.ndarray
    attenuation: np.ndarray
    is_spot: np.ndarray
    exponent_slope: np.ndarray | None = None
    chroma: np.ndarray | None = None

    def __post_init__(self):
        if self.exponent_slope is None:
            self.exponent_slope = np.zeros(len(self.intensity))
        if self.chroma is None:
            self.chroma = np.ones((len(self.intensity), 3))

    @property
    def m(self) -> int:
        return len(self.intensity)

    @classmethod
    def from_spotlights(cls, lights, frame: Frame) -> LightArrays:
        lights = list(lights)
        if not lights:
            z3 = np.zeros((0, 3))
            z = np.zeros(0)
            return cls(z3, z3.copy(), z, z.copy(), z.copy(), z3.copy(), np.zeros(0, bool))
        pos = frame.to_local([s.position for s in lights])
        direction = np.array([s.direction for s in lights])
        att = np.array([s.attenuation for s in lights], dtype=float)
        att[:, 1] *= frame.scale
        att[:, 2] *= frame.scale**2
        cone_deg = np.array([s.cone_angle for s in lights])
        return cls(
            position=pos,
            direction=direction,
            intensity=np.array([s.gray for s in lights]),
            cone=np.radians(cone_deg),
            exponent=np.array([s.exponent for s in lights]),
            attenuation=att,
            is_spot=cone_deg <= 90.0,
            exponent_slope=np.array([s.exponent_slope for s in lights]),
            chroma=np.array([light_chroma(s.color) for s in lights]),
        )


def light_chroma(color) -> np.ndarray:
    """(3,) colour divided by its luminance (white where the colour is black)."""
    lum = luminance(color)
    return np.asarray(color, dtype=float) / lum if lum > 0 else np.ones(3)


@dataclass
class LightGradient:
    """Derivatives of ``sum_i w_i c_i`` (or per vertex, with a leading (n,) axis).

    position, direction : (m, 3) or (n, m, 3); intensity, cone : (m,) or (n, m).
    ``direction`` is with respect to the (unit) direction vector as given; ``cone`` is per
    radian of half-angle and is zero for a hard cut-off (``softness = 0``).
    """

    position: np.ndarray
    direction: np.ndarray
    intensity: np.ndarray
    cone: np.ndarray


def _spot_factor(cd, lights: LightArrays, softness: float, want_grad: bool):
    """Spot term s(cd, psi) (n, m) and its derivatives by cd and psi."""
    cos_cone = np.cos(lights.cone)
    e = lights.exponent
    cdp = np.maximum(cd, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        pe = np.where(e == 0.0, 1.0, cdp**e)
    if softness > 0.0:
        u = np.clip((cd - cos_cone) / softness + 0.5, 0.0, 1.0)
        gate = u * u * (3.0 - 2.0 * u)
    else:
        u = None
        gate = (cd >= cos_cone).astype(float)
    s = np.where(lights.is_spot, gate * pe, 1.0)
    if not want_grad:
        return s, None, None
    with np.errstate(divide="ignore", invalid="ignore"):
        dpe = np.where((cdp > 0.0) & (e != 0.0), e * cdp ** (e - 1.0), 0.0)
    ds_dcd = gate * dpe
    # A soft spot's exponent follows its cone: d(cd^e)/d(psi) = cd^e ln(cd) de/dpsi.
    with np.errstate(divide="ignore", invalid="ignore"):
        log_cd = np.where(cdp > 0.0, np.log(np.where(cdp > 0.0, cdp, 1.0)), 0.0)
    ds_dpsi = gate * pe * log_cd * lights.exponent_slope
    if u is not None:
        dgate = 6.0 * u * (1.0 - u) / softness
        ds_dcd = ds_dcd + dgate * pe
        ds_dpsi = ds_dpsi + dgate * np.sin(lights.cone) * pe
    ds_dcd = np.where(lights.is_spot, ds_dcd, 0.0)
    ds_dpsi = np.where(lights.is_spot, ds_dpsi, 0.0)
    return s, ds_dcd, ds_dpsi


def shade(
    points,
    normals,
    lights: LightArrays,
    material: Material | Appearance,
    *,
    eye=None,
    effects: Effects | None = None,
    softness: float = 0.0,
    weights=None,
    jacobian: bool = False,
    shadow=None,
):
    """Per-vertex intensity, optionally with derivatives.

    Parameters
    ----------
    points, normals : (n, 3) float
        Vertex positions (in the lights' frame) and unit normals.
    lights : LightArrays
        ``m`` lights in the same frame.
    material : Material or Appearance
        Uniform white coefficients, or per-vertex colours (n rows, one per point) whose
        luminance is returned.
    eye : (3,) float, optional
        Eye position for the specular term (required when ``effects.specular``).
    effects : Effects, optional
        Terms to simulate; defaults to :meth:`Effects.full`. A term left out must be absent
        from the scene (the reduced paths equal the full formula there).
    softness : float
        Width of the smoothed spot edge in cosine units; 0 is VTK's hard cut-off.
    weights : (n,) float or callable, optional
        Return the gradient of ``sum(weights * c)`` (a vector-Jacobian product). A callable
        gets ``c`` and returns the weights, so an objective's derivative by ``c`` can be
        formed from this same evaluation (one pass for value and gradient).
    jacobian : bool
        Return per-vertex derivatives (memory n * m * 8 floats; for tests and small n).
    shadow : (n, m) float, optional
        Per-vertex, per-light shadow factor in [0, 1] that multiplies each light's diffuse
        and specular terms (VTK's shadow map pass). Held constant in the derivatives: it
        changes as a light moves, and callers refresh it between steps.

    Returns
    -------
    c : (n,) float
        Unclamped intensity (luminance for an :class:`Appearance`).
    grad : LightGradient
        Only when ``weights`` is given or ``jacobian`` is true.
    """
    effects = Effects.full() if effects is None else effects
    X = np.asarray(points, dtype=float)
    N = np.asarray(normals, dtype=float)
    n, m = len(X), lights.m
    want_grad = weights is not None or jacobian
    # Per-vertex (n,) / (n, m) coefficients of an Appearance, or a Material's scalars.
    ka: np.ndarray | float
    kd: np.ndarray | float
    ks: np.ndarray | float
    p: np.ndarray | float
    if isinstance(material, Appearance):
        ka = material.base_luminance()
        kd, ks = material.light_coefficients(lights.chroma)
        p = material.specular_power[:, None]
    else:
        ka, kd, ks = material.ambient, material.diffuse, material.specular
        p = material.specular_power
    c = np.full(n, 0.0) + ka
    if m == 0:
        if not want_grad:
            return c
        shape = (n, 0) if jacobian else (0,)
        return c, LightGradient(
            np.zeros(shape + (3,)), np.zeros(shape + (3,)), np.zeros(shape), np.zeros(shape)
        )

    D = X[:, None, :] - lights.position[None, :, :]
    d = np.sqrt(np.einsum("nmk,nmk->nm", D, D))
    d = np.maximum(d, 1e-12)  # a light exactly on a vertex: finite, direction arbitrary
    L = D / d[..., None]
    ndl = -np.einsum("nk,nmk->nm", N, L)

    if effects.attenuation:
        c0, c1, c2 = lights.attenuation.T
        q = c0 + c1 * d + c2 * d * d
        h = 1.0 / q
        dh_dd = -(c1 + 2.0 * c2 * d) * h * h
    else:
        h, dh_dd = 1.0, 0.0

    if effects.cone:
        cd = np.einsum("nmk,mk->nm", L, lights.direction)
        s, ds_dcd, ds_dpsi = _spot_factor(cd, lights, softness, want_grad)
    else:
        cd, s, ds_dcd, ds_dpsi = 0.0, 1.0, 0.0, 0.0

    att = h * s
    if shadow is not None:
        shadow = np.asarray(shadow, dtype=float)
        att = att * shadow
    g = att * ndl
    active = g > 0.0
    df = np.where(active, g, 0.0)
    I = lights.intensity
    c = c + (kd * df) @ I

    # Without the specular term its factors are scalar zeros that broadcast (Vr is read only
    # under effects.specular).
    pw: np.ndarray | float
    sf: np.ndarray | float
    rv: np.ndarray | float
    if effects.specular:
        if eye is None:
            raise ValueError("the specular term needs an eye position")
        V = np.asarray(eye, dtype=float)[None, :] - X
        V /= np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-300)
        Vr = V - 2.0 * np.einsum("nk,nk->n", N, V)[:, None] * N  # rv = reflect(L, N).V = L.Vr
        rv = np.einsum("nmk,nk->nm", L, Vr)
        mrv = np.maximum(rv, _SPEC_FLOOR)
        pw = mrv**p
        sf = np.where(active, att * pw, 0.0)
        c = c + (ks * sf) @ I
    else:
        pw = sf = rv = 0.0

    if not want_grad:
        return c

    act = active.astype(float) * I[None, :]
    a1 = act * (kd * ndl + ks * pw)  # coefficient of d(h s); a shadow factor scales it
    if shadow is not None:
        a1 = a1 * shadow
    a2 = act * kd * att  # coefficient of d(ndl)
    if effects.specular:
        a3 = act * ks * att * p * np.where(rv > _SPEC_FLOOR, mrv ** (p - 1.0), 0.0)  # of d(rv)
    else:
        a3 = 0.0
    inv_d = 1.0 / d
    h_ds = h * ds_dcd
    alpha = a1 * (-s * dh_dd + h_ds * cd * inv_d) + a2 * ndl * inv_d + a3 * rv * inv_d  # along L
    beta = a2 * inv_d  # along N
    gamma = -a1 * h_ds * inv_d  # along the light direction
    delta = -a3 * inv_d  # along Vr
    dir_coef = a1 * h_ds  # dc/da = dir_coef * L
    dI = kd * df + ks * sf
    dpsi = a1 * h * ds_dpsi

    def full(x):
        return np.broadcast_to(x, (n, m)).astype(float)

    if jacobian:
        dP = full(alpha)[..., None] * L + full(beta)[..., None] * N[:, None, :]
        dP += full(gamma)[..., None] * lights.direction[None, :, :]
        if effects.specular:
            dP += full(delta)[..., None] * Vr[:, None, :]
        dA = full(dir_coef)[..., None] * L
        grad = LightGradient(dP, dA, full(dI), full(dpsi))
        return c, grad

    if callable(weights):
        weights = weights(c)
    w = np.asarray(weights, dtype=float)[:, None]
    gP = np.einsum("nm,nmk->mk", full(alpha) * w, L) + np.einsum("nm,nk->mk", full(beta) * w, N)
    gP += (full(gamma) * w).sum(axis=0)[:, None] * lights.direction
    if effects.specular:
        gP += np.einsum("nm,nk->mk", full(delta) * w, Vr)
    gA = np.einsum("nm,nmk->mk", full(dir_coef) * w, L)
    return c, LightGradient(gP, gA, (full(dI) * w).sum(axis=0), (full(dpsi) * w).sum(axis=0))


def shade_rgb(
    points,
    normals,
    lights: LightArrays,
    appearance: Appearance,
    *,
    eye=None,
    effects=None,
    shadow=None,
):
    """Per-vertex RGB, unclamped: each light's diffuse and specular terms in its own colour.

    Parameters
    ----------
    points, normals : (n, 3) float
    lights : LightArrays
    appearance : Appearance
        n rows.
    eye, effects, shadow :
        As in :func:`shade`.

    Returns
    -------
    (n, 3) float
        Its luminance is ``shade(points, normals, lights, appearance, ...)``.
    """
    n = len(points)
    rgb = appearance.ambient + appearance.emission
    zeros, ones = np.zeros((n, 3)), np.ones((n, 3))
    unit_diffuse = Appearance(zeros, ones, zeros, appearance.specular_power, zeros, np.ones(n))
    unit_specular = Appearance(zeros, zeros, ones, appearance.specular_power, zeros, np.ones(n))
    chroma = lights.chroma
    assert chroma is not None  # LightArrays.__post_init__ fills it
    for j in range(lights.m):
        one = LightArrays(
            *(getattr(lights, f)[j : j + 1] for f in LightArrays.__dataclass_fields__)
        )
        column = None if shadow is None else np.asarray(shadow)[:, j : j + 1]
        kw = dict(eye=eye, effects=effects, shadow=column)
        diffuse = shade(points, normals, one, unit_diffuse, **kw)
        rgb = rgb + appearance.diffuse * chroma[j] * diffuse[:, None]
        if appearance.has_specular and (effects is None or effects.specular):
            specular = shade(points, normals, one, unit_specular, **kw)
            rgb = rgb + appearance.specular * chroma[j] * specular[:, None]
    return rgb
