"""The crayon desktop viewer: a Qt window around ``plotter.crayon``.

A thin layer over :class:`~crayon_vtk.ui.plotter_component.CrayonComponent`: a toolbar with the
two pens, the brush size, Solve / Cancel / Undo / Redo / Repeat last input; a dock listing the
lights with per-light DOF switches; a status bar with the solve's stage and progress; a File
menu to open a mesh, load / save lights JSON and export a screenshot. Every action calls one
component (or designer) method; the viewer holds no numerics.

The window is a facade; each of its jobs is an object it holds, in a module of its own:
:mod:`~crayon_vtk.ui.window.actions` (actions, toolbar, menus, file dialogs),
:mod:`~crayon_vtk.ui.window.docks` (the Lights and Parts docks),
:mod:`~crayon_vtk.ui.window.parts` (a scene's part actors),
:mod:`~crayon_vtk.ui.window.solving` (the solve's worker thread, progress and busy lock) and
:mod:`~crayon_vtk.ui.window.errors` (the status bar's and dialogs' errors).

A solve runs on a worker thread and reports its progress through a Qt signal, so the window
stays live and Cancel can stop it (the designer then keeps its lights, history and strokes).
The busy state is the component's (:attr:`CrayonComponent.solving`). A solve with the GPU
backend stays on the GUI thread: its GL context belongs to the thread that created it.

While a solve runs, nothing that changes the designer's mesh, lights or strokes reaches it:
Shadows, the Parts and Lights docks, File > Open and Load lights, Undo, Redo, Repeat and Clear
are disabled and their commands refuse with a status-bar message; strokes painted meanwhile
are queued and become pending strokes for the next solve. The solve commits on the GUI thread,
and only if the designer is still as it found it (:class:`~crayon_vtk.session.working_copy.
SolveTicket`). No exception leaves a Qt slot of the viewer (PyQt6 aborts on one): a
:class:`~crayon_vtk.errors.CrayonError` goes to the status bar, anything else to an error
dialog and the log.

The keys of the component work while the 3-D view has the focus (``l`` bright pen, ``d``
dark pen, ``n`` rotate, Enter solve, ``u`` undo, ``y`` redo, ``a`` repeat, ``[``/``]`` brush,
``h`` help); the menus add the usual Ctrl+O / Ctrl+S / Ctrl+Z / Ctrl+Shift+Z shortcuts.

Run it with ``crayon-vtk view MESH [MESH ...]`` or ``python -m crayon_vtk view MESH``; with
no mesh it opens the embedded frog skeleton (:func:`crayon_vtk.data.frog_skeleton`). Several
meshes, or a ``.vtm`` MultiBlock (one part per block), open into one scene, each part in its
own colour; a Parts dock sets each part's colour and visibility.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..errors import CrayonError

try:  # Qt is an optional dependency (the "qt" extra): fail only when the viewer is used.
    from pyvistaqt import QtInteractor
    from qtpy import QtCore, QtGui, QtWidgets
except ImportError as _exc:  # pragma: no cover - exercised only without the extra
    _QT_ERROR: ImportError | None = _exc
else:
    _QT_ERROR = None

from . import plotter_component  # noqa: F401  (registers plotter.crayon)


def _require_qt() -> None:
    if _QT_ERROR is not None:
        raise ImportError(
            "the crayon viewer needs Qt: pip install 'crayon-vtk[qt]' (pyvistaqt, qtpy, PyQt6) "
            "or 'crayon-vtk[pyside6]'"
        ) from _QT_ERROR


if _QT_ERROR is None:
    # the viewer's parts build Qt objects: imported only when Qt is there
    from .window.actions import ViewerActions
    from .window.docks import LightsPanel, PartsPanel, add_dock
    from .window.errors import ErrorReport
    from .window.parts import SceneParts
    from .window.solving import SolveController

    class CrayonViewer(QtWidgets.QMainWindow):
        """Main window of the crayon desktop viewer.

        A facade: its properties :attr:`part_actors`, :attr:`last_error`, :attr:`error_box`,
        :attr:`last_result`, :attr:`progress` and :attr:`worker_hook` read the objects it
        holds, which own them.

        Parameters
        ----------
        mesh : pyvista.DataSet | str | pathlib.Path, optional
            The model; ``None`` opens :func:`crayon_vtk.data.frog_skeleton`.
        designer_options : dict, optional
            Passed to :class:`~crayon_vtk.LightDesigner` (``lights``, ``material``, ``seed``,
            ``backend``) for this and every mesh opened later.
        solve_options : dict, optional
            Passed to every :meth:`LightDesigner.solve` (e.g. ``{"method": "paper"}``).
        modal_dialogs : bool
            Error dialogs block (``exec``) when True; when False (tests, scripts) they are shown
            without blocking and kept in :attr:`error_box`.

        Examples
        --------
        It runs an event loop, so it is shown as code rather than a doctest (the viewer tests
        drive it under Xvfb):

        .. code-block:: python

            from qtpy import QtWidgets
            from crayon_vtk.ui.viewer import CrayonViewer

            app = QtWidgets.QApplication([])
            win = CrayonViewer("pelvis.ply", designer_options={"backend": "numpy"})
            win.set_pen("bright")
            win.show()
            app.exec()

        Attributes
        ----------
        plotter : pyvistaqt.QtInteractor
            The 3-D view; ``plotter.crayon`` is the component.
        actions : dict of str -> QAction
            ``bright``, ``dark``, ``rotate``, ``solve``, ``cancel``, ``undo``, ``redo``,
            ``repeat``, ``clear``, ``open``, ``load_lights``, ``save_lights``,
            ``screenshot``, ``quit``, ``shadows``, ``show_lights``.
        brush : QSpinBox
            Brush radius in pixels.
        lights_panel : LightsPanel
        parts_panel : PartsPanel
        solve_finished : Signal(object)
            Emitted on the GUI thread when a solve ends, with :attr:`last_result`.
        """

        solve_finished = QtCore.Signal(object)

        def __init__(
            self,
            mesh=None,
            *,
            designer_options=None,
            solve_options=None,
            modal_dialogs: bool = True,
            parent=None,
        ):
            super().__init__(parent)
            self.setWindowTitle("crayon-vtk")
            self.designer_options = dict(designer_options or {})
            self.solve_options = dict(solve_options or {})
            self.modal_dialogs = modal_dialogs
            self.mesh_name = ""
            self._errors = ErrorReport(self)
            self.plotter = QtInteractor(
                self, off_screen=False, auto_update=False
            )  # a window, even if pv.OFF_SCREEN
            self.setCentralWidget(self.plotter)
            self.crayon = self.plotter.crayon
            self._solves = SolveController(self, self._errors, self._update_enabled)
            menus = ViewerActions(self, self._errors)
            self._menus = menus
            # The documented ``actions`` dict shadows QWidget.actions() (public since 0.1, the
            # tests and users index it); Qt's C++ side still reaches its own method.
            self.actions: dict[str, QtGui.QAction] = menus.actions  # type: ignore[assignment]
            self.toolbar, self.brush = menus.toolbar, menus.brush
            self._build_docks()
            self._parts = SceneParts(self.plotter, self.parts_panel, self._solves, self._errors)
            self.crayon.add_listener(self._on_crayon)
            # VTK prints and swallows an observer's exception: guard the keys' commands too
            self.crayon.bind_key("Return", self._errors.guarded("Solve", self.solve))
            self.crayon.bind_key("a", self._errors.guarded("Repeat last input", self.repeat_last))
            if mesh is None:
                from ..data import frog_skeleton

                mesh, self.mesh_name = frog_skeleton(), "frog skeleton (embedded)"
            elif isinstance(mesh, (str, Path)):
                self.mesh_name = Path(mesh).name
            if _is_scene(mesh):
                self._parts.enable(mesh, self.designer_options)
            else:
                self.crayon.enable(mesh, show_status=False, **self.designer_options)
            self._parts.show()
            self._set_title()

        def _build_docks(self) -> None:
            """The Lights dock (DOF switches, hovering a light highlights it) and the Parts
            dock."""
            guarded = self._errors.guarded
            self.lights_panel = LightsPanel(
                guarded("Light DOFs", self.set_dofs),
                guarded("Highlight", self.crayon.highlight_light),
            )
            self.lights_dock = add_dock(self, "Lights", "lights-dock", self.lights_panel)
            self.parts_panel = PartsPanel(
                guarded("Parts", self.set_part_color), guarded("Parts", self.set_part_visible)
            )
            self.parts_dock = add_dock(self, "Parts", "parts-dock", self.parts_panel)

        # -- what the held objects keep ------------------------------------------------
        @property
        def last_error(self) -> str:
            """Text of the last error shown ("" if none)."""
            return self._errors.last_error

        @property
        def error_box(self):
            """The last error dialog, a QMessageBox (``None`` if none was shown)."""
            return self._errors.error_box

        @property
        def last_result(self):
            """Result of the last solve that finished (``None`` if it failed or was cancelled)."""
            return self._solves.last_result

        @property
        def progress(self):
            """The status bar's stage label and progress bar (a
            :class:`~crayon_vtk.ui.window.solving.SolveProgress`)."""
            return self._solves.progress

        @property
        def worker_hook(self):
            """``None``, or a callable ``(stage: str, fraction: float)`` run on the worker
            thread with each progress report of a solve, before the viewer sees it; scripts
            and tests hold a solve there (e.g. a ``threading.Event().wait``). An exception it
            raises fails the solve."""
            return self._solves.worker_hook

        @worker_hook.setter
        def worker_hook(self, hook) -> None:
            self._solves.worker_hook = hook

        @property
        def part_actors(self) -> list:
            """One actor per part of a scene, in its order (empty for a single mesh)."""
            return self._parts.actors

        # -- component events ----------------------------------------------------------
        def _on_crayon(self, event: str) -> None:
            c = self.crayon
            if event == "pen":
                self._menus.show_pen(c.pen, c.radius_px)
            if event in ("designer", "lights"):
                self._show_lights()
            if c.message:
                self._status_bar().showMessage(c.message)
            self._update_enabled()

        def _status_bar(self) -> QtWidgets.QStatusBar:
            """The window's status bar (QMainWindow.statusBar() makes it on first use)."""
            bar = self.statusBar()
            assert bar is not None
            return bar

        def _show_lights(self) -> None:
            """The lights dock and the Shadows check mark show the designer's state."""
            d = self.crayon.designer
            self.lights_panel.show_lights(d.lights, d.dofs, d.fixed_lights)
            self._menus.show_shadows(d.shadows)

        def _reshow_lights(self) -> None:
            self._errors.safely("Lights", self._show_lights)

        def _update_enabled(self) -> None:
            """Enable what may run now: while a solve runs, nothing that changes the
            designer's mesh, lights or strokes (strokes are queued, the pens stay)."""
            d, busy = self.crayon.designer, self.busy
            has = d is not None
            pending = has and bool(d.pending_strokes)
            self.actions["solve"].setEnabled(pending and not busy)
            self.actions["clear"].setEnabled(pending and not busy)
            self.actions["undo"].setEnabled(has and d.can_undo and not busy)
            self.actions["redo"].setEnabled(has and d.can_redo and not busy)
            self.actions["repeat"].setEnabled(has and not busy)
            for name in ("open", "load_lights", "shadows"):
                self.actions[name].setEnabled(not busy)
            self.actions["cancel"].setEnabled(busy and not self._solves.cancelling)
            self.lights_panel.setEnabled(not busy)  # DOF switches: the solve reads them
            self.parts_panel.setEnabled(self._parts.usable and not busy)

        def _set_title(self) -> None:
            d = self.crayon.designer
            self.setWindowTitle(
                f"crayon-vtk - {self.mesh_name or 'mesh'} ({d.mesh.n_points} vertices)"
            )

        # -- commands (menus, toolbar and tests call these) ---------------------------
        @property
        def designer(self):
            """The current :class:`~crayon_vtk.LightDesigner`."""
            return self.crayon.designer

        def set_pen(self, pen) -> None:
            """Choose ``"bright"``, ``"dark"`` or ``None`` (rotate)."""
            self.crayon.set_pen(pen)

        @property
        def busy(self) -> bool:
            """Whether a solve is running (the component's state: one busy flag)."""
            return self._solves.busy

        def solve(self, **options) -> bool:
            """Start a solve from the pending strokes; returns whether it started.

            The result arrives later (:attr:`solve_finished`, :attr:`last_result`); errors
            (e.g. nothing painted) are shown in a dialog.
            """
            return self._solves.start("solve", "Solve", {**self.solve_options, **options})

        def repeat_last(self) -> bool:
            """Start applying the last solved input again (paper 5.3); see :meth:`solve`."""
            return self._solves.start("repeat", "Repeat last input", dict(self.solve_options))

        def set_shadows(self, on: bool) -> bool:
            """Turn shadows on or off (Lights > Shadows); refused while a solve runs.

            Returns whether it took effect (the check mark shows the designer's state).
            """
            if self._solves.refuse_while_busy("Shadows"):
                self._show_lights()  # the check mark back to the designer's state
                return False
            self.crayon.set_shadows(bool(on))
            return True

        def cancel_solve(self) -> None:
            """Stop the running solve at its next progress report; the lights stay."""
            self._solves.cancel()

        def wait_for_solve(self, timeout_s: float = 120.0) -> bool:
            """Run the event loop until the running solve has ended (scripts, tests)."""
            return self._solves.wait(timeout_s)

        def solves_off_thread(self) -> bool:
            """Whether solves run on the worker thread: yes unless a GPU backend may run
            (its GL context belongs to the thread that created it)."""
            return self._solves.off_thread()

        def undo(self) -> bool:
            if self._solves.refuse_while_busy("Undo"):
                return False
            return bool(self.crayon.undo())

        def redo(self) -> bool:
            if self._solves.refuse_while_busy("Redo"):
                return False
            return bool(self.crayon.redo())

        def clear_strokes(self) -> bool:
            if self._solves.refuse_while_busy("Clear strokes"):
                return False
            self.crayon.clear_strokes()
            return True

        def set_dofs(self, index: int, switches: dict) -> bool:
            """Per-light DOF switches from the lights panel -> :meth:`LightDesigner.set_dofs`.

            Refused while a solve runs (it reads them); returns whether it took effect.
            """
            if self._solves.refuse_while_busy("DOF switches"):
                # the check boxes back to the designer's switches, once the toggling box's
                # signal has returned (the panel's rebuild deletes it)
                QtCore.QTimer.singleShot(0, self._reshow_lights)
                return False
            self.designer.set_dofs(index, **switches)
            return True

        def set_part_color(self, index: int, rgb) -> bool:
            """Give part ``index`` the colour ``rgb``; the design reads it (lights stay).

            Refused while a solve runs; returns whether it took effect.
            """
            return self._parts.set_color(index, rgb)

        def set_part_visible(self, index: int, visible: bool) -> bool:
            """Show or hide part ``index``; the design then covers the visible parts only.

            Returns whether it took effect (not for the last visible part, nor while a solve
            runs).
            """
            return self._parts.set_visible(index, visible)

        def open_mesh(self, path) -> bool:
            """Start a new session on the mesh at ``path``; on failure keep the current one.

            Returns
            -------
            bool
                Whether the mesh was opened (an error dialog says why not; the status bar
                while a solve runs).
            """
            if self._solves.refuse_while_busy("Open mesh"):
                return False
            try:
                if _is_scene(path):
                    self._parts.enable(path, self.designer_options)
                else:
                    self.crayon.enable(path, show_status=False, **self.designer_options)
                    self._parts.drop()
            except CrayonError as exc:
                self.show_error("Open mesh", f"Cannot open {_label(path)}:\n{exc}")
                return False
            self.mesh_name = _label(path)
            self._parts.show()
            self._set_title()
            return True

        def load_lights(self, path) -> bool:
            """Replace the lights by those of a lights JSON file (undoable), with the scene
            lights it kept; refused while a solve runs."""
            if self._solves.refuse_while_busy("Load lights"):
                return False
            try:
                self.crayon.load_lights(path)
            except CrayonError as exc:
                self.show_error("Load lights", f"Cannot load {Path(path).name}:\n{exc}")
                return False
            return True

        def save_lights(self, path) -> bool:
            """Write the lights (and material) to a JSON file."""
            try:
                self.designer.save(path)
            except (CrayonError, OSError) as exc:
                self.show_error("Save lights", f"Cannot save {path}:\n{exc}")
                return False
            self._status_bar().showMessage(f"lights saved to {path}")
            return True

        def save_screenshot(self, path, *, window: bool = True) -> Path:
            """Save the whole window (``window=True``) or only the 3-D view as a PNG."""
            path = Path(path)
            self.plotter.render()
            QtWidgets.QApplication.processEvents()
            widget = self if window else self.plotter
            if not widget.grab().save(str(path)):
                self.show_error("Export screenshot", f"Cannot write {path}")
            return path

        def show_error(self, title: str, message: str) -> str:
            """Show an error dialog; returns its text (also kept in :attr:`last_error`)."""
            return self._errors.show_error(title, message)

        # -- lifecycle ---------------------------------------------------------------
        def closeEvent(self, event):
            """Closing ends the session: the plotter is closed and the window deleted.

            The deletion is Qt's (``deleteLater``), not Python's garbage collector: a
            collector-driven destruction of a pyvistaqt widget calls into Python slots the
            collector has already cleared and crashes. A running solve is cancelled first and
            the window closes when it has ended.
            """
            if self.busy:
                self._solves.close_when_done = True
                self.cancel_solve()
                event.ignore()
                return
            self._errors.safely("Close", self._end_session)
            super().closeEvent(event)
            self.deleteLater()

        def _end_session(self) -> None:
            self._solves.shutdown()
            self.crayon.remove_listener(self._on_crayon)
            self.plotter.close()


def _is_scene(source) -> bool:
    """Several meshes, or a MultiBlock (a .vtm file): one scene of parts."""
    import pyvista as pv

    if isinstance(source, (list, tuple)):
        return True
    if isinstance(source, pv.MultiBlock):
        return True
    return isinstance(source, (str, Path)) and Path(source).suffix.lower() == ".vtm"


def _label(source) -> str:
    if isinstance(source, (list, tuple)):
        return ", ".join(_label(s) for s in source)
    return Path(source).name if isinstance(source, (str, Path)) else type(source).__name__


def _has_display() -> bool:
    if os.environ.get("QT_QPA_PLATFORM", "").split(":")[0] not in ("", "xcb", "wayland"):
        return True
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def run_viewer(mesh_path=None, argv=None) -> int:
    """Open the crayon viewer and run the Qt event loop until the window closes.

    Parameters
    ----------
    mesh_path : str | pathlib.Path | list, optional
        Mesh to open, or several (or a ``.vtm`` file) to open as one scene; ``None`` opens
        the embedded frog skeleton.
    argv : list of str, optional
        Arguments for ``QApplication`` (default: the program name only).

    Returns
    -------
    int
        Exit status: 0 after a normal close, 1 when no display or Qt is available, 2 when
        ``mesh_path`` is not a usable mesh.

    Examples
    --------
    .. code-block:: python

        from crayon_vtk.ui.viewer import run_viewer

        run_viewer("skull.ply")  # returns 0 when the window is closed
    """
    try:
        _require_qt()
    except ImportError as exc:
        print(f"crayon-vtk view: {exc}", file=sys.stderr)
        return 1
    if not _has_display():
        print(
            "crayon-vtk view: no display (DISPLAY is not set); run it on a desktop or under "
            "xvfb-run",
            file=sys.stderr,
        )
        return 1
    mesh = None
    if mesh_path is not None:
        from ..model.mesh import PreparedMesh
        from ..model.scene import read_parts

        try:
            mesh = read_parts(mesh_path) if _is_scene(mesh_path) else PreparedMesh(mesh_path)
        except CrayonError as exc:
            print(f"crayon-vtk view: {exc}", file=sys.stderr)
            return 2
        if isinstance(mesh, list):
            mesh = mesh_path  # checked; the viewer reads the parts with their names
    app: QtCore.QCoreApplication = QtWidgets.QApplication.instance() or QtWidgets.QApplication(
        list(argv or sys.argv[:1])
    )
    viewer = CrayonViewer(mesh)
    if mesh_path is not None:
        viewer.mesh_name = _label(mesh_path)
        viewer._set_title()
    viewer.resize(1100, 750)
    viewer.show()
    status = int(app.exec())
    # the window deleted itself on close; run that deletion now, while Python holds it
    QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)
    return status
