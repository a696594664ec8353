"""Rigs in and out of crayon-vtk: the lights JSON file (and, as they come, other exports).

Imports :mod:`crayon_vtk.model`, :mod:`crayon_vtk.files` and :mod:`crayon_vtk.errors` only.
"""
