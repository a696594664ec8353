"""The crayon desktop viewer: a Qt window around ``plotter.crayon``.

A thin layer over :class:`~crayon_vtk.ui.plotter_component.CrayonComponent`: a toolbar with the
two pens, the brush size, Solve / Cancel / Undo / Redo / Repeat last input; a dock listing the
lights with per-light DOF switches; a status bar with the solve's stage and progress; a File
menu to open a mesh, load / save lights JSON and export a screenshot. Every action calls one
component (or designer) method; the viewer holds no numerics.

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

import functools
import logging
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ..errors import CrayonError, SolveCancelled

try:  # Qt is an optional dependency (the "qt" extra): fail only when the viewer is used.
    from pyvistaqt import QtInteractor
    from qtpy import QtCore, QtGui, QtWidgets
except ImportError as _exc:  # pragma: no cover - exercised only without the extra
    _QT_ERROR: ImportError | None = _exc
else:
    _QT_ERROR = None

from . import plotter_component  # noqa: F401  (registers plotter.crayon)

MESH_FILTER = (
    "Meshes (*.ply *.stl *.obj *.vtk *.vtp *.vtu *.vtm *.g *.off *.glb *.gltf);;All files (*)"
)
#: Colours of the parts of a scene, in order (bone, then distinct muted hues).
PART_COLORS = ("ivory", "lightsteelblue", "tan", "palegreen", "lightpink", "khaki")
LIGHTS_FILTER = "Lights JSON (*.json);;All files (*)"
IMAGE_FILTER = "PNG image (*.png);;All files (*)"
DOF_NAMES = ("position", "direction", "intensity", "cone")
log = logging.getLogger("crayon_vtk")


def _require_qt() -> None:
    if _QT_ERROR is not None:
        raise ImportError(
            "the crayon viewer needs Qt: pip install 'crayon-vtk[qt]' (pyvistaqt and PyQt6)"
        ) from _QT_ERROR


def _swatch(rgb) -> QtGui.QIcon:
    """A square icon of one colour (the pens' crayons)."""
    pix = QtGui.QPixmap(16, 16)
    pix.fill(QtGui.QColor.fromRgbF(*rgb))
    return QtGui.QIcon(pix)


if _QT_ERROR is None:

    class LightsPanel(QtWidgets.QScrollArea):
        """Dock content: one box per light with its parameters and four DOF check boxes,
        then the scene's kept lights (a light kit's headlight and camera lights), which
        light the picture but which the solver does not move.

        ``dof_boxes[i][name]`` is the check box of DOF ``name`` of light ``i``; toggling one
        calls ``on_dofs(i, {name: bool, ...})`` with all four switches of that light.
        ``fixed_labels[k]`` describes kept light ``k``.
        """

        def __init__(self, on_dofs, on_highlight=None, parent=None):
            super().__init__(parent)
            self._on_dofs = on_dofs
            self._on_highlight = on_highlight
            self.setWidgetResizable(True)
            self.dof_boxes: list[dict] = []
            self.labels: list = []
            self.fixed_labels: list = []
            self._rebuild([], lambda i: {}, ())

        def show_lights(self, lights, dofs_of, fixed=()) -> None:
            """Show ``lights`` (Spotlights); ``dofs_of(i)`` gives light ``i``'s DOF switches;
            ``fixed`` (FixedLights) are the kept lights, listed below them."""
            self._rebuild(lights, dofs_of, fixed)

        def _rebuild(self, lights, dofs_of, fixed) -> None:
            body = QtWidgets.QWidget()
            layout = QtWidgets.QVBoxLayout(body)
            self.dof_boxes, self.labels, self.fixed_labels = [], [], []
            mono = QtGui.QFontDatabase.systemFont(QtGui.QFontDatabase.SystemFont.FixedFont)
            for i, light in enumerate(lights):
                box = QtWidgets.QGroupBox(f"Light {i + 1}")
                inner = QtWidgets.QVBoxLayout(box)
                label = QtWidgets.QLabel(self.describe(light))
                label.setFont(mono)
                label.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
                inner.addWidget(label)
                grid = QtWidgets.QGridLayout()
                switches = dofs_of(i)
                checks = {}
                for k, name in enumerate(DOF_NAMES):
                    check = QtWidgets.QCheckBox(name)
                    check.setChecked(bool(switches.get(name, True)))
                    check.setToolTip(f"let the solver change this light's {name}")
                    check.toggled.connect(lambda _on, i=i: self._changed(i))
                    grid.addWidget(check, k // 2, k % 2)
                    checks[name] = check
                inner.addLayout(grid)
                if self._on_highlight is not None:
                    box.installEventFilter(self)
                    box.setProperty("light_index", i)
                layout.addWidget(box)
                self.dof_boxes.append(checks)
                self.labels.append(label)
            if not lights:
                layout.addWidget(QtWidgets.QLabel("no lights"))
            if fixed:
                box = QtWidgets.QGroupBox(f"Kept lights ({len(fixed)})")
                box.setToolTip("lights of the scene that the solver does not move")
                inner = QtWidgets.QVBoxLayout(box)
                for light in fixed:
                    label = QtWidgets.QLabel(self.describe_fixed(light))
                    label.setFont(mono)
                    inner.addWidget(label)
                    self.fixed_labels.append(label)
                layout.addWidget(box)
            layout.addStretch(1)
            self.setWidget(body)
            self.setMinimumWidth(
                body.sizeHint().width() + self.verticalScrollBar().sizeHint().width() + 4
            )

        @staticmethod
        def describe(light) -> str:
            p, d = light.position, light.direction
            return (
                f"I {light.intensity:.3f}  cone {light.cone_angle:.1f}\u00b0\n"
                f"pos {p[0]:.3g}, {p[1]:.3g}, {p[2]:.3g}\n"
                f"dir {d[0]:+.2f}, {d[1]:+.2f}, {d[2]:+.2f}"
            )

        @staticmethod
        def describe_fixed(light) -> str:
            """A kept light: what it follows and its intensity; a scene light's position
            on a second line."""
            text = f"{light.kind:<9s} I {light.intensity:.3f}"
            if light.kind == "scene":
                p = light.position
                text += f"\n  pos {p[0]:.3g}, {p[1]:.3g}, {p[2]:.3g}"
            return text

        def _changed(self, index: int) -> None:
            self._on_dofs(
                index, {name: box.isChecked() for name, box in self.dof_boxes[index].items()}
            )

        def eventFilter(self, obj, event):
            kind = event.type()
            if kind == QtCore.QEvent.Type.Enter:
                self._on_highlight(obj.property("light_index"))
            elif kind == QtCore.QEvent.Type.Leave:
                self._on_highlight(None)
            return False

    class PartsPanel(QtWidgets.QWidget):
        """The parts of a scene: per part a colour button and a visibility box."""

        def __init__(self, on_color, on_visible, parent=None):
            super().__init__(parent)
            self._on_color, self._on_visible = on_color, on_visible
            self.setLayout(QtWidgets.QVBoxLayout())
            self.rows: list = []

        def show_parts(self, names, colors, visible) -> None:
            layout = self.layout()
            while layout.count():
                item = layout.takeAt(0)
                if item.widget() is not None:
                    item.widget().deleteLater()
            self.rows = []
            for i, (name, rgb, shown) in enumerate(zip(names, colors, visible)):
                row = QtWidgets.QWidget()
                box = QtWidgets.QHBoxLayout(row)
                box.setContentsMargins(0, 0, 0, 0)
                check = QtWidgets.QCheckBox(name)
                check.setChecked(shown)
                check.toggled.connect(lambda on, i=i: self._on_visible(i, on))
                button = QtWidgets.QPushButton()
                button.setIcon(_swatch(rgb))
                button.setToolTip(f"Colour of {name}")
                button.clicked.connect(lambda _c=False, i=i: self._ask_color(i))
                box.addWidget(button)
                box.addWidget(check, 1)
                layout.addWidget(row)
                self.rows.append((check, button))
            layout.addStretch(1)

        def _ask_color(self, index: int) -> None:
            color = QtWidgets.QColorDialog.getColor(parent=self)
            if color.isValid():
                self._on_color(index, (color.redF(), color.greenF(), color.blueF()))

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

    class CrayonViewer(QtWidgets.QMainWindow):
        """Main window of the crayon desktop viewer.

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
        last_error : str
            Text of the last error shown ("" if none).
        last_result : SolveResult or None
            Result of the last solve that finished (``None`` if it failed or was cancelled).
        solve_finished : Signal(object)
            Emitted on the GUI thread when a solve ends, with :attr:`last_result`.
        worker_hook : callable (stage: str, fraction: float) or None
            Called on the worker thread with each progress report of a solve, before the
            viewer sees it; scripts and tests hold a solve there (e.g. a
            ``threading.Event().wait``). An exception it raises fails the solve.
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
            self.last_error = ""
            self.error_box = None
            self.last_result = None
            self.mesh_name = ""
            # One worker thread for every solve: what a solve caches stays on one thread.
            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="crayon-solve")
            self._cancel = threading.Event()
            self._solve_title = ""
            self._close_when_done = False
            self.worker_hook = None
            self._parts_usable = False
            self._signals = _SolveSignals(self)
            self._signals.progressed.connect(self._guarded("Solve", self._on_progress))
            self._signals.finished.connect(self._guarded("Solve", self._on_solved))
            self.plotter = QtInteractor(
                self, off_screen=False, auto_update=False
            )  # a window, even if pv.OFF_SCREEN
            self.setCentralWidget(self.plotter)
            self.crayon = self.plotter.crayon
            self.actions: dict = {}
            self._build_actions()
            self._build_toolbar()
            self._build_menus()
            self._build_dock()
            self.progress = SolveProgress(self.statusBar())
            self.crayon.add_listener(self._on_crayon)
            # VTK prints and swallows an observer's exception: guard the keys' commands too
            self.crayon.bind_key("Return", self._guarded("Solve", self.solve))
            self.crayon.bind_key("a", self._guarded("Repeat last input", self.repeat_last))
            self.part_actors: list = []
            if mesh is None:
                from ..data import frog_skeleton

                mesh, self.mesh_name = frog_skeleton(), "frog skeleton (embedded)"
            elif isinstance(mesh, (str, Path)):
                self.mesh_name = Path(mesh).name
            if _is_scene(mesh):
                self._enable_scene(mesh)
            else:
                self.crayon.enable(mesh, show_status=False, **self.designer_options)
            self._show_parts()
            self._set_title()

        # -- construction ------------------------------------------------------------
        def _action(self, name, text, slot, *, tip="", shortcut=None, checkable=False, icon=None):
            action = QtGui.QAction(text, self)
            if icon is not None:
                action.setIcon(icon)
            action.setToolTip(tip or text)
            action.setStatusTip(tip or text)
            if shortcut:
                action.setShortcut(QtGui.QKeySequence(shortcut))
            action.setCheckable(checkable)
            # the slot takes no argument: `triggered` passes `checked`, dropped here
            action.triggered.connect(lambda _checked=False: self._safely(text, slot))
            self.actions[name] = action
            return action

        def _safely(self, title: str, fn, *args):
            """Run ``fn(*args)`` for a Qt slot: no exception leaves it (PyQt6 aborts on one).

            A :class:`CrayonError` (bad input, a change refused) is shown in the status bar;
            anything else is a bug: logged, and shown in an error dialog. Returns ``fn``'s
            value, or ``None`` when it raised.
            """
            try:
                return fn(*args)
            except CrayonError as exc:
                self.statusBar().showMessage(f"{title}: {exc}")
            except Exception as exc:  # noqa: BLE001 - the last stop before Qt's abort
                log.error("%s failed", title, exc_info=exc)
                self.show_error(title, f"{type(exc).__name__}: {exc}")
            return None

        def _guarded(self, title: str, fn):
            """``fn`` as a slot run through :meth:`_safely` (signal arguments passed on)."""
            return functools.partial(self._safely, title, fn)

        def _build_actions(self):
            from .overlays import PEN_COLORS

            group = QtGui.QActionGroup(self)
            group.setExclusive(True)
            for name, text, pen, tip in (
                ("rotate", "Rotate", None, "No pen: the mouse rotates the camera (key n)"),
                (
                    "bright",
                    "Bright pen",
                    "bright",
                    "Orange pen: paint where it should be brighter (key l)",
                ),
                ("dark", "Dark pen", "dark", "Blue pen: paint where it should be darker (key d)"),
            ):
                icon = _swatch(PEN_COLORS[pen]) if pen else None
                action = self._action(
                    name,
                    text,
                    lambda _c=False, pen=pen: self.set_pen(pen),
                    tip=tip,
                    checkable=True,
                    icon=icon,
                )
                group.addAction(action)
            self.actions["rotate"].setChecked(True)
            self._action(
                "solve",
                "Solve",
                self.solve,
                tip="Derive lights from the strokes (Enter)",
                shortcut="Ctrl+Return",
            )
            self._action(
                "cancel",
                "Cancel",
                self.cancel_solve,
                tip="Stop the running solve; the lights stay as they were (Esc)",
                shortcut="Escape",
            )
            self._action(
                "undo",
                "Undo",
                self.undo,
                tip="Back to the lights before the last solve (u)",
                shortcut=QtGui.QKeySequence.StandardKey.Undo,
            )
            self._action(
                "redo",
                "Redo",
                self.redo,
                tip="Re-apply an undone solve (y)",
                shortcut=QtGui.QKeySequence.StandardKey.Redo,
            )
            self._action(
                "repeat",
                "Repeat last input",
                self.repeat_last,
                tip="Apply the last strokes again from the current lights (a)",
            )
            self._action(
                "clear",
                "Clear strokes",
                self.clear_strokes,
                tip="Forget the strokes not solved yet",
            )
            self._action(
                "open",
                "Open mesh...",
                self._ask_open_mesh,
                shortcut=QtGui.QKeySequence.StandardKey.Open,
            )
            self._action("load_lights", "Load lights...", self._ask_load_lights, shortcut="Ctrl+L")
            self._action(
                "save_lights",
                "Save lights...",
                self._ask_save_lights,
                shortcut=QtGui.QKeySequence.StandardKey.Save,
            )
            self._action(
                "screenshot", "Export screenshot...", self._ask_screenshot, shortcut="Ctrl+E"
            )
            self._action("quit", "Quit", self.close, shortcut=QtGui.QKeySequence.StandardKey.Quit)

        def _build_toolbar(self):
            bar = self.addToolBar("Crayon")
            bar.setObjectName("crayon-toolbar")
            bar.setToolButtonStyle(QtCore.Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
            for name in ("rotate", "bright", "dark"):
                bar.addAction(self.actions[name])
            bar.addSeparator()
            bar.addWidget(QtWidgets.QLabel(" Brush "))
            self.brush = QtWidgets.QSpinBox()
            self.brush.setRange(1, 200)
            self.brush.setSuffix(" px")
            self.brush.setValue(round(self.crayon.radius_px))
            self.brush.setToolTip("Brush radius in pixels ([ and ] in the view)")
            self.brush.valueChanged.connect(self._guarded("Brush", self._brush_changed))
            bar.addWidget(self.brush)
            bar.addSeparator()
            for name in ("solve", "cancel", "undo", "redo", "repeat", "clear"):
                bar.addAction(self.actions[name])
            self.toolbar = bar

        def _build_menus(self):
            menu = self.menuBar().addMenu("&File")
            for name in ("open", "load_lights", "save_lights", "screenshot"):
                menu.addAction(self.actions[name])
            menu.addSeparator()
            menu.addAction(self.actions["quit"])
            edit = self.menuBar().addMenu("&Edit")
            for name in ("undo", "redo", "repeat", "clear"):
                edit.addAction(self.actions[name])
            lights = self.menuBar().addMenu("&Lights")
            for name in ("rotate", "bright", "dark", "solve", "cancel"):
                lights.addAction(self.actions[name])
            shadows = QtGui.QAction("Shadows", self, checkable=True)
            shadows.setToolTip("VTK's shadow maps, in the picture and in the design's model")
            shadows.setChecked(bool(self.crayon.designer and self.crayon.designer.shadows))
            shadows.toggled.connect(self._guarded("Shadows", self.set_shadows))
            lights.addAction(shadows)
            self.actions["shadows"] = shadows
            show = QtGui.QAction("Show light glyphs", self, checkable=True, checked=True)
            show.toggled.connect(self._guarded("Show light glyphs", self.crayon.show_lights))
            lights.addAction(show)
            self.actions["show_lights"] = show
            help_menu = self.menuBar().addMenu("&Help")
            keys = QtGui.QAction("Keys in the 3-D view", self)
            keys.triggered.connect(
                lambda _checked=False: self._safely(
                    "Keys", self._show_message, "Keys", self.crayon.help_text
                )
            )
            help_menu.addAction(keys)

        def _build_dock(self):
            dock = QtWidgets.QDockWidget("Lights", self)
            dock.setObjectName("lights-dock")
            self.lights_panel = LightsPanel(
                self._guarded("Light DOFs", self.set_dofs),
                self._guarded("Highlight", self.crayon.highlight_light),
            )
            dock.setWidget(self.lights_panel)
            self.addDockWidget(QtCore.Qt.DockWidgetArea.RightDockWidgetArea, dock)
            self.lights_dock = dock
            parts = QtWidgets.QDockWidget("Parts", self)
            parts.setObjectName("parts-dock")
            self.parts_panel = PartsPanel(
                self._guarded("Parts", self.set_part_color),
                self._guarded("Parts", self.set_part_visible),
            )
            parts.setWidget(self.parts_panel)
            self.addDockWidget(QtCore.Qt.DockWidgetArea.RightDockWidgetArea, parts)
            self.parts_dock = parts

        # -- component events ----------------------------------------------------------
        def _on_crayon(self, event: str) -> None:
            c = self.crayon
            if event == "pen":
                self.actions[c.pen or "rotate"].setChecked(True)
                if self.brush.value() != round(c.radius_px):
                    self.brush.blockSignals(True)
                    self.brush.setValue(round(c.radius_px))
                    self.brush.blockSignals(False)
            if event in ("designer", "lights"):
                self._show_lights()
            if c.message:
                self.statusBar().showMessage(c.message)
            self._update_enabled()

        def _show_lights(self) -> None:
            """The lights dock and the Shadows check mark show the designer's state."""
            d = self.crayon.designer
            self.lights_panel.show_lights(d.lights, d.dofs, d.fixed_lights)
            shadows = self.actions.get("shadows")
            if shadows is not None and shadows.isChecked() != d.shadows:
                shadows.blockSignals(True)
                shadows.setChecked(d.shadows)
                shadows.blockSignals(False)

        def _reshow_lights(self) -> None:
            self._safely("Lights", self._show_lights)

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
            self.actions["cancel"].setEnabled(busy and not self._cancel.is_set())
            self.lights_panel.setEnabled(not busy)  # DOF switches: the solve reads them
            self.parts_panel.setEnabled(self._parts_usable and not busy)

        def _refuse_while_busy(self, what: str) -> bool:
            """Say in the status bar that ``what`` waits for the running solve; whether
            one is running."""
            if not self.busy:
                return False
            self.statusBar().showMessage(
                f"{what}: not while a solve is running (wait for it, or Cancel it)"
            )
            return True

        def _brush_changed(self, value: int) -> None:
            self.crayon.set_radius(float(value))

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
            return self.crayon.solving

        def solve(self, **options) -> bool:
            """Start a solve from the pending strokes; returns whether it started.

            The result arrives later (:attr:`solve_finished`, :attr:`last_result`); errors
            (e.g. nothing painted) are shown in a dialog.
            """
            return self._start("solve", "Solve", {**self.solve_options, **options})

        def repeat_last(self) -> bool:
            """Start applying the last solved input again (paper 5.3); see :meth:`solve`."""
            return self._start("repeat", "Repeat last input", dict(self.solve_options))

        def set_shadows(self, on: bool) -> bool:
            """Turn shadows on or off (Lights > Shadows); refused while a solve runs.

            Returns whether it took effect (the check mark shows the designer's state).
            """
            if self._refuse_while_busy("Shadows"):
                self._show_lights()  # the check mark back to the designer's state
                return False
            self.crayon.set_shadows(bool(on))
            return True

        def cancel_solve(self) -> None:
            """Stop the running solve at its next progress report; the lights stay."""
            if self.busy:
                self._cancel.set()
                self.progress.stage.setText("cancelling")
                self._update_enabled()

        def wait_for_solve(self, timeout_s: float = 120.0) -> bool:
            """Run the event loop until the running solve has ended (scripts, tests)."""
            loop = QtCore.QEventLoop()
            self.solve_finished.connect(loop.quit)
            QtCore.QTimer.singleShot(round(1000 * timeout_s), loop.quit)
            if self.busy:
                loop.exec()
            self.solve_finished.disconnect(loop.quit)
            return not self.busy

        def solves_off_thread(self) -> bool:
            """Whether solves run on the worker thread: yes unless a GPU backend may run.

            A GPU backend's GL context belongs to the thread that created it, so solves that
            may use one stay on the GUI thread, with the progress bar painted directly.
            """
            from ..solve.backends import auto_choice
            from ..solve.solver import SolveOptions

            d = self.designer
            if d.backend != "auto":
                return d.backend == "numpy"
            # the solve's problem: at most max_hits hit vertices plus the V_other sample
            opts = SolveOptions()
            choice, _, gpu = auto_choice(min(d.prepared.n_points, opts.max_hits + opts.n_other))
            if gpu is not None:
                gpu.close()
            return choice == "numpy"

        def _start(self, what: str, title: str, options: dict) -> bool:
            if self._refuse_while_busy(title):
                return False
            off_thread = self.solves_off_thread()
            progress = self._progress_from_worker if off_thread else self._progress_here
            self._cancel.clear()
            try:
                job = self.crayon.begin_solve(what, progress=progress, **options)
            except CrayonError as exc:
                self.show_error(title, str(exc))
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
                    self.last_result = self.crayon.end_solve(result)
                except CrayonError as exc:  # the designer changed under it: not committed
                    error = exc
                self._report(result, error)
            finally:
                self._update_enabled()
                self.solve_finished.emit(self.last_result)
                if self._close_when_done:
                    QtCore.QTimer.singleShot(0, self.close)

        def _report(self, result, error) -> None:
            """Show how a solve ended: cancelled, refused or failed, or its warnings."""
            if isinstance(error, SolveCancelled):
                text = "solve cancelled: the lights are as they were"
                if self.crayon.last_queued:
                    text += (
                        f"; {self.crayon.last_queued} stroke(s) painted during the solve "
                        "pending for the next"
                    )
                self.statusBar().showMessage(text)
            elif isinstance(error, CrayonError):
                self.statusBar().showMessage(str(error))
                self.show_error(self._solve_title, str(error))
            elif error is not None:
                log.error("solve failed", exc_info=error)
                self.show_error(self._solve_title, f"{type(error).__name__}: {error}")
            elif result.warnings:
                self.statusBar().showMessage(
                    f"{self.crayon.message}; " + "; ".join(result.warnings)
                )

        def undo(self) -> bool:
            if self._refuse_while_busy("Undo"):
                return False
            return bool(self.crayon.undo())

        def redo(self) -> bool:
            if self._refuse_while_busy("Redo"):
                return False
            return bool(self.crayon.redo())

        def clear_strokes(self) -> bool:
            if self._refuse_while_busy("Clear strokes"):
                return False
            self.crayon.clear_strokes()
            return True

        def set_dofs(self, index: int, switches: dict) -> bool:
            """Per-light DOF switches from the lights panel -> :meth:`LightDesigner.set_dofs`.

            Refused while a solve runs (it reads them); returns whether it took effect.
            """
            if self._refuse_while_busy("DOF switches"):
                # the check boxes back to the designer's switches, once the toggling box's
                # signal has returned (the panel's rebuild deletes it)
                QtCore.QTimer.singleShot(0, self._reshow_lights)
                return False
            self.designer.set_dofs(index, **switches)
            return True

        # -- scenes of several parts ---------------------------------------------------
        def _enable_scene(self, sources) -> None:
            """Add each part in its own colour and design for them all (one scene)."""
            from ..model.scene import read_parts

            parts = read_parts(sources)
            old = list(self.part_actors)
            actors = [
                self.plotter.add_mesh(
                    data,
                    color=PART_COLORS[i % len(PART_COLORS)],
                    smooth_shading=True,
                    name=f"part {i}: {name}",
                    reset_camera=False,
                )
                for i, (name, data) in enumerate(parts)
            ]
            try:
                for actor in old:
                    actor.SetVisibility(False)
                self.plotter.reset_camera()
                self.crayon.enable(show_status=False, **self.designer_options)
            except CrayonError:
                for actor in actors:
                    self.plotter.remove_actor(actor, render=False)
                for actor in old:
                    actor.SetVisibility(True)
                raise
            for actor in old:
                self.plotter.remove_actor(actor, render=False)
            self.part_actors = actors

        def _show_parts(self) -> None:
            d = self.designer
            self._parts_usable = d.scene is not None and bool(self.part_actors)
            if not self._parts_usable:
                self.parts_panel.show_parts([d.part_names[0]], [(1.0, 1.0, 1.0)], [True])
            else:
                names = [name for name, _ in self._named_parts()]
                colors = [a.prop.color.float_rgb for a in self.part_actors]
                visible = [bool(a.GetVisibility()) for a in self.part_actors]
                self.parts_panel.show_parts(names, colors, visible)
            self.parts_panel.setEnabled(self._parts_usable and not self.busy)

        def _named_parts(self):
            names = {id(a): k for k, a in self.plotter.renderer.actors.items()}
            return [(names.get(id(a), "part"), a) for a in self.part_actors]

        def set_part_color(self, index: int, rgb) -> bool:
            """Give part ``index`` the colour ``rgb``; the design reads it (lights stay).

            Refused while a solve runs (its model has the colours as they were); returns
            whether it took effect.
            """
            if self._refuse_while_busy("Part colour"):
                return False
            actor = self.part_actors[index]
            old = actor.prop.color
            actor.prop.color = rgb
            try:
                self.crayon.refresh_scene()
            except CrayonError:
                actor.prop.color = old
                raise
            finally:
                self._show_parts()
            return True

        def set_part_visible(self, index: int, visible: bool) -> bool:
            """Show or hide part ``index``; the design then covers the visible parts only.

            Returns whether it took effect (hiding the last visible part does not, nor
            anything while a solve runs: it was set up on the visible parts as they were).
            """
            if self._refuse_while_busy("Parts"):
                self._show_parts()  # the check box back to the part's visibility
                return False
            actor = self.part_actors[index]
            actor.SetVisibility(bool(visible))
            try:
                self.crayon.refresh_scene()
            except CrayonError as exc:
                actor.SetVisibility(not visible)
                self.show_error("Parts", str(exc))
                self._show_parts()
                return False
            self._show_parts()
            return True

        def open_mesh(self, path) -> bool:
            """Start a new session on the mesh at ``path``; on failure keep the current one.

            Returns
            -------
            bool
                Whether the mesh was opened (an error dialog says why not; the status bar
                while a solve runs).
            """
            if self._refuse_while_busy("Open mesh"):
                return False
            try:
                if _is_scene(path):
                    self._enable_scene(path)
                else:
                    self.crayon.enable(path, show_status=False, **self.designer_options)
                    for actor in self.part_actors:
                        self.plotter.remove_actor(actor, render=False)
                    self.part_actors = []
            except CrayonError as exc:
                self.show_error("Open mesh", f"Cannot open {_label(path)}:\n{exc}")
                return False
            self.mesh_name = _label(path)
            self._show_parts()
            self._set_title()
            return True

        def load_lights(self, path) -> bool:
            """Replace the lights by those of a lights JSON file (undoable), with the scene
            lights it kept; refused while a solve runs."""
            if self._refuse_while_busy("Load lights"):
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
            self.statusBar().showMessage(f"lights saved to {path}")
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
            self.last_error = message
            box = QtWidgets.QMessageBox(
                QtWidgets.QMessageBox.Icon.Critical,
                title,
                message,
                QtWidgets.QMessageBox.StandardButton.Ok,
                self,
            )
            self.error_box = box
            if self.modal_dialogs:
                box.exec()
            else:
                box.setModal(False)
                box.show()
            return message

        def _show_message(self, title: str, message: str) -> None:
            box = QtWidgets.QMessageBox(
                QtWidgets.QMessageBox.Icon.Information,
                title,
                message,
                QtWidgets.QMessageBox.StandardButton.Ok,
                self,
            )
            box.exec() if self.modal_dialogs else box.show()

        # -- file dialogs ------------------------------------------------------------
        def _ask_open_mesh(self):
            path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Open mesh", "", MESH_FILTER)
            if path:
                self.open_mesh(path)

        def _ask_load_lights(self):
            path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Load lights", "", LIGHTS_FILTER)
            if path:
                self.load_lights(path)

        def _ask_save_lights(self):
            path, _ = QtWidgets.QFileDialog.getSaveFileName(
                self, "Save lights", "lights.json", LIGHTS_FILTER
            )
            if path:
                self.save_lights(path)

        def _ask_screenshot(self):
            path, _ = QtWidgets.QFileDialog.getSaveFileName(
                self, "Export screenshot", "crayon.png", IMAGE_FILTER
            )
            if path:
                self.save_screenshot(path, window=False)

        # -- lifecycle ---------------------------------------------------------------
        def closeEvent(self, event):
            """Closing ends the session: the plotter is closed and the window deleted.

            The deletion is Qt's (``deleteLater``), not Python's garbage collector: a
            collector-driven destruction of a pyvistaqt widget calls into Python slots the
            collector has already cleared and crashes. A running solve is cancelled first and
            the window closes when it has ended.
            """
            if self.busy:
                self._close_when_done = True
                self.cancel_solve()
                event.ignore()
                return
            self._safely("Close", self._end_session)
            super().closeEvent(event)
            self.deleteLater()

        def _end_session(self) -> None:
            self._executor.shutdown(wait=True)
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
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(list(argv or sys.argv[:1]))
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
