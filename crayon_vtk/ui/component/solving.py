"""A solve of ``plotter.crayon`` in progress: the busy state, its working copy of the session,
the strokes painted while it runs, and what its end commits and says."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ...errors import CrayonError, InvalidArgumentError
from ...model.strokes import stroke_from_screen
from ...session.working_copy import SolveTicket


@dataclass
class QueuedStroke:
    """A stroke drawn while a solve runs, kept for the next solve.

    Attributes
    ----------
    xy : (k, 2) float
        The polyline in display pixels, VTK y-up.
    camera : vtkCamera
        A copy of the view it was drawn through.
    window_size : (int, int)
    pen : {"bright", "dark"}
    radius_px : float
    stroke : crayon_vtk.model.strokes.Stroke
        Its vertices on the session's mesh (``.ids`` (h,) int), drawn as pending marks.
    """

    xy: np.ndarray
    camera: object
    window_size: tuple
    pen: str
    radius_px: float
    stroke: object


class SolveState:
    """The busy state of one solve at a time, on a working copy of the session.

    Attributes
    ----------
    solving : bool
        Between :meth:`begin` and :meth:`end`.
    queued : list of QueuedStroke
        Strokes drawn during the running solve, oldest first.
    last_queued : int
        Strokes painted during the last solve that became pending strokes when it ended.
    """

    def __init__(self):
        self.solving = False
        self.queued: list[QueuedStroke] = []
        self.last_queued = 0
        self._ticket: SolveTicket | None = None

    def begin(self, d, what: str, options: dict):
        """Enter the busy state on designer ``d``; return the solve to run (no arguments).

        ``what`` is ``"solve"`` or ``"repeat"``; bad ``options`` are refused here, before the
        busy state (not on the solve's thread).
        """
        if what not in ("solve", "repeat"):
            raise InvalidArgumentError(f"what must be 'solve' or 'repeat', got {what!r}")
        if self.solving:
            raise InvalidArgumentError("a solve is already running")
        d.solve_options(**{k: v for k, v in options.items() if k != "progress"})
        ticket = SolveTicket(d)
        runs = {"solve": ticket.work.solve, "repeat": ticket.work.repeat_last}
        self._ticket, self.queued = ticket, []
        self.solving = True
        return functools.partial(runs[what], **options)

    def queue(self, d, drag, plotter) -> QueuedStroke:
        """Keep ``drag`` (a finished :class:`Drag` through ``plotter``'s view) for the next
        solve, its vertices found on designer ``d``'s mesh (read only by the solve)."""
        from vtkmodules.vtkRenderingCore import vtkCamera

        camera = vtkCamera()
        camera.DeepCopy(plotter.camera)
        window = tuple(int(v) for v in plotter.window_size)
        xy = np.asarray(drag.xy, dtype=float)
        stroke = stroke_from_screen(
            d.prepared,
            xy,
            camera=camera,
            window_size=window,
            pen=drag.pen,
            radius_px=drag.radius_px,
        )
        queued = QueuedStroke(xy, camera, window, drag.pen, drag.radius_px, stroke)
        self.queued.append(queued)
        return queued

    def end(self, d, result) -> tuple[str, list[str]]:
        """Leave the busy state: commit ``result`` to designer ``d`` if it did not change, hand
        it the queued strokes, and return (the outcome's message, what changed meanwhile)."""
        ticket, self._ticket = self._ticket, None
        queued, self.queued = self.queued, []
        self.solving = False
        changed = ticket.changes(d) if ticket is not None else []
        if ticket is not None and changed:
            ticket.discard()
        elif ticket is not None and result is not None:
            ticket.commit()
        elif ticket is not None:
            ticket.keep_caches()
        stale = "the mesh" in changed or "the designer" in changed  # what queued ids point at
        self.last_queued = 0 if stale else self._hand_over(d, queued)
        return self._outcome(changed, result, len(queued)), changed

    def _outcome(self, changed: list[str], result, n_queued: int) -> str:
        """The status message of a solve's end."""
        if changed:
            message = (
                f"solve discarded: {', '.join(changed)} changed while it ran; "
                "the lights are as they were"
            )
        elif result is not None:
            message = self._describe(result)
        else:
            message = "no solve result: the lights are as they were"
        if n_queued > self.last_queued:
            message += f"; {n_queued - self.last_queued} stroke(s) painted during it dropped"
        if self.last_queued:
            message += (
                f"; {self.last_queued} stroke(s) painted during the solve pending for the next"
            )
        return message

    @staticmethod
    def _hand_over(d, queued) -> int:
        """Record the strokes queued during a solve as designer ``d``'s; returns how many."""
        kept = 0
        for q in queued:
            try:
                d.stroke(
                    q.xy,
                    camera=q.camera,
                    window_size=q.window_size,
                    pen=q.pen,
                    radius_px=q.radius_px,
                )
            except CrayonError:  # not on an unchanged mesh; the message counts any dropped
                continue
            kept += 1
        return kept

    @staticmethod
    def _describe(result) -> str:
        """One line on a :class:`SolveResult`: accepted or not, lights, added, removed, f."""

        def count(v):
            return v if isinstance(v, (int, np.integer)) else len(v)

        verdict = "solved" if getattr(result, "accepted", True) else "rejected"
        return (
            f"{verdict}: {len(result.lights)} light(s), +{count(result.added)} "
            f"-{count(result.removed)}, "
            f"f={result.objective:.4g}"
        )
