"""What one ``plotter.crayon`` works on (its designer, pen, running solve and overlays) and how
it answers a change: the plotter shows it, the status text says it, the listeners hear it."""

from __future__ import annotations

from ...errors import InvalidArgumentError
from .display import SessionDisplay
from .pen import PenInput
from .solving import SolveState


class ComponentState:
    """The state of a crayon component, shared by the objects it delegates to.

    Parameters
    ----------
    plotter : pyvista.BasePlotter

    Attributes
    ----------
    designer : LightDesigner or None
        The session (``None`` before ``enable()`` and after ``disable()``).
    message : str
        The last line of the status text.
    display : SessionDisplay
    pen : PenInput
    solve : SolveState
    """

    def __init__(self, plotter):
        self.designer = None
        self.message = ""
        self.display = SessionDisplay(plotter)
        self.solve = SolveState()
        self.pen = PenInput(plotter, self.display, self.require)
        self._listeners: list = []

    def require(self):
        """The designer; :class:`InvalidArgumentError` when there is no session."""
        if self.designer is None:
            raise InvalidArgumentError("no crayon session: call plotter.crayon.enable(mesh) first")
        return self.designer

    def add_listener(self, callback) -> None:
        """Call ``callback(event: str)`` after every change."""
        self._listeners.append(callback)

    def remove_listener(self, callback) -> None:
        """Stop calling ``callback`` (no error if it was not added)."""
        if callback in self._listeners:
            self._listeners.remove(callback)

    def clear_listeners(self) -> None:
        """Forget every listener (they may hold the plotter's window)."""
        self._listeners = []

    def emit(self, event: str) -> None:
        """Call every listener with ``event``."""
        for callback in list(self._listeners):
            callback(event)

    def tell(self, message: str, event: str) -> None:
        """Show ``message`` in the status text, render, and tell the listeners ``event``."""
        self.message = message
        self.notify(event)

    def notify(self, event: str) -> None:
        """Update the status text, render, and tell the listeners ``event``."""
        self.update_status()
        self.render()
        self.emit(event)

    def sync(self) -> None:
        """Make the scene show the designer's state: lights, glyphs, pending marks."""
        if self.designer is None:
            return
        self.display.show(self.designer, self.solve.queued)
        self.update_status()

    def update_status(self) -> None:
        """Write pen, brush and :attr:`message` in the status text (with a session)."""
        if self.designer is not None:
            self.display.update_status(self.pen.pen, self.pen.radius_px, self.message)

    def render(self) -> None:
        """Render the plotter, if it still has a window."""
        self.display.render()
