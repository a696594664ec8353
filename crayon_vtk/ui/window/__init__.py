"""The parts of the Qt viewer (:mod:`crayon_vtk.ui.viewer` is the window): its actions and
menus, docks, scene parts, solve controller and error reports.

Imported by the viewer only when Qt is there; may import ``plotter_component`` and overlays.
"""
