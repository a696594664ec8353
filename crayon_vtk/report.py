"""An environment report for bug reports, as ``pyvista.Report()`` gives (scooby).

``print(crayon_vtk.report.Report())`` lists crayon-vtk's version, Python, the OS, the packages
crayon-vtk runs on (pyvista, vtk, numpy, scipy) and those of its viewers (trame, pyvistaqt,
qtpy, PyQt6 or PySide6); the OpenGL vendor, renderer and version VTK gets offscreen (the
context of crayon-vtk's GPU objective backend) and whether that backend runs there; and what
``backend="auto"`` chose on this machine for each problem-size class (its measurements in
:func:`~crayon_vtk.solve.backends.cache_file`). It works headless; a broken GL driver shows as
``error: ...`` in the GL rows instead of stopping the report.
"""

from __future__ import annotations

import scooby

#: Always listed (a missing one shows "Module not found").
CORE = ["crayon_vtk", "pyvista", "vtk", "numpy", "scipy", "scooby", "threadpoolctl"]
#: Listed where installed: the viewers' packages.
OPTIONAL = [
    "trame",
    "trame_vtk",
    "trame_vuetify",
    "pyvistaqt",
    "qtpy",
    "PyQt6",
    "PySide6",
    "PIL",
    "IPython",
]


#: ``ReportCapabilities`` lines -> the report's rows.
_GL_STRINGS = {
    "OpenGL vendor string:": "GL Vendor",
    "OpenGL renderer string:": "GL Renderer",
    "OpenGL version string:": "GL Version",
}


def gl_rows() -> list[tuple[str, str]]:
    """The OpenGL context VTK gives crayon-vtk's GPU backend: an offscreen render window as the
    backend makes it (EGL, else OSMesa, else X), its vendor, renderer and version, and whether
    the backend can run on it.

    Returns
    -------
    list of (str, str)
        ``("Render Window", class)``, ``("GL Vendor", ...)``, ``("GL Renderer", ...)``,
        ``("GL Version", ...)`` and ``("crayon GPU backend", "available" | "unavailable: why")``;
        a row reads ``"error: ..."`` when VTK fails there (a report for a rendering bug must
        not fail on that bug).
    """
    from .errors import BackendUnavailableError
    from .solve.backends.gpu import _offscreen_window, _require_context

    try:
        window = _offscreen_window()
    except Exception as exc:
        return [("Render Window", f"error: {type(exc).__name__}: {exc}")]
    rows = [("Render Window", window.GetClassName())]
    try:
        _require_context(window)
        backend = "available"
    except BackendUnavailableError as exc:
        backend = f"unavailable: {exc}"
    except Exception as exc:
        backend = f"error: {type(exc).__name__}: {exc}"
    if window.GetInitialized():
        rows += _capabilities(window.ReportCapabilities())
        window.Finalize()
    return [*rows, ("crayon GPU backend", backend)]


def _capabilities(text: str) -> list[tuple[str, str]]:
    """The vendor, renderer and version rows of a ``ReportCapabilities`` text."""
    rows = []
    for line in text.splitlines():
        for prefix, name in _GL_STRINGS.items():
            if line.startswith(prefix):
                rows.append((name, line[len(prefix) :].strip()))
    return rows


def auto_backend_rows() -> list[tuple[str, str]]:
    """What ``backend="auto"`` chose on this machine, per problem-size class.

    Read from :func:`~crayon_vtk.solve.backends.cache_file` (this machine's entry) and from
    the choices this process made; nothing is measured.

    Returns
    -------
    list of (str, str)
        ``("auto backend <size>", "gpu (numpy 1.1 ms, gpu 0.73 ms)")`` per size class,
        smallest first, after a ``("auto backend cache", path)`` row; one
        ``("auto backend", "not measured ...")`` row when nothing was measured yet.
    """
    from .solve import backends

    path = backends.cache_file()
    records = {
        int(size): record
        for size, record in backends._read_cache().get(backends._machine(), {}).items()
    }
    records.update(backends._AUTO_CACHE)  # this process's choices, "unavailable" ones too
    rows = [("auto backend cache", str(path))]
    if not records:
        return [*rows, ("auto backend", "not measured on this machine yet")]
    for size in sorted(records):
        rows.append((f"auto backend {size}", _describe(records[size])))
    return rows


def _describe(record: dict) -> str:
    """One size class's choice in words: ``"gpu (numpy 1.1 ms, gpu 0.73 ms)"``."""
    if "numpy_s" not in record:
        return f"{record['choice']} ({record.get('reason', record.get('source', ''))})"
    return (
        f"{record['choice']} (numpy {1e3 * record['numpy_s']:.3g} ms, "
        f"gpu {1e3 * record['gpu_s']:.3g} ms)"
    )


class Report(scooby.Report):
    """The environment of crayon-vtk, for bug reports (``print(Report())``).

    Parameters
    ----------
    additional : list of str or module, optional
        More packages to list.
    ncol : int, default 3
        Columns of the HTML table (notebooks).
    text_width : int, default 80
        Width of the text form.
    sort : bool, default False
        List the packages alphabetically.
    gpu : bool, default True
        Open an offscreen GL context for the OpenGL rows; pass False when rendering itself
        is what fails.

    Examples
    --------
    >>> from crayon_vtk.report import Report
    >>> text = str(Report(gpu=False))
    >>> "crayon_vtk" in text and "vtk" in text
    True
    """

    def __init__(self, additional=None, ncol=3, text_width=80, sort=False, gpu=True):
        meta = gl_rows() if gpu else [("GL Details", "not asked (gpu=False)")]
        meta += auto_backend_rows()
        super().__init__(
            additional=additional,
            core=[*CORE],  # copies (scooby's lists may hold modules too)
            optional=[*OPTIONAL],
            ncol=ncol,
            text_width=text_width,
            sort=sort,
            extra_meta=meta,
        )
