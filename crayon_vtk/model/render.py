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


def scene_lights(plotter) -> list[list]:
    """The lights of each renderer of ``plotter``, in order: what :func:`restore_lights` takes."""
    return [list(renderer.lights) for renderer in plotter.renderers]


def _remove_lights(renderer) -> None:
    """Remove every light of ``renderer`` together with the light actor pyvista added for it.

    ``Renderer.add_light`` adds a hidden ``vtkLightActor`` per spotlight, and
    ``remove_all_lights`` leaves it behind (2 stale props after one call, 12 after ten).
    """
    for light in renderer.lights:
        actor = getattr(light, "actor", None)
        if actor is not None:
            renderer.remove_actor(actor, reset_camera=False, render=False)
        attached = getattr(light, "renderers", None)
        if attached is not None and renderer in attached:
            attached.remove(renderer)  # a later cone/positional change must not re-add it here
    renderer.remove_all_lights()


def set_scene_lights(plotter, lights) -> list[pv.Light]:
    """Replace every light of ``plotter`` (its light kit included) by ``lights``' pv.Lights.

    Parameters
    ----------
    plotter : pyvista.BasePlotter
    lights : sequence of Spotlight

    Returns
    -------
    list of pyvista.Light
        The lights now in the scene (each renderer shares them), in the order of ``lights``.
    """
    new = [_as_pv_light(s.to_vtk()) for s in lights]
    for renderer in plotter.renderers:
        _remove_lights(renderer)
        for light in new:
            renderer.add_light(light)
    return new


def _as_pv_light(light) -> pv.Light:
    return light if isinstance(light, pv.Light) else pv.Light.from_vtk(light)


def restore_lights(plotter, saved: list[list]) -> None:
    """Give each renderer of ``plotter`` back the lights :func:`scene_lights` recorded."""
    for renderer, lights in zip(plotter.renderers, saved):
        _remove_lights(renderer)
        for light in lights:
            renderer.add_light(light)
