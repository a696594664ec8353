"""A sphinx-gallery image scraper for the pictures the demos write to disk."""

from __future__ import annotations

import shutil
from pathlib import Path

from sphinx_gallery.scrapers import figure_rst


class PNGScraper:
    """The pictures a demo writes into its working directory (sphinx-gallery runs each demo
    in demos/), moved into the gallery after each cell that wrote them."""

    def __repr__(self) -> str:
        return "PNGScraper"

    def __call__(self, block, block_vars, gallery_conf):
        folder = Path(block_vars["src_file"]).parent
        names = []
        for png in sorted(folder.glob("*.png")):
            dest = block_vars["image_path_iterator"].next()
            shutil.move(png, dest)
            names.append(dest)
        return figure_rst(names, gallery_conf["src_dir"])


class OpenPlotterScraper:
    """pyvista's :class:`pyvista.Scraper` on the plotters a demo left open to be shown.

    With ``pyvista.BUILDING_GALLERY`` pyvista keeps closed plotters in its registry too, and
    the demos render their pictures through short-lived offscreen plotters they close; those
    are dropped here (their pictures come through :class:`PNGScraper`).
    """

    def __init__(self):
        import pyvista

        self.scraper = pyvista.Scraper()

    def __repr__(self) -> str:
        return "OpenPlotterScraper"

    def __call__(self, block, block_vars, gallery_conf):
        from pyvista.plotting import plotter

        registry = plotter._ALL_PLOTTERS  # the registry pyvista's own scraper reads
        for key in [k for k, p in registry.items() if p._closed]:
            registry.pop(key).deep_clean()
        return self.scraper(block, block_vars, gallery_conf)
