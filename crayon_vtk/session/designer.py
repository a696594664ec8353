"""LightDesigner: the design session. It orchestrates the pipeline and keeps the history;
the numerics live in their own modules (mesh, shading, strokes, target, solver)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import InvalidArgumentError, InvalidLightError, SolveError
from ..exchange.light_file import load_fixed_lights, load_lights, save_lights
from ..model.appearance import Appearance
from ..model.material import Material
from ..model.mesh import PreparedMesh
from ..model.render import mesh_actor, set_scene_lights
from ..model.scene import OVERLAY_PREFIX, has_shadow_pass, is_scene_source, read_scene
from ..model.scene_lights import split_lights
from ..model.shading import Effects, Frame, LightArrays, shade, shade_rgb
from ..model.spotlight import SPOT_STYLES, Spotlight, default_spotlight
from ..model.strokes import stroke_from_ids, stroke_from_screen
from ..solve.objective import DOF_KINDS
from ..solve.problem import build_problem
from ..solve.solver import SolveOptions, SolveResult, staged_solve

BACKENDS = ("auto", "numpy", "gpu")


@dataclass(frozen=True)
class DesignState:
    """One point of the undo history: the rig, its per-light DOF switches, the input that
    produced it (for repeat_last) and the vertices all inputs so far painted (kept in V_other
    so their results are retained; undo forgets an undone input's)."""

    lights: tuple
    dofs: tuple
    input: tuple = ()
    past_hits: np.ndarray = field(default_factory=lambda: np.zeros(0, int), compare=False)


def coerce_lights(lights) -> list[Spotlight]:
    """Spotlights from a list of :class:`Spotlight` and/or ``vtkLight``/``pv.Light``."""
    if lights is None:
        return []
    if isinstance(lights, Spotlight) or hasattr(lights, "GetPositional"):
        lights = [lights]
    try:
        items = list(lights)
    except TypeError:
        raise InvalidLightError(
            f"lights must be a list of Spotlight or vtkLight, got {type(lights).__name__}"
        ) from None
    out = []
    for item in items:
        if isinstance(item, Spotlight):
            out.append(item)
        elif hasattr(item, "GetPositional"):
            out.append(Spotlight.from_vtk(item))
        else:
            raise InvalidLightError(
                f"lights must be Spotlight or vtkLight objects, got {type(item).__name__}"
            )
    return out


def eye_of(camera) -> np.ndarray:
    """Eye position (3,) of a ``pv.Camera``/``vtkCamera``, or a plotter's active camera."""
    if hasattr(camera, "camera") and hasattr(camera.camera, "GetPosition"):
        camera = camera.camera
    if not hasattr(camera, "GetPosition"):
        raise InvalidArgumentError(
            f"camera must be a pv.Camera or vtkCamera, got {type(camera).__name__}"
        )
    eye = np.asarray(camera.GetPosition(), dtype=float)
    if not np.all(np.isfinite(eye)):
        raise InvalidArgumentError("camera position is not finite")
    return eye


class LightDesigner:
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
        if backend not in BACKENDS:
            raise InvalidArgumentError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if spots not in SPOT_STYLES:
            raise InvalidArgumentError(f"spots must be one of {SPOT_STYLES}, got {spots!r}")
        self.spots = spots
        if shadows not in (None, True, False):
            raise InvalidArgumentError(f"shadows must be None, True or False, got {shadows!r}")
        self._shadows = shadows
        self._shadow_maps = None
        #: How far a light moves (in diagonals, degrees) before a solve bakes its shadow map
        #: again (:class:`~crayon_vtk.model.shadow_map.ShadowTerm`): benchmarks/results/shadows.md
        self.shadow_tolerances = dict(position_tolerance=0.02, angle_tolerance_deg=2.0)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise InvalidArgumentError(f"seed must be an integer, got {seed!r}")
        self.material = Material.coerce(material)
        #: The user's scene (None for a single mesh), its per-vertex colours and the lights
        #: the design keeps fixed (camera lights, the headlight, directional lights).
        self.scene = None
        self.appearance: Appearance | None = None
        self.fixed_lights: list = []
        self._stroke_camera = None
        if is_scene_source(mesh) and not isinstance(mesh, PreparedMesh):
            self._read_scene(mesh)
        else:
            self.prepared = mesh if isinstance(mesh, PreparedMesh) else PreparedMesh(mesh)
        self.seed = int(seed)
        self.backend = backend
        self.frame = Frame(self.prepared.center.copy(), self.prepared.diagonal)
        start = coerce_lights(lights)
        if lights is None and self.scene is not None and self.scene.renderer is not None:
            start, self.fixed_lights = split_lights(self.scene.lights)
            lights = start if (start or self.fixed_lights) else None
        self._lights = start if lights is not None else [self.default_light()]
        # A default eye for the specular term: pyvista's isometric view direction.
        self.eye = self.prepared.center + self.prepared.diagonal * 1.5 * np.ones(3) / np.sqrt(3.0)
        self._dofs = [{k: True for k in DOF_KINDS} for _ in self._lights]
        self.pending_strokes: list = []
        self._past_hits = np.zeros(0, int)  # vertices earlier inputs painted: their result is kept
        self._history = [DesignState(tuple(self._lights), tuple(dict(d) for d in self._dofs))]
        self._cursor = 0
        self._backend_obj = None
        self._backend_size = 0
        self.last_result: SolveResult | None = None

    def _read_scene(self, source) -> None:
        self.scene = read_scene(source, material=self.material)
        parts = self.scene.parts
        self.prepared = PreparedMesh.from_parts([p.surface for p in parts])
        pm = self.prepared
        self.appearance = Appearance.concatenate(
            part.appearance.take(pm.input_point_ids[pm.part == k]) for k, part in enumerate(parts)
        )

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
        if self.scene is None or self.scene.renderer is None:
            raise InvalidArgumentError("only a designer made from a plotter reads its scene again")
        old_points = self.prepared.points
        scene, prepared, appearance = self.scene, self.prepared, self.appearance
        try:
            self._read_scene(self.scene.renderer)
        except Exception:
            self.scene, self.prepared, self.appearance = scene, prepared, appearance
            raise
        same = self.prepared.points.shape == old_points.shape and np.array_equal(
            self.prepared.points, old_points
        )
        if not same:
            self.frame = Frame(self.prepared.center.copy(), self.prepared.diagonal)
            self.pending_strokes = []
            self._past_hits = np.zeros(0, int)
            self._history = [
                replace(s, input=(), past_hits=np.zeros(0, int)) for s in self._history
            ]
            self._backend_obj = None
        self._shadow_maps = None
        return same

    @property
    def part_names(self) -> list[str]:
        """Name of each part (``mesh["crayon_part"]`` indexes this list)."""
        return [p.name for p in self.scene.parts] if self.scene is not None else ["mesh"]

    def camera(self):
        """The camera the model is evaluated for: the last stroke's, else the scene's."""
        if self._stroke_camera is not None:
            return self._stroke_camera
        if self.scene is not None and self.scene.renderer is not None:
            return self.scene.renderer.GetActiveCamera()
        return None

    def _eye_for(self, camera) -> np.ndarray:
        if camera is not None:
            return eye_of(camera)
        scene_camera = self.camera() if self._stroke_camera is None else None
        return eye_of(scene_camera) if scene_camera is not None else self.eye

    def _surface(self, camera=None, shadow=None):
        """The Material, or the Appearance with the fixed lights' light for ``camera``
        (``shadow``: their (n, k) shadow factors, from :meth:`_shadows_of`)."""
        if self.appearance is None and not self.fixed_lights:
            return self.material
        surface = self.appearance
        if surface is None:
            surface = Appearance.uniform(self.material, self.prepared.n_points)
        if not self.fixed_lights:
            return surface
        camera = self._view_camera(camera)
        world = [f.in_world(camera).as_spotlight(self.frame.scale) for f in self.fixed_lights]
        eye = self._eye_for(camera)
        unlit = surface.with_emission(np.zeros((surface.n, 3)))
        pm = self.prepared
        rgb = shade_rgb(
            self.frame.to_local(pm.points),
            pm.normals,
            LightArrays.from_spotlights(world, self.frame),
            unlit,
            eye=self.frame.to_local(eye),
            effects=Effects.for_scene(world, surface),
            shadow=shadow,
        )
        return surface.with_emission(rgb - unlit.ambient)

    def rendered_lights(self) -> list:
        """What the plotter shows: the fixed lights, then the designed spotlights."""
        return list(self.fixed_lights) + list(self._lights)

    @property
    def shadows(self) -> bool:
        """Whether the model includes VTK's shadows (see the ``shadows`` parameter)."""
        if self._shadows is not None:
            return self._shadows
        renderer = self.scene.renderer if self.scene is not None else None
        return renderer is not None and has_shadow_pass(renderer)

    @shadows.setter
    def shadows(self, value) -> None:
        if value not in (None, True, False):
            raise InvalidArgumentError(f"shadows must be None, True or False, got {value!r}")
        self._shadows = value

    def shadow_maps(self):
        """The :class:`~crayon_vtk.model.shadow_map.ShadowMaps` of this surface (built once; for a
        plotter's scene, fitted to its props as VTK's baker is)."""
        if self._shadow_maps is None:
            from ..model.shadow_map import ShadowMaps, prop_bounds

            renderer = self.scene.renderer if self.scene is not None else None
            if renderer is None:
                self._shadow_maps = ShadowMaps(self.mesh)
            else:  # the baker clears empty texels with the renderer's background
                self._shadow_maps = ShadowMaps(
                    self.mesh,
                    bounds=prop_bounds(renderer),
                    background=renderer.GetBackground()[0],
                )
        return self._shadow_maps

    def _placed_fixed(self, camera):
        """The fixed lights as world ``vtkLight``s for ``camera`` (what the baker sees)."""
        camera = self._view_camera(camera)
        return [f.in_world(camera).to_vtk() for f in self.fixed_lights]

    def _view_camera(self, camera):
        """``camera`` (a plotter's, a pv.Camera, a vtkCamera) or :meth:`camera` if None."""
        camera = self.camera() if camera is None else camera
        if hasattr(camera, "camera") and hasattr(camera.camera, "GetPosition"):
            camera = camera.camera
        return camera

    def _shadows_of(self, rig, camera):
        """Shadow factors (n, k) of the fixed lights and (n, m) of ``rig``, or (None, None)
        when the model has no shadows. One scene: every light's map is fitted to the box
        that all the lights' actors enlarge, as VTK's baker fits it."""
        if not self.shadows:
            return None, None
        fixed = self._placed_fixed(camera)
        lights = fixed + list(rig)
        if not lights:
            return None, None
        factors = self.shadow_maps().factors(lights, self.prepared.points)
        k = len(fixed)
        return (factors[:, :k] if k else None), (factors[:, k:] if rig else None)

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
        self.eye = np.asarray(camera.GetPosition(), dtype=float)
        if self.fixed_lights or self.scene is not None:
            from vtkmodules.vtkRenderingCore import vtkCamera

            snapshot = vtkCamera()
            snapshot.DeepCopy(camera)
            self._stroke_camera = snapshot
        return stroke.ids

    def clear_strokes(self) -> None:
        self.pending_strokes = []

    def default_light(self) -> Spotlight:
        return default_spotlight(
            self.prepared.center, self.prepared.sphere_radius, spots=self.spots
        )

    def effects(self, lights=None) -> Effects:
        """The lighting terms the scene calls for (see :class:`Effects`)."""
        surface = self.material if self.appearance is None else self.appearance
        rig = self._lights if lights is None else coerce_lights(lights)
        effects = Effects.for_scene(rig, surface)
        return replace(effects, shadows=True) if self.shadows and rig else effects

    # -- model ---------------------------------------------------------------------------
    def intensities(self, lights=None, camera=None) -> np.ndarray:
        """Model intensity of every vertex, unclamped.

        Parameters
        ----------
        lights : list of Spotlight or vtkLight, optional
            Defaults to :attr:`lights`.
        camera : pv.Camera | vtkCamera, optional
            Its position is the eye of the specular term (default :attr:`eye`).

        Returns
        -------
        (n_points,) float
            The luminance (Rec. 709) of :meth:`colors` before VTK's clamp; on a white
            surface under white lights, the grey level.
        """
        return self._model(lights, camera, rgb=False)

    def colors(self, lights=None, camera=None) -> np.ndarray:
        """Modelled RGB of every vertex, as VTK renders the scene (clamped to [0, 1]).

        Parameters
        ----------
        lights : list of Spotlight or vtkLight, optional
            The designed lights (defaults to :attr:`lights`); the fixed lights are added.
        camera : pv.Camera | vtkCamera, optional
            The eye of the specular term and the camera that camera lights follow
            (default: the last stroke's camera, else the scene's active camera).

        Returns
        -------
        (n_points, 3) float

        Examples
        --------
        >>> import pyvista as pv, crayon_vtk as cv
        >>> p = pv.Plotter(off_screen=True)
        >>> _ = p.add_mesh(pv.Sphere(), color="tan", smooth_shading=True)
        >>> d = cv.LightDesigner(p)
        >>> rgb = d.colors()
        >>> rgb.shape == (d.mesh.n_points, 3), bool(rgb[:, 0].mean() > rgb[:, 2].mean())
        (True, True)
        >>> p.close()
        """
        return np.clip(self._model(lights, camera, rgb=True), 0.0, 1.0)

    def _model_inputs(self, rig, camera):
        """The surface (fixed lights included) and the rig's shadow factors for ``camera``:
        one bake of every light."""
        fixed_shadow, rig_shadow = self._shadows_of(rig, camera)
        return self._surface(camera, fixed_shadow), rig_shadow

    def _model(self, lights, camera, *, rgb: bool, inputs=None) -> np.ndarray:
        rig = self._lights if lights is None else coerce_lights(lights)
        pm = self.prepared
        surface, rig_shadow = self._model_inputs(rig, camera) if inputs is None else inputs
        if rgb and isinstance(surface, Material):
            surface = Appearance.uniform(surface, pm.n_points)
        model = shade_rgb if rgb else shade
        return model(
            self.frame.to_local(pm.points),
            pm.normals,
            LightArrays.from_spotlights(rig, self.frame),
            surface,
            eye=self.frame.to_local(self._eye_for(camera)),
            effects=self.effects(rig),
            shadow=rig_shadow,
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
        if self.scene is None:
            actor = mesh_actor(self.mesh, self.material)
            # the overlay prefix: a scene read from this plotter leaves the design's own mesh out
            plotter.add_actor(actor, reset_camera=True, name=f"{OVERLAY_PREFIX}mesh-{id(self)}")
            set_scene_lights(plotter, self._lights)
            return actor
        renderer = getattr(plotter, "renderer", plotter)
        if renderer is not self.scene.renderer:
            for part in self.scene.parts:
                actor = part.actor
                if actor is None:
                    actor = mesh_actor(self.prepared_part(part), self.material)
                plotter.add_actor(actor, reset_camera=False)
        set_scene_lights(plotter, self.rendered_lights())
        return None

    def prepared_part(self, part) -> object:
        """The prepared vertices of one scene part as ``pv.PolyData`` (for parts that are
        plain meshes: shown with their normals)."""
        index = self.scene.parts.index(part)
        return self.mesh.extract_points(
            np.flatnonzero(self.prepared.part == index), adjacent_cells=False
        ).extract_surface(algorithm="dataset_surface")

    def save(self, path):
        """Write the lights (and material) to a JSON file that :func:`load_lights` reads;
        a scene's fixed lights go with them
        (:func:`crayon_vtk.exchange.light_file.load_fixed_lights`)."""
        return save_lights(path, self._lights, self.material, fixed_lights=self.fixed_lights)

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
        if fixed:
            self.fixed_lights = fixed
        self.lights = lights

    # -- solve (paper 4) ------------------------------------------------------------------
    def solve(self, progress=None, **options) -> SolveResult:
        """Turn the pending strokes into lights.

        Transactional: if the solve raises, or ends with a degenerate rig (non-finite values,
        no improvement of f), :attr:`lights`, the history and the pending strokes are left
        exactly as they were and :attr:`SolveResult.warnings` (or the error) says why.
        With ``max_lights`` below the current number of lights the merge is a hard limit:
        its best rig is kept even when f rises, and the rise is in the warnings.

        Parameters
        ----------
        progress : callable (stage: str, fraction: float), optional
        **options
            Fields of :class:`SolveOptions` (``method="fast" | "paper"``, ``threshold``, ...).

        Raises
        ------
        InvalidOptionError
            An unknown option or a bad value (named), before anything changes.
        SolveError
            Nothing to solve, or no valid rig (see :func:`crayon_vtk.solve.solver.staged_solve`).

        Examples
        --------
        >>> import pyvista as pv, crayon_vtk as cv
        >>> d = cv.LightDesigner(pv.Sphere(theta_resolution=30, phi_resolution=30))
        >>> _ = d.paint(range(0, 60), pen="bright")
        >>> res = d.solve()
        >>> res.accepted and len(d.lights) >= 1
        True
        """
        opts = self.solve_options(**options)
        if not self.pending_strokes:
            raise SolveError("nothing to solve: paint or stroke first")
        strokes = list(self.pending_strokes)
        snapshot = (
            list(self._lights),
            [dict(d) for d in self._dofs],
            list(self._history),
            self._cursor,
        )
        try:
            # The solve's arrays are small: BLAS threads only add wake-up latency (measured
            # on 2 cores: 0.87 s -> 0.25 s per pelvis solve with one thread).
            with threadpool_limits(limits=1, user_api="blas"):
                result = self._solve(strokes, opts, progress)
        except Exception:
            self._lights, self._dofs, self._history, self._cursor = snapshot
            raise
        self.last_result = result
        return result

    def solve_options(self, **options) -> SolveOptions:
        """The :class:`SolveOptions` a :meth:`solve` with ``options`` runs with (the
        designer's ``spots`` unless given); changes nothing.

        Raises
        ------
        InvalidOptionError
            An unknown name or a bad value, named
            (:func:`~crayon_vtk.solve.solver.validate_options`).
        """
        return SolveOptions.from_options({"spots": self.spots, **options})

    def _solve(self, strokes, opts: SolveOptions, progress) -> SolveResult:
        t0 = time.perf_counter()
        # New lights are spotlights: the cone test is simulated as soon as one may be added.
        effects = self.effects()
        if opts.max_new_lights > 0 and not effects.cone:
            effects = replace(effects, cone=True)
        inputs = self._model_inputs(self._lights, None)  # the maps are baked once here
        surface = inputs[0]
        problem = build_problem(
            self.prepared,
            self.frame,
            strokes=strokes,
            current=self._model(None, None, rgb=False, inputs=inputs),
            material=surface,
            eye=self._eye_for(None),
            effects=effects,
            options=opts,
            rng=np.random.default_rng(self.seed),
            past_hits=self._past_hits,
        )
        if effects.shadows:  # VTK's shadow factors at the problem's vertices, per light
            from ..model.shadow_map import ShadowTerm

            ids = np.concatenate([problem.hit_ids, problem.other_ids])
            problem.backend_problem.shadows = ShadowTerm(
                self.shadow_maps(),
                self.prepared.points[ids],
                self.frame,
                scene_lights=self._placed_fixed(None),
                **self.shadow_tolerances,
            )
        backend = self._backend(problem.backend_problem.n)
        backend.set_problem(problem.backend_problem)
        evals0 = backend.evaluations
        out = staged_solve(
            self._lights,
            self._dofs,
            frame=self.frame,
            backend=backend,
            problem=problem,
            options=opts,
            progress=progress,
        )
        warnings = problem.warnings + out.warnings
        finite = all(
            np.all(np.isfinite(np.r_[s.position, s.focal_point, s.intensity, s.cone_angle]))
            for s in out.lights
        )
        accepted = True
        if not finite or not np.isfinite(out.f):
            accepted = False
            warnings.append("rejected: the solve produced non-finite values; lights unchanged")
        elif not out.f < out.history[0] - 1e-12 and not self._over_limit(opts):
            # a rig already within max_lights is judged like any solve; one above it must
            # shrink (the hard limit), so its best merge is kept with the rise in warnings
            accepted = False
            warnings.append("rejected: f did not decrease; lights unchanged")
        result = SolveResult(
            lights=out.lights if accepted else list(self._lights),
            objective=out.f,
            history=out.history,
            seconds=0.0,
            stages=out.stages,
            added=out.added,
            removed=out.removed,
            effects=effects,
            backend=backend.name,
            warnings=warnings,
            success=out.success and accepted,
            compliance=out.compliance,
            evaluations=backend.evaluations - evals0,
            method=opts.method,
            accepted=accepted,
        )
        if accepted:
            if any(f.kind != "scene" for f in self.fixed_lights):
                # designed for this camera: camera lights stay where it put them
                camera = self.camera()
                self.fixed_lights = [f.in_world(camera) for f in self.fixed_lights]
            self._lights = list(out.lights)
            self._dofs = [dict(d) for d in out.dofs]
            self._past_hits = np.union1d(self._past_hits, problem.field.hit_ids)
            self._push_state(tuple(strokes))
            self.pending_strokes = []
        result.seconds = time.perf_counter() - t0
        return result

    def _over_limit(self, opts: SolveOptions) -> bool:
        """Whether the current rig has more lights than ``opts.max_lights`` allows."""
        return opts.max_lights is not None and len(self._lights) > opts.max_lights

    def _backend(self, n_vertices: int):
        # "auto" decides again when the problem outgrows the numpy choice made for a smaller one
        grown = (
            self.backend == "auto"
            and self._backend_obj is not None
            and self._backend_obj.name == "numpy"
            and n_vertices > self._backend_size
        )
        if self._backend_obj is None or grown:
            self._backend_size = n_vertices
            if self.backend == "numpy":
                from ..solve.backends.numpy_backend import NumpyBackend

                self._backend_obj = NumpyBackend()
            else:
                from ..solve.backends import make_backend

                self._backend_obj = make_backend(self.backend, n_vertices)
        return self._backend_obj

    # -- history ---------------------------------------------------------------------------
    def _push_state(self, strokes) -> None:
        if not hasattr(self, "_history"):
            return
        del self._history[self._cursor + 1 :]
        self._history.append(
            DesignState(
                tuple(self._lights),
                tuple(dict(d) for d in self._dofs),
                tuple(strokes),
                self._past_hits.copy(),
            )
        )
        self._cursor = len(self._history) - 1

    def _restore(self, state: DesignState) -> None:
        self._lights = list(state.lights)
        self._dofs = [dict(d) for d in state.dofs]
        self._past_hits = state.past_hits.copy()

    @property
    def can_undo(self) -> bool:
        return self._cursor > 0

    @property
    def can_redo(self) -> bool:
        return self._cursor < len(self._history) - 1

    def undo(self) -> bool:
        """Go back to the lights before the last solve; returns False when there is none."""
        if not self.can_undo:
            return False
        self._cursor -= 1
        self._restore(self._history[self._cursor])
        return True

    def redo(self) -> bool:
        """Re-apply a solve undone by :meth:`undo`; returns False when there is none."""
        if not self.can_redo:
            return False
        self._cursor += 1
        self._restore(self._history[self._cursor])
        return True

    def match_image(
        self, picture, *, camera, window_size, rounds=None, progress=None, **solve_options
    ):
        """Derive lights from a picture of this mesh (the paper's Figure 5, made automatic).

        Each round compares the model with ``picture`` at the vertices ``camera`` sees, paints
        bright and dark strokes where they differ (luminance, through the picture's estimated
        gain and gamma; its background is never compared), and solves. Rounds go on while
        the error to the picture falls. Each round is an ordinary input: :meth:`undo` goes
        back one round.

        Parameters
        ----------
        picture : (h, w) or (h, w, 3|4) array, or str or pathlib.Path
            uint8, or float in [0, 1], row 0 at the top, as ``plotter.screenshot()`` returns
            it; or an image file (PNG, JPEG, TIFF, BMP).
        camera : pv.Camera | vtkCamera | pv.Plotter
            The camera the picture was taken with.
        window_size : (int, int)
            The picture's size in pixels (width, height).
        rounds : int, optional
            Most rounds (default 6).
        progress : callable (stage: str, fraction: float), optional
        **solve_options
            :class:`SolveOptions` fields for every round (default: two new lights in the
            first round, one later, ``max_lights=4``); ``tone="none"`` takes the picture as
            this renderer's. Checked before anything changes (:meth:`solve_options`).

        Pending strokes are set aside during the match and pending again afterwards,
        whatever its outcome (as :meth:`repeat_last` keeps them).

        Returns
        -------
        crayon_vtk.session.match.MatchResult
            ``.history`` (error to the picture per round), ``.tone``, ``.rounds``, ``.lights``.

        Raises
        ------
        InvalidPictureError
            Wrong size, NaN/Inf, out-of-range values, an unreadable file, or background where
            the model is; nothing is painted then.
        InvalidOptionError
            An unknown or bad solve option, named; the designer is unchanged.
        """
        from .match import match_image

        return match_image(
            self,
            picture,
            camera=camera,
            window_size=window_size,
            rounds=rounds,
            progress=progress,
            **solve_options,
        )

    def repeat_last(self, progress=None, **options) -> SolveResult:
        """Apply the last solved input again from the current lights (paper 5.3), e.g. when
        the result looks right in kind but not in amount."""
        last = next((s.input for s in reversed(self._history[: self._cursor + 1]) if s.input), None)
        if not last:
            raise SolveError("no earlier input to repeat")
        saved = self.pending_strokes
        self.pending_strokes = list(last)
        try:
            result = self.solve(progress=progress, **options)
        finally:  # whatever the outcome, the user's own pending strokes are back
            self.pending_strokes = saved
        return result

    def close(self) -> None:
        """Release the objective backend's resources (GL objects for the GPU pass)."""
        if self._backend_obj is not None:
            self._backend_obj.close()
            self._backend_obj = None
