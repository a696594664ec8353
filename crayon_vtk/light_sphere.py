"""The sphere of lights (paper 4.3): scored bins, hot-spot tests, initial lights."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spotlight import Spotlight


def equal_area_bins(n_bins: int = 400) -> np.ndarray:
    """(b, 3) unit centres of quadrilateral bins of equal area.

    Bands uniform in z (Archimedes: equal z-extent means equal area) times equal azimuth
    slices, so no bin crowds at the poles. ``n_bins`` is rounded to ``n_z * n_phi`` with
    ``n_z ~ sqrt(n_bins / 2)`` (bins roughly square at the equator).
    """
    n_z = max(2, int(round(np.sqrt(n_bins / np.pi))))
    n_phi = max(3, int(round(n_bins / n_z)))
    z = -1.0 + (np.arange(n_z) + 0.5) * 2.0 / n_z
    phi = (np.arange(n_phi) + 0.5) * 2.0 * np.pi / n_phi
    zz, pp = np.meshgrid(z, phi, indexing="ij")
    rho = np.sqrt(1.0 - zz**2)
    return np.stack([rho * np.cos(pp), rho * np.sin(pp), zz], axis=-1).reshape(-1, 3)


@dataclass
class LightSphere:
    """Scored bins on the sphere of lights.

    Attributes
    ----------
    directions : (b, 3) unit bin centres; positions are ``center + radius * directions``
    scores : (b,) float, the paper's per-bin probability of adding a light there
    """

    center: np.ndarray
    radius: float
    directions: np.ndarray
    scores: np.ndarray
    points: np.ndarray | None = None  # (h, 3) the scored vertices
    contributions: np.ndarray | None = None  # (h, b) what each vertex added to each bin

    @classmethod
    def score(
        cls,
        center,
        radius,
        hit_points,
        hit_normals,
        hit_sign,
        n_bins=400,
        visibility=None,
        weights=None,
    ):
        """Score bins from the hit vertices (paper 4.3).

        A bright vertex adds ``w * max(0, n.q)`` to a bin and a dark one ``(1 - w)(1 - n.q)``
        (as published), with ``q`` the unit vector from the vertex to the bin centre and
        ``w`` in [0, 1] the visibility of the bin from the vertex. ``visibility=None`` means
        ``w = 1`` everywhere, which is what VTK's shadowless rendering does: every bin lights
        the vertex, so a dark vertex then adds nothing (no new light can darken it; the
        solver darkens by moving and dimming lights). ``weights`` (h,) scale each vertex's
        contribution (default 1).
        """
        directions = equal_area_bins(n_bins)
        positions = center + radius * directions
        q = positions[None, :, :] - hit_points[:, None, :]
        q /= np.linalg.norm(q, axis=2, keepdims=True)
        nq = np.einsum("hk,hbk->hb", hit_normals, q)
        bright = hit_sign > 0
        w = 1.0 if visibility is None else visibility
        contrib = np.where(bright[:, None], w * np.maximum(nq, 0.0), (1.0 - w) * (1.0 - nq))
        if weights is not None:
            contrib = contrib * np.asarray(weights, float)[:, None]
        return cls(
            np.asarray(center, float),
            float(radius),
            directions,
            contrib.sum(axis=0),
            np.asarray(hit_points, float),
            contrib,
        )

    def hot_spot_ratio(self) -> float:
        """std / max of the bin scores (paper 4.4: no clear hot spot once it exceeds K).

        Attenuating around picked bins lowers the maximum faster than the spread, so the
        ratio rises as clear choices run out. A sphere with no positive score has none.
        """
        top = self.scores.max()
        if not top > 0:
            return np.inf
        return float(self.scores.std() / top)

    def best(self) -> int:
        return int(np.argmax(self.scores))

    def attenuate(self, index: int, width_deg: float = 40.0) -> None:
        """Damp scores around bin ``index`` so the next pick is not its neighbour."""
        cosang = np.clip(self.directions @ self.directions[index], -1.0, 1.0)
        ang = np.degrees(np.arccos(cosang))
        self.scores = self.scores * (1.0 - np.exp(-((ang / width_deg) ** 2)))

    def initial_light(self, index: int, aim: str = "hits", intensity: float = 0.5) -> Spotlight:
        """The light a bin holds.

        ``aim="center"`` is the paper's: aimed at the sphere's centre with a 10 degree cone.
        ``aim="hits"`` (default) aims at the centroid of the vertices that scored this bin
        highest, with a cone just covering them: a narrow cone aimed at the centre can miss
        an off-centre stroke entirely, and a light that touches no hit vertex has zero
        derivatives and gets deleted as useless.
        """
        position = self.center + self.radius * self.directions[index]
        if aim == "center" or self.points is None:
            return Spotlight(
                position=position, focal_point=self.center, intensity=intensity, cone_angle=10.0
            )
        share = self.contributions[:, index]
        hit_points = self.points[share >= 0.5 * share.max()] if share.max() > 0 else self.points
        focal = hit_points.mean(axis=0)
        axis = focal - position
        axis /= np.linalg.norm(axis)
        to_hits = hit_points - position
        to_hits /= np.linalg.norm(to_hits, axis=1, keepdims=True)
        spread = np.degrees(np.arccos(np.clip(to_hits @ axis, -1.0, 1.0))).max()
        cone = float(np.clip(1.3 * spread + 2.0, 5.0, 60.0))
        return Spotlight(position=position, focal_point=focal, intensity=intensity, cone_angle=cone)
