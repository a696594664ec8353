"""Strokes to lights (paper 4-5): target field, V_other sample, sphere of lights, objective,
staged solver and its backends (numpy, VTK's OpenGL pass).

Imports :mod:`crayon_vtk.model`, :mod:`crayon_vtk.files` and :mod:`crayon_vtk.errors` only.
"""
