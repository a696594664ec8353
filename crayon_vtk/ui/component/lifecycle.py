"""How a ``plotter.crayon`` session starts and ends: the designer made or taken, its mesh actor,
the VTK observers, and the plotter's own lights kept at the start and given back at the end."""

from __future__ import annotations

from ...errors import InvalidArgumentError
from ...model.render import restore_lights, scene_lights
from .mouse import MouseStrokes


class SessionLifecycle:
    """Start, end and close of a crayon component's session.

    Parameters
    ----------
    plotter : pyvista.BasePlotter
    state : ComponentState
        Whose designer this starts and ends.
    component : CrayonComponent
        What the mouse observers call.

    Attributes
    ----------
    actor : pyvista.Actor or None
        The mesh's actor (``None`` for the plotter's own scene).
    """

    def __init__(self, plotter, state, component):
        self._plotter = plotter
        self._state = state
        self._component = component
        self.actor = None
        self._mouse = None
        self._owns_designer = False
        self._user_lights: list | None = None  # the plotter's lights before enable()

    def enable(self, mesh, show_help: bool, show_status: bool, designer_options: dict):
        """Start a session on ``mesh`` (see ``CrayonComponent.enable``); return its designer."""
        from ...session.designer import LightDesigner

        s = self._state
        if s.solve.solving:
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
        s.designer, self._owns_designer = designer, owned
        self.actor = designer.add_to(self._plotter)  # None for the plotter's own scene
        s.display.start(show_help, show_status)
        if self._mouse is None and self._plotter.iren is not None:
            self._mouse = MouseStrokes(self._component, self._plotter.iren.interactor)
        s.message = f"{designer.mesh.n_points} vertices, {len(designer.lights)} light(s)"
        s.sync()
        s.emit("designer")
        return designer

    def disable(self, keep_lights: bool) -> None:
        """End the session; give the plotter its lights back unless ``keep_lights``."""
        s = self._state
        if s.solve.solving:
            raise InvalidArgumentError("cannot disable while a solve is running")
        if not keep_lights and self._user_lights is not None:
            restore_lights(self._plotter, self._user_lights)
        self._user_lights = None
        self._teardown_scene(keep_mesh=True)
        self._remove_mouse()
        s.display.remove_cursor()
        self._release_designer()
        s.pen.pen = None

    def close(self) -> None:
        """Drop everything when the plotter closes (no lights to give back)."""
        self._remove_mouse()
        self._state.clear_listeners()
        self._teardown_scene()
        self._release_designer()
        self.actor = None
        self._state.display.cursor = None
        self._user_lights = None  # the plotter is going: nothing to give the lights back to

    def _release_designer(self) -> None:
        """Drop the session; close its backend (GL objects) when this component made it."""
        s = self._state
        if s.designer is not None and self._owns_designer:
            s.designer.close()
        s.designer, self._owns_designer = None, False

    def _teardown_scene(self, keep_mesh: bool = False) -> None:
        self._state.pen.cancel()
        self._state.display.clear()
        if self.actor is not None and not keep_mesh:
            self._plotter.remove_actor(self.actor, render=False)
            self.actor = None

    def _remove_mouse(self) -> None:
        if self._mouse is not None:
            self._mouse.remove()
            self._mouse = None
