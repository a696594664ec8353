"""The paper's objective f(X) = w1 f_change + w2 f_retain + w3 f_barrier (section 4.2, the
weights in :data:`PAPER_WEIGHTS`) over a parametrised rig, with analytic gradients through the
forward model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.shading import Frame, LightArrays, light_chroma
from ..model.spotlight import (
    MIN_SOFT_CONE_DEG,
    Spotlight,
    luminance,
    soft_exponent,
    soft_exponent_slope,
)


@dataclass(frozen=True)
class PaperWeights:
    """The weights [w1, w2, w3] of f = w1 f_change + w2 f_retain + w3 f_barrier (paper eq. 1)."""

    change: float = 0.7
    retain: float = 0.1
    barrier: float = 0.2


#: The paper's weights, used for all its results; defined here only.
PAPER_WEIGHTS = PaperWeights()

DOF_KINDS = ("position", "direction", "intensity", "cone")
#: Designed cone half-angles stay inside VTK's spot range.
CONE_BOUNDS_DEG = (1.0, 89.0)
#: A soft spot's cone stays where its exponent can fade it out (see ``soft_exponent``).
SOFT_CONE_BOUNDS_DEG = (MIN_SOFT_CONE_DEG, 89.0)
_POLE_MARGIN = 0.05  # radians kept from a chart's poles


def _chart(v) -> np.ndarray:
    """(3, 3) orthonormal rows e1, e2, e3 with e1 = v / |v|: v sits on the chart's equator."""
    e1 = v / np.linalg.norm(v)
    helper = np.eye(3)[np.argmin(np.abs(e1))]
    e2 = helper - (helper @ e1) * e1
    e2 /= np.linalg.norm(e2)
    return np.array([e1, e2, np.cross(e1, e2)])


def _unit(theta, phi, chart):
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    u = st * cp * chart[0] + st * sp * chart[1] + ct * chart[2]
    du_dtheta = ct * cp * chart[0] + ct * sp * chart[1] - st * chart[2]
    du_dphi = -st * sp * chart[0] + st * cp * chart[1]
    return u, du_dtheta, du_dphi


@dataclass
class _Light:
    radius: float
    pos_chart: np.ndarray
    dir_chart: np.ndarray
    angles: np.ndarray  # theta, phi, theta_dir, phi_dir
    intensity: float
    cone: float  # radians
    focal_distance: float
    source: Spotlight


class RigParameters:
    """Maps a vector ``x`` of enabled DOFs to lights and gradients back to ``x``.

    Each light's position lies on a sphere about the frame's origin (the sphere of lights
    for new lights) in polar angles ``(theta, phi)``, and its direction is a unit vector in
    polar angles ``(theta_dir, phi_dir)``: the paper's DOFs. Each light gets its own rotated
    chart in which it starts on the equator, so the azimuth derivative never vanishes at a
    pole. Intensity and cone (radians) complete the DOFs.

    Parameters
    ----------
    lights : list of Spotlight
    frame : Frame
    enabled : list of set of str
        Per light, the enabled kinds among ``DOF_KINDS``.
    max_intensity : (m,) float, optional
        Per light, the largest intensity magnitude (default 1, the paper's barrier). The
        greedy stage caps earlier lights at their current value: they may dim, while new
        lights do the brightening, so a stroke does not relight the whole model.
    """

    def __init__(self, lights, frame: Frame, enabled, max_intensity=None):
        self.frame = frame
        #: (m,) largest intensity magnitude per light (the barrier's and the bounds' top)
        self.max_intensity = (
            np.ones(len(lights)) if max_intensity is None else np.asarray(max_intensity, float)
        )
        self.lights = []
        self.slots = []  # (light index, kind, component)
        for j, (s, kinds) in enumerate(zip(lights, enabled)):
            p = frame.to_local(s.position)
            a = s.direction
            r = float(np.linalg.norm(p))
            if r < 1e-9:  # a light at the very centre has no sphere to move on
                kinds = set(kinds) - {"position"}
                p = np.array([1e-9, 0.0, 0.0])
            light = _Light(
                radius=r,
                pos_chart=_chart(p),
                dir_chart=_chart(a),
                angles=np.array([np.pi / 2, 0.0, np.pi / 2, 0.0]),
                intensity=s.intensity,
                cone=np.radians(min(s.cone_angle, 180.0)),
                focal_distance=float(np.linalg.norm(np.subtract(s.focal_point, s.position))),
                source=s,
            )
            self.lights.append(light)
            for kind in DOF_KINDS:
                if kind not in kinds:
                    continue
                if kind == "cone" and not s.is_spot:
                    continue  # an omnidirectional light has no cone to design
                if kind in ("position", "direction"):
                    self.slots += [(j, kind, 0), (j, kind, 1)]
                else:
                    self.slots.append((j, kind, 0))

    @property
    def size(self) -> int:
        return len(self.slots)

    def x0(self) -> np.ndarray:
        x = np.empty(self.size)
        for i, (j, kind, comp) in enumerate(self.slots):
            L = self.lights[j]
            x[i] = {
                "position": L.angles[comp],
                "direction": L.angles[2 + comp],
                "intensity": L.intensity,
                "cone": L.cone,
            }[kind]
        return x

    def signs(self) -> np.ndarray:
        """(m,) +1 for additive lights, -1 for subtractive ones (a light keeps its sign)."""
        return np.array([-1.0 if L.source.is_subtractive else 1.0 for L in self.lights])

    def bounds(self) -> list[tuple[float, float]]:
        """Box bounds per slot: intensity in [0, max_intensity] (mirrored for subtractive
        lights), cone in VTK's (or the soft) range, polar angles off the chart's poles."""
        out = []
        for j, kind, comp in self.slots:
            if kind in ("position", "direction"):
                out.append((_POLE_MARGIN, np.pi - _POLE_MARGIN) if comp == 0 else (-np.pi, np.pi))
            elif kind == "intensity":
                top = float(self.max_intensity[j])
                out.append((-top, 0.0) if self.lights[j].source.is_subtractive else (0.0, top))
            else:
                out.append(tuple(np.radians(self._cone_bounds(self.lights[j].source))))
        return out

    @staticmethod
    def _cone_bounds(source: Spotlight) -> tuple[float, float]:
        return SOFT_CONE_BOUNDS_DEG if source.is_soft else CONE_BOUNDS_DEG

    def _state(self, x):
        """Per-light (angles, intensity, cone) with x's values filled in."""
        angles = [L.angles.copy() for L in self.lights]
        inten = [L.intensity for L in self.lights]
        cone = [L.cone for L in self.lights]
        for value, (j, kind, comp) in zip(x, self.slots):
            if kind == "position":
                angles[j][comp] = value
            elif kind == "direction":
                angles[j][2 + comp] = value
            elif kind == "intensity":
                inten[j] = value
            else:
                cone[j] = value
        return angles, np.array(inten), np.array(cone)

    def raw_intensities(self, x) -> np.ndarray:
        """(m,) intensities before clipping (the barrier acts on these)."""
        return self._state(x)[1]

    def arrays(self, x) -> tuple[LightArrays, tuple[list, np.ndarray, np.ndarray]]:
        """LightArrays for ``x`` (intensity clipped to >= 0, cone to VTK's range) and what
        :meth:`chain` needs: the per-light derivative pieces (four (3,) arrays each), the (m,)
        colour luminances and the (m,) intensities before clipping."""
        angles, inten, cone = self._state(x)
        pos, dirs, pieces = [], [], []
        for L, ang in zip(self.lights, angles):
            u, du_t, du_p = _unit(ang[0], ang[1], L.pos_chart)
            a, da_t, da_p = _unit(ang[2], ang[3], L.dir_chart)
            pos.append(L.radius * u)
            dirs.append(a)
            pieces.append((L.radius * du_t, L.radius * du_p, da_t, da_p))
        src = [L.source for L in self.lights]
        att = np.array([s.attenuation for s in src], dtype=float).reshape(-1, 3)
        att[:, 1] *= self.frame.scale
        att[:, 2] *= self.frame.scale**2
        color = np.array([luminance(s.color) if s.on else 0.0 for s in src])  # off: VTK skips it
        is_spot = np.array([s.is_spot for s in src])
        low, high = np.radians([self._cone_bounds(s) for s in src]).reshape(-1, 2).T
        cone_used = np.where(is_spot, np.clip(cone, low, high), cone)
        exponent = np.array([s.exponent for s in src])
        slope = np.zeros(len(src))
        for j, s in enumerate(src):
            if s.is_soft:  # the exponent follows the cone (no visible edge)
                cone_deg = float(np.degrees(cone_used[j]))
                exponent[j] = soft_exponent(cone_deg)
                slope[j] = soft_exponent_slope(cone_deg)
        arrays = LightArrays(
            position=np.array(pos).reshape(-1, 3),
            direction=np.array(dirs).reshape(-1, 3),
            intensity=self._clip_sign(inten) * color,
            cone=cone_used,
            exponent=exponent,
            attenuation=att,
            is_spot=is_spot,
            exponent_slope=slope,
            chroma=np.array([light_chroma(s.color) for s in src]).reshape(-1, 3),
        )
        return arrays, (pieces, color, inten)

    def _clip_sign(self, inten) -> np.ndarray:
        """Intensities clipped to each light's sign (>= 0 additive, <= 0 subtractive)."""
        return np.where(self.signs() < 0, np.minimum(inten, 0.0), np.maximum(inten, 0.0))

    def chain(self, grad, extra) -> np.ndarray:
        """Gradient with respect to ``x`` from a :class:`LightGradient` of the same rig."""
        pieces, color, inten = extra
        g = np.empty(self.size)
        for i, (j, kind, comp) in enumerate(self.slots):
            dp_t, dp_p, da_t, da_p = pieces[j]
            if kind == "position":
                g[i] = grad.position[j] @ (dp_t if comp == 0 else dp_p)
            elif kind == "direction":
                g[i] = grad.direction[j] @ (da_t if comp == 0 else da_p)
            elif kind == "intensity":
                g[i] = grad.intensity[j] * color[j] * (inten[j] * self.signs()[j] >= 0)
            else:
                g[i] = grad.cone[j]
        return g

    def spotlights(self, x) -> list[Spotlight]:
        """World-frame spotlights for ``x`` (the focal distance of each light is kept)."""
        arrays, _ = self.arrays(x)
        _, inten, _ = self._state(x)
        out = []
        for j, L in enumerate(self.lights):
            pos = (
                self.frame.to_world(arrays.position[j])
                if L.radius >= 1e-9
                else np.asarray(L.source.position)
            )
            focal = pos + arrays.direction[j] * L.focal_distance
            cone = float(np.degrees(arrays.cone[j])) if L.source.is_spot else L.source.cone_angle
            exponent = float(arrays.exponent[j])
            out.append(
                L.source.replace(
                    position=pos,
                    focal_point=focal,
                    intensity=float(self._clip_sign(inten)[j]),
                    cone_angle=cone,
                    exponent=exponent,
                )
            )
        return out


class Objective:
    """f(x) for one problem and one parametrised rig.

    The paper's w1 and w2 (:data:`PAPER_WEIGHTS`) are already folded
    into the backend problem's per-vertex weights.
    """

    def __init__(
        self, backend, params: RigParameters, barrier_weight: float = PAPER_WEIGHTS.barrier
    ):
        self.backend = backend
        self.params = params
        self.barrier_weight = barrier_weight

    def barrier(self, x) -> float:
        """The paper's f_barrier: intensities outside [0, max_intensity] (1 by default;
        mirrored for subtractive lights)."""
        mag = self.params.raw_intensities(x) * self.params.signs()
        top = self.params.max_intensity
        return float(np.sum(np.maximum(0.0, -mag) + np.maximum(0.0, mag - top)))

    def terms(self, x, softness: float = 0.0) -> np.ndarray:
        """(3,) f_change, f_retain (both weighted) and the weighted barrier."""
        arrays, _ = self.params.arrays(x)
        data = self.backend.data_terms(arrays, softness)
        return np.array([data[0], data[1], self.barrier_weight * self.barrier(x)])

    def __call__(self, x, softness: float = 0.0) -> float:
        return float(self.terms(x, softness).sum())

    def value_and_grad(self, x, softness: float, abs_eps: float):
        """Smoothed f and its analytic gradient (backends with gradients only)."""
        arrays, extra = self.params.arrays(x)
        data, grad = self.backend.data_terms_and_grad(arrays, softness, abs_eps)
        g = self.params.chain(grad, extra)
        signs = self.params.signs()
        mag = self.params.raw_intensities(x) * signs
        f = float(data.sum()) + self.barrier_weight * self.barrier(x)
        top = self.params.max_intensity
        gb = self.barrier_weight * signs * (-(mag < 0).astype(float) + (mag > top).astype(float))
        for i, (j, kind, _) in enumerate(self.params.slots):
            if kind == "intensity":
                g[i] += gb[j]
        return f, g
