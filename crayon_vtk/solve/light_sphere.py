"""The sphere of lights (paper 4.3): scored bins, the best bin, initial lights."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.spotlight import MIN_SOFT_CONE_DEG, Spotlight, soft_cone


def equal_area_bins(n_bins: int = 400) -> np.ndarray:
    """(b, 3) unit centres of quadrilateral bins of equal area.

    Bands uniform in z (Archimedes: equal z-extent means equal area) times equal azimuth
    slices, so no bin crowds at the poles. ``n_bins`` is rounded to ``n_z * n_phi`` with
    ``n_z = sqrt(n_bins / pi)``, so an equatorial bin's height ``2 / n_z`` equals its width
    ``2 pi / n_phi`` (bins roughly square at the equator).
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
    signs: np.ndarray | None = None  # (h,) +1 bright, -1 dark vertex
    subtractive: bool = False  # dark vertices scored for subtractive lights

    @classmethod
    def score(
        cls,
        center,
        radius,
        hit_points,
        hit_normals,
        hit_sign,
        *,
        n_bins=400,
        visibility=None,
        weights=None,
        subtractive=False,
    ):
        """Score bins from the hit vertices (paper 4.3).

        A bright vertex adds ``w * max(0, n.q)`` to a bin (the paper's ``w n.q``, clamped so a
        bin behind the surface subtracts nothing) and a dark one ``(1 - w)(1 - n.q)`` (as
        published), with ``q`` the unit vector from the vertex to the bin centre and
        ``w`` in [0, 1] the visibility of the bin from the vertex. ``visibility=None`` means
        ``w = 1`` everywhere, which is what VTK's shadowless rendering does: every bin lights
        the vertex, so a dark vertex then adds nothing (no new light can darken it; the
        solver darkens by moving and dimming lights). ``weights`` (h,) scale each vertex's
        contribution (default 1). ``subtractive=True`` also lets a dark vertex add
        ``w * max(0, n.q)``: a subtractive (negative-intensity) light at that bin darkens it.
        """
        directions = equal_area_bins(n_bins)
        positions = center + radius * directions
        q = positions[None, :, :] - hit_points[:, None, :]
        q /= np.linalg.norm(q, axis=2, keepdims=True)
        nq = np.einsum("hk,hbk->hb", hit_normals, q)
        bright = hit_sign > 0
        w = 1.0 if visibility is None else visibility
        reach = w * np.maximum(nq, 0.0)
        dark = (1.0 - w) * (1.0 - nq) + (reach if subtractive else 0.0)
        contrib = np.where(bright[:, None], reach, dark)
        if weights is not None:
            contrib = contrib * np.asarray(weights, float)[:, None]
        return cls(
            np.asarray(center, float),
            float(radius),
            directions,
            contrib.sum(axis=0),
            np.asarray(hit_points, float),
            contrib,
            np.where(bright, 1.0, -1.0),
            bool(subtractive),
        )

    @property
    def exhausted(self) -> bool:
        """No bin scores above 0: no light here can help any painted vertex."""
        return not self.scores.max() > 0

    def best(self) -> int:
        return int(np.argmax(self.scores))

    def attenuate(self, index: int, width_deg: float = 40.0) -> None:
        """Damp scores around bin ``index`` so the next pick is not its neighbour."""
        cosang = np.clip(self.directions @ self.directions[index], -1.0, 1.0)
        ang = np.degrees(np.arccos(cosang))
        self.scores = self.scores * (1.0 - np.exp(-((ang / width_deg) ** 2)))

    def initial_light(
        self, index: int, aim: str = "hits", intensity: float = 0.5, spots: str = "soft"
    ) -> Spotlight:
        """The light a bin holds.

        ``aim="center"`` is the paper's: aimed at the sphere's centre with a 10 degree cone.
        ``aim="hits"`` (default) aims at the centroid of the vertices that scored this bin
        highest, with a cone just covering them: a narrow cone aimed at the centre can miss
        an off-centre stroke entirely, and a light that touches no hit vertex has zero
        derivatives and gets deleted as useless. On a sphere scored with
        ``subtractive=True``, a bin scored mostly by dark vertices holds a subtractive light
        (intensity ``-intensity``) aimed at them. ``spots="soft"`` gives a soft spot
        (:meth:`Spotlight.soft`) that keeps half its axis intensity at the edge of those
        vertices; ``"hard"`` the paper's exponent-1 spot with VTK's hard cut-off.
        """
        position = self.center + self.radius * self.directions[index]
        if aim == "center" or self.points is None:
            if spots == "soft":
                return Spotlight.soft(
                    position=position,
                    focal_point=self.center,
                    intensity=intensity,
                    cone_angle=MIN_SOFT_CONE_DEG,
                )
            return Spotlight(
                position=tuple(position),
                focal_point=tuple(self.center),
                intensity=intensity,
                cone_angle=10.0,
            )
        assert self.contributions is not None  # score() sets it with points
        share = self.contributions[:, index]
        if self.subtractive and self.signs is not None:
            # the pen that scored this bin most decides: dark -> a subtractive light
            dark = self.signs < 0
            if share[dark].sum() > share[~dark].sum():
                intensity = -abs(intensity)
            share = np.where(dark == (intensity < 0), share, 0.0)
        hit_points = self.points[share >= 0.5 * share.max()] if share.max() > 0 else self.points
        focal = hit_points.mean(axis=0)
        axis = focal - position
        axis /= np.linalg.norm(axis)
        to_hits = hit_points - position
        to_hits /= np.linalg.norm(to_hits, axis=1, keepdims=True)
        spread = np.degrees(np.arccos(np.clip(to_hits @ axis, -1.0, 1.0))).max()
        fields = dict(position=position, focal_point=focal, intensity=intensity)
        if spots == "soft":
            return Spotlight.soft(**fields, cone_angle=soft_cone(1.15 * spread + 1.0, keep=0.5))
        return Spotlight(**fields, cone_angle=float(np.clip(1.3 * spread + 2.0, 5.0, 60.0)))
