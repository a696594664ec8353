"""The pen of ``plotter.crayon``: the active pen and brush radius, and the drag being drawn from
press to release, as a trail on the surface under the brush cursor."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import InvalidArgumentError
from ...model.camera import display_to_rays
from ...model.raycast import first_hits
from ...model.strokes import PENS
from ..overlays import MARK_OFFSET

#: Brush radius limits in pixels.
MIN_RADIUS_PX, MAX_RADIUS_PX = 1.0, 200.0


@dataclass
class Drag:
    """A drag in progress: its pen, brush radius and polyline ``xy`` [(x, y), ...] in display
    pixels, VTK y-up."""

    pen: str
    radius_px: float
    xy: list = field(default_factory=list)


class PenInput:
    """The active pen and brush, and the drag being drawn with them.

    Parameters
    ----------
    plotter : pyvista.BasePlotter
    display : SessionDisplay
        Whose stroke marks draw the trail and whose brush cursor follows the mouse.
    require : callable
        ``require()`` returns the session's :class:`LightDesigner`, or raises
        :class:`~crayon_vtk.errors.InvalidArgumentError` when there is none.
    """

    def __init__(self, plotter, display, require):
        self._plotter = plotter
        self._display = display
        self._require = require
        self.pen: str | None = None
        self.radius_px: float = 10.0
        self.drag: Drag | None = None

    def choose(self, pen: str | None, radius_px: float | None = None) -> None:
        """Make ``pen`` ({"bright", "dark", None}) the active pen; drop the drag in progress."""
        if pen is not None and pen not in PENS:
            raise InvalidArgumentError(f"pen must be 'bright', 'dark' or None, got {pen!r}")
        if radius_px is not None:
            self.set_radius(radius_px)
        self.pen = pen
        self.cancel()
        if pen is None and self._display.cursor is not None:
            self._display.cursor.hide()

    def set_radius(self, radius_px: float) -> None:
        """Set the brush radius in pixels (clipped to [1, 200])."""
        if isinstance(radius_px, bool) or not isinstance(
            radius_px, (int, float, np.integer, np.floating)
        ):
            raise InvalidArgumentError(f"radius_px must be a number, got {radius_px!r}")
        if not np.isfinite(radius_px) or radius_px <= 0:
            raise InvalidArgumentError(f"radius_px must be finite and > 0, got {radius_px}")
        self.radius_px = float(np.clip(radius_px, MIN_RADIUS_PX, MAX_RADIUS_PX))

    def begin(self, xy, pen: str | None = None, radius_px: float | None = None) -> None:
        """Start a drag at display pixel ``xy`` with ``pen`` (default: the active pen)."""
        self._require()
        pen = self.pen if pen is None else pen
        if pen not in PENS:
            raise InvalidArgumentError(
                f"no pen to stroke with: set_pen('bright' | 'dark') first, got {pen!r}"
            )
        self.drag = Drag(pen, self.radius_px if radius_px is None else float(radius_px))
        self._display.marks.start_trail(pen)
        self.extend(xy)

    def extend(self, xy) -> None:
        """Add display pixel ``xy`` to the drag and draw it on the surface."""
        if self.drag is None:
            return
        xy = (float(xy[0]), float(xy[1]))
        if self.drag.xy and self.drag.xy[-1] == xy:
            return
        self.drag.xy.append(xy)
        self._display.marks.extend_trail(self._surface_point(xy))
        if self._display.cursor is not None:
            self._display.cursor.show(xy, self.drag.radius_px, self.drag.pen)
        self._display.render()

    def finish(self) -> Drag | None:
        """End the drag and return it (``None``: there was none); its trail goes."""
        drag = self.drag
        self.cancel()
        return drag

    def cancel(self) -> None:
        """Forget the drag in progress and its trail."""
        self.drag = None
        self._display.marks.clear_trail()

    def hover(self, xy) -> None:
        """Move the brush cursor to display pixel ``xy`` while a pen is active."""
        if self._display.cursor is not None and self.pen is not None:
            self._display.cursor.show(xy, self.radius_px, self.pen)
            self._display.render()

    def _surface_point(self, xy):
        """The first surface point under display pixel ``xy`` (lifted off it), or ``None``."""
        pm = self._require().prepared
        near, far = display_to_rays(
            np.asarray([xy]), self._plotter.camera, tuple(self._plotter.window_size)
        )
        cells, points = first_hits(pm.locator, near, far)
        if cells[0] < 0:
            return None
        return points[0] + MARK_OFFSET * pm.diagonal * pm.face_normals[cells[0]]
