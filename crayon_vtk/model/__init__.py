"""The scene and how VTK lights it: mesh, material, spotlights, shading, shadow maps, strokes.

Imports :mod:`crayon_vtk.files` and :mod:`crayon_vtk.errors` only; no Qt, no solver.
"""
