"""Host-side inputs of the GPU passes: the per-vertex arrays and shadow factors uploaded as
textures, the light uniforms, and the check that a rig is within what float32 shading resolves.
"""

from __future__ import annotations

import numpy as np

from ...errors import InvalidLightError
from ...model.appearance import Appearance
from ...model.shading import LightArrays
from ...model.spotlight import LUMINANCE_WEIGHTS
from .base import Problem

#: Largest |coordinate| (frame units) of a light the float32 pass takes: a squared distance
#: beyond 1e36 overflows float32 (3.4e38) to inf, and the shading to NaN.
MAX_LIGHT_COORDINATE = 1e18


def check_lights(lights: LightArrays) -> None:
    """Refuse, by name, light parameters the float32 pass cannot shade (it would give NaN).

    Raises
    ------
    InvalidLightError
        A non-finite position, direction, intensity, cone, exponent, attenuation or colour,
        or a position beyond :data:`MAX_LIGHT_COORDINATE`, naming the light and the field.
    """
    if lights.m == 0:
        return
    fields = {
        "position": lights.position,
        "direction": lights.direction,
        "intensity": lights.intensity,
        "cone": lights.cone,
        "exponent": lights.exponent,
        "attenuation": lights.attenuation,
        "exponent_slope": lights.exponent_slope,
        "chroma": lights.chroma,
    }
    for name, values in fields.items():
        values = np.asarray(values, dtype=float).reshape(lights.m, -1)
        bad = np.flatnonzero(~np.all(np.isfinite(values), axis=1))
        if len(bad):
            raise InvalidLightError(
                f"GPU pass: light {int(bad[0])} has a non-finite {name} {values[bad[0]].tolist()}"
            )
    reach = np.abs(np.asarray(lights.position, float)).max(axis=1)
    far = np.flatnonzero(reach > MAX_LIGHT_COORDINATE)
    if len(far):
        raise InvalidLightError(
            f"GPU pass: light {int(far[0])} at {lights.position[far[0]].tolist()} lies beyond "
            f"{MAX_LIGHT_COORDINATE:g} frame units, past what float32 shading resolves"
        )


def vertex_data(problem: Problem, side: int) -> list[np.ndarray]:
    """The (side*side, 4) float32 arrays uploaded per problem, zero-padded: points, normals,
    reflect(V, N), the over-exposure penalty (gain, cap) of ``Problem.exposure_gain``, and
    for a per-vertex :class:`~crayon_vtk.model.appearance.Appearance` two more: the diffuse RGB
    times the luminance weights with the base luminance (ambient and fixed lights), and the
    specular RGB times the weights with the specular power."""
    n = problem.n
    X = np.asarray(problem.points, dtype=float)
    N = np.asarray(problem.normals, dtype=float)
    vr = np.zeros((n, 3))
    if problem.effects.specular:
        # shade(): rv = reflect(L, N) . V = L . reflect(V, N); V depends on the vertex only.
        V = np.asarray(problem.eye, dtype=float)[None, :] - X
        V /= np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-300)
        vr = V - 2.0 * np.einsum("nk,nk->n", N, V)[:, None] * N
    gain = np.zeros(n) if problem.exposure_gain is None else problem.exposure_gain
    cap = np.ones(n) if problem.exposure_cap is None else problem.exposure_cap
    columns = [
        np.c_[X, problem.targets],
        np.c_[N, problem.weights],
        np.c_[vr, (np.asarray(problem.groups) != 0).astype(float)],
        np.c_[gain, cap, np.zeros((n, 2))],
    ]
    if isinstance(problem.material, Appearance):
        a, w = problem.material, np.asarray(LUMINANCE_WEIGHTS)
        columns += [
            np.c_[a.diffuse * w, a.base_luminance()],
            np.c_[a.specular * w, a.specular_power],
        ]
    out = []
    for col in columns:
        padded = np.zeros((side * side, 4), dtype=np.float32)
        padded[:n] = col
        out.append(padded)
    return out


def shadow_data(shadow, start: int, stop: int, side: int, textures: int) -> list[np.ndarray]:
    """Shadow factors of lights ``start:stop`` as ``textures`` (side*side, 4) float32 arrays,
    four lights per texture (1 where there is no light)."""
    n = len(shadow)
    packed = np.ones((side * side, 4 * textures), dtype=np.float32)
    packed[:n, : stop - start] = shadow[:, start:stop]
    return [np.ascontiguousarray(packed[:, 4 * k : 4 * k + 4]) for k in range(textures)]


def light_uniforms(
    lights: LightArrays, start: int, stop: int, sine: bool = False, chroma: bool = False
) -> dict:
    """Flat float32 uniform arrays for lights ``start:stop`` (``u_sin`` for the gradient)."""
    sl = slice(start, stop)

    def flat(a):
        return [float(v) for v in np.asarray(a[sl], dtype=np.float32).reshape(-1)]

    out = {
        "u_pos": (3, flat(lights.position)),
        "u_dir": (3, flat(lights.direction)),
        "u_att": (3, flat(lights.attenuation)),
        "u_int": (1, flat(lights.intensity)),
        "u_cos": (1, flat(np.cos(lights.cone))),
        "u_exp": (1, flat(lights.exponent)),
        "u_spot": (1, flat(lights.is_spot.astype(float))),
    }
    if chroma:
        out["u_chroma"] = (3, flat(lights.chroma))
    if sine:
        out["u_sin"] = (1, flat(np.sin(lights.cone)))
        out["u_eslope"] = (1, flat(lights.exponent_slope))
    return out


def set_light_uniforms(
    program, lights: LightArrays, start: int, stop: int, sine=False, chroma=False
) -> None:
    """Set ``u_m`` and the uniform arrays of lights ``start:stop`` on a bound ``program``."""
    program.SetUniformi("u_m", stop - start)
    if stop > start:
        for name, (comps, values) in light_uniforms(lights, start, stop, sine, chroma).items():
            setter = program.SetUniform3fv if comps == 3 else program.SetUniform1fv
            setter(name, stop - start, values)
