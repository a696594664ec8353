"""Sphinx configuration: the API reference and the gallery built from demos/, offscreen.

Build with ``pip install . --group docs && sphinx-build -b html docs docs/_build/html``
(pip >= 25.1).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pyvista

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # document the checkout's crayon_vtk, not an older install
sys.path.insert(0, str(ROOT / "docs"))  # the scraper lives in a module: Sphinx pickles it

from gallery_scrapers import OpenPlotterScraper, PNGScraper  # noqa: E402

os.environ["PYVISTA_OFF_SCREEN"] = "true"
pyvista.OFF_SCREEN = True
# pyvista's documented switch for a gallery build (demos/_common.py reads it to write into
# demos/, where PNGScraper collects the pictures)
pyvista.BUILDING_GALLERY = True

project = "crayon-vtk"
author = "crayon-vtk developers"
copyright = "2026, crayon-vtk developers"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]
numpydoc_show_class_members = False  # the API page lists the members it documents
autodoc_member_order = "bysource"
exclude_patterns = ["_build"]

# Links to the libraries the API names (pyvista.Plotter, numpy.ndarray, ...). VTK's docs publish
# no Sphinx inventory (https://vtk.org/doc/nightly/html is Doxygen), so VTK classes stay text.
intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable", None),
    "scipy": ("https://docs.scipy.org/doc/scipy", None),
    "pyvista": ("https://docs.pyvista.org", None),
}
intersphinx_timeout = 10  # an offline build warns and goes on without the links
numpydoc_xref_param_type = True  # "pyvista.Plotter" in a Parameters section becomes a link
numpydoc_xref_ignore = {"optional", "default", "of", "or", "shape", "array-like"}

try:
    import pydata_sphinx_theme  # noqa: F401

    html_theme = "pydata_sphinx_theme"
except ImportError:  # the docs still build with Sphinx's own theme
    html_theme = "alabaster"


sphinx_gallery_conf = {
    "examples_dirs": "../demos",
    "gallery_dirs": "gallery",
    "filename_pattern": r"\.py$",  # run every demo, not only plot_*.py
    "ignore_pattern": r"(^|/)_[^/]*\.py$",  # demos/_common.py is a helper
    "image_scrapers": (PNGScraper(), OpenPlotterScraper()),
    "reset_modules": (),
    "download_all_examples": False,
    "remove_config_comments": True,
}
