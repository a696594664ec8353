"""The keys of ``plotter.crayon``: the key table, its help text, and the callable each key runs
(a default action of the component, or one a caller bound in its place)."""

from __future__ import annotations

from ...errors import InvalidArgumentError
from .pen import MIN_RADIUS_PX

#: keysym -> (method name of :class:`KeyBindings`, description). Shown by :func:`help_text`.
KEYS = {
    "l": ("_key_bright", "bright (orange) pen"),
    "d": ("_key_dark", "dark (blue) pen"),
    "n": ("_key_no_pen", "no pen: rotate"),
    "Return": ("_key_solve", "solve"),
    "u": ("_key_undo", "undo"),
    "y": ("_key_redo", "redo"),
    "a": ("_key_repeat", "repeat last input"),
    "bracketright": ("_key_grow", "larger brush"),
    "bracketleft": ("_key_shrink", "smaller brush"),
    "h": ("_key_help", "toggle this help"),
}
_KEY_LABELS = {"Return": "Enter", "bracketright": "]", "bracketleft": "["}


def help_text() -> str:
    """The key bindings as shown on screen, one ``[key] action`` a line.

    >>> help_text().splitlines()[:2]
    ['crayon: drag with a pen to paint', '[l] bright (orange) pen']
    """
    lines = [f"[{_KEY_LABELS.get(k, k)}] {desc}" for k, (_, desc) in KEYS.items()]
    return "\n".join(["crayon: drag with a pen to paint"] + lines)


class KeyBindings:
    """Which callable each key of :data:`KEYS` runs on a component.

    Parameters
    ----------
    component : CrayonComponent
        Whose public methods the default actions call.
    """

    def __init__(self, component):
        self._component = component
        self._overrides: dict = {}

    def bind(self, key: str, callback) -> None:
        """Let ``key`` call ``callback()`` instead of its default action."""
        if key not in KEYS:
            raise InvalidArgumentError(f"key must be one of {sorted(KEYS)}, got {key!r}")
        if not callable(callback):
            raise InvalidArgumentError("callback must be callable")
        self._overrides[key] = callback

    def action(self, key: str):
        """The callable key ``key`` (a VTK keysym of :data:`KEYS`) runs."""
        return self._overrides.get(key) or getattr(self, KEYS[key][0])

    def press(self, key: str) -> None:
        """Run the action of ``key``; refuse a key that is not in :data:`KEYS`."""
        if key not in KEYS:
            raise InvalidArgumentError(f"key must be one of {sorted(KEYS)}, got {key!r}")
        self.action(key)()

    def clear(self) -> None:
        """Forget the bound callables (they may hold the plotter's window)."""
        self._overrides = {}

    def _key_bright(self):
        self._component.set_pen("bright")

    def _key_dark(self):
        self._component.set_pen("dark")

    def _key_no_pen(self):
        self._component.set_pen(None)

    def _key_solve(self):
        self._component.solve()

    def _key_undo(self):
        self._component.undo()

    def _key_redo(self):
        self._component.redo()

    def _key_repeat(self):
        self._component.repeat_last()

    def _key_grow(self):
        radius = self._component.radius_px
        self._component.set_radius(radius + max(1.0, round(radius * 0.25)))

    def _key_shrink(self):
        radius = self._component.radius_px
        self._component.set_radius(max(MIN_RADIUS_PX, radius - max(1.0, round(radius * 0.2))))

    def _key_help(self):
        self._component.toggle_help()
