"""Target field (paper 4.1): current intensities raised/lowered at the strokes by amounts
linear in k_v, falling off smoothly over nearby vertices."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Smallest colour luminance a stroke's step is scaled by (viridis's darkest is 0.07).
MIN_ALBEDO = 0.3


@dataclass
class TargetField:
    """The target intensity of every vertex for one input.

    Attributes
    ----------
    target : (n,) float in [0, 1]
    hit_ids : (h,) int, vertices painted by the input (V_h), conflicts removed
    hit_sign : (h,) float, +1 bright, -1 dark
    requested : (h,) float, target - current at the hit vertices (signed)
    conflicts : (c,) int, vertices painted both bright and dark (left out of V_h)
    adjacent_conflicts : int, edges joining a bright and a dark hit vertex
    """

    target: np.ndarray
    hit_ids: np.ndarray
    hit_sign: np.ndarray
    requested: np.ndarray
    conflicts: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    adjacent_conflicts: int = 0


def accumulate(strokes, n_points: int, max_strength: float):
    """Per-vertex bright and dark strength (n,) summed over ``strokes``."""
    bright = np.zeros(n_points)
    dark = np.zeros(n_points)
    for s in strokes:
        np.add.at(bright if s.pen == "bright" else dark, s.ids, s.strength)
    return np.minimum(bright, max_strength), np.minimum(dark, max_strength)


def build_target(
    current,
    strokes,
    prepared,
    *,
    base_step: float = 0.15,
    k_gain: float = 0.5,
    falloff: float = 0.05,
    max_strength: float = 3.0,
    albedo=None,
) -> TargetField:
    """Target field for ``strokes`` starting from ``current`` (n,) intensities.

    A hit vertex moves by ``(base_step + k_gain * k_v) * sqrt(strength)`` (retraced strokes
    ask for more, with diminishing returns), clipped to [0, 1]. A vertex within ``falloff``
    (fraction of the bounding-box diagonal) of a hit vertex moves by its nearest hit's
    change times ``(1 - (d / r)^2)^2``, so the field varies gradually (paper 4.1); on a
    scene's :attr:`PreparedMesh.part` only over the painted part.
    Vertices painted both bright and dark are conflicts: reported, and left unchanged rather
    than averaged. ``albedo`` (n,), the luminance of each vertex's surface colour, scales
    the step (floored at :data:`MIN_ALBEDO`): a stroke asks a dark-coloured region for the
    change its colour can show, as it asks a white one for the full step.
    """
    current = np.clip(np.asarray(current, dtype=float), 0.0, 1.0)
    bright, dark = accumulate(strokes, prepared.n_points, max_strength)
    both = (bright > 0) & (dark > 0)
    signed = np.where(both, 0.0, bright - dark)
    hit = np.flatnonzero(signed != 0)
    sign = np.sign(signed[hit])
    step = (base_step + k_gain * prepared.k[hit]) * np.sqrt(np.abs(signed[hit]))
    if albedo is not None:
        step = step * np.maximum(np.asarray(albedo, float)[hit], MIN_ALBEDO)
    target = current.copy()
    target[hit] = np.clip(current[hit] + sign * step, 0.0, 1.0)
    delta = np.zeros(prepared.n_points)
    delta[hit] = target[hit] - current[hit]

    if len(hit) and falloff > 0:
        from scipy.spatial import cKDTree

        radius = falloff * prepared.diagonal
        # the field falls off over the painted part only: a stroke on one actor of a scene
        # does not ask the plate under it to be brighter (one mesh is one part)
        part = prepared.part
        points = prepared.points - prepared.center
        for index in np.unique(part[hit]):
            hits_here = hit[part[hit] == index]
            rows = np.flatnonzero((part == index) & (signed == 0) & ~both)
            dist, nearest = cKDTree(points[hits_here]).query(
                points[rows], distance_upper_bound=radius
            )
            ok = np.isfinite(dist)
            rows, dist, nearest = rows[ok], dist[ok], nearest[ok]
            wgt = (1.0 - (dist / radius) ** 2) ** 2
            target[rows] = np.clip(current[rows] + wgt * delta[hits_here[nearest]], 0.0, 1.0)

    edges = prepared.edges
    adjacent = int(
        np.count_nonzero(
            ((bright[edges[:, 0]] > 0) & (dark[edges[:, 1]] > 0))
            | ((dark[edges[:, 0]] > 0) & (bright[edges[:, 1]] > 0))
        )
    )
    return TargetField(
        target, hit, sign, target[hit] - current[hit], np.flatnonzero(both), adjacent
    )
