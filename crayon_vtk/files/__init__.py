"""Files from outside, read bounded and checked before VTK sees them; our files written atomically.

Imports only :mod:`crayon_vtk.errors` (and numpy, pyvista, VTK): every other part may use it.
"""
