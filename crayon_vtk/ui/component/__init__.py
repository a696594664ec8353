"""The parts of ``plotter.crayon`` (:mod:`crayon_vtk.ui.plotter_component` is the facade): its
state, pen and drag, keys, mouse observers, display, edits, solves, start and end.

Imports the parts below ``ui`` and :mod:`crayon_vtk.ui.overlays`; no Qt.
"""
