"""Where the viewer's errors go: no exception leaves a Qt slot (PyQt6 aborts on one); a
:class:`~crayon_vtk.errors.CrayonError` goes to the status bar, anything else to the log and an
error dialog.

Qt widgets: imported by :mod:`crayon_vtk.ui.viewer` only when Qt is installed.
"""

from __future__ import annotations

import functools
import logging

from qtpy import QtWidgets

from ...errors import CrayonError

log = logging.getLogger(__name__)


class ErrorReport:
    """The status bar and the message boxes of one window, and the guard of its slots.

    Parameters
    ----------
    window : QtWidgets.QMainWindow
        The window; its ``modal_dialogs`` (bool) says whether the boxes block (``exec``)
        or are shown without blocking and kept in :attr:`error_box`.

    Attributes
    ----------
    last_error : str
        Text of the last error shown ("" if none).
    error_box : QtWidgets.QMessageBox or None
        The last error dialog.
    """

    def __init__(self, window):
        self._window = window
        self.last_error = ""
        self.error_box = None

    def safely(self, title: str, fn, *args):
        """Run ``fn(*args)`` for a Qt slot: no exception leaves it (PyQt6 aborts on one).

        A :class:`CrayonError` (bad input, a change refused) is shown in the status bar;
        anything else is a bug: logged, and shown in an error dialog. Returns ``fn``'s
        value, or ``None`` when it raised.
        """
        try:
            return fn(*args)
        except CrayonError as exc:
            self._window.statusBar().showMessage(f"{title}: {exc}")
        except Exception as exc:  # noqa: BLE001 - the last stop before Qt's abort
            log.error("%s failed", title, exc_info=exc)
            self.show_error(title, f"{type(exc).__name__}: {exc}")
        return None

    def guarded(self, title: str, fn):
        """``fn`` as a slot run through :meth:`safely` (signal arguments passed on)."""
        return functools.partial(self.safely, title, fn)

    def show_error(self, title: str, message: str) -> str:
        """Show an error dialog; returns its text (also kept in :attr:`last_error`)."""
        self.last_error = message
        box = QtWidgets.QMessageBox(
            QtWidgets.QMessageBox.Icon.Critical,
            title,
            message,
            QtWidgets.QMessageBox.StandardButton.Ok,
            self._window,
        )
        self.error_box = box
        if self._window.modal_dialogs:
            box.exec()
        else:
            box.setModal(False)
            box.show()
        return message

    def show_message(self, title: str, message: str) -> None:
        """Show an information dialog (blocking as the error dialogs do)."""
        box = QtWidgets.QMessageBox(
            QtWidgets.QMessageBox.Icon.Information,
            title,
            message,
            QtWidgets.QMessageBox.StandardButton.Ok,
            self._window,
        )
        box.exec() if self._window.modal_dialogs else box.show()
