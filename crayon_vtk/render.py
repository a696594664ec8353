"""Rendering glue: put the prepared mesh and designed lights into a pyvista plotter."""

from __future__ import annotations

import pyvista as pv
from vtkmodules.vtkRenderingCore import vtkPolyDataMapper

from .material import Material


def mesh_actor(polydata: pv.PolyData, material: Material) -> pv.Actor:
    """An actor that renders ``polydata`` with its own point normals and ``material``.

    No pyvista smoothing filter sits in between (``add_mesh(smooth_shading=True)`` would
    recompute normals): the pixels use exactly the normals the lighting model uses.
    """
    mapper = vtkPolyDataMapper()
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
