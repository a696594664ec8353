"""The embedded default mesh: a frog skeleton contoured from pyvista's bundled CT labels."""

from __future__ import annotations

import numpy as np
import pyvista as pv

SKELETON_LABEL = 13


def frog_skeleton(target_faces: int = 40_000) -> pv.PolyData:
    """A real anatomical surface with no download.

    The skeleton label of ``pyvista.examples.load_frog_tissues()`` (shipped in pyvista's
    wheel) is contoured at half resolution in x and y, its largest component kept, lightly
    Taubin-smoothed against voxel stairs and decimated to about ``target_faces`` triangles.
    Takes about a second.

    Examples
    --------
    >>> from crayon_vtk.data import frog_skeleton
    >>> mesh = frog_skeleton(target_faces=20_000)
    >>> 15_000 < mesh.n_cells < 25_000
    True
    """
    from pyvista import examples

    volume = examples.load_frog_tissues()
    nx, ny, nz = volume.dimensions
    sub = volume.extract_subset((0, nx - 1, 0, ny - 1, 0, nz - 1), rate=(2, 2, 1))
    sub.point_data["skeleton"] = (np.asarray(sub.active_scalars) == SKELETON_LABEL).astype(
        np.float32
    )
    surface = sub.contour([0.5], scalars="skeleton").connectivity("largest")
    surface = surface.smooth_taubin(n_iter=20)
    if surface.n_cells > target_faces:
        surface = surface.decimate(1.0 - target_faces / surface.n_cells)
    return surface.clean()


def plate_under(mesh, *, size: float = 1.8, resolution: int = 150) -> pv.PolyData:
    """A flat triangulated plate just under ``mesh`` (its bounding box's floor), ``size``
    times its footprint: a ground for shadows to fall on in demos and benchmarks.

    Examples
    --------
    >>> import pyvista as pv
    >>> from crayon_vtk.data import plate_under
    >>> plate = plate_under(pv.Sphere(), resolution=10)
    >>> plate.n_cells, round(plate.bounds[4], 3)
    (200, -0.51)
    """
    lo, hi = np.asarray(mesh.bounds, dtype=float).reshape(3, 2).T
    extent = hi - lo
    return pv.Plane(
        center=(lo[0] + extent[0] / 2, lo[1] + extent[1] / 2, lo[2] - 0.01 * extent.max()),
        i_size=size * extent[0],
        j_size=size * extent[1],
        i_resolution=resolution,
        j_resolution=resolution,
    ).triangulate()
