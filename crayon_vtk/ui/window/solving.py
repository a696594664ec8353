"""The viewer's solves and its busy lock: one solve at a time, on a worker thread (on the GUI
thread for a GPU backend), its progress in the status bar, Cancel, and the commit on the GUI
thread.

Qt objects: imported by :mod:`crayon_vtk.ui.viewer` only when Qt is installed.
"""

from __future__ import annotations

import logging
import threading
from concurrent.futures import ThreadPoolExecutor

from qtpy import QtCore, QtWidgets

from ...errors import CrayonError, SolveCancelled

log = logging.getLogger(__name__)


class SolveProgress:
    """Status-bar stage label and progress bar; called on the GUI thread with each of
    the solver's progress reports (``stage``, ``fraction``)."""

    def __init__(self, status_bar):
        self.stage = QtWidgets.QLabel("")
        self.bar = QtWidgets.QProgressBar()
        self.bar.setRange(0, 100)
        self.bar.setMaximumWidth(160)
        self.bar.setVisible(False)
        status_bar.addPermanentWidget(self.stage)
        status_bar.addPermanentWidget(self.bar)
        self.stages_seen: list[tuple[str, float]] = []

    def start(self) -> None:
        self.stages_seen = []
        self.bar.setValue(0)
        self.bar.setVisible(True)
        self("solving", 0.0)

    def __call__(self, stage: str, fraction: float) -> None:
        if self.stages_seen and self.stages_seen[-1] == (stage, float(fraction)):
            return  # the optimiser's per-iteration ticks repeat the stage's last report
        self.stages_seen.append((stage, float(fraction)))
        self.stage.setText(stage)
        self.bar.setValue(round(100 * min(max(fraction, 0.0), 1.0)))

    def repaint(self) -> None:
        """Paint now, without the event loop (a solve on the GUI thread)."""
        self.stage.repaint()
        self.bar.repaint()

    def stop(self) -> None:
        self.bar.setVisible(False)
        self.stage.setText("")


class _SolveSignals(QtCore.QObject):
    """Emitted from the solve's worker thread; delivered on the GUI thread (queued)."""

    progressed = QtCore.Signal(str, float)
    finished = QtCore.Signal(object, object)  # SolveResult or None, exception or None


class SolveController:
    """Runs a window's solves through its ``plotter.crayon`` and holds the busy lock.

    The busy state is the component's (:attr:`CrayonComponent.solving`); the window's
    commands that change the designer ask :meth:`refuse_while_busy` first.

    Parameters
    ----------
    window : QtWidgets.QMainWindow
        The viewer: its ``crayon`` runs the solves, its status bar shows them, its
        ``solve_finished`` signal is emitted when one ends, and its ``close`` is called then
        if :attr:`close_when_done`.
    errors : ErrorReport
        Shows the errors of a solve and guards the slots of its signals.
    on_change : callable ()
        Called when the busy state (or its cancelling) changes: the window enables what may
        run now.

    Attributes
    ----------
    progress : SolveProgress
        The status bar's stage label and progress bar.
    last_result : SolveResult or None
        Result of the last solve that finished (``None`` if it failed or was cancelled).
    worker_hook : callable (stage: str, fraction: float) or None
        Called on the worker thread with each progress report of a solve, before the
        window sees it; an exception it raises fails the solve.
    close_when_done : bool
        Close the window once the running solve has ended.
    """

    def __init__(self, window, errors, on_change):
        self._window = window
        self._crayon = window.crayon
        self._errors = errors
        self._on_change = on_change
        # One worker thread for every solve: what a solve caches stays on one thread.
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="crayon-solve")
        self._cancel = threading.Event()
        self._solve_title = ""
        self.close_when_done = False
        self.worker_hook = None
        self.last_result = None
        self._signals = _SolveSignals(window)
        self._signals.progressed.connect(errors.guarded("Solve", self._on_progress))
        self._signals.finished.connect(errors.guarded("Solve", self._on_solved))
        self.progress = SolveProgress(window.statusBar())

    @property
    def busy(self) -> bool:
        """Whether a solve is running (the component's state: one busy flag)."""
        return self._crayon.solving

    @property
    def cancelling(self) -> bool:
        """Whether Cancel was asked for the running solve."""
        return self._cancel.is_set()

    def refuse_while_busy(self, what: str) -> bool:
        """Say in the status bar that ``what`` waits for the running solve; whether
        one is running."""
        if not self.busy:
            return False
        self._window.statusBar().showMessage(
            f"{what}: not while a solve is running (wait for it, or Cancel it)"
        )
        return True

    def cancel(self) -> None:
        """Stop the running solve at its next progress report; the lights stay."""
        if self.busy:
            self._cancel.set()
            self.progress.stage.setText("cancelling")
            self._on_change()

    def wait(self, timeout_s: float = 120.0) -> bool:
        """Run the event loop until the running solve has ended (scripts, tests)."""
        loop = QtCore.QEventLoop()
        self._window.solve_finished.connect(loop.quit)
        QtCore.QTimer.singleShot(round(1000 * timeout_s), loop.quit)
        if self.busy:
            loop.exec()
        self._window.solve_finished.disconnect(loop.quit)
        return not self.busy

    def off_thread(self) -> bool:
        """Whether solves run on the worker thread: yes unless a GPU backend may run.

        A GPU backend's GL context belongs to the thread that created it, so solves that
        may use one stay on the GUI thread, with the progress bar painted directly.
        """
        from ...solve.backends import auto_choice
        from ...solve.solver import SolveOptions

        d = self._crayon.designer
        if d.backend != "auto":
            return d.backend == "numpy"
        # the solve's problem: at most max_hits hit vertices plus the V_other sample
        opts = SolveOptions()
        choice, _, gpu = auto_choice(min(d.prepared.n_points, opts.max_hits + opts.n_other))
        if gpu is not None:
            gpu.close()
        return choice == "numpy"

    def start(self, what: str, title: str, options: dict) -> bool:
        """Start ``crayon.begin_solve(what, **options)``; returns whether it started (an
        error dialog titled ``title`` says why not)."""
        if self.refuse_while_busy(title):
            return False
        off_thread = self.off_thread()
        progress = self._progress_from_worker if off_thread else self._progress_here
        self._cancel.clear()
        try:
            job = self._crayon.begin_solve(what, progress=progress, **options)
        except CrayonError as exc:
            self._errors.show_error(title, str(exc))
            return False
        self._solve_title = title
        self.progress.start()
        if off_thread:
            self._executor.submit(self._run, job)
        else:
            self._run(job)
        return True

    def _run(self, job) -> None:
        """Run ``job`` and send its outcome to the GUI thread (a queued signal)."""
        try:
            result = job()
        except Exception as exc:  # noqa: BLE001 - every outcome must end the busy state
            self._signals.finished.emit(None, exc)
        else:
            self._signals.finished.emit(result, None)

    def _progress_from_worker(self, stage: str, fraction: float) -> None:
        hook = self.worker_hook
        if hook is not None:
            hook(stage, fraction)
        if self._cancel.is_set():
            raise SolveCancelled("solve cancelled")
        self._signals.progressed.emit(stage, float(fraction))

    def _progress_here(self, stage: str, fraction: float) -> None:
        self.progress(stage, fraction)
        self.progress.repaint()

    def _on_progress(self, stage: str, fraction: float) -> None:
        if self.busy and not self._cancel.is_set():
            self.progress(stage, fraction)

    def _on_solved(self, result, error) -> None:
        """The solve's outcome, on the GUI thread: commit it, or say why not; the busy
        state ends whatever happens here."""
        self.last_result = None
        try:
            self.progress.stop()
            try:
                self.last_result = self._crayon.end_solve(result)
            except CrayonError as exc:  # the designer changed under it: not committed
                error = exc
            self._report(result, error)
        finally:
            self._on_change()
            self._window.solve_finished.emit(self.last_result)
            if self.close_when_done:
                QtCore.QTimer.singleShot(0, self._window.close)

    def _report(self, result, error) -> None:
        """Show how a solve ended: cancelled, refused or failed, or its warnings."""
        if isinstance(error, SolveCancelled):
            text = "solve cancelled: the lights are as they were"
            if self._crayon.last_queued:
                text += (
                    f"; {self._crayon.last_queued} stroke(s) painted during the solve "
                    "pending for the next"
                )
            self._window.statusBar().showMessage(text)
        elif isinstance(error, CrayonError):
            self._window.statusBar().showMessage(str(error))
            self._errors.show_error(self._solve_title, str(error))
        elif error is not None:
            log.error("solve failed", exc_info=error)
            self._errors.show_error(self._solve_title, f"{type(error).__name__}: {error}")
        elif result.warnings:
            self._window.statusBar().showMessage(
                f"{self._crayon.message}; " + "; ".join(result.warnings)
            )

    def shutdown(self) -> None:
        """Wait for the worker thread to end (the window closes)."""
        self._executor.shutdown(wait=True)
