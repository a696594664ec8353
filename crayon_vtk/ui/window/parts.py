"""The parts of a scene in the viewer: one actor per part in its own colour, the Parts dock that
shows them, and the commands that recolour or hide a part (the design follows).
"""

from __future__ import annotations

from ...errors import CrayonError

#: Colours of the parts of a scene, in order (bone, then distinct muted hues).
PART_COLORS = ("ivory", "lightsteelblue", "tan", "palegreen", "lightpink", "khaki")


class SceneParts:
    """A window's scene parts: their actors in the plotter and their rows in the Parts dock.

    Parameters
    ----------
    plotter : pyvistaqt.QtInteractor
        The 3-D view; ``plotter.crayon`` designs for the visible parts.
    panel : PartsPanel
        The Parts dock's content.
    solves : SolveController
        Its busy lock: parts do not change while a solve runs.
    errors : ErrorReport
        Shows why a part could not change.

    Attributes
    ----------
    actors : list of pyvista.Actor
        One actor per part, in the scene's order (empty for a single mesh).
    usable : bool
        Whether the Parts dock has parts to change (a scene of parts is shown).
    """

    def __init__(self, plotter, panel, solves, errors):
        self._plotter = plotter
        self._crayon = plotter.crayon
        self._panel = panel
        self._solves = solves
        self._errors = errors
        self.actors: list = []
        self.usable = False

    def enable(self, sources, designer_options: dict) -> None:
        """Add each part in its own colour and design for them all (one scene).

        ``sources`` are several meshes or a MultiBlock (a ``.vtm`` file); the designer is
        made with ``designer_options``. On a :class:`CrayonError` the parts shown before
        stay.
        """
        from ...model.scene import read_parts

        parts = read_parts(sources)
        old = list(self.actors)
        actors = [
            self._plotter.add_mesh(
                data,
                color=PART_COLORS[i % len(PART_COLORS)],
                smooth_shading=True,
                name=f"part {i}: {name}",
                reset_camera=False,
            )
            for i, (name, data) in enumerate(parts)
        ]
        try:
            for actor in old:
                actor.SetVisibility(False)
            self._plotter.reset_camera()
            self._crayon.enable(show_status=False, **designer_options)
        except CrayonError:
            for actor in actors:
                self._plotter.remove_actor(actor, render=False)
            for actor in old:
                actor.SetVisibility(True)
            raise
        for actor in old:
            self._plotter.remove_actor(actor, render=False)
        self.actors = actors

    def drop(self) -> None:
        """Remove the parts' actors (a single mesh replaces the scene)."""
        for actor in self.actors:
            self._plotter.remove_actor(actor, render=False)
        self.actors = []

    def show(self) -> None:
        """The Parts dock shows the parts (one row for a single mesh, disabled)."""
        d = self._crayon.designer
        self.usable = d.scene is not None and bool(self.actors)
        if not self.usable:
            self._panel.show_parts([d.part_names[0]], [(1.0, 1.0, 1.0)], [True])
        else:
            names = [name for name, _ in self._named()]
            colors = [a.prop.color.float_rgb for a in self.actors]
            visible = [bool(a.GetVisibility()) for a in self.actors]
            self._panel.show_parts(names, colors, visible)
        self._panel.setEnabled(self.usable and not self._solves.busy)

    def _named(self):
        """(name in the renderer, actor) of each part."""
        names = {id(a): k for k, a in self._plotter.renderer.actors.items()}
        return [(names.get(id(a), "part"), a) for a in self.actors]

    def set_color(self, index: int, rgb) -> bool:
        """Give part ``index`` the colour ``rgb``; the design reads it (lights stay).

        Refused while a solve runs (its model has the colours as they were); returns
        whether it took effect.
        """
        if self._solves.refuse_while_busy("Part colour"):
            return False
        actor = self.actors[index]
        old = actor.prop.color
        actor.prop.color = rgb
        try:
            self._crayon.refresh_scene()
        except CrayonError:
            actor.prop.color = old
            raise
        finally:
            self.show()
        return True

    def set_visible(self, index: int, visible: bool) -> bool:
        """Show or hide part ``index``; the design then covers the visible parts only.

        Returns whether it took effect (hiding the last visible part does not, nor
        anything while a solve runs: it was set up on the visible parts as they were).
        """
        if self._solves.refuse_while_busy("Parts"):
            self.show()  # the check box back to the part's visibility
            return False
        actor = self.actors[index]
        actor.SetVisibility(bool(visible))
        try:
            self._crayon.refresh_scene()
        except CrayonError as exc:
            actor.SetVisibility(not visible)
            self._errors.show_error("Parts", str(exc))
            self.show()
            return False
        self.show()
        return True
