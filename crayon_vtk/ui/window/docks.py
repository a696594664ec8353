"""The viewer's docks: the lights with their DOF switches and the scene's kept lights, and the
parts of a scene with their colour and visibility.

Qt widgets: imported by :mod:`crayon_vtk.ui.viewer` only when Qt is installed.
"""

from __future__ import annotations

from qtpy import QtCore, QtGui, QtWidgets

DOF_NAMES = ("position", "direction", "intensity", "cone")


def swatch(rgb) -> QtGui.QIcon:
    """A square icon of one colour (the pens' crayons, the parts' colour buttons).

    Parameters
    ----------
    rgb : tuple of float, shape (3,)
        The colour, each channel in [0, 1].
    """
    pix = QtGui.QPixmap(16, 16)
    pix.fill(QtGui.QColor.fromRgbF(*rgb))
    return QtGui.QIcon(pix)


def add_dock(window, title: str, name: str, panel) -> QtWidgets.QDockWidget:
    """Put ``panel`` in a dock of ``window`` (a QMainWindow) on its right side.

    ``name`` is the dock's object name (Qt saves and restores the window's state by it).
    """
    dock = QtWidgets.QDockWidget(title, window)
    dock.setObjectName(name)
    dock.setWidget(panel)
    window.addDockWidget(QtCore.Qt.DockWidgetArea.RightDockWidgetArea, dock)
    return dock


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
        scroll = self.verticalScrollBar()
        assert scroll is not None  # a QScrollArea owns its scroll bars
        self.setMinimumWidth(body.sizeHint().width() + scroll.sizeHint().width() + 4)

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
        self._on_dofs(index, {name: box.isChecked() for name, box in self.dof_boxes[index].items()})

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
        self._rows_layout = QtWidgets.QVBoxLayout()
        self.setLayout(self._rows_layout)
        self.rows: list = []

    def show_parts(self, names, colors, visible) -> None:
        layout = self._rows_layout
        while layout.count():
            item = layout.takeAt(0)
            widget = item.widget() if item is not None else None
            if widget is not None:
                widget.deleteLater()
        self.rows = []
        for i, (name, rgb, shown) in enumerate(zip(names, colors, visible)):
            row = QtWidgets.QWidget()
            box = QtWidgets.QHBoxLayout(row)
            box.setContentsMargins(0, 0, 0, 0)
            check = QtWidgets.QCheckBox(name)
            check.setChecked(shown)
            check.toggled.connect(lambda on, i=i: self._on_visible(i, on))
            button = QtWidgets.QPushButton()
            button.setIcon(swatch(rgb))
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
