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

from typing import TYPE_CHECKING

import numpy as np
import pyvista as pv

from ..errors import InvalidArgumentError
from .component.edits import SessionEdits
from .component.keys import KEYS, KeyBindings, help_text
from .component.lifecycle import SessionLifecycle
from .component.mouse import PRIORITY, MouseStrokes
from .component.pen import MAX_RADIUS_PX, MIN_RADIUS_PX
from .component.solving import QueuedStroke
from .component.state import ComponentState
from .overlays import MARK_OFFSET

if TYPE_CHECKING:  # the designer (and scipy under it) loads on the first enable()
    from ..session.designer import LightDesigner

#: Names kept here for the callers of this module (the web page, tests, scripts).
__all__ = [
    "KEYS",
    "MARK_OFFSET",
    "MAX_RADIUS_PX",
    "MIN_RADIUS_PX",
    "PRIORITY",
    "CrayonComponent",
    "MouseStrokes",
    "QueuedStroke",
]


@pv.register_plotter_component("crayon")
class CrayonComponent:
    """Crayon lighting on a pyvista plotter: ``plotter.crayon``.

    Built by pyvista on the first access of ``plotter.crayon``; call :meth:`enable` to start a
    session on a mesh. A facade: the session's start and end
    (:class:`~crayon_vtk.ui.component.lifecycle.SessionLifecycle`), its changes
    (:class:`~crayon_vtk.ui.component.edits.SessionEdits`), the pen, display and running solve
    they share (:class:`~crayon_vtk.ui.component.state.ComponentState`) and the keys
    (:class:`~crayon_vtk.ui.component.keys.KeyBindings`) are the objects it holds.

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
        self._state = ComponentState(plotter)
        self._life = SessionLifecycle(plotter, self._state, self)
        self._edits = SessionEdits(plotter, self._state)
        self._keys = KeyBindings(self)

    # -- state held by the parts ---------------------------------------------------
    @property
    def designer(self) -> LightDesigner | None:
        """The session's :class:`LightDesigner` (``None`` without a session)."""
        return self._state.designer

    @property
    def actor(self):
        """The mesh's actor (``None`` for the plotter's own scene, or without a session)."""
        return self._life.actor

    @property
    def message(self) -> str:
        """The last line of the status text."""
        return self._state.message

    @property
    def pen(self) -> str | None:
        """The active pen: ``"bright"``, ``"dark"`` or ``None`` (the mouse rotates)."""
        return self._state.pen.pen

    @property
    def radius_px(self) -> float:
        """The brush radius in pixels."""
        return self._state.pen.radius_px

    @property
    def solving(self) -> bool:
        """Whether a solve runs (between :meth:`begin_solve` and :meth:`end_solve`)."""
        return self._state.solve.solving

    @property
    def last_queued(self) -> int:
        """Strokes painted during the last solve that became pending strokes when it ended."""
        return self._state.solve.last_queued

    @property
    def help_visible(self) -> bool:
        """Whether the key bindings show in the upper-left corner."""
        return self._state.display.help_visible

    @property
    def _marks(self):
        """The stroke marks (:class:`~crayon_vtk.ui.overlays.StrokeMarks`; tests read it)."""
        return self._state.display.marks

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
        return self._life.enable(mesh, show_help, show_status, designer_options)

    def set_shadows(self, on: bool) -> None:
        """Turn VTK's shadows on or off in the plotter and in the design's model."""
        self._edits.set_shadows(on)

    def refresh_scene(self) -> None:
        """Read the plotter's actors again after their colours or visibility changed
        (:meth:`LightDesigner.refresh_scene`); the lights stay.

        Raises
        ------
        InvalidArgumentError
            While a solve runs: it was set up on the mesh as it is.
        """
        self._edits.refresh_scene()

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
        self._life.disable(keep_lights)

    # -- listeners -------------------------------------------------------------------
    def add_listener(self, callback) -> None:
        """Call ``callback(event: str)`` after every change.

        Events: ``"designer"`` (new session), ``"pen"`` (pen or brush), ``"strokes"``
        (pending strokes changed), ``"busy"`` (a solve began: :attr:`solving`), ``"lights"``
        (lights changed, or a solve ended), ``"message"``.
        """
        self._state.add_listener(callback)

    def remove_listener(self, callback) -> None:
        """Stop calling ``callback`` (no error if it was not added)."""
        self._state.remove_listener(callback)

    def report(self, message: str) -> None:
        """Show ``message`` in the status text and tell the listeners (``"message"``)."""
        self._state.tell(str(message), "message")

    # -- pen and strokes (the mouse observers and replay_stroke share these) ------------
    def set_pen(self, pen: str | None, radius_px: float | None = None) -> None:
        """Choose the pen: ``"bright"`` (orange), ``"dark"`` (blue) or ``None`` (rotate).

        Parameters
        ----------
        pen : {"bright", "dark", None}
        radius_px : float, optional
            Brush radius in pixels; unchanged if omitted.
        """
        self._state.pen.choose(pen, radius_px)
        self._state.notify("pen")

    def set_radius(self, radius_px: float, notify: bool = True) -> None:
        """Set the brush radius in pixels (clipped to [1, 200])."""
        self._state.pen.set_radius(radius_px)
        if notify:
            self._state.notify("pen")

    @property
    def drawing(self) -> bool:
        """Whether a stroke is being drawn (between press and release)."""
        return self._state.pen.drag is not None

    def begin_stroke(self, xy, pen: str | None = None, radius_px: float | None = None) -> None:
        """Start a stroke at display pixel ``xy`` (VTK y-up) with ``pen`` (default: active)."""
        self._state.pen.begin(xy, pen, radius_px)

    def extend_stroke(self, xy) -> None:
        """Add display pixel ``xy`` to the stroke being drawn and draw it on the surface."""
        self._state.pen.extend(xy)

    def finish_stroke(self) -> np.ndarray:
        """Hand the drawn polyline to :meth:`LightDesigner.stroke`; return the hit point ids.

        While a solve runs the stroke is queued instead (:attr:`queued_strokes`, drawn with
        the pending marks) and becomes a pending stroke of the session when the solve ends.

        Raises
        ------
        InvalidStrokeError
            If the stroke misses the model entirely (nothing is recorded then).
        """
        return self._edits.finish_stroke()

    @property
    def queued_strokes(self) -> list:
        """Strokes drawn during the running solve (:class:`QueuedStroke`), oldest first."""
        return list(self._state.solve.queued)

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
        self._state.pen.hover(xy)

    def clear_strokes(self) -> None:
        """Forget the pending strokes."""
        self._edits.clear_strokes()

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
        return self._edits.run_solve("solve", options)

    def repeat_last(self, **options):
        """Apply the last input again (:meth:`LightDesigner.repeat_last`) and show the lights."""
        return self._edits.run_solve("repeat", options)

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
        return self._edits.begin_solve(what, options)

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
        return self._edits.end_solve(result)

    def undo(self):
        """Undo the last change of the designer and show its lights."""
        return self._edits.history("undo")

    def redo(self):
        """Redo the last undone change and show its lights."""
        return self._edits.history("redo")

    def set_lights(self, lights) -> None:
        """Replace the designer's lights and show them (undoable)."""
        self._edits.change_lights(lambda d: setattr(d, "lights", lights))

    def load_lights(self, path) -> None:
        """Take a rig file's spotlights and kept scene lights (:meth:`LightDesigner.load`)
        and show them (the spotlights undoable)."""
        self._edits.change_lights(lambda d: d.load(path))

    # -- display ---------------------------------------------------------------------
    @property
    def light_glyphs(self) -> list:
        """The arrow actors, one per light, in the order of :attr:`LightDesigner.lights`."""
        return list(self._state.display.glyphs.actors)

    @property
    def mark_actors(self) -> dict:
        """Actors of the pending strokes' marks, by pen."""
        return dict(self._state.display.marks.pending_actors)

    @property
    def help_text(self) -> str:
        """The key bindings as shown on screen."""
        return help_text()

    def show_lights(self, visible: bool = True) -> None:
        """Show or hide the light glyphs."""
        self._state.display.glyphs.set_visible(visible)
        self._state.render()

    def highlight_light(self, index: int | None) -> None:
        """Draw light ``index``'s glyph in red (``None``: no highlight)."""
        self._state.display.glyphs.highlight(index)
        self._state.render()

    def toggle_help(self) -> None:
        """Show the key bindings if hidden, hide them if shown."""
        self._state.display.toggle_help()

    # -- keys ------------------------------------------------------------------------
    def bind_key(self, key: str, callback) -> None:
        """Let one of the :data:`KEYS` call ``callback()`` instead of its default action.

        The Qt viewer binds Enter and ``a`` to its own solve, which shows progress.
        """
        self._keys.bind(key, callback)

    def key_action(self, key: str):
        """The callable key ``key`` (a VTK keysym of :data:`KEYS`) runs."""
        return self._keys.action(key)

    def press_key(self, key: str) -> None:
        """Run the action of key ``key`` as a key press in the view would (scripts, tests)."""
        self._keys.press(key)

    # -- pyvista lifecycle -----------------------------------------------------------
    def __plotter_close__(self) -> None:
        """Release the observers and drop the session when the plotter closes."""
        self._keys.clear()
        self._life.close()
