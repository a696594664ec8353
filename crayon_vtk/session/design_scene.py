"""What a design session is evaluated on: the prepared surface, the user's scene (its actors'
appearance and the lights it keeps fixed) and the camera the model is seen through."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyvista as pv

from ..errors import InvalidArgumentError
from ..model.appearance import Appearance
from ..model.mesh import PreparedMesh, Progress, checked_progress
from ..model.render import mesh_actor, set_scene_lights
from ..model.scene import OVERLAY_PREFIX, Scene, ScenePart, is_scene_source, read_scene
from ..model.scene_lights import FixedLight
from ..model.shading import Effects, Frame, LightArrays, shade_rgb
from ..model.spotlight import Spotlight

if TYPE_CHECKING:
    from vtkmodules.vtkRenderingCore import vtkCamera

    from ..model.material import Material

log = logging.getLogger(__name__)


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


class DesignScene:
    """The surface a :class:`~crayon_vtk.session.designer.LightDesigner` designs for.

    Parameters
    ----------
    mesh : pyvista.DataSet | str | pathlib.Path | pyvista.Plotter | list | pyvista.MultiBlock
        A mesh, or a scene source (:func:`~crayon_vtk.model.scene.is_scene_source`) whose
        visible surface actors are read with their colours and lights.
    material : Material
        The coefficients of parts that carry no material of their own.
    progress : callable (stage: str, fraction: float), optional
        Reports the mesh preparation (:class:`~crayon_vtk.model.mesh.PreparedMesh`), also
        when :meth:`refresh` prepares the scene again.

    Attributes
    ----------
    scene : crayon_vtk.model.scene.Scene or None
        The user's scene (None for a single mesh).
    prepared : PreparedMesh
        All parts as one surface; every vertex id of the session refers to it.
    appearance : Appearance or None
        The scene's per-vertex colours (None for a single mesh).
    fixed_lights : list of FixedLight
        The lights the design keeps (camera lights, the headlight, directional lights).
    frame : Frame
        The normalised coordinates of the numerics.
    eye : (3,) float
        The eye of the specular term when no camera is known.
    stroke_camera : vtkCamera or None
        A copy of the last stroke's camera (for a scene or fixed lights).
    """

    def __init__(self, mesh, material: Material, progress: Progress | None = None):
        self.scene: Scene | None = None
        self.appearance: Appearance | None = None
        self.fixed_lights: list[FixedLight] = []
        self.stroke_camera: vtkCamera | None = None
        self.progress = checked_progress(progress)
        self.prepared: PreparedMesh
        if is_scene_source(mesh) and not isinstance(mesh, PreparedMesh):
            self.read(mesh, material)
        elif isinstance(mesh, PreparedMesh):
            self.prepared = mesh
        else:
            self.prepared = PreparedMesh(mesh, progress=self.progress)
            if isinstance(mesh, (str, Path)):
                log.info(
                    "read mesh %s: %d vertices, %d triangles",
                    mesh,
                    self.prepared.n_points,
                    len(self.prepared.faces),
                )
        self.frame = Frame(self.prepared.center.copy(), self.prepared.diagonal)
        # A default eye for the specular term: pyvista's isometric view direction.
        self.eye = self.prepared.center + self.prepared.diagonal * 1.5 * np.ones(3) / np.sqrt(3.0)

    @property
    def renderer(self):
        """The renderer the scene was read from, or None."""
        return self.scene.renderer if self.scene is not None else None

    def read(self, source, material) -> None:
        """Read the scene's parts, their surface and their per-vertex appearance."""
        self.scene = read_scene(source, material=material)
        parts = self.scene.parts
        self.prepared = PreparedMesh.from_parts([p.surface for p in parts], progress=self.progress)
        pm = self.prepared
        self.appearance = Appearance.concatenate(
            part.appearance.take(pm.input_point_ids[pm.part == k]) for k, part in enumerate(parts)
        )

    def refresh(self, material) -> bool:
        """Read the renderer's actors again; whether the surface kept its vertices.

        Raises
        ------
        InvalidArgumentError
            For a design not made from a plotter or renderer.
        UnsupportedSceneError
            When the scene can no longer be modelled; nothing changes then.
        """
        renderer = self.renderer
        if renderer is None:
            raise InvalidArgumentError("only a designer made from a plotter reads its scene again")
        old_points = self.prepared.points
        scene, prepared, appearance = self.scene, self.prepared, self.appearance
        try:
            self.read(renderer, material)
        except Exception:
            self.scene, self.prepared, self.appearance = scene, prepared, appearance
            raise
        same = self.prepared.points.shape == old_points.shape and np.array_equal(
            self.prepared.points, old_points
        )
        if not same:
            self.frame = Frame(self.prepared.center.copy(), self.prepared.diagonal)
        return same

    @property
    def part_names(self) -> list[str]:
        """Name of each part (``mesh["crayon_part"]`` indexes this list)."""
        return [p.name for p in self.scene.parts] if self.scene is not None else ["mesh"]

    def camera(self) -> vtkCamera | None:
        """The camera the model is evaluated for: the last stroke's, else the scene's."""
        if self.stroke_camera is not None:
            return self.stroke_camera
        if self.renderer is not None:
            return self.renderer.GetActiveCamera()
        return None

    def remember_camera(self, camera) -> None:
        """Take a stroke's ``vtkCamera``: its eye, and a copy for the scene's camera lights."""
        self.eye = np.asarray(camera.GetPosition(), dtype=float)
        if self.fixed_lights or self.scene is not None:
            from vtkmodules.vtkRenderingCore import vtkCamera

            snapshot = vtkCamera()
            snapshot.DeepCopy(camera)
            self.stroke_camera = snapshot

    def eye_for(self, camera) -> np.ndarray:
        """The eye (3,) of ``camera``, else of the scene's camera, else :attr:`eye`."""
        if camera is not None:
            return eye_of(camera)
        scene_camera = self.camera() if self.stroke_camera is None else None
        return eye_of(scene_camera) if scene_camera is not None else self.eye

    def view_camera(self, camera):
        """``camera`` (a plotter's, a pv.Camera, a vtkCamera) or :meth:`camera` if None."""
        camera = self.camera() if camera is None else camera
        if hasattr(camera, "camera") and hasattr(camera.camera, "GetPosition"):
            camera = camera.camera
        return camera

    def placed_fixed(self, camera) -> list:
        """The fixed lights as world ``vtkLight``s for ``camera`` (what the baker sees)."""
        camera = self.view_camera(camera)
        return [f.in_world(camera).to_vtk() for f in self.fixed_lights]

    def fix_camera_lights(self) -> None:
        """Fix the camera lights where the current camera puts them (a solve designed for it)."""
        if any(f.kind != "scene" for f in self.fixed_lights):
            camera = self.camera()
            self.fixed_lights = [f.in_world(camera) for f in self.fixed_lights]

    def surface(self, material, camera=None, shadow=None):
        """``material``, or the Appearance with the fixed lights' light for ``camera``.

        Parameters
        ----------
        material : Material
        camera : pv.Camera | vtkCamera, optional
        shadow : (n_points, k) float, optional
            The shadow factors of the k fixed lights.
        """
        if self.appearance is None and not self.fixed_lights:
            return material
        surface = self.appearance
        if surface is None:
            surface = Appearance.uniform(material, self.prepared.n_points)
        if not self.fixed_lights:
            return surface
        camera = self.view_camera(camera)
        world = [f.in_world(camera).as_spotlight(self.frame.scale) for f in self.fixed_lights]
        eye = self.eye_for(camera)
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

    def show(self, plotter, material: Material, lights, owner: int) -> pv.Actor | None:
        """Add the design to ``plotter`` (see :meth:`LightDesigner.add_to`).

        ``lights`` are the designed spotlights; ``owner`` names the design's own mesh actor.
        Returns the mesh actor for a single mesh, else None.
        """
        if self.scene is None:
            actor = mesh_actor(self.prepared.polydata, material)
            # the overlay prefix: a scene read from this plotter leaves the design's own mesh out
            plotter.add_actor(actor, reset_camera=True, name=f"{OVERLAY_PREFIX}mesh-{owner}")
            set_scene_lights(plotter, lights)
            return actor
        renderer = getattr(plotter, "renderer", plotter)
        if renderer is not self.scene.renderer:
            for part in self.scene.parts:
                shown = part.actor
                if shown is None:
                    shown = mesh_actor(self.prepared_part(part), material)
                plotter.add_actor(shown, reset_camera=False)
        set_scene_lights(plotter, self.rendered(lights))
        return None

    def rendered(self, lights) -> list[FixedLight | Spotlight]:
        """What a plotter shows: the fixed lights, then the designed ``lights``."""
        return list(self.fixed_lights) + list(lights)

    def prepared_part(self, part: ScenePart) -> pv.PolyData:
        """The prepared vertices of one scene part as ``pv.PolyData`` (for parts that are
        plain meshes: shown with their normals)."""
        assert self.scene is not None, "a single mesh has no scene parts"
        index = self.scene.parts.index(part)
        rows = np.flatnonzero(self.prepared.part == index)
        # pyvista hints NDArray[int], which no numpy integer dtype matches
        return self.prepared.polydata.extract_points(
            rows,  # type: ignore[arg-type]
            adjacent_cells=False,
        ).extract_surface(algorithm="dataset_surface")
