"""What VTK prints: the render window class chosen headless, and VTK's messages kept quiet.

Two sources of noise reach a headless command line run:

* VTK 9.4+ picks its OpenGL window class at run time and tries ``vtkXOpenGLRenderWindow``
  first unless ``VTK_DEFAULT_OPENGL_WINDOW`` names one; without a display that try logs
  "bad X server connection. DISPLAY=" before VTK falls back to EGL (pyvista's first
  ``Plotter`` makes such a window to ask whether EGL is used).
  :func:`prefer_headless_window` names the window VTK would fall back to, before VTK makes
  its first window, so the X try and its warning never happen and the same class renders.
* A reader given a file that is not what its suffix says (text renamed ``.stl``, ``.vtp``)
  reports through ``vtkLogger``, ``vtkOutputWindow``, pyvista's error observer (on the root
  logger) and a pyvista ``UserWarning``: some 25 lines before crayon-vtk's own refusal.
  :func:`quiet_vtk` keeps all four off the terminal while input is read and passes their
  text to the ``crayon_vtk.vtk`` logger at DEBUG (``crayon-vtk -vv`` shows it).

Only the command line uses these: a library does not change its user's VTK settings.
"""

from __future__ import annotations

import contextlib
import ctypes.util
import logging
import os
import sys
import warnings
from collections.abc import Iterator, Mapping, MutableMapping

#: VTK's variable naming the OpenGL window class it makes (VTK >= 9.4).
WINDOW_VARIABLE = "VTK_DEFAULT_OPENGL_WINDOW"
#: Headless window classes, in VTK's own fallback order, with the library each needs.
HEADLESS_WINDOWS = (("vtkEGLRenderWindow", "EGL"), ("vtkOSOpenGLRenderWindow", "OSMesa"))

#: Where the quieted messages go (a child of the package logger).
log = logging.getLogger("crayon_vtk.vtk")


def has_display(environ: Mapping[str, str] = os.environ, platform: str = sys.platform) -> bool:
    """Whether VTK's on-screen window could reach a display server.

    Parameters
    ----------
    environ : mapping of str to str
        The process environment.
    platform : str
        ``sys.platform``; only Linux and the BSDs need ``DISPLAY`` / ``WAYLAND_DISPLAY``.

    Returns
    -------
    bool
    """
    if not platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return True
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def headless_window_class(find_library=ctypes.util.find_library) -> str | None:
    """The first headless window class this VTK has and whose GL library is installed.

    Parameters
    ----------
    find_library : callable
        ``ctypes.util.find_library``: library name -> its file name or None.

    Returns
    -------
    str or None
        ``"vtkEGLRenderWindow"``, ``"vtkOSOpenGLRenderWindow"`` or None (leave VTK's choice).
    """
    from vtkmodules import vtkRenderingOpenGL2

    for name, library in HEADLESS_WINDOWS:
        if hasattr(vtkRenderingOpenGL2, name) and find_library(library):
            return name
    return None


def prefer_headless_window(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Name VTK's headless window when there is no display and nobody named one.

    Call it before VTK makes its first render window (VTK reads the variable at each
    window's creation). A set ``VTK_DEFAULT_OPENGL_WINDOW`` or a display leaves VTK's choice.

    Parameters
    ----------
    environ : mutable mapping of str to str
        The environment to read and set (``os.environ``, which VTK sees).

    Returns
    -------
    str or None
        The class set, or None when nothing was changed.
    """
    if environ.get(WINDOW_VARIABLE) or has_display(environ):
        return None
    name = headless_window_class()
    if name is not None:
        environ[WINDOW_VARIABLE] = name
        log.debug("no display: %s=%s (VTK would try X first)", WINDOW_VARIABLE, name)
    return name


@contextlib.contextmanager
def _vtk_logger_off() -> Iterator[None]:
    """``vtkLogger``'s stderr output off (its loguru-formatted ``ERR|`` / ``WARN|`` lines)."""
    from vtkmodules.vtkCommonCore import vtkLogger

    before = vtkLogger.GetCurrentVerbosityCutoff()
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    try:
        yield
    finally:
        vtkLogger.SetStderrVerbosity(before)


@contextlib.contextmanager
def _output_window_to_string() -> Iterator[list[str]]:
    """``vtkOutputWindow`` replaced by a string window; yields a list that gets its text."""
    from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow

    window = vtkStringOutputWindow()
    before = vtkOutputWindow.GetInstance()
    vtkOutputWindow.SetInstance(window)
    text: list[str] = []
    try:
        yield text
    finally:
        vtkOutputWindow.SetInstance(before)
        text.append(window.GetOutput())


@contextlib.contextmanager
def _root_logging_held() -> Iterator[list[logging.LogRecord]]:
    """Records reaching an unconfigured root logger (pyvista's VTK error observer calls
    ``logging.error``) kept, instead of ``logging.basicConfig`` printing them; yields them."""
    root = logging.getLogger()
    if root.handlers:  # the application configured logging: its choice stands
        yield []
        return
    held: list[logging.LogRecord] = []

    class Hold(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            held.append(record)

    handler = Hold()
    root.addHandler(handler)  # a handler there: module-level logging.error adds none
    try:
        yield held
    finally:
        root.removeHandler(handler)


def _replay_warnings(caught: list[warnings.WarningMessage]) -> None:
    """crayon-vtk's own warnings issued again where they were; pyvista's and VTK's logged."""
    from ..errors import CrayonWarning

    for w in caught:
        if issubclass(w.category, CrayonWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        else:
            log.debug("%s: %s", w.category.__name__, w.message)


@contextlib.contextmanager
def quiet_vtk() -> Iterator[None]:
    """Keep VTK's and pyvista's messages off stderr while input is read.

    ``vtkLogger``'s stderr output, ``vtkOutputWindow``, records on an unconfigured root
    logger and non-crayon warnings are held and passed to the ``crayon_vtk.vtk`` logger at
    DEBUG; crayon-vtk's own warnings are issued as before. Exceptions pass through unchanged
    (the caller's refusal is the one message the user sees).

    Examples
    --------
    A text file named ``.stl`` reads as an empty mesh, and nothing is printed:

    >>> import os, tempfile
    >>> import pyvista as pv
    >>> from crayon_vtk.model.vtk_output import quiet_vtk
    >>> path = os.path.join(tempfile.mkdtemp(), "notes.stl")
    >>> _ = open(path, "w").write("not a mesh")
    >>> with quiet_vtk():
    ...     mesh = pv.read(path)
    >>> mesh.n_points
    0
    """
    with contextlib.ExitStack() as stack:
        stack.enter_context(_vtk_logger_off())
        text = stack.enter_context(_output_window_to_string())
        records = stack.enter_context(_root_logging_held())
        caught = stack.enter_context(warnings.catch_warnings(record=True))
        warnings.simplefilter("always")
        try:
            yield
        finally:
            stack.close()  # restore VTK, logging and warnings before passing anything on
            for record in records:
                log.debug("%s", record.getMessage())
            if text and text[0].strip():
                log.debug("%s", text[0].strip())
            _replay_warnings(caught)
