"""LightDesigner: the design session users call. It holds the rig, its DOF switches and the
strokes; its parts hold the scene, shadows, history and solve runs, and its model and solve
calls are mixed in from their own modules; the numerics live in model/ and solve/."""

from __future__ import annotations

import logging

import numpy as np

from ..errors import InvalidArgumentError
from ..exchange.light_file import load_fixed_lights, load_lights, save_lights
from ..model.material import Material
from ..model.scene_lights import split_lights
from ..model.spotlight import SPOT_STYLES, Spotlight, default_spotlight
from ..model.strokes import stroke_from_ids, stroke_from_screen
from ..solve.objective import DOF_KINDS
from ..solve.solver import SolveResult
from .design_lighting import DesignLighting, coerce_lights
from .design_scene import DesignScene
from .design_shadows import DesignShadows
from .design_solving import DesignSolving
from .history import DesignHistory, DesignState
from .solve_runner import SolveRunner

log = logging.getLogger(__name__)


def _delegate(part: str, name: str, doc: str) -> property:
    """A property that reads and sets attribute ``name`` of the part the designer holds in
    attribute ``part`` (where the attribute moved when the designer was split by job)."""
    return property(
        lambda self: getattr(getattr(self, part), name),
        lambda self, value: setattr(getattr(self, part), name, value),
        doc=doc,
    )


class LightDesigner(DesignLighting, DesignSolving):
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
    ):
        self._runner = SolveRunner(backend)
        if spots not in SPOT_STYLES:
            raise InvalidArgumentError(f"spots must be one of {SPOT_STYLES}, got {spots!r}")
        self.spots = spots
        self._shadowing = DesignShadows(shadows)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise InvalidArgumentError(f"seed must be an integer, got {seed!r}")
        self.material = Material.coerce(material)
        self._view = DesignScene(mesh, self.material)
        self.seed = int(seed)
        start = coerce_lights(lights)
        if lights is None and self._view.renderer is not None:
            start, self.fixed_lights = split_lights(self.scene.lights)
            lights = start if (start or self.fixed_lights) else None
        self._lights = start if lights is not None else [self.default_light()]
        self._dofs = [{k: True for k in DOF_KINDS} for _ in self._lights]
        self.pending_strokes: list = []
        self._past_hits = np.zeros(0, int)  # vertices earlier inputs painted: their result is kept
        self._record = DesignHistory(
            DesignState(tuple(self._lights), tuple(dict(d) for d in self._dofs))
        )
        self.last_result: SolveResult | None = None

    def refresh_scene(self) -> bool:
        """Read the scene's actors again after the user changed them (colours, visibility).

        The lights and their history stay. Returns whether the surface kept its vertices;
        when it did not (an actor shown or hidden), pending strokes and what earlier inputs
        painted refer to vertices that are gone, so they are dropped.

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

    def camera(self):
        """The camera the model is evaluated for: the last stroke's, else the scene's."""
        return self._view.camera()

    def rendered_lights(self) -> list:
        """What the plotter shows: the fixed lights, then the designed spotlights."""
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

    # -- degrees of freedom (paper 5.3) ---------------------------------------------------
    def dofs(self, light_index: int) -> dict:
        """Which DOFs of a light the solver may change: ``{"position": True, ...}``."""
        return dict(self._dofs[self._check_index(light_index)])

    def set_dofs(self, light_index: int, **enabled) -> None:
        """Enable or disable DOFs of one light, e.g. ``set_dofs(0, position=False)``."""
        i = self._check_index(light_index)
        unknown = set(enabled) - set(DOF_KINDS)
        if unknown:
            raise InvalidArgumentError(f"unknown DOFs {sorted(unknown)}; choose from {DOF_KINDS}")
        for k, v in enabled.items():
            if not isinstance(v, (bool, np.bool_)):
                raise InvalidArgumentError(f"DOF switch {k} must be True or False, got {v!r}")
            self._dofs[i][k] = bool(v)

    def _check_index(self, i) -> int:
        if (
            isinstance(i, bool)
            or not isinstance(i, (int, np.integer))
            or not 0 <= i < len(self._lights)
        ):
            raise InvalidArgumentError(
                f"light index must be in [0, {len(self._lights)}), got {i!r}"
            )
        return int(i)

    # -- strokes (paper 3) -----------------------------------------------------------------
    def paint(self, point_ids, pen: str = "bright", strength: float = 1.0) -> np.ndarray:
        """Mark prepared-mesh vertices to become brighter or darker; returns the ids.

        Examples
        --------
        >>> import pyvista as pv, crayon_vtk as cv
        >>> d = cv.LightDesigner(pv.Sphere())
        >>> d.paint([0, 1, 2], pen="dark").tolist()
        [0, 1, 2]
        """
        stroke = stroke_from_ids(point_ids, pen, strength, self.prepared.n_points)
        self.pending_strokes.append(stroke)
        return stroke.ids

    def stroke(
        self, xy, *, camera, window_size, pen: str = "bright", radius_px: float = 10.0
    ) -> np.ndarray:
        """Paint along a screen polyline (display pixels, VTK y-up) seen through ``camera``.

        Parameters
        ----------
        xy : (k, 2) float
            The polyline in display pixels, VTK's y-up convention (``y = h - 1 - y_qt``).
        camera : pv.Camera | vtkCamera | pv.Plotter
            The camera the stroke was drawn through (a plotter's active camera).
        window_size : (int, int)
            Width and height of the view in pixels.
        pen : {"bright", "dark"}, default: "bright"
        radius_px : float, default: 10.0
            Brush radius in pixels; vertices within it get weight ``1 - (d/r)^2``.

        Returns
        -------
        (h,) int
            The hit vertex ids.

        Raises
        ------
        InvalidStrokeError
            When the stroke misses the model entirely (partial misses are fine), or for a
            malformed polyline, window size or radius.

        Examples
        --------
        >>> import pyvista as pv, crayon_vtk as cv
        >>> d = cv.LightDesigner(pv.Sphere())
        >>> p = pv.Plotter(off_screen=True, window_size=(200, 200))
        >>> _ = d.add_to(p)
        >>> ids = d.stroke([[90, 100], [110, 100]], camera=p.camera, window_size=(200, 200))
        >>> len(ids) > 0
        True
        >>> p.close()
        """
        if hasattr(camera, "camera") and hasattr(camera.camera, "GetPosition"):
            camera = camera.camera
        stroke = stroke_from_screen(
            self.prepared, xy, camera=camera, window_size=window_size, pen=pen, radius_px=radius_px
        )
        self.pending_strokes.append(stroke)
        self._view.remember_camera(camera)
        return stroke.ids

    def clear_strokes(self) -> None:
        self.pending_strokes = []

    def default_light(self) -> Spotlight:
        return default_spotlight(
            self.prepared.center, self.prepared.sphere_radius, spots=self.spots
        )

    # -- output --------------------------------------------------------------------------
    def add_to(self, plotter):
        """Show the design in ``plotter``: the model and the lights.

        For a mesh: adds the prepared mesh with this material and replaces the plotter's
        own lights (pyvista's light kit) by the designed ones, so the picture shows exactly
        what :meth:`intensities` models; returns the mesh actor. For a scene read from this
        plotter: only the lights change (the fixed lights, then the designed ones); the
        user's actors stay as they are; returns None. A scene shown in another plotter
        gets the user's actors added there (the same objects).
        """
        if self.shadows:
            plotter.enable_shadows()
        return self._view.show(plotter, self.material, self._lights, owner=id(self))

    def prepared_part(self, part) -> object:
        """The prepared vertices of one scene part as ``pv.PolyData`` (for parts that are
        plain meshes: shown with their normals)."""
        return self._view.prepared_part(part)

    def save(self, path):
        """Write the lights (and material) to a JSON file that :func:`load_lights` reads;
        a scene's fixed lights go with them
        (:func:`crayon_vtk.exchange.light_file.load_fixed_lights`)."""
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
        return self._record.can_undo

    @property
    def can_redo(self) -> bool:
        return self._record.can_redo

    def undo(self) -> bool:
        """Go back to the lights before the last solve; returns False when there is none."""
        return self._restore(self._record.undo())

    def redo(self) -> bool:
        """Re-apply a solve undone by :meth:`undo`; returns False when there is none."""
        return self._restore(self._record.redo())

    def close(self) -> None:
        """Release the objective backend's resources (GL objects for the GPU pass)."""
        self._runner.close()
