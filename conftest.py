"""Settings for every test and doctest run: offscreen rendering, and a private cache folder
for ``backend="auto"``'s measured choice (never the user's ~/.cache)."""

import os
import tempfile

os.environ.setdefault("CRAYON_VTK_CACHE_DIR", tempfile.mkdtemp(prefix="crayon-vtk-cache-"))

import pyvista as pv  # noqa: E402  (after the environment it reads)

pv.OFF_SCREEN = True
