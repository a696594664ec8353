"""The changes ``plotter.crayon`` makes to its session (strokes, solves, history, lights, shadows,
parts): each refused while a solve runs where it would race it, then shown and told."""

from __future__ import annotations

import numpy as np

from ...errors import InvalidArgumentError, SolveError


class SessionEdits:
    """Session changes on behalf of a crayon component.

    Parameters
    ----------
    plotter : pyvista.BasePlotter
    state : ComponentState
        The designer changed, and where each change is shown and told.
    """

    def __init__(self, plotter, state):
        self._plotter = plotter
        self._state = state

    def set_shadows(self, on: bool) -> None:
        """Turn VTK's shadows on or off in the plotter and in the design's model."""
        s = self._state
        d = s.require()
        if s.solve.solving:
            raise InvalidArgumentError("cannot change shadows while a solve is running")
        d.shadows = bool(on)
        if on:
            self._plotter.enable_shadows()
        else:
            self._plotter.disable_shadows()
        s.tell("shadows on" if on else "shadows off", "lights")

    def refresh_scene(self) -> None:
        """Read the plotter's actors again (:meth:`LightDesigner.refresh_scene`)."""
        s = self._state
        d = s.require()
        if s.solve.solving:
            raise InvalidArgumentError("cannot change the scene's parts while a solve is running")
        if not d.refresh_scene():
            s.display.marks.clear()
        s.message = f"{d.mesh.n_points} vertices in {len(d.part_names)} part(s)"
        s.sync()
        s.render()
        s.emit("designer")

    def finish_stroke(self) -> np.ndarray:
        """Record the drag just drawn (queue it while a solve runs); return the hit point ids."""
        s = self._state
        drag = s.pen.finish()
        if drag is None or not drag.xy:
            return np.empty(0, dtype=np.int64)
        d = s.require()
        if s.solve.solving:
            return self._queue_stroke(d, drag)
        try:
            ids = d.stroke(
                np.asarray(drag.xy),
                camera=self._plotter.camera,
                window_size=tuple(self._plotter.window_size),
                pen=drag.pen,
                radius_px=drag.radius_px,
            )
        finally:
            s.sync()
        pending = len(d.pending_strokes)
        s.tell(f"{drag.pen} stroke: {len(ids)} vertices; {pending} pending", "strokes")
        return ids

    def _queue_stroke(self, d, drag) -> np.ndarray:
        """Keep a stroke drawn during a solve for the next one (the session is the solve's)."""
        s = self._state
        try:
            ids = s.solve.queue(d, drag, self._plotter).stroke.ids
        finally:
            s.sync()
        s.tell(
            f"{drag.pen} stroke queued: {len(ids)} vertices; it waits for the next "
            f"solve ({len(s.solve.queued)} queued)",
            "strokes",
        )
        return ids

    def clear_strokes(self) -> None:
        """Forget the pending strokes."""
        s = self._state
        d = s.require()
        if s.solve.solving:
            raise InvalidArgumentError("cannot clear the strokes while a solve is running")
        n = len(d.pending_strokes)
        d.clear_strokes()
        s.message = f"{n} pending stroke(s) cleared"
        s.sync()
        s.emit("strokes")
        s.emit("message")

    def begin_solve(self, what: str, options: dict):
        """Enter the busy state; return the solve to run (see ``CrayonComponent.begin_solve``)."""
        job = self._state.solve.begin(self._state.require(), what, options)
        self._state.emit("busy")
        return job

    def end_solve(self, result):
        """Leave the busy state, commit ``result`` and show the lights; return ``result``."""
        s = self._state
        message, changed = s.solve.end(s.designer, result)
        s.sync()
        s.tell(message, "lights")
        if changed:
            raise SolveError(s.message)
        return result

    def run_solve(self, what: str, options: dict):
        """Run a solve (``what``: "solve" or "repeat") on this thread, from begin to end."""
        job = self.begin_solve(what, options)
        result = None
        try:
            result = job()
        finally:
            self.end_solve(result)
        return result

    def history(self, what: str):
        """Undo or redo (``what``) the last change and show the lights."""
        s = self._state
        d = s.require()
        if s.solve.solving:
            raise InvalidArgumentError(f"cannot {what} while a solve is running")
        possible = d.can_undo if what == "undo" else d.can_redo
        if not possible:
            s.tell(f"nothing to {what}", "message")
            return None
        out = getattr(d, what)()
        s.sync()
        s.tell(f"{what}: {len(d.lights)} light(s)", "lights")
        return out

    def change_lights(self, change) -> None:
        """Run ``change(designer)`` on the lights and show them."""
        s = self._state
        d = s.require()
        if s.solve.solving:
            raise InvalidArgumentError("cannot change the lights while a solve is running")
        change(d)
        s.sync()
        s.tell(f"{len(d.lights)} light(s) set", "lights")
