"""Rendering glue: put the prepared mesh and designed lights into a pyvista plotter, and
map between world coordinates and display pixels exactly as VTK's camera does."""

from __future__ import annotations

import numpy as np
import pyvista as pv
import vtk

from .material import Material


def mesh_actor(polydata: pv.PolyData, material: Material) -> pv.Actor:
    """An actor that renders ``polydata`` with its own point normals and ``material``.

    No pyvista smoothing filter sits in between (``add_mesh(smooth_shading=True)`` would
    recompute normals): the pixels use exactly the normals the lighting model uses.
    """
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputData(polydata)
    mapper.ScalarVisibilityOff()
    actor = pv.Actor(mapper=mapper)
    prop = actor.GetProperty()
    material.apply_to(prop)
    prop.SetInterpolationToPhong()
    return actor


def set_scene_lights(plotter, lights) -> list:
    """Replace every light of ``plotter`` (its light kit included) by ``lights``' VTK lights."""
    plotter.remove_all_lights()
    vtk_lights = [s.to_vtk() for s in lights]
    for light in vtk_lights:
        plotter.add_light(light)
    return vtk_lights


def projection_matrix(camera, window_size) -> np.ndarray:
    """(4, 4) world -> normalised device coordinates for a ``vtkCamera``."""
    w, h = window_size
    m = camera.GetCompositeProjectionTransformMatrix(w / h, -1.0, 1.0)
    return np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])


def world_to_display(points, renderer, window_size) -> np.ndarray:
    """Project (n, 3) world points to (n, 3) display ``(x, y, depth)``, VTK's y-up pixels.

    ``x, y`` are continuous pixel coordinates (pixel ``i`` covers ``[i, i + 1)``) and depth
    is in [0, 1] as in VTK's z-buffer.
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
