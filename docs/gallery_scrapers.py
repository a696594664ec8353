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
    """The pyvista plotters a demo left open in its namespace, shot and closed after each cell.

    Public API only: the cell's globals (sphinx-gallery's ``block_vars["example_globals"]``),
    :class:`pyvista.BasePlotter`, ``render_window`` (``None`` once a plotter is closed),
    ``screenshot`` and :func:`pyvista.close_all`. pyvista's own :class:`pyvista.Scraper` shoots
    every plotter in pyvista's registry, which with ``pyvista.BUILDING_GALLERY`` keeps the closed
    ones too: the demos render their pictures through short-lived offscreen plotters they close,
    and those would come out as extra figures (their pictures come through
    :class:`PNGScraper`). ``close_all`` then empties the registry, closed plotters included.
    """

    def __repr__(self) -> str:
        return "OpenPlotterScraper"

    def __call__(self, block, block_vars, gallery_conf):
        import pyvista

        names = []
        for plotter in open_plotters(block_vars["example_globals"]):
            dest = block_vars["image_path_iterator"].next()
            plotter.screenshot(dest)
            names.append(dest)
        pyvista.close_all()  # the shot plotters and the closed ones pyvista kept for the gallery
        return figure_rst(names, gallery_conf["src_dir"])


def open_plotters(namespace) -> list:
    """The distinct, still open :class:`pyvista.BasePlotter` objects among ``namespace``'s values.

    Parameters
    ----------
    namespace : dict
        A demo's globals.

    Returns
    -------
    list of pyvista.BasePlotter
        In the order the names were bound.
    """
    import pyvista

    found = {}
    for value in list(namespace.values()):
        if isinstance(value, pyvista.BasePlotter) and value.render_window is not None:
            found.setdefault(id(value), value)
    return list(found.values())
