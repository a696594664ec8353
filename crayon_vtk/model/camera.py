"""Camera maths: world points to VTK display pixels and display pixels to world rays,
exactly as a ``vtkCamera`` projects them."""

from __future__ import annotations

import numpy as np


def projection_matrix(camera, window_size) -> np.ndarray:
    """(4, 4) world -> normalised device coordinates for a ``vtkCamera``."""
    w, h = window_size
    m = camera.GetCompositeProjectionTransformMatrix(w / h, -1.0, 1.0)
    return np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])


def world_to_display(points, renderer, window_size) -> np.ndarray:
    """Project (n, 3) world points to (n, 3) display ``(x, y, depth)``, VTK's y-up pixels.

    ``x, y`` are continuous pixel coordinates (pixel ``i`` covers ``[i, i + 1)``) and depth
    is in [0, 1] as in VTK's z-buffer.

    Examples
    --------
    >>> from vtkmodules.vtkRenderingCore import vtkRenderer
    >>> from crayon_vtk.model.camera import world_to_display
    >>> r = vtkRenderer()
    >>> r.GetActiveCamera().SetPosition(0, 0, 5)
    >>> world_to_display([[0.0, 0.0, 0.0]], r, (200, 100))[0, :2].tolist()
    [100.0, 50.0]
    """
    w, h = window_size
    M = projection_matrix(renderer.GetActiveCamera(), window_size)
    hom = np.c_[np.asarray(points, dtype=float), np.ones(len(points))] @ M.T
    ndc = hom[:, :3] / hom[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) * 0.5 * w, (ndc[:, 1] + 1) * 0.5 * h, (ndc[:, 2] + 1) * 0.5]


def display_to_rays(xy, camera, window_size) -> tuple[np.ndarray, np.ndarray]:
    """World-space ray segments through display pixels ``xy`` (n, 2), VTK y-up.

    Returns ``(near, far)`` points (n, 3) on the camera's near and far clipping planes.
    """
    w, h = window_size
    inv = np.linalg.inv(projection_matrix(camera, window_size))
    xy = np.asarray(xy, dtype=float)
    ndc_x = xy[:, 0] / w * 2.0 - 1.0
    ndc_y = xy[:, 1] / h * 2.0 - 1.0

    def unproject(z):
        hom = np.c_[ndc_x, ndc_y, np.full(len(xy), z), np.ones(len(xy))] @ inv.T
        return hom[:, :3] / hom[:, 3:4]

    return unproject(-1.0), unproject(1.0)
