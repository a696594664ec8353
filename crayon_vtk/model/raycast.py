"""First-hit ray queries on a prepared mesh: the one ray cast that strokes, bin visibility,
picking and the benchmarks' visibility checks share (the paper's C_ray, section 3)."""

from __future__ import annotations

import numpy as np
from vtkmodules.vtkCommonCore import reference


def first_hits(locator, starts, ends) -> tuple[np.ndarray, np.ndarray]:
    """The first surface hit on each segment ``starts[i] -> ends[i]``.

    VTK 9.7 has no batched ray API; one ``IntersectWithLine`` per segment through a built
    ``vtkCellLocator`` runs at about 150k rays/s from Python (measured on 2 cores).

    Parameters
    ----------
    locator : vtkCellLocator
        A built locator, e.g. :attr:`crayon_vtk.model.mesh.PreparedMesh.locator`.
    starts, ends : (n, 3) float
        Segment end points in the locator's (world) coordinates; ``ends`` may also be a
        single (3,) point shared by every segment.

    Returns
    -------
    cells : (n,) int
        Id of the first cell hit, ``-1`` where the segment hits nothing.
    points : (n, 3) float
        The hit points (NaN where nothing is hit).

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> from vtkmodules.vtkCommonDataModel import vtkCellLocator
    >>> from crayon_vtk.model.raycast import first_hits
    >>> loc = vtkCellLocator()
    >>> loc.SetDataSet(pv.Sphere(radius=1.0))
    >>> loc.BuildLocator()
    >>> cells, pts = first_hits(loc, [[0, 0, 5], [5, 5, 5]], [[0, 0, 0], [5, 5, 6]])
    >>> int(cells[1]), bool(cells[0] >= 0), round(float(pts[0, 2]), 1)
    (-1, True, 1.0)
    """
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    ends = np.asarray(ends, dtype=float)
    ends = np.broadcast_to(ends, starts.shape) if ends.ndim == 1 else np.atleast_2d(ends)
    cells = np.full(len(starts), -1, dtype=np.int64)
    points = np.full((len(starts), 3), np.nan)
    t, sub, cell = reference(0.0), reference(0), reference(0)
    x, pc = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    for i, (a, b) in enumerate(zip(starts.tolist(), ends.tolist())):
        if locator.IntersectWithLine(a, b, 0.0, t, x, pc, sub, cell):
            cells[i] = int(cell)
            points[i] = x
    return cells, points
