"""The paper's visibility term w (4.3): is a bin of the sphere of lights visible from a vertex?

Casting one ray per (vertex, bin) pair from Python runs at about 150k rays/s through a
``vtkCellLocator`` (DESIGN.md section 4), so callers pass a few representative vertices.
VTK's default rendering casts no shadows, so the solver only asks for this when shadows
are simulated or ``visibility="rays"`` is chosen explicitly.
"""

from __future__ import annotations

import numpy as np

from .light_sphere import equal_area_bins


def bin_visibility(prepared, vertex_ids, n_bins: int) -> np.ndarray:
    """(h, b) float: 1 where the segment from vertex to bin centre leaves the surface unhit.

    Each ray starts a small offset (1e-4 of the diagonal) along the vertex normal so it does
    not hit the vertex's own triangles.
    """
    import vtk

    loc = prepared.locator
    bins = prepared.center + prepared.sphere_radius * equal_area_bins(n_bins)
    eps = 1e-4 * prepared.diagonal
    t = vtk.mutable(0.0)
    sub = vtk.mutable(0)
    cell = vtk.mutable(0)
    x = [0.0, 0.0, 0.0]
    pc = [0.0, 0.0, 0.0]
    vis = np.ones((len(vertex_ids), len(bins)))
    for i, v in enumerate(vertex_ids):
        start = prepared.points[v] + eps * prepared.normals[v]
        for b, end in enumerate(bins):
            if loc.IntersectWithLine(start, end, 0.0, t, x, pc, sub, cell):
                vis[i, b] = 0.0
    return vis
