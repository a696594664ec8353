"""A design session: the LightDesigner (strokes, solves, history, files) and picture matching.

Imports :mod:`crayon_vtk.solve`, :mod:`crayon_vtk.exchange`, :mod:`crayon_vtk.model`,
:mod:`crayon_vtk.files` and :mod:`crayon_vtk.errors`; never :mod:`crayon_vtk.ui` or Qt.
"""
