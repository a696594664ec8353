"""LightDesigner: the design session. It orchestrates the pipeline and keeps the history;
the numerics live in their own modules (mesh, shading, strokes, target, solver)."""

from __future__ import annotations

import numpy as np

from .errors import InvalidArgumentError, InvalidLightError
from .light_file import save_lights
from .material import Material
from .mesh import PreparedMesh
from .render import mesh_actor, set_scene_lights
from .shading import Effects, Frame, LightArrays, shade
from .spotlight import Spotlight, default_spotlight

BACKENDS = ("auto", "numpy", "gpu")


def coerce_lights(lights) -> list[Spotlight]:
    """Spotlights from a list of :class:`Spotlight` and/or ``vtkLight``/``pv.Light``."""
    if lights is None:
        return []
    if isinstance(lights, Spotlight) or hasattr(lights, "GetPositional"):
        lights = [lights]
    try:
        items = list(lights)
    except TypeError:
        raise InvalidLightError(f"lights must be a list of Spotlight or vtkLight, got {type(lights).__name__}") from None
    out = []
    for item in items:
        if isinstance(item, Spotlight):
            out.append(item)
        elif hasattr(item, "GetPositional"):
            out.append(Spotlight.from_vtk(item))
        else:
            raise InvalidLightError(f"lights must be Spotlight or vtkLight objects, got {type(item).__name__}")
    return out


def eye_of(camera) -> np.ndarray:
    """Eye position (3,) of a ``pv.Camera``/``vtkCamera``, or a plotter's active camera."""
    if hasattr(camera, "camera") and hasattr(camera.camera, "GetPosition"):
        camera = camera.camera
    if not hasattr(camera, "GetPosition"):
        raise InvalidArgumentError(f"camera must be a pv.Camera or vtkCamera, got {type(camera).__name__}")
    eye = np.asarray(camera.GetPosition(), dtype=float)
    if not np.all(np.isfinite(eye)):
        raise InvalidArgumentError("camera position is not finite")
    return eye


class LightDesigner:
    """Sketch-guided design of positional spotlights for one mesh.

    Parameters
    ----------
    mesh : pyvista.DataSet | str | pathlib.Path
        The model; it is triangulated, cleaned and oriented (see :class:`PreparedMesh`).
    lights : list of Spotlight or vtkLight, optional
        Starting lights. ``None`` gives the default lighting: one spotlight on the sphere of
        lights aimed at the centre, wide enough to light the whole model.
    material : Material | dict, optional
        Surface coefficients (ambient, diffuse, specular, specular_power).
    seed : int
        Seed of every random choice (sampling), so equal inputs give equal lights.
    backend : {"auto", "numpy", "gpu"}
        Objective evaluator used by :meth:`solve`.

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

    def __init__(self, mesh, lights=None, material=None, seed: int = 0, backend: str = "auto"):
        if backend not in BACKENDS:
            raise InvalidArgumentError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise InvalidArgumentError(f"seed must be an integer, got {seed!r}")
        self.prepared = mesh if isinstance(mesh, PreparedMesh) else PreparedMesh(mesh)
        self.material = Material.coerce(material)
        self.seed = int(seed)
        self.backend = backend
        self.frame = Frame(self.prepared.center.copy(), self.prepared.diagonal)
        start = coerce_lights(lights)
        self._lights = start if lights is not None else [self.default_light()]
        # A default eye for the specular term: pyvista's isometric view direction.
        self.eye = self.prepared.center + self.prepared.diagonal * 1.5 * np.ones(3) / np.sqrt(3.0)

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

    def default_light(self) -> Spotlight:
        return default_spotlight(self.prepared.center, self.prepared.sphere_radius)

    def effects(self, lights=None) -> Effects:
        """The lighting terms the scene calls for (see :class:`Effects`)."""
        return Effects.for_scene(self._lights if lights is None else coerce_lights(lights), self.material)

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
        """
        rig = self._lights if lights is None else coerce_lights(lights)
        eye = self.eye if camera is None else eye_of(camera)
        pm = self.prepared
        arrays = LightArrays.from_spotlights(rig, self.frame)
        return shade(
            self.frame.to_local(pm.points), pm.normals, arrays, self.material,
            self.frame.to_local(eye), Effects.for_scene(rig, self.material),
        )

    # -- output --------------------------------------------------------------------------
    def add_to(self, plotter):
        """Add the prepared mesh with this material and the designed lights to ``plotter``.

        The plotter's own lights (pyvista's light kit) are removed first, so the picture
        shows exactly what :meth:`intensities` models. Returns the mesh actor.
        """
        actor = mesh_actor(self.mesh, self.material)
        plotter.add_actor(actor, reset_camera=True)
        set_scene_lights(plotter, self._lights)
        return actor

    def save(self, path):
        """Write the lights (and material) to a JSON file that :func:`load_lights` reads."""
        return save_lights(path, self._lights, self.material)

    def solve(self, **options):
        raise NotImplementedError("the solver arrives with issue 3")
