"""The VTK interactor observers of ``plotter.crayon``: plain left drags become strokes while a
pen is active, and the crayon's keys run their actions."""

from __future__ import annotations

from ...errors import CrayonError
from .keys import KEYS

#: Observer priority: above the interactor style (0) and pyvista's own observers.
PRIORITY = 10.0


class MouseStrokes:
    """VTK interactor observers that turn plain left drags into strokes while a pen is active.

    The observers run before the interactor style (priority :data:`PRIORITY`) and abort the
    event in paint mode, so the trackball never sees the drag. Shift/Ctrl drags and drags with
    no pen reach the style untouched (pan / spin / rotate). Every handler calls the same
    component methods that :meth:`CrayonComponent.replay_stroke` calls.
    """

    EVENTS = ("LeftButtonPressEvent", "MouseMoveEvent", "LeftButtonReleaseEvent", "KeyPressEvent")

    def __init__(self, component, interactor):
        self._component = component
        self._iren = interactor
        self._tags: dict[str, int] = {}
        handlers = (self._on_press, self._on_move, self._on_release, self._on_key)
        for event, handler in zip(self.EVENTS, handlers):
            self._tags[event] = interactor.AddObserver(event, handler, PRIORITY)

    @staticmethod
    def _position(obj) -> tuple[float, float]:
        """The event's pixel centre in continuous display coordinates (pixel i spans [i, i+1))."""
        x, y = obj.GetEventPosition()
        return (x + 0.5, y + 0.5)

    def _abort(self, obj, event) -> None:
        command = obj.GetCommand(self._tags[event])
        if command is not None:
            command.SetAbortFlag(1)

    def _on_press(self, obj, event):
        c = self._component
        if c.pen is None or c.designer is None or obj.GetShiftKey() or obj.GetControlKey():
            return
        self._abort(obj, event)
        c.begin_stroke(self._position(obj))

    def _on_move(self, obj, event):
        c = self._component
        if c.drawing:
            self._abort(obj, event)
            c.extend_stroke(self._position(obj))
        elif c.pen is not None:
            c.hover(self._position(obj))

    def _on_release(self, obj, event):
        c = self._component
        if not c.drawing:
            return
        self._abort(obj, event)
        c.extend_stroke(self._position(obj))
        try:
            c.finish_stroke()
        except CrayonError as exc:  # a stroke that misses the model: say so, keep going
            c.report(str(exc))

    def _on_key(self, obj, event):
        c = self._component
        key = obj.GetKeySym()
        if c.designer is None or key not in KEYS:
            return
        try:
            c.key_action(key)()
        except CrayonError as exc:
            c.report(str(exc))

    def remove(self) -> None:
        for tag in self._tags.values():
            self._iren.RemoveObserver(tag)
        self._tags = {}
