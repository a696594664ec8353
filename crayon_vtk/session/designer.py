"""LightDesigner: the design session users call. It holds the rig, its DOF switches and the
strokes; its parts hold the scene, shadows, history and solve runs, and its model and solve
calls are mixed in from their own modules; the numerics live in model/ and solve/."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyvista as pv

from ..errors import InvalidArgumentError
from ..exchange.light_file import load_fixed_lights, load_lights, save_lights
from ..model.material import Material
from ..model.mesh import Progress, checked_progress
from ..model.scene import ScenePart
from ..model.scene_lights import FixedLight, split_lights
from ..model.spotlight import SPOT_STYLES, Spotlight, default_spotlight
from ..model.strokes import Stroke
from ..solve.objective import DOF_KINDS
from .design_inputs import DesignInputs
from .design_lighting import coerce_lights
from .design_scene import DesignScene
from .design_shadows import DesignShadows
from .design_solving import DesignSolving
from .history import DesignHistory, DesignState
from .solve_runner import SolveRunner

if TYPE_CHECKING:
    from vtkmodules.vtkRenderingCore import vtkCamera

log = logging.getLogger(__name__)


def _delegate(part: str, name: str, doc: str) -> property:
    """A property that reads and sets attribute ``name`` of the part the designer holds in
    attribute ``part`` (where the attribute moved when the designer was split by job)."""
    return property(
        lambda self: getattr(getattr(self, part), name),
        lambda self, value: setattr(getattr(self, part), name, value),
        doc=doc,
    )


class LightDesigner(DesignInputs, DesignSolving):
    """Sketch-guided design of positional spotlights for a mesh or a whole scene.

    Parameters
    ----------
    mesh : pyvista.DataSet | str | pathlib.Path | pyvista.Plotter | list | pyvista.MultiBlock
        The model; it is triangulated, cleaned and oriented (see :class:`PreparedMesh`).
        A plotter or renderer is the user's scene: every visible surface actor, in world
        coordinates, with its own colours, scalars, material and normals, lit by the
        plotter's own lights (see :mod:`crayon_vtk.model.scene`); a list of meshes and/or actors
        or a MultiBlock (one part per block) is a scene without lights of its own.
        :attr:`mesh` then holds all parts, with the point array ``crayon_part``.
    lights : list of Spotlight or vtkLight, optional
        Starting lights. ``None`` gives the plotter's own lights for a plotter or renderer
        (its positional scene lights are designed; camera lights, the headlight and
        directional lights are kept, and a solve fixes them in the scene where the design
        camera put them), and otherwise the default lighting: one spotlight on the sphere
        of lights aimed at the centre, wide enough to light the whole model.
    material : Material | dict, optional
        Surface coefficients (ambient, diffuse, specular, specular_power).
    seed : int
        Seed of every random choice (sampling), so equal inputs give equal lights.
    backend : {"auto", "numpy", "gpu"}
        Objective evaluator used by :meth:`solve`.
    spots : {"soft", "hard"}, default: "soft"
        Style of the default light and of the lights solves add. Soft spots fade out before
        their cone edge (exponent tied to the cone), so no hard disc edge shows on the
        model; ``"hard"`` keeps the paper's exponent-1 spots and VTK's hard cut-off.
    shadows : bool, optional
        Whether the model includes VTK's shadow maps (``plotter.enable_shadows()``): each
        light's diffuse and specular terms times its shadow factor, recomputed as the solve
        moves the lights, and new lights placed with ray-cast visibility so that dark
        strokes can be met by shadowing. ``None`` (the default) follows the scene: on when
        the plotter it was made from renders shadows, else off (no maps, no rays: no cost).
    progress : callable (stage: str, fraction: float), optional
        Reports the mesh preparation (the stages of :class:`PreparedMesh`, ``"reading"`` at
        0.0 first and ``"done"`` at 1.0 last; for a scene, also when :meth:`refresh_scene`
        prepares it again). An exception it raises stops the preparation and propagates.

    Examples
    --------
    >>> import pyvista as pv
    >>> import crayon_vtk as cv
    >>> d = cv.LightDesigner(pv.Sphere())
    >>> len(d.lights)
    1
    >>> c = d.intensities()
    >>> c.shape == (d.mesh.n_points,)
    True
    """

    #: The attributes holding the session's parts; a solve's working copy copies each
    #: (:class:`~crayon_vtk.session.working_copy.SolveTicket`).
    _PARTS = ("_view", "_shadowing", "_record", "_runner")

    scene = _delegate("_view", "scene", "The user's scene (None for a single mesh).")
    appearance = _delegate("_view", "appearance", "The scene's per-vertex colours, or None.")
    fixed_lights = _delegate(
        "_view", "fixed_lights", "The lights the design keeps fixed (camera lights, ...)."
    )
    prepared = _delegate("_view", "prepared", "The :class:`PreparedMesh` of all parts.")
    frame = _delegate("_view", "frame", "The normalised coordinates of the numerics.")
    eye = _delegate("_view", "eye", "The eye (3,) of the specular term when no camera is known.")
    backend = _delegate("_runner", "backend", 'The objective evaluator: "auto", "numpy", "gpu".')
    shadow_tolerances = _delegate(
        "_shadowing", "tolerances", "How far a light moves before a solve bakes it again."
    )
    # private names that tests, benchmarks and demos read
    _history = _delegate("_record", "states", "The history's states, oldest first.")
    _backend_obj = _delegate("_runner", "backend_obj", "The objective backend, or None.")
    _backend_size = _delegate("_runner", "backend_size", "The size it was chosen for.")
    _shadow_maps = _delegate("_shadowing", "maps", "The shadow maps, or None until built.")

    def __init__(
        self,
        mesh,
        *,
        lights=None,
        material=None,
        seed: int = 0,
        backend: str = "auto",
        spots: str = "soft",
        shadows: bool | None = None,
        progress: Progress | None = None,
    ):
        progress = checked_progress(progress)
        self._runner = SolveRunner(backend)
        if spots not in SPOT_STYLES:
            raise InvalidArgumentError(f"spots must be one of {SPOT_STYLES}, got {spots!r}")
        self.spots = spots
        self._shadowing = DesignShadows(shadows)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise InvalidArgumentError(f"seed must be an integer, got {seed!r}")
        self.material = Material.coerce(material)
        self._view = DesignScene(mesh, self.material, progress)
        self.seed = int(seed)
        start = coerce_lights(lights)
        if lights is None and self._view.renderer is not None:
            start, self.fixed_lights = split_lights(self.scene.lights)
            lights = start if (start or any(f.on for f in self.fixed_lights)) else None
        self._lights = start if lights is not None else [self.default_light()]
        self._dofs = [{k: True for k in DOF_KINDS} for _ in self._lights]
        self.pending_strokes: list[Stroke] = []
        self._past_hits = np.zeros(0, int)  # vertices earlier inputs painted: their result is kept
        self._record = DesignHistory(
            DesignState(tuple(self._lights), tuple(dict(d) for d in self._dofs))
        )
        self.last_result = None

    def refresh_scene(self) -> bool:
        """Read the scene's actors again after the user changed them (colours, visibility).

        The lights and their history stay. When the surface lost or gained vertices (an
        actor shown or hidden), pending strokes and what earlier inputs painted refer to
        vertices that are gone, so they are dropped.

        Returns
        -------
        bool
            Whether the surface kept its vertices (same count, same coordinates).

        Raises
        ------
        InvalidArgumentError
            For a designer not made from a plotter or renderer.
        UnsupportedSceneError
            When the scene can no longer be modelled; the designer is then unchanged.
        """
        same = self._view.refresh(self.material)
        if not same:
            self.pending_strokes = []
            self._past_hits = np.zeros(0, int)
            self._record.forget_inputs()
            self._runner.backend_obj = None
        self._shadowing.maps = None
        return same

    @property
    def part_names(self) -> list[str]:
        """Name of each part (``mesh["crayon_part"]`` indexes this list)."""
        return self._view.part_names

    def camera(self) -> vtkCamera | None:
        """The camera the model is evaluated for.

        Returns
        -------
        vtkCamera or None
            A copy of the last stroke's camera, else the scene's active camera; None for a
            single mesh that has not been stroked through a camera.
        """
        return self._view.camera()

    def rendered_lights(self) -> list[FixedLight | Spotlight]:
        """What the plotter shows.

        Returns
        -------
        list of FixedLight and Spotlight
            The fixed lights, then the designed spotlights (what :meth:`add_to` puts in a
            plotter).
        """
        return self._view.rendered(self._lights)

    # -- state ---------------------------------------------------------------------------
    @property
    def mesh(self):
        """The prepared ``pv.PolyData``; every point id the designer takes refers to it."""
        return self.prepared.polydata

    @property
    def lights(self) -> list[Spotlight]:
        """The current spotlights (a copy of the list; spotlights are immutable)."""
        return list(self._lights)

    @lights.setter
    def lights(self, value):
        self._lights = coerce_lights(value)
        self._dofs = [{k: True for k in DOF_KINDS} for _ in self._lights]
        self._push_state(())

    def default_light(self) -> Spotlight:
        """The light a design starts with when it is given none.

        Returns
        -------
        Spotlight
            On the sphere of lights, aimed at the centre, wide enough to light the whole
            model, in the designer's ``spots`` style.
        """
        return default_spotlight(
            self.prepared.center, self.prepared.sphere_radius, spots=self.spots
        )

    # -- output --------------------------------------------------------------------------
    def add_to(self, plotter) -> pv.Actor | None:
        """Show the design in ``plotter``: the model and the lights.

        For a mesh: adds the prepared mesh with this material and replaces the plotter's
        own lights (pyvista's light kit) by the designed ones, so the picture shows exactly
        what :meth:`intensities` models. For a scene read from this plotter: only the
        lights change (the fixed lights, then the designed ones); the user's actors stay as
        they are. A scene shown in another plotter gets the user's actors added there (the
        same objects). With :attr:`shadows` on, the plotter's shadows are enabled.

        Parameters
        ----------
        plotter : pyvista.Plotter
            Where to show the design.

        Returns
        -------
        pyvista.Actor or None
            The mesh actor for a single mesh, else None.
        """
        if self.shadows:
            plotter.enable_shadows()
        return self._view.show(plotter, self.material, self._lights, owner=id(self))

    def prepared_part(self, part: ScenePart) -> pv.PolyData:
        """The prepared vertices of one scene part.

        Parameters
        ----------
        part : crayon_vtk.model.scene.ScenePart
            One of ``scene.parts``.

        Returns
        -------
        pyvista.PolyData
            The part's vertices of :attr:`mesh` and their triangles, with the prepared
            ``Normals`` (how a part that is a plain mesh is shown).
        """
        return self._view.prepared_part(part)

    def save(self, path) -> Path:
        """Write the lights and the material to a JSON file.

        :func:`~crayon_vtk.exchange.light_file.load_lights` and :meth:`load` read it; a
        scene's fixed lights go with them
        (:func:`crayon_vtk.exchange.light_file.load_fixed_lights`).

        Parameters
        ----------
        path : str or pathlib.Path
            The file to write (replaced atomically).

        Returns
        -------
        pathlib.Path
            The file written.
        """
        out = save_lights(path, self._lights, self.material, fixed_lights=self.fixed_lights)
        log.info("wrote %d light(s) to %s", len(self._lights), out)
        return out

    def load(self, path) -> None:
        """Take the rig :meth:`save` wrote: its spotlights, and the fixed lights it kept.

        The spotlights replace :attr:`lights` (undoable, as assigning :attr:`lights`). A file
        saved from a scene also holds the lights that scene kept (its light kit, fixed where
        the camera put them by a solve): they replace :attr:`fixed_lights`, so the rig looks
        as it did when it was saved. A file without them leaves the fixed lights as they are.
        The file is read and checked whole before anything changes.

        Parameters
        ----------
        path : str or pathlib.Path
            A file :meth:`save` (or :func:`~crayon_vtk.exchange.light_file.save_lights`) wrote.

        Raises
        ------
        LightFileError
            Missing, unreadable, oversized or malformed files (nothing changes).

        Examples
        --------
        >>> import os, tempfile
        >>> import pyvista as pv, crayon_vtk as cv
        >>> p = pv.Plotter(off_screen=True)
        >>> _ = p.add_mesh(pv.Sphere(), smooth_shading=True)
        >>> path = cv.LightDesigner(p).save(os.path.join(tempfile.mkdtemp(), "rig.json"))
        >>> d = cv.LightDesigner(pv.Sphere())  # a mesh of its own: no fixed lights
        >>> d.load(path)
        >>> len(d.fixed_lights), len(d.rendered_lights())
        (5, 5)
        >>> p.close()
        """
        lights, fixed = load_lights(path), load_fixed_lights(path)
        log.info("read %d light(s) and %d fixed light(s) from %s", len(lights), len(fixed), path)
        if fixed:
            self.fixed_lights = fixed
        self.lights = lights

    # -- history ---------------------------------------------------------------------------
    def _push_state(self, strokes) -> None:
        self._record.push(
            DesignState(
                tuple(self._lights),
                tuple(dict(d) for d in self._dofs),
                tuple(strokes),
                self._past_hits.copy(),
            )
        )

    def _restore(self, state: DesignState | None) -> bool:
        """Take the rig of ``state``; whether there was one."""
        if state is None:
            return False
        self._lights = list(state.lights)
        self._dofs = [dict(d) for d in state.dofs]
        self._past_hits = state.past_hits.copy()
        return True

    @property
    def can_undo(self) -> bool:
        """Whether :meth:`undo` has an earlier rig to go back to."""
        return self._record.can_undo

    @property
    def can_redo(self) -> bool:
        """Whether :meth:`redo` has an undone rig to re-apply."""
        return self._record.can_redo

    def undo(self) -> bool:
        """Go back to the lights before the last solve (or assignment of :attr:`lights`).

        Returns
        -------
        bool
            False when there is nothing to undo (nothing changes then).
        """
        return self._restore(self._record.undo())

    def redo(self) -> bool:
        """Re-apply a solve undone by :meth:`undo`.

        Returns
        -------
        bool
            False when there is nothing to redo (nothing changes then).
        """
        return self._restore(self._record.redo())

    def close(self) -> None:
        """Release the objective backend's resources (GL objects for the GPU pass)."""
        self._runner.close()
