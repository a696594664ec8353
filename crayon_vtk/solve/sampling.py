"""V_other sampling (paper 5.2): Sampling-By-Random-Number, denser near each hit region."""

from __future__ import annotations

import numpy as np


def hit_regions(hit_ids, edges, n_points: int) -> list[np.ndarray]:
    """Contiguous groups of hit vertices (connected through mesh edges among themselves)."""
    from scipy import sparse
    from scipy.sparse import csgraph

    hit_ids = np.asarray(hit_ids)
    is_hit = np.zeros(n_points, bool)
    is_hit[hit_ids] = True
    inner = edges[is_hit[edges[:, 0]] & is_hit[edges[:, 1]]]
    local = np.full(n_points, -1)
    local[hit_ids] = np.arange(len(hit_ids))
    graph = sparse.coo_matrix(
        (np.ones(len(inner)), (local[inner[:, 0]], local[inner[:, 1]])), shape=(len(hit_ids),) * 2
    )
    n, labels = csgraph.connected_components(graph, directed=False)
    return [hit_ids[labels == i] for i in range(n)]


def srn_sample(
    points,
    hit_ids,
    edges,
    n_samples: int,
    rng: np.random.Generator,
    *,
    exclude=None,
    uniform_share: float = 0.3,
) -> np.ndarray:
    """Sample about ``n_samples`` vertices of V \\ V_h, more densely near the hit regions.

    Each vertex gets a random number r_i ~ U(0, 1) and a score growing with its distance to
    the nearest hit-region centroid (paper 5.2); it is selected when ``score < r_i``. The
    score is ``1 - beta (1 - s_i)`` with ``s_i`` the distance normalised to [0, 1] and
    ``beta`` set so the expected sample size is ``n_samples``: selection probability falls
    linearly with distance, and the budget keeps f_retain cheap and from pinning the solve.
    ``uniform_share`` of the selection probability is spread evenly over the mesh so the
    sample stays "fairly representative of the whole mesh" (paper 5.2): without it, far
    regions are so sparse that f_retain barely notices a moved key light.

    Returns
    -------
    (k,) int, sorted vertex ids
    """
    n = len(points)
    candidates = np.ones(n, bool)
    candidates[hit_ids] = False
    if exclude is not None:
        candidates[exclude] = False
    if n_samples <= 0 or not candidates.any():
        return np.zeros(0, int)
    centroids = np.array([points[r].mean(axis=0) for r in hit_regions(hit_ids, edges, n)])
    dist = np.full(n, np.inf)
    for c in centroids:
        dist = np.minimum(dist, np.linalg.norm(points - c, axis=1))
    s = dist / max(dist[candidates].max(), 1e-300)
    near = np.where(candidates, 1.0 - s, 0.0)
    near *= candidates.sum() / max(near.sum(), 1e-300)  # mean 1 over candidates
    closeness = np.where(candidates, (1.0 - uniform_share) * near + uniform_share, 0.0)
    beta = n_samples / closeness.sum()
    for _ in range(20):  # probabilities clip at 1: rescale the rest to keep the budget
        p = np.minimum(1.0, beta * closeness)
        expected = p.sum()
        if expected >= min(n_samples, candidates.sum()) * 0.98:
            break
        free = p < 1.0
        beta *= 1.0 + (n_samples - expected) / max((beta * closeness[free]).sum(), 1e-300)
    r = rng.random(n)
    return np.flatnonzero(candidates & (1.0 - p < r))
