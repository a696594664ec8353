"""``plotter.crayon``: paint strokes on a pyvista plotter and solve for its lights.

A thin interaction layer over :class:`~crayon_vtk.LightDesigner`. Importing this module
registers the component on every pyvista plotter (``pyvista.Plotter``,
``pyvistaqt.QtInteractor``, ``BackgroundPlotter``); the ``pyvista.plotter_components`` entry
point makes pyvista import it on the first access of ``plotter.crayon``, so scripts need no
explicit import.

While a pen is active a plain left-mouse drag is a stroke: it is drawn on the surface as it
goes (orange for the bright pen, blue for the dark pen) and handed to
:meth:`LightDesigner.stroke` on release. With no pen the mouse moves the camera as usual.
While a solve runs (:meth:`CrayonComponent.begin_solve`, e.g. on the Qt viewer's worker) a
stroke is queued and becomes a pending stroke when the solve ends; the solve works on a copy
of the session and commits on the plotter's thread only if the session did not change.

Key bindings (chosen not to clash with pyvista's and VTK's own: ``r`` reset camera,
``s``/``w`` surface/wireframe, ``b`` pick, ``+``/``-`` line width, ``q``/``e`` close,
``v`` isometric view, ``f`` fly to, ``p`` pick, ``c``/``C`` picking):

=========  ===========================================
``l``      bright (orange) pen: lighten
``d``      dark (blue) pen: darken
``n``      no pen: the mouse rotates the camera
``Return`` solve: derive lights from the pending strokes
``u``      undo
``y``      redo
``a``      repeat the last input (again)
``]``      larger brush
``[``      smaller brush
``h``      show / hide the help text
=========  ===========================================
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pyvista as pv

from ..errors import CrayonError, InvalidArgumentError, SolveError
from ..model.camera import display_to_rays
from ..model.raycast import first_hits
from ..model.render import restore_lights, scene_lights, set_scene_lights
from ..model.strokes import PENS, stroke_from_screen
from ..session.working_copy import SolveTicket
from .overlays import MARK_OFFSET, BrushCursor, LightGlyphs, StrokeMarks

if TYPE_CHECKING:  # the designer (and scipy under it) loads on the first enable()
    from ..session.designer import LightDesigner

#: Brush radius limits in pixels.
MIN_RADIUS_PX, MAX_RADIUS_PX = 1.0, 200.0
#: Observer priority: above the interactor style (0) and pyvista's own observers.
PRIORITY = 10.0

#: keysym -> (method name, description). Shown by :attr:`CrayonComponent.help_text`.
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


def _help_text() -> str:
    lines = [f"[{_KEY_LABELS.get(k, k)}] {desc}" for k, (_, desc) in KEYS.items()]
    return "\n".join(["crayon: drag with a pen to paint"] + lines)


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


@dataclass
class _Drag:
    pen: str
    radius_px: float
    xy: list = field(default_factory=list)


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


@pv.register_plotter_component("crayon")
class CrayonComponent:
    """Crayon lighting on a pyvista plotter: ``plotter.crayon``.

    Built by pyvista on the first access of ``plotter.crayon``; call :meth:`enable` to start a
    session on a mesh.

    Parameters
    ----------
    plotter : pyvista.BasePlotter
        The plotter (``pv.Plotter``, ``pyvistaqt.QtInteractor``, ...).

    Examples
    --------
    >>> import numpy as np
    >>> import pyvista as pv
    >>> p = pv.Plotter(off_screen=True, window_size=(300, 300))
    >>> d = p.crayon.enable(pv.Sphere(theta_resolution=40, phi_resolution=40))
    >>> len(p.crayon.light_glyphs) == len(d.lights)
    True
    >>> p.crayon.set_pen("bright", radius_px=12)
    >>> ids = p.crayon.replay_stroke([(130, 150), (170, 150)])
    >>> len(ids) > 0, len(d.pending_strokes)
    (True, 1)
    >>> p.close()
    """

    def __init__(self, plotter):
        self._plotter = plotter
        self.designer: LightDesigner | None = None
        self.actor = None
        self.pen: str | None = None
        self.radius_px: float = 10.0
        self.help_visible = True
        self.message = ""
        self.solving = False
        #: Strokes painted during the last solve that became pending strokes when it ended.
        self.last_queued = 0
        self._ticket: SolveTicket | None = None
        self._queued: list[QueuedStroke] = []
        self._drag: _Drag | None = None
        self._listeners: list = []
        self._glyphs = LightGlyphs(plotter)
        self._marks = StrokeMarks(plotter)
        self._cursor = None
        self._mouse = None
        self._help_actor = None
        self._status_actor = None
        self._show_status = True
        self._owns_designer = False
        self._key_overrides: dict = {}
        self._user_lights: list | None = None  # the plotter's lights before enable()

    # -- session ---------------------------------------------------------------------
    def enable(
        self, mesh=None, *, show_help: bool = True, show_status: bool = True, **designer_options
    ) -> LightDesigner:
        """Start a design session on ``mesh``, or on the plotter's own scene.

        Parameters
        ----------
        mesh : pyvista.DataSet | str | pathlib.Path | LightDesigner, optional
            The model (or a ready designer, whose state is kept). ``None``: design for the
            plotter's visible surface actors as they are, with their colours, under the
            plotter's own lights; only the lights change (see :class:`LightDesigner`).
        show_help : bool
            Show the key bindings in the upper-left corner (``h`` toggles).
        show_status : bool
            Show pen, brush and last solve in the lower-left corner.
        **designer_options
            Passed to :class:`LightDesigner` (``lights``, ``material``, ``seed``, ``backend``).

        Returns
        -------
        LightDesigner
            The session; also :attr:`designer`.

        Raises
        ------
        CrayonError
            If the mesh cannot be used; a running session is then left as it was.
        """
        from ..session.designer import LightDesigner

        if self.solving:
            raise InvalidArgumentError("cannot start a session while a solve is running")
        if isinstance(mesh, LightDesigner):
            if designer_options:
                raise InvalidArgumentError("designer options cannot be given with a LightDesigner")
            designer, owned = mesh, False
        else:
            source = self._plotter if mesh is None else mesh
            designer, owned = LightDesigner(source, **designer_options), True
        self._teardown_scene()
        self._release_designer()
        if self._user_lights is None:  # a second enable() keeps the lights of the first
            self._user_lights = scene_lights(self._plotter)
        self.designer, self._owns_designer = designer, owned
        self.actor = designer.add_to(self._plotter)  # None for the plotter's own scene
        if self._cursor is None:
            self._cursor = BrushCursor(self._plotter)
        if self._mouse is None and self._plotter.iren is not None:
            self._mouse = MouseStrokes(self, self._plotter.iren.interactor)
        self.help_visible = bool(show_help)
        self._show_status = bool(show_status)
        self._help_actor = self._plotter.add_text(
            _help_text(),
            position="upper_left",
            font_size=7,
            name="crayon-help",
            render=False,
        )
        self._help_actor.SetVisibility(self.help_visible)
        self.message = f"{designer.mesh.n_points} vertices, {len(designer.lights)} light(s)"
        self._sync()
        self._emit("designer")
        return designer

    def set_shadows(self, on: bool) -> None:
        """Turn VTK's shadows on or off in the plotter and in the design's model."""
        d = self._require()
        if self.solving:
            raise InvalidArgumentError("cannot change shadows while a solve is running")
        d.shadows = bool(on)
        if on:
            self._plotter.enable_shadows()
        else:
            self._plotter.disable_shadows()
        self.message = "shadows on" if on else "shadows off"
        self._update_status()
        self._render()
        self._emit("lights")

    def refresh_scene(self) -> None:
        """Read the plotter's actors again after their colours or visibility changed
        (:meth:`LightDesigner.refresh_scene`); the lights stay.

        Raises
        ------
        InvalidArgumentError
            While a solve runs: it was set up on the mesh as it is.
        """
        d = self._require()
        if self.solving:
            raise InvalidArgumentError("cannot change the scene's parts while a solve is running")
        if not d.refresh_scene():
            self._marks.clear()
        self.message = f"{d.mesh.n_points} vertices in {len(d.part_names)} part(s)"
        self._sync()
        self._render()
        self._emit("designer")

    def disable(self, *, keep_lights: bool = False) -> None:
        """End the session: remove observers, marks, glyphs and texts (the mesh stays).

        Parameters
        ----------
        keep_lights : bool, default: False
            By default the plotter gets back the lights it had before :meth:`enable` (the
            same ``pv.Light`` objects: positions, intensities, types), as pyvista's own
            ``disable_*`` methods undo their ``enable_*``: turning the plugin off leaves the
            scene as it found it. ``True`` keeps the designed rig lighting the scene.
        """
        if self.solving:
            raise InvalidArgumentError("cannot disable while a solve is running")
        if not keep_lights and self._user_lights is not None:
            restore_lights(self._plotter, self._user_lights)
        self._user_lights = None
        self._teardown_scene(keep_mesh=True)
        if self._mouse is not None:
            self._mouse.remove()
            self._mouse = None
        if self._cursor is not None:
            self._cursor.remove()
            self._cursor = None
        self._release_designer()
        self.pen = None

    def _release_designer(self) -> None:
        """Drop the session; close its backend (GL objects) when this component made it."""
        if self.designer is not None and self._owns_designer:
            self.designer.close()
        self.designer, self._owns_designer = None, False

    def _teardown_scene(self, keep_mesh: bool = False) -> None:
        self._drag = None
        self._marks.clear()
        self._glyphs.clear()
        for name in ("crayon-help", "crayon-status"):
            self._plotter.remove_actor(name, render=False)
        self._help_actor = self._status_actor = None
        if self.actor is not None and not keep_mesh:
            self._plotter.remove_actor(self.actor, render=False)
            self.actor = None

    def _require(self) -> LightDesigner:
        if self.designer is None:
            raise InvalidArgumentError("no crayon session: call plotter.crayon.enable(mesh) first")
        return self.designer

    # -- listeners -------------------------------------------------------------------
    def add_listener(self, callback) -> None:
        """Call ``callback(event: str)`` after every change.

        Events: ``"designer"`` (new session), ``"pen"`` (pen or brush), ``"strokes"``
        (pending strokes changed), ``"busy"`` (a solve began: :attr:`solving`), ``"lights"``
        (lights changed, or a solve ended), ``"message"``.
        """
        self._listeners.append(callback)

    def remove_listener(self, callback) -> None:
        if callback in self._listeners:
            self._listeners.remove(callback)

    def _emit(self, event: str) -> None:
        for callback in list(self._listeners):
            callback(event)

    def report(self, message: str) -> None:
        """Show ``message`` in the status text and tell the listeners (``"message"``)."""
        self.message = str(message)
        self._update_status()
        self._render()
        self._emit("message")

    # -- pen -------------------------------------------------------------------------
    def set_pen(self, pen: str | None, radius_px: float | None = None) -> None:
        """Choose the pen: ``"bright"`` (orange), ``"dark"`` (blue) or ``None`` (rotate).

        Parameters
        ----------
        pen : {"bright", "dark", None}
        radius_px : float, optional
            Brush radius in pixels; unchanged if omitted.
        """
        if pen is not None and pen not in PENS:
            raise InvalidArgumentError(f"pen must be 'bright', 'dark' or None, got {pen!r}")
        if radius_px is not None:
            self.set_radius(radius_px, notify=False)
        self.pen = pen
        self._drag = None
        self._marks.clear_trail()
        if pen is None and self._cursor is not None:
            self._cursor.hide()
        self._update_status()
        self._render()
        self._emit("pen")

    def set_radius(self, radius_px: float, notify: bool = True) -> None:
        """Set the brush radius in pixels (clipped to [1, 200])."""
        if isinstance(radius_px, bool) or not isinstance(
            radius_px, (int, float, np.integer, np.floating)
        ):
            raise InvalidArgumentError(f"radius_px must be a number, got {radius_px!r}")
        if not np.isfinite(radius_px) or radius_px <= 0:
            raise InvalidArgumentError(f"radius_px must be finite and > 0, got {radius_px}")
        self.radius_px = float(np.clip(radius_px, MIN_RADIUS_PX, MAX_RADIUS_PX))
        if notify:
            self._update_status()
            self._render()
            self._emit("pen")

    # -- strokes (mouse handlers and replay_stroke share these) ------------------------
    @property
    def drawing(self) -> bool:
        """Whether a stroke is being drawn (between press and release)."""
        return self._drag is not None

    def begin_stroke(self, xy, pen: str | None = None, radius_px: float | None = None) -> None:
        """Start a stroke at display pixel ``xy`` (VTK y-up) with ``pen`` (default: active)."""
        self._require()
        pen = self.pen if pen is None else pen
        if pen not in PENS:
            raise InvalidArgumentError(
                f"no pen to stroke with: set_pen('bright' | 'dark') first, got {pen!r}"
            )
        self._drag = _Drag(pen, self.radius_px if radius_px is None else float(radius_px))
        self._marks.start_trail(pen)
        self.extend_stroke(xy)

    def extend_stroke(self, xy) -> None:
        """Add display pixel ``xy`` to the stroke being drawn and draw it on the surface."""
        if self._drag is None:
            return
        xy = (float(xy[0]), float(xy[1]))
        if self._drag.xy and self._drag.xy[-1] == xy:
            return
        self._drag.xy.append(xy)
        self._marks.extend_trail(self._surface_point(xy))
        if self._cursor is not None:
            self._cursor.show(xy, self._drag.radius_px, self._drag.pen)
        self._render()

    def finish_stroke(self) -> np.ndarray:
        """Hand the drawn polyline to :meth:`LightDesigner.stroke`; return the hit point ids.

        While a solve runs the stroke is queued instead (:attr:`queued_strokes`, drawn with
        the pending marks) and becomes a pending stroke of the session when the solve ends.

        Raises
        ------
        InvalidStrokeError
            If the stroke misses the model entirely (nothing is recorded then).
        """
        drag, self._drag = self._drag, None
        self._marks.clear_trail()
        if drag is None or not drag.xy:
            return np.empty(0, dtype=np.int64)
        d = self._require()
        if self.solving:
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
            self._sync()
        self.message = f"{drag.pen} stroke: {len(ids)} vertices; {len(d.pending_strokes)} pending"
        self._update_status()
        self._render()
        self._emit("strokes")
        return ids

    def _queue_stroke(self, d, drag: _Drag) -> np.ndarray:
        """Keep a stroke drawn during a solve for the next one (the session is the solve's)."""
        from vtkmodules.vtkRenderingCore import vtkCamera

        camera = vtkCamera()
        camera.DeepCopy(self._plotter.camera)
        window = tuple(int(v) for v in self._plotter.window_size)
        xy = np.asarray(drag.xy, dtype=float)
        try:  # the session's mesh is read only by the solve: the same vertices as later
            stroke = stroke_from_screen(
                d.prepared,
                xy,
                camera=camera,
                window_size=window,
                pen=drag.pen,
                radius_px=drag.radius_px,
            )
        finally:
            self._sync()
        self._queued.append(QueuedStroke(xy, camera, window, drag.pen, drag.radius_px, stroke))
        self._sync()
        self.message = (
            f"{drag.pen} stroke queued: {len(stroke.ids)} vertices; it waits for the next "
            f"solve ({len(self._queued)} queued)"
        )
        self._update_status()
        self._render()
        self._emit("strokes")
        return stroke.ids

    @property
    def queued_strokes(self) -> list:
        """Strokes drawn during the running solve (:class:`QueuedStroke`), oldest first."""
        return list(self._queued)

    def replay_stroke(
        self, xy, pen: str | None = None, radius_px: float | None = None
    ) -> np.ndarray:
        """Replay a drag along the polyline ``xy`` (k, 2) display pixels, VTK y-up.

        Runs exactly the press / move / release path of a mouse drag.

        Parameters
        ----------
        xy : (k, 2) float
        pen : {"bright", "dark"}, optional
            Pen of this stroke (default: the active pen; the active pen is not changed).
        radius_px : float, optional
            Brush radius of this stroke (default: :attr:`radius_px`).

        Returns
        -------
        (h,) int
            Prepared-mesh ids of the vertices the stroke hit.
        """
        xy = np.asarray(xy, dtype=float)
        if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) == 0:
            raise InvalidArgumentError(f"xy must have shape (k, 2) with k >= 1, got {xy.shape}")
        self.begin_stroke(xy[0], pen=pen, radius_px=radius_px)
        for point in xy[1:]:
            self.extend_stroke(point)
        return self.finish_stroke()

    def hover(self, xy) -> None:
        """Move the brush cursor to display pixel ``xy`` (mouse moves with a pen, no button)."""
        if self._cursor is not None and self.pen is not None:
            self._cursor.show(xy, self.radius_px, self.pen)
            self._render()

    def clear_strokes(self) -> None:
        """Forget the pending strokes."""
        d = self._require()
        if self.solving:
            raise InvalidArgumentError("cannot clear the strokes while a solve is running")
        n = len(d.pending_strokes)
        d.clear_strokes()
        self.message = f"{n} pending stroke(s) cleared"
        self._sync()
        self._emit("strokes")
        self._emit("message")

    def _surface_point(self, xy):
        """The first surface point under display pixel ``xy`` (lifted off it), or ``None``."""
        pm = self.designer.prepared
        near, far = display_to_rays(
            np.asarray([xy]), self._plotter.camera, tuple(self._plotter.window_size)
        )
        cells, points = first_hits(pm.locator, near, far)
        if cells[0] < 0:
            return None
        return points[0] + MARK_OFFSET * pm.diagonal * pm.face_normals[cells[0]]

    # -- solve and history -----------------------------------------------------------
    def solve(self, **options):
        """Solve for lights from the pending strokes and show them.

        Parameters
        ----------
        **options
            Passed to :meth:`LightDesigner.solve` (``method``, ``progress``, ...). The solve
            runs on this thread; ``progress(stage, fraction)`` is called between optimiser
            iterations, and an exception it raises (e.g.
            :class:`~crayon_vtk.errors.SolveCancelled`) ends the
            solve with the lights, history and strokes as they were.

        Returns
        -------
        SolveResult
        """
        return self._run_solve("solve", options)

    def repeat_last(self, **options):
        """Apply the last input again (:meth:`LightDesigner.repeat_last`) and show the lights."""
        return self._run_solve("repeat", options)

    def begin_solve(self, what: str = "solve", **options):
        """Enter the busy state and return the solve to run, as a callable of no arguments.

        For a solve on another thread (the Qt viewer): the callable runs only the numerics,
        on a working copy of the session
        (:class:`~crayon_vtk.session.working_copy.SolveTicket`), and never touches the
        plotter or the session. Hand its result to :meth:`end_solve` on the plotter's thread
        (``None`` if it raised), which commits it. In between, :attr:`solving` is True:
        undo, redo, light, shadow, part and session changes are refused, and strokes are
        queued for the next solve (:attr:`queued_strokes`).

        Parameters
        ----------
        what : {"solve", "repeat"}
            :meth:`LightDesigner.solve` or :meth:`LightDesigner.repeat_last`.
        **options
            Passed to it.
        """
        d = self._require()
        if what not in ("solve", "repeat"):
            raise InvalidArgumentError(f"what must be 'solve' or 'repeat', got {what!r}")
        if self.solving:
            raise InvalidArgumentError("a solve is already running")
        # bad options are refused here, before the busy state (not on the solve's thread)
        d.solve_options(**{k: v for k, v in options.items() if k != "progress"})
        ticket = SolveTicket(d)
        runs = {"solve": ticket.work.solve, "repeat": ticket.work.repeat_last}
        self._ticket, self._queued = ticket, []
        self.solving = True
        self._emit("busy")
        return functools.partial(runs[what], **options)

    def end_solve(self, result=None):
        """Leave the busy state of :meth:`begin_solve`, commit the result and show the lights.

        ``result`` is the solve's :class:`SolveResult`, or ``None`` when it raised: the
        session then keeps its lights, history and strokes exactly (the solve ran on a
        copy). Strokes queued during the solve become pending strokes.

        Raises
        ------
        SolveError
            When the session changed while the solve ran (e.g. its mesh, by a script that
            called :meth:`LightDesigner.refresh_scene`): the result is discarded, the
            session's lights are shown as they are, and the queued strokes are dropped
            if the mesh changed.
        """
        ticket, self._ticket = self._ticket, None
        queued, self._queued = self._queued, []
        self.solving = False
        changed = ticket.changes(self.designer) if ticket is not None else []
        if changed:
            ticket.discard()
        elif ticket is not None and result is not None:
            ticket.commit()
        elif ticket is not None:
            ticket.keep_caches()
        stale = "the mesh" in changed or "the designer" in changed  # what queued ids point at
        self.last_queued = 0 if stale else self._hand_over(queued)
        self._sync()
        if changed:
            self.message = (
                f"solve discarded: {', '.join(changed)} changed while it ran; "
                "the lights are as they were"
            )
        elif result is not None:
            self.message = self._describe(result)
        else:
            self.message = "no solve result: the lights are as they were"
        if len(queued) > self.last_queued:
            self.message += (
                f"; {len(queued) - self.last_queued} stroke(s) painted during it dropped"
            )
        if self.last_queued:
            self.message += (
                f"; {self.last_queued} stroke(s) painted during the solve pending for the next"
            )
        self._update_status()
        self._render()
        self._emit("lights")
        if changed:
            raise SolveError(self.message)
        return result

    def _hand_over(self, queued) -> int:
        """Record the strokes queued during a solve as the session's; returns how many."""
        d = self.designer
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

    def _run_solve(self, what: str, options: dict):
        job = self.begin_solve(what, **options)
        result = None
        try:
            result = job()
        finally:
            self.end_solve(result)
        return result

    def undo(self):
        """Undo the last change of the designer and show its lights."""
        return self._history("undo")

    def redo(self):
        """Redo the last undone change and show its lights."""
        return self._history("redo")

    def _history(self, what: str):
        d = self._require()
        if self.solving:
            raise InvalidArgumentError(f"cannot {what} while a solve is running")
        possible = d.can_undo if what == "undo" else d.can_redo
        if not possible:
            self.report(f"nothing to {what}")
            return None
        out = getattr(d, what)()
        self._sync()
        self.message = f"{what}: {len(d.lights)} light(s)"
        self._update_status()
        self._render()
        self._emit("lights")
        return out

    def set_lights(self, lights) -> None:
        """Replace the designer's lights and show them (undoable)."""
        self._change_lights(lambda d: setattr(d, "lights", lights))

    def load_lights(self, path) -> None:
        """Take a rig file's spotlights and kept scene lights (:meth:`LightDesigner.load`)
        and show them (the spotlights undoable)."""
        self._change_lights(lambda d: d.load(path))

    def _change_lights(self, change) -> None:
        d = self._require()
        if self.solving:
            raise InvalidArgumentError("cannot change the lights while a solve is running")
        change(d)
        self._sync()
        self.message = f"{len(d.lights)} light(s) set"
        self._update_status()
        self._render()
        self._emit("lights")

    @staticmethod
    def _describe(result) -> str:
        def count(v):
            return v if isinstance(v, (int, np.integer)) else len(v)

        verdict = "solved" if getattr(result, "accepted", True) else "rejected"
        return (
            f"{verdict}: {len(result.lights)} light(s), +{count(result.added)} "
            f"-{count(result.removed)}, "
            f"f={result.objective:.4g}"
        )

    # -- display ---------------------------------------------------------------------
    @property
    def light_glyphs(self) -> list:
        """The arrow actors, one per light, in the order of :attr:`LightDesigner.lights`."""
        return list(self._glyphs.actors)

    @property
    def mark_actors(self) -> dict:
        """Actors of the pending strokes' marks, by pen."""
        return dict(self._marks.pending_actors)

    @property
    def help_text(self) -> str:
        """The key bindings as shown on screen."""
        return _help_text()

    def show_lights(self, visible: bool = True) -> None:
        """Show or hide the light glyphs."""
        self._glyphs.set_visible(visible)
        self._render()

    def highlight_light(self, index: int | None) -> None:
        """Draw light ``index``'s glyph in red (``None``: no highlight)."""
        self._glyphs.highlight(index)
        self._render()

    def toggle_help(self) -> None:
        self.help_visible = not self.help_visible
        if self._help_actor is not None:
            self._help_actor.SetVisibility(self.help_visible)
        self._render()

    def _sync(self) -> None:
        """Make the scene show the designer's state: lights, glyphs, pending marks."""
        d = self.designer
        if d is None:
            return
        set_scene_lights(self._plotter, d.rendered_lights())
        self._glyphs.update(d.lights, d.prepared.diagonal)
        pm = d.prepared
        strokes = list(d.pending_strokes) + [q.stroke for q in self._queued]
        self._marks.show_pending(strokes, pm.points, pm.normals, MARK_OFFSET * pm.diagonal)
        self._update_status()

    def _update_status(self) -> None:
        if not self._show_status or self.designer is None:
            return
        pen = {"bright": "bright (orange)", "dark": "dark (blue)", None: "none (rotate)"}[self.pen]
        text = f"pen: {pen}   brush: {self.radius_px:g} px\n{self.message}"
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

    def _render(self) -> None:
        if self._plotter.render_window is not None:
            self._plotter.render()

    # -- keys ------------------------------------------------------------------------
    def bind_key(self, key: str, callback) -> None:
        """Let one of the :data:`KEYS` call ``callback()`` instead of its default action.

        The Qt viewer binds Enter and ``a`` to its own solve, which shows progress.
        """
        if key not in KEYS:
            raise InvalidArgumentError(f"key must be one of {sorted(KEYS)}, got {key!r}")
        if not callable(callback):
            raise InvalidArgumentError("callback must be callable")
        self._key_overrides[key] = callback

    def key_action(self, key: str):
        """The callable key ``key`` (a VTK keysym of :data:`KEYS`) runs."""
        return self._key_overrides.get(key) or getattr(self, KEYS[key][0])

    def press_key(self, key: str) -> None:
        """Run the action of key ``key`` as a key press in the view would (scripts, tests)."""
        if key not in KEYS:
            raise InvalidArgumentError(f"key must be one of {sorted(KEYS)}, got {key!r}")
        self.key_action(key)()

    def _key_bright(self):
        self.set_pen("bright")

    def _key_dark(self):
        self.set_pen("dark")

    def _key_no_pen(self):
        self.set_pen(None)

    def _key_solve(self):
        self.solve()

    def _key_undo(self):
        self.undo()

    def _key_redo(self):
        self.redo()

    def _key_repeat(self):
        self.repeat_last()

    def _key_grow(self):
        self.set_radius(self.radius_px + max(1.0, round(self.radius_px * 0.25)))

    def _key_shrink(self):
        self.set_radius(max(MIN_RADIUS_PX, self.radius_px - max(1.0, round(self.radius_px * 0.2))))

    def _key_help(self):
        self.toggle_help()

    # -- pyvista lifecycle -----------------------------------------------------------
    def __plotter_close__(self) -> None:
        """Release the observers and drop the session when the plotter closes."""
        if self._mouse is not None:
            self._mouse.remove()
            self._mouse = None
        self._listeners = []
        self._key_overrides = {}
        self._teardown_scene()
        self._release_designer()
        self.actor = None
        self._cursor = None
        self._user_lights = None  # the plotter is going: nothing to give the lights back to
