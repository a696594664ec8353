"""What ``plotter.crayon`` shows of its session: the plotter's lights, the light glyphs, the
stroke marks, the brush cursor, and the help and status texts."""

from __future__ import annotations

from ...model.render import set_scene_lights
from ..overlays import MARK_OFFSET, BrushCursor, LightGlyphs, StrokeMarks
from .keys import help_text

#: Status line of each pen.
PEN_LABELS = {"bright": "bright (orange)", "dark": "dark (blue)", None: "none (rotate)"}


class SessionDisplay:
    """The overlays and texts of a crayon session on one plotter.

    Parameters
    ----------
    plotter : pyvista.BasePlotter

    Attributes
    ----------
    glyphs : LightGlyphs
    marks : StrokeMarks
        The trail being drawn and the pending strokes' marks.
    cursor : BrushCursor or None
        From the first :meth:`start` until the session ends.
    help_visible : bool
    """

    def __init__(self, plotter):
        self._plotter = plotter
        self.glyphs = LightGlyphs(plotter)
        self.marks = StrokeMarks(plotter)
        self.cursor: BrushCursor | None = None
        self.help_visible = True
        self._help_actor = None
        self._status_actor = None
        self._show_status = True

    def start(self, show_help: bool, show_status: bool) -> None:
        """Add the brush cursor (once) and the help text for a new session."""
        if self.cursor is None:
            self.cursor = BrushCursor(self._plotter)
        self.help_visible = bool(show_help)
        self._show_status = bool(show_status)
        self._help_actor = self._plotter.add_text(
            help_text(),
            position="upper_left",
            font_size=7,
            name="crayon-help",
            render=False,
        )
        self._help_actor.SetVisibility(self.help_visible)

    def show(self, designer, queued) -> None:
        """Show the designer's lights, their glyphs and the marks of its pending strokes and of
        ``queued`` (:class:`QueuedStroke` list) on the plotter."""
        set_scene_lights(self._plotter, designer.rendered_lights())
        self.glyphs.update(designer.lights, designer.prepared.diagonal)
        pm = designer.prepared
        strokes = list(designer.pending_strokes) + [q.stroke for q in queued]
        self.marks.show_pending(strokes, pm.points, pm.normals, MARK_OFFSET * pm.diagonal)

    def update_status(self, pen: str | None, radius_px: float, message: str) -> None:
        """Write pen, brush and ``message`` in the lower-left corner (if the status is shown)."""
        if not self._show_status:
            return
        text = f"pen: {PEN_LABELS[pen]}   brush: {radius_px:g} px\n{message}"
        if self._status_actor is None:
            self._status_actor = self._plotter.add_text(
                text,
                position="lower_left",
                font_size=7,
                name="crayon-status",
                render=False,
            )
        else:
            self._status_actor.SetText(0, text)

    def toggle_help(self) -> None:
        """Show the help text if hidden, hide it if shown."""
        self.help_visible = not self.help_visible
        if self._help_actor is not None:
            self._help_actor.SetVisibility(self.help_visible)
        self.render()

    def render(self) -> None:
        """Render the plotter, if it still has a window."""
        if self._plotter.render_window is not None:
            self._plotter.render()

    def clear(self) -> None:
        """Remove the marks, glyphs and texts (the brush cursor stays)."""
        self.marks.clear()
        self.glyphs.clear()
        for name in ("crayon-help", "crayon-status"):
            self._plotter.remove_actor(name, render=False)
        self._help_actor = self._status_actor = None

    def remove_cursor(self) -> None:
        """Take the brush cursor off the plotter."""
        if self.cursor is not None:
            self.cursor.remove()
            self.cursor = None
