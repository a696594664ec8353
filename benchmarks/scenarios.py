"""Scripted stroke scenarios on real meshes, shared by the solver benchmarks and tests."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyvista as pv

MESH_DIR = Path(
    os.environ.get("CRAYON_TEST_MESHES", Path(__file__).resolve().parents[2] / "shared" / "meshes")
)


def load_mesh(name: str) -> pv.PolyData:
    path = MESH_DIR / name
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} not found: set CRAYON_TEST_MESHES to the shared meshes folder"
        )
    return pv.read(path)


def patch(prepared, seed_vertex: int, radius_frac: float, facing=None) -> np.ndarray:
    """Vertices within ``radius_frac`` of the diagonal around a vertex (optionally only
    those whose normal faces ``facing``): a painted patch as a user would paint it."""
    d = np.linalg.norm(prepared.points - prepared.points[seed_vertex], axis=1)
    sel = d < radius_frac * prepared.diagonal
    if facing is not None:
        sel &= prepared.normals @ np.asarray(facing) > 0.2
    return np.flatnonzero(sel)


def scripted_inputs(designer, kind: str, seed: int = 0):
    """Paint one scripted input on ``designer``: ``bright`` (a dim patch to brighten),
    ``dark`` (a lit patch to darken) or ``mixed`` (one of each, apart)."""
    pm = designer.prepared
    c = designer.intensities()
    rng = np.random.default_rng(seed)
    view = designer.eye - pm.center
    view /= np.linalg.norm(view)
    front = pm.normals @ view > 0.3
    if kind in ("bright", "mixed"):
        candidates = np.flatnonzero(front & (c < np.percentile(c[front], 30)))
        v = int(rng.choice(candidates))
        designer.paint(patch(pm, v, 0.06, view), "bright")
    if kind in ("dark", "mixed"):
        candidates = np.flatnonzero(front & (c > np.percentile(c[front], 70)))
        if kind == "mixed":  # keep the dark patch away from the bright one
            bright_ids = designer.pending_strokes[-1].ids
            far = (
                np.linalg.norm(pm.points[candidates] - pm.points[bright_ids].mean(axis=0), axis=1)
                > 0.25 * pm.diagonal
            )
            candidates = candidates[far] if far.any() else candidates
        v = int(rng.choice(candidates))
        designer.paint(patch(pm, v, 0.06, view), "dark")
