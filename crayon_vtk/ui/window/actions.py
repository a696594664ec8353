"""What the viewer's user clicks: its actions, the toolbar (pens, brush size, solve and history),
the menus, and the file dialogs the File menu opens.

Qt widgets: imported by :mod:`crayon_vtk.ui.viewer` only when Qt is installed.
"""

from __future__ import annotations

from qtpy import QtCore, QtGui, QtWidgets

from .docks import swatch

MESH_FILTER = (
    "Meshes (*.ply *.stl *.obj *.vtk *.vtp *.vtu *.vtm *.g *.off *.glb *.gltf);;All files (*)"
)
LIGHTS_FILTER = "Lights JSON (*.json);;All files (*)"
IMAGE_FILTER = "PNG image (*.png);;All files (*)"


class ViewerActions:
    """Builds a window's actions, toolbar and menus; each action calls one window command.

    Parameters
    ----------
    window : QtWidgets.QMainWindow
        The viewer: its ``crayon`` and its commands (``solve``, ``undo``, ``open_mesh``,
        ``save_lights``, ...) are what the actions call; the toolbar and menus are added to it.
    errors : ErrorReport
        Runs every action's command so that no exception leaves a Qt slot.

    Attributes
    ----------
    actions : dict of str -> QAction
        ``bright``, ``dark``, ``rotate``, ``solve``, ``cancel``, ``undo``, ``redo``,
        ``repeat``, ``clear``, ``open``, ``load_lights``, ``save_lights``,
        ``screenshot``, ``quit``, ``shadows``, ``show_lights``.
    toolbar : QToolBar
    brush : QSpinBox
        Brush radius in pixels.
    """

    def __init__(self, window, errors):
        self._window = window
        self._crayon = window.crayon
        self._errors = errors
        self.actions: dict[str, QtGui.QAction] = {}
        self._build_actions()
        self._build_toolbar()
        self._build_menus()

    def show_pen(self, pen, radius_px: float) -> None:
        """Check the action of ``pen`` (``None``: rotate) and show ``radius_px`` in the brush
        box, without calling back (the view's keys changed them)."""
        self.actions[pen or "rotate"].setChecked(True)
        if self.brush.value() != round(radius_px):
            self.brush.blockSignals(True)
            self.brush.setValue(round(radius_px))
            self.brush.blockSignals(False)

    def show_shadows(self, on: bool) -> None:
        """The Shadows check mark shows ``on``, without calling back."""
        shadows = self.actions["shadows"]
        if shadows.isChecked() != on:
            shadows.blockSignals(True)
            shadows.setChecked(on)
            shadows.blockSignals(False)

    def _action(self, name, text, slot, *, tip="", shortcut=None, checkable=False, icon=None):
        """A QAction ``actions[name]`` that runs ``slot()`` through the error guard."""
        action = QtGui.QAction(text, self._window)
        if icon is not None:
            action.setIcon(icon)
        action.setToolTip(tip or text)
        action.setStatusTip(tip or text)
        if shortcut:
            action.setShortcut(QtGui.QKeySequence(shortcut))
        action.setCheckable(checkable)
        # the slot takes no argument: `triggered` passes `checked`, dropped here
        action.triggered.connect(lambda _checked=False: self._errors.safely(text, slot))
        self.actions[name] = action
        return action

    def _build_actions(self):
        """The pens (one checked at a time), the commands and the File menu's actions."""
        from ..overlays import PEN_COLORS

        group = QtGui.QActionGroup(self._window)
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
            icon = swatch(PEN_COLORS[pen]) if pen else None
            action = self._action(
                name,
                text,
                lambda _c=False, pen=pen: self._window.set_pen(pen),
                tip=tip,
                checkable=True,
                icon=icon,
            )
            group.addAction(action)
        self.actions["rotate"].setChecked(True)
        self._action(
            "solve",
            "Solve",
            self._window.solve,
            tip="Derive lights from the strokes (Enter)",
            shortcut="Ctrl+Return",
        )
        self._action(
            "cancel",
            "Cancel",
            self._window.cancel_solve,
            tip="Stop the running solve; the lights stay as they were (Esc)",
            shortcut="Escape",
        )
        self._action(
            "undo",
            "Undo",
            self._window.undo,
            tip="Back to the lights before the last solve (u)",
            shortcut=QtGui.QKeySequence.StandardKey.Undo,
        )
        self._action(
            "redo",
            "Redo",
            self._window.redo,
            tip="Re-apply an undone solve (y)",
            shortcut=QtGui.QKeySequence.StandardKey.Redo,
        )
        self._action(
            "repeat",
            "Repeat last input",
            self._window.repeat_last,
            tip="Apply the last strokes again from the current lights (a)",
        )
        self._action(
            "clear",
            "Clear strokes",
            self._window.clear_strokes,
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
        self._action("screenshot", "Export screenshot...", self._ask_screenshot, shortcut="Ctrl+E")
        self._action(
            "quit", "Quit", self._window.close, shortcut=QtGui.QKeySequence.StandardKey.Quit
        )

    def _build_toolbar(self):
        """The toolbar: the pens, the brush size, then the solve and history actions."""
        bar = self._window.addToolBar("Crayon")
        bar.setObjectName("crayon-toolbar")
        bar.setToolButtonStyle(QtCore.Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
        for name in ("rotate", "bright", "dark"):
            bar.addAction(self.actions[name])
        bar.addSeparator()
        bar.addWidget(QtWidgets.QLabel(" Brush "))
        self.brush = QtWidgets.QSpinBox()
        self.brush.setRange(1, 200)
        self.brush.setSuffix(" px")
        self.brush.setValue(round(self._crayon.radius_px))
        self.brush.setToolTip("Brush radius in pixels ([ and ] in the view)")
        self.brush.valueChanged.connect(self._errors.guarded("Brush", self._brush_changed))
        bar.addWidget(self.brush)
        bar.addSeparator()
        for name in ("solve", "cancel", "undo", "redo", "repeat", "clear"):
            bar.addAction(self.actions[name])
        self.toolbar = bar

    def _build_menus(self):
        """File, Edit, Lights (with the Shadows and light-glyph switches) and Help."""
        menu = self._window.menuBar().addMenu("&File")
        for name in ("open", "load_lights", "save_lights", "screenshot"):
            menu.addAction(self.actions[name])
        menu.addSeparator()
        menu.addAction(self.actions["quit"])
        edit = self._window.menuBar().addMenu("&Edit")
        for name in ("undo", "redo", "repeat", "clear"):
            edit.addAction(self.actions[name])
        lights = self._window.menuBar().addMenu("&Lights")
        for name in ("rotate", "bright", "dark", "solve", "cancel"):
            lights.addAction(self.actions[name])
        shadows = QtGui.QAction("Shadows", self._window, checkable=True)
        shadows.setToolTip("VTK's shadow maps, in the picture and in the design's model")
        shadows.setChecked(bool(self._crayon.designer and self._crayon.designer.shadows))
        shadows.toggled.connect(self._errors.guarded("Shadows", self._window.set_shadows))
        lights.addAction(shadows)
        self.actions["shadows"] = shadows
        show = QtGui.QAction("Show light glyphs", self._window, checkable=True, checked=True)
        show.toggled.connect(self._errors.guarded("Show light glyphs", self._crayon.show_lights))
        lights.addAction(show)
        self.actions["show_lights"] = show
        help_menu = self._window.menuBar().addMenu("&Help")
        keys = QtGui.QAction("Keys in the 3-D view", self._window)
        keys.triggered.connect(
            lambda _checked=False: self._errors.safely(
                "Keys", self._errors.show_message, "Keys", self._crayon.help_text
            )
        )
        help_menu.addAction(keys)

    def _brush_changed(self, value: int) -> None:
        """The brush box's value is the pen's radius in pixels."""
        self._crayon.set_radius(float(value))

    def _ask_open_mesh(self):
        """Ask for a mesh to open; nothing happens if the dialog is cancelled."""
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self._window, "Open mesh", "", MESH_FILTER)
        if path:
            self._window.open_mesh(path)

    def _ask_load_lights(self):
        """Ask for a lights JSON to load; nothing happens if the dialog is cancelled."""
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self._window, "Load lights", "", LIGHTS_FILTER
        )
        if path:
            self._window.load_lights(path)

    def _ask_save_lights(self):
        """Ask for where to save the lights; nothing happens if the dialog is cancelled."""
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self._window, "Save lights", "lights.json", LIGHTS_FILTER
        )
        if path:
            self._window.save_lights(path)

    def _ask_screenshot(self):
        """Ask for where to save the 3-D view; nothing happens if the dialog is cancelled."""
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self._window, "Export screenshot", "crayon.png", IMAGE_FILTER
        )
        if path:
            self._window.save_screenshot(path, window=False)
