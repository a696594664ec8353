"""VTK's shadow-map factor, modelled: what ``plotter.enable_shadows()`` multiplies each light by.

pyvista's ``enable_shadows()`` adds ``vtkShadowMapPass`` and its ``vtkShadowMapBakerPass``
(resolution 1024, exponential constant 11). Read from VTK 9's sources and checked against its
pixels, the factor of light ``j`` at a surface point ``x`` is::

    ldepth(x) = (w(x) - near) / (far - near)        w: depth along the light camera's axis
    M(u, v)   = exp(c * ldepth of the nearest surface) per texel (background texels: the
                renderer's clear colour, red channel), sampled bilinearly (GL_LINEAR)
    factor    = 1 - a + a * min(1, M(project(x)) * exp(-c * ldepth(x)))

with ``a`` the light's shadow attenuation (1 by default). It multiplies that light's diffuse
and specular terms. The light camera (``vtkShadowMapBakerPass::BuildCameraLight``) sits at the
light, looks along it with a view angle of twice the cone and a clipping range fitted to the
box of every prop of the renderer, visible or not (:func:`prop_bounds`): that box includes the
hidden ``vtkLightActor`` pyvista adds for each spotlight (a cone one world unit high at the
light), so the range, and with it the softness of the shadows, depends on the lights and on
the scene's units (on a pelvis in metres the shadows are much softer than on the same pelvis
in millimetres). Directional lights get an orthographic camera fitted to that box. Which
lights get a map (``LightCreatesShadow``): every switched-on light except the headlight and
positional lights with a cone of 90 degrees or more.

The maps are rendered here with VTK (an offscreen window, a camera built as the baker builds
it, depth and coverage read back) and the exponential maths is done in numpy, so the factor
at any set of points can be sampled without rendering the user's view. Not modelled: gradient
or textured backgrounds (the clear value of empty texels), PBR materials, translucent props.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyvista as pv
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkFloatArray, vtkMath, vtkUnsignedCharArray
from vtkmodules.vtkRenderingCore import (
    vtkActor,
    vtkCamera,
    vtkLight,
    vtkLightActor,
    vtkPolyDataMapper,
    vtkRenderer,
    vtkRenderWindow,
)

from ..errors import BackendUnavailableError, InvalidArgumentError, InvalidLightError
from .shading import Frame, LightArrays
from .spotlight import Spotlight

#: VTK's ``vtkShadowMapBakerPass`` defaults (the values pyvista's ``enable_shadows`` uses).
RESOLUTION = 1024
EXPONENTIAL_CONSTANT = 11.0


def creates_shadow(light) -> bool:
    """Whether VTK bakes a shadow map for ``light`` (``vtkShadowMapBakerPass::LightCreatesShadow``).

    Parameters
    ----------
    light : Spotlight or vtkLight
        A light of the scene.

    Returns
    -------
    bool
        Switched on, not the headlight, and directional or a spotlight under 90 degrees.

    Examples
    --------
    >>> import crayon_vtk as cv
    >>> from crayon_vtk.model.shadow_map import creates_shadow
    >>> creates_shadow(cv.Spotlight(cone_angle=45)), creates_shadow(cv.Spotlight(cone_angle=90))
    (True, False)
    """
    light = _as_vtk_light(light)
    return bool(
        light.GetSwitch()
        and not light.LightTypeIsHeadlight()
        and (not light.GetPositional() or light.GetConeAngle() < 90.0)
    )


def _as_vtk_light(light) -> vtkLight:
    if isinstance(light, Spotlight):
        return light.to_vtk()
    if isinstance(light, vtkLight):
        return light
    raise InvalidLightError(f"expected a Spotlight or a vtkLight, got {type(light).__name__}")


def _world_light(light, camera) -> vtkLight:
    """``light`` with valid transformed geometry: a camera light is placed by ``camera``.

    Without ``camera`` a camera light keeps the transform its renderer last gave it.
    """
    light = _as_vtk_light(light)
    if light.LightTypeIsSceneLight() or light.LightTypeIsHeadlight():
        return light  # a headlight casts no shadow: its geometry is never used
    if camera is None:
        if light.GetTransformMatrix() is None:
            raise InvalidArgumentError(
                "a camera light follows the view: pass camera= to place it (or render it first)"
            )
        return light
    placed = vtkLight()
    placed.DeepCopy(light)
    placed.SetTransformMatrix(camera.GetCameraLightTransformMatrix())
    return placed


def light_actor_bounds(light) -> np.ndarray | None:
    """(6,) bounds of the hidden ``vtkLightActor`` pyvista adds for a spotlight, else None.

    ``Renderer.add_light`` adds one for every positional light with a cone below 90 degrees;
    invisible, it still counts in the box the baker fits its light cameras to.

    Parameters
    ----------
    light : Spotlight or vtkLight
        A light of the scene, in world coordinates.

    Returns
    -------
    (6,) numpy.ndarray or None
        ``(xmin, xmax, ymin, ymax, zmin, zmax)`` of the light actor; ``None`` for a light
        without one.
    """
    light = _as_vtk_light(light)
    if not (light.GetPositional() and light.GetConeAngle() < 90.0):
        return None
    actor = vtkLightActor()
    actor.SetLight(light)
    return np.array(actor.GetBounds(), dtype=float)


def prop_bounds(renderer) -> np.ndarray | None:
    """(6,) union of the bounds of ``renderer``'s props other than light actors, or None.

    The baker fits its light cameras to the bounds of every prop, visible or not (axes and
    grids included); light actors are left out here because they move with the lights
    (:meth:`ShadowMaps.scene_bounds` adds them back for a given rig). This is what
    ``ShadowMaps(..., bounds=)`` takes for a plotter's scene.

    Parameters
    ----------
    renderer : vtkRenderer
        The scene's renderer (``plotter.renderer``).

    Returns
    -------
    (6,) numpy.ndarray or None
        ``(xmin, xmax, ymin, ymax, zmin, zmax)``; ``None`` for a renderer without props.
    """
    props = renderer.GetViewProps()
    props.InitTraversal()
    box = None
    for _ in range(props.GetNumberOfItems()):
        prop = props.GetNextProp()
        bounds = prop.GetBounds()
        if bounds is None or prop.IsA("vtkLightActor"):
            continue
        box = np.array(bounds, dtype=float) if box is None else _union(box, np.array(bounds))
    return box


def _union(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array(
        [
            min(a[0], b[0]),
            max(a[1], b[1]),
            min(a[2], b[2]),
            max(a[3], b[3]),
            min(a[4], b[4]),
            max(a[5], b[5]),
        ]
    )


def _box_near_far(bounds: np.ndarray, origin, direction) -> tuple[float, float]:
    """Min and max of ``(corner - origin) . direction`` over the 8 corners of ``bounds``."""
    corners = np.array(
        [[bounds[i], bounds[2 + j], bounds[4 + k]] for k in (0, 1) for j in (0, 1) for i in (0, 1)]
    )
    dots = (corners - np.asarray(origin, dtype=float)) @ np.asarray(direction, dtype=float)
    return float(dots.min()), float(dots.max())


@dataclass
class LightCamera:
    """The camera VTK's baker renders a light's shadow map with.

    Parameters
    ----------
    camera : vtkCamera
    matrix : (4, 4) float
        World to shadow-map coordinates: ``bias * projection * view``; x, y in [0, 1] over
        the map after division by w.
    near, far : float
        The camera's clipping range (world units).
    parallel : bool
        Orthographic (a directional light).
    """

    camera: vtkCamera
    matrix: np.ndarray
    near: float
    far: float
    parallel: bool

    @classmethod
    def build(cls, light: vtkLight, bounds) -> LightCamera:
        """``vtkShadowMapBakerPass::BuildCameraLight``: ``light`` and the scene box ``bounds``.

        Parameters
        ----------
        light : vtkLight
            A light in world coordinates.
        bounds : (6,) float
            The scene box the camera's frustum is fitted to.

        Returns
        -------
        LightCamera
            Perspective for a positional light, parallel for a directional one.
        """
        bounds = np.asarray(bounds, dtype=float)
        cam = vtkCamera()
        pos = np.array(light.GetTransformedPosition(), dtype=float)
        focal = np.array(light.GetTransformedFocalPoint(), dtype=float)
        cam.SetPosition(*pos)
        cam.SetFocalPoint(*focal)
        direction = [float(v) for v in focal - pos]
        vtkMath.Normalize(direction)
        vx, vup = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        vtkMath.Perpendiculars(direction, vx, vup, 0.0)
        near, far = _box_near_far(bounds, pos, direction)
        cam.SetViewUp(*vup)
        if light.GetPositional():
            cam.SetParallelProjection(0)
            cam.SetViewAngle(light.GetConeAngle() * 2.0)
            near_min = (far - near) / 100.0
            near = max(near, near_min)
            if far < near_min:
                far = 2.0 * near_min
            cam.SetClippingRange(near, far)
        else:
            cam.SetParallelProjection(1)
            lo_x, hi_x = _box_near_far(bounds, (0, 0, 0), vx)
            lo_y, hi_y = _box_near_far(bounds, (0, 0, 0), vup)
            lo_z, hi_z = _box_near_far(bounds, (0, 0, 0), direction)
            d, ux, uy = np.array(direction), np.array(vx), np.array(vup)
            real = d * (lo_z - 1.0) + 0.5 * (lo_x + hi_x) * ux + 0.5 * (lo_y + hi_y) * uy
            cam.SetPosition(*real)
            cam.SetFocalPoint(*(real + d))
            cam.SetParallelScale(max(hi_x - lo_x, hi_y - lo_y) / 2.0)
            cam.SetClippingRange(1.0, 1.0 + hi_z - lo_z)
        near, far = cam.GetClippingRange()
        proj = _to_numpy(cam.GetProjectionTransformMatrix(1.0, -1.0, 1.0))
        view = _to_numpy(cam.GetViewTransformMatrix())
        bias = np.array(
            [[0.5, 0, 0, 0.5], [0, 0.5, 0, 0.5], [0, 0, 0.5, 0.5], [0, 0, 0, 1.0]], dtype=float
        )
        return cls(cam, bias @ proj @ view, near, far, bool(cam.GetParallelProjection()))

    def project(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Map coordinates, normalised light depth and in-frustum mask of ``points``.

        Parameters
        ----------
        points : (n, 3) float
            World points.

        Returns
        -------
        uv : (n, 2) float
            Shadow-map coordinates in [0, 1] where ``inside``.
        ldepth : (n,) float
            ``(w - near) / (far - near)`` (perspective) or the biased NDC depth (parallel).
        inside : (n,) bool
            In front of the light and within the map (VTK's test before it samples).
        """
        p = np.asarray(points, dtype=float)
        m = self.matrix
        # elementwise, not BLAS: its threads contend with llvmpipe's right after a render
        h = p[:, :1] * m[:3, 0] + p[:, 1:2] * m[:3, 1] + p[:, 2:] * m[:3, 2] + m[:3, 3]
        w = p[:, 0] * m[3, 0] + p[:, 1] * m[3, 1] + p[:, 2] * m[3, 2] + m[3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = h[:, :2] / w[:, None]
        inside = (w > 0.0) & np.all((uv >= 0.0) & (uv <= 1.0), axis=1)
        ldepth = h[:, 2] if self.parallel else (w - self.near) / (self.far - self.near)
        return uv, ldepth, inside


def _to_numpy(matrix) -> np.ndarray:
    return np.array([[matrix.GetElement(i, j) for j in range(4)] for i in range(4)], dtype=float)


class ShadowMaps:
    """Bakes VTK's exponential shadow maps of an occluding scene and samples their factor.

    Parameters
    ----------
    polydata : pyvista.PolyData
        The occluding scene in world coordinates (it may hold several parts that shadow each
        other; every part also receives).
    resolution : int
        Side of each square map in texels (``vtkShadowMapBakerPass::Resolution``).
    exponential_constant : float
        ``c`` of the exponential maps (VTK's ``depthC``).
    background : float, optional
        Red channel of the renderer's clear colour: the baker clears its float map with it,
        so it is the value of texels that see no surface. None: pyvista's theme background.
    bounds : (6,) float, optional
        Bounds of the renderer's other props, visible or not, light actors excepted
        (:func:`prop_bounds` of the plotter's renderer); the box is their union with
        ``polydata``'s bounds. None: ``polydata`` alone.
    light_actors : bool
        Count the hidden ``vtkLightActor`` pyvista's ``add_light`` adds per spotlight in the
        scene box, as VTK does (False for lights added with plain ``vtkRenderer.AddLight``).

    Examples
    --------
    >>> import numpy as np, pyvista as pv, crayon_vtk as cv
    >>> from crayon_vtk.model.shadow_map import ShadowMaps
    >>> ground = pv.Plane(i_size=4, j_size=4, i_resolution=40, j_resolution=40)
    >>> scene = ground.merge(pv.Cube(center=(0, 0, 0.6)).triangulate())  # a box on the ground
    >>> maps = ShadowMaps(scene, resolution=256)
    >>> spot = cv.Spotlight(position=(0.5, 0.5, 3), focal_point=(0, 0, 0), cone_angle=45)
    >>> maps.factors([spot], [(0, 0, 0), (1.5, 1.5, 0)]).round(2).tolist()  # under it; beside
    [[0.03], [1.0]]
    """

    def __init__(
        self,
        polydata,
        *,
        resolution: int = RESOLUTION,
        exponential_constant: float = EXPONENTIAL_CONSTANT,
        background: float | None = None,
        bounds=None,
        light_actors: bool = True,
    ):
        if not isinstance(polydata, pv.PolyData) or polydata.n_cells == 0:
            raise InvalidArgumentError("ShadowMaps needs a pv.PolyData with at least one cell")
        if int(resolution) != resolution or not 1 <= resolution <= 8192:
            raise InvalidArgumentError(
                f"resolution must be an integer in [1, 8192], got {resolution}"
            )
        if not (math.isfinite(exponential_constant) and exponential_constant > 0):
            raise InvalidArgumentError(
                f"exponential_constant must be positive and finite, got {exponential_constant}"
            )
        self.polydata = polydata
        self.resolution = int(resolution)
        self.exponential_constant = float(exponential_constant)
        if background is None:
            background = pv.global_theme.background.float_rgb[0]
        self.background = float(background)
        self.bounds = np.array(polydata.bounds, dtype=float)
        if bounds is not None:
            self.bounds = _union(self.bounds, np.asarray(bounds, dtype=float))
        self.light_actors = bool(light_actors)
        #: number of maps rendered so far (one per shadowing light per :meth:`factors` call)
        self.bakes = 0
        self._window: vtkRenderWindow | None = None
        self._renderer: vtkRenderer | None = None

    # -- the scene box and cameras ---------------------------------------------------------
    def scene_bounds(self, lights) -> np.ndarray:
        """The box the baker fits its light cameras to, for a scene holding ``lights``.

        Parameters
        ----------
        lights : sequence of vtkLight
            The scene's lights in world coordinates (their light actors count).

        Returns
        -------
        (6,) numpy.ndarray
            ``(xmin, xmax, ymin, ymax, zmin, zmax)``.
        """
        box = self.bounds.copy()
        if self.light_actors:
            for light in lights:
                extra = light_actor_bounds(light)
                if extra is not None:
                    box = _union(box, extra)
        return box

    def light_cameras(self, lights, *, camera=None) -> list[LightCamera | None]:
        """The light camera of each light of the scene, None for a light without a map.

        Parameters
        ----------
        lights : sequence of Spotlight or vtkLight
            Every light of the renderer.
        camera : vtkCamera or pyvista.Camera, optional
            The view, needed only to place camera lights.

        Returns
        -------
        list of LightCamera or None
            One per light, in order.
        """
        placed = [_world_light(light, camera) for light in lights]
        box = self.scene_bounds(placed)
        return [
            LightCamera.build(light, box) if creates_shadow(light) else None for light in placed
        ]

    # -- baking ----------------------------------------------------------------------------
    def _context(self):
        if self._window is None:
            window = vtkRenderWindow()  # the factory picks EGL, else OSMesa, else X
            window.SetOffScreenRendering(1)
            window.SetMultiSamples(0)
            window.SetSize(self.resolution, self.resolution)
            renderer = vtkRenderer()
            renderer.SetBackground(0.0, 0.0, 0.0)  # colour only marks coverage: white on black
            renderer.SetAutomaticLightCreation(False)
            mapper = vtkPolyDataMapper()
            mapper.SetInputData(self.polydata)
            mapper.ScalarVisibilityOff()
            actor = vtkActor()
            actor.SetMapper(mapper)
            actor.GetProperty().LightingOff()
            actor.GetProperty().SetColor(1.0, 1.0, 1.0)
            renderer.AddActor(actor)
            window.AddRenderer(renderer)
            window.Render()
            if not window.IsA("vtkOpenGLRenderWindow") or not window.GetInitialized():
                raise BackendUnavailableError("no offscreen OpenGL context to bake shadow maps")
            self._window, self._renderer = window, renderer
        return self._window, self._renderer

    def _render(self, light_camera: LightCamera) -> tuple[np.ndarray, np.ndarray]:
        """Window depth (res, res) float32 and coverage (res, res) bool seen by a light camera."""
        window, renderer = self._context()
        renderer.SetActiveCamera(light_camera.camera)
        window.Render()
        res = self.resolution
        z = vtkFloatArray()
        window.GetZbufferData(0, 0, res - 1, res - 1, z)
        rgba = vtkUnsignedCharArray()
        window.GetRGBACharPixelData(0, 0, res - 1, res - 1, 0, rgba)
        self.bakes += 1
        # the colour, not depth < 1, says where a surface won the (GL_LEQUAL) depth test: a
        # surface lying on the far plane is drawn with depth 1
        covered = vtk_to_numpy(rgba).reshape(res, res, 4)[..., 0] > 0
        return vtk_to_numpy(z).reshape(res, res), covered

    def _texel_values(self, light_camera: LightCamera, depth, covered) -> np.ndarray:
        """The baker's float32 texel: ``exp(c * ldepth)`` where covered, else the background."""
        depth = np.asarray(depth, dtype=float)
        if light_camera.parallel:
            ldepth = depth  # the baker writes gl_FragCoord.z for orthographic cameras
        else:
            # eye distance from window depth, inverting the camera's own projection row
            proj = _to_numpy(light_camera.camera.GetProjectionTransformMatrix(1.0, -1.0, 1.0))
            w = proj[2, 3] / (2.0 * depth - 1.0 + proj[2, 2])
            ldepth = (w - light_camera.near) / (light_camera.far - light_camera.near)
        with np.errstate(over="ignore"):
            value = np.exp(self.exponential_constant * ldepth)
        return np.where(covered, value, self.background).astype(np.float32)

    def bake(self, light_camera: LightCamera) -> np.ndarray:
        """The exponential map of one light camera.

        Parameters
        ----------
        light_camera : LightCamera
            The light's camera (:meth:`light_cameras`).

        Returns
        -------
        (resolution, resolution) numpy.ndarray of float32
            Row 0 at the bottom (texture t = 0): ``exp(c * ldepth)`` of the nearest surface
            per texel, and :attr:`background` where no surface is seen.
        """
        return self._texel_values(light_camera, *self._render(light_camera))

    # -- sampling ----------------------------------------------------------------------------
    def sample(
        self, light_camera: LightCamera, shadow_map: np.ndarray, points, *, attenuation: float = 1.0
    ) -> np.ndarray:
        """VTK's ``calcShadow`` at ``points`` (n, 3) for one baked map: (n,) factor.

        Points outside the light's frustum get 1 (VTK gives them ``1 + 7a``, but a spotlight
        casts no light there and a directional camera covers the whole scene box).

        Parameters
        ----------
        light_camera : LightCamera
            The camera ``shadow_map`` was baked with.
        shadow_map : (resolution, resolution) numpy.ndarray
            From :meth:`bake`.
        points : (n, 3) float
            World points on the surface.
        attenuation : float, optional
            The light's ``ShadowAttenuation`` (1: full shadow).

        Returns
        -------
        (n,) numpy.ndarray
            The shadow factor at each point, in [0, 1].
        """
        return self._sample(light_camera, points, attenuation, lambda y, x: shadow_map[y, x])

    def bake_and_sample(self, light_camera: LightCamera, points, *, attenuation: float = 1.0):
        """``sample(light_camera, bake(light_camera), points)``, converting only what it reads.

        Only the texels the points read are converted (a few per point instead of the whole
        map).

        Parameters
        ----------
        light_camera : LightCamera
            The light's camera (:meth:`light_cameras`).
        points : (n, 3) float
            World points on the surface.
        attenuation : float, optional
            The light's ``ShadowAttenuation`` (1: full shadow).

        Returns
        -------
        (n,) numpy.ndarray
            The shadow factor at each point, in [0, 1].
        """
        depth, covered = self._render(light_camera)
        return self._sample(
            light_camera,
            points,
            attenuation,
            lambda y, x: self._texel_values(light_camera, depth[y, x], covered[y, x]),
        )

    def _sample(self, light_camera: LightCamera, points, attenuation: float, texels):
        """Bilinear ESM look-up (GL_LINEAR, clamp to edge); ``texels(rows, cols)`` reads the map."""
        uv, ldepth, inside = light_camera.project(points)
        res = self.resolution
        s = np.clip(uv[inside] * res - 0.5, 0.0, res - 1.0)  # texel centres, clamp to edge
        i0 = np.minimum(np.floor(s).astype(int), max(res - 2, 0))
        t = s - i0
        i1 = np.minimum(i0 + 1, res - 1)
        rows = np.stack([i0[:, 1], i0[:, 1], i1[:, 1], i1[:, 1]])
        cols = np.stack([i0[:, 0], i1[:, 0], i0[:, 0], i1[:, 0]])
        m = np.asarray(texels(rows, cols), dtype=float)
        tx, ty = t[:, 0], t[:, 1]
        blurred = (
            m[0] * (1 - tx) * (1 - ty)
            + m[1] * tx * (1 - ty)
            + m[2] * (1 - tx) * ty
            + m[3] * tx * ty
        )
        exp_factor = np.minimum(blurred * np.exp(-self.exponential_constant * ldepth[inside]), 1.0)
        out = np.ones(len(uv))
        out[inside] = 1.0 - attenuation + attenuation * exp_factor
        return out

    def factors(self, lights, points, *, camera=None) -> np.ndarray:
        """VTK's shadow factor of each light of a scene at ``points``.

        Parameters
        ----------
        lights : sequence of Spotlight or vtkLight
            Every light of the renderer, in world coordinates (camera lights and the
            headlight are placed with ``camera``). The spotlights among them also shape the
            scene box (see ``light_actors``).
        points : (n, 3) float
            World points on the surface.
        camera : vtkCamera or pyvista.Camera, optional
            The view, needed only to place camera lights.

        Returns
        -------
        (n, m) float
            In [0, 1]; a column of ones for a light VTK bakes no map for.
        """
        lights = list(lights)
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.ones((len(pts), len(lights)))
        vtk_lights = [_world_light(light, camera) for light in lights]
        cams = self.light_cameras(vtk_lights)  # placed already: their transforms are kept
        for j, (light, cam) in enumerate(zip(vtk_lights, cams)):
            if cam is not None:
                out[:, j] = self.bake_and_sample(cam, pts, attenuation=light.GetShadowAttenuation())
        return out

    def close(self) -> None:
        """Release the offscreen window."""
        if self._window is not None:
            self._window.Finalize()
        self._window = self._renderer = None


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(min(1.0, max(-1.0, cos))))


@dataclass
class _Column:
    position: np.ndarray
    direction: np.ndarray
    cone_deg: float
    clipping: tuple[float, float]
    values: np.ndarray


class ShadowTerm:
    """VTK's shadow factor at fixed sample points for the solver (``Problem.shadows``).

    :meth:`factors` takes a rig in the designer's normalised :class:`Frame` and returns the
    factor of each light at ``points_world``. A light's column is cached: a light whose
    shadow camera moved less than the tolerances (position and clipping range by
    ``position_tolerance * frame.scale``, direction and cone by ``angle_tolerance_deg``)
    reuses it, so a line search or a finite difference does not rebake. The trade: within
    the tolerances the factor is that of a nearby light (the shadow is off by at most about
    the light's own movement); outside them each shadowing light costs one bake.

    Parameters
    ----------
    maps : ShadowMaps
        The occluding scene.
    points_world : (n, 3) float
        Where the factor is wanted (the problem's sample vertices, world coordinates).
    frame : Frame
        The frame of the :class:`LightArrays` that :meth:`factors` receives.
    position_tolerance : float
        Reuse distance for position and clipping range, in units of ``frame.scale``.
    angle_tolerance_deg : float
        Reuse angle for direction and cone, in degrees.
    shadow_attenuation : float
        The lights' ``vtkLight.ShadowAttenuation`` (1: a shadow blocks all of a light).
    scene_lights : sequence of Spotlight or vtkLight
        Lights of the scene that the rig does not hold: their light actors enlarge the scene
        box that every light camera is fitted to.
    cache_size : int
        Columns kept (the least recently used are dropped).

    Attributes
    ----------
    bakes, reuses : int
        Columns baked and columns served from the cache so far.

    Examples
    --------
    >>> import numpy as np, pyvista as pv, crayon_vtk as cv
    >>> from crayon_vtk.model.shading import Frame, LightArrays
    >>> from crayon_vtk.model.shadow_map import ShadowMaps, ShadowTerm
    >>> ground = pv.Plane(i_size=4, j_size=4, i_resolution=40, j_resolution=40)
    >>> scene = ground.merge(pv.Cube(center=(0, 0, 0.6)).triangulate())
    >>> frame = Frame(origin=np.zeros(3), scale=2.0)
    >>> term = ShadowTerm(ShadowMaps(scene, resolution=256), [(0, 0, 0), (1.5, 1.5, 0)], frame)
    >>> spot = cv.Spotlight(position=(0.5, 0.5, 3), focal_point=(0, 0, 0), cone_angle=45)
    >>> rig = LightArrays.from_spotlights([spot], frame)
    >>> term.factors(rig).round(2).tolist(), term.bakes
    ([[0.03], [1.0]], 1)
    >>> rig.position = rig.position + 1e-5  # a line-search step: the column is reused
    >>> _ = term.factors(rig)
    >>> term.bakes, term.reuses
    (1, 1)
    """

    def __init__(
        self,
        maps: ShadowMaps,
        points_world,
        frame: Frame,
        *,
        position_tolerance: float = 1e-3,
        angle_tolerance_deg: float = 0.1,
        shadow_attenuation: float = 1.0,
        scene_lights=(),
        cache_size: int = 32,
    ):
        if not 0.0 <= shadow_attenuation <= 1.0:
            raise InvalidArgumentError(
                f"shadow_attenuation must lie in [0, 1], got {shadow_attenuation}"
            )
        self.maps = maps
        self.points = np.asarray(points_world, dtype=float).reshape(-1, 3)
        self.frame = frame
        self.position_tolerance = float(position_tolerance) * frame.scale
        self.angle_tolerance_deg = float(angle_tolerance_deg)
        self.shadow_attenuation = float(shadow_attenuation)
        self.scene_lights = [_as_vtk_light(light) for light in scene_lights]
        self.cache_size = int(cache_size)
        self.bakes = 0
        self.reuses = 0
        self._cache: list[_Column] = []
        self._held: dict | None = None

    def world_lights(self, lights: LightArrays) -> list[vtkLight]:
        """The rig as positional ``vtkLight``s in world coordinates (geometry only).

        Parameters
        ----------
        lights : LightArrays
            The rig, in the solver's frame.

        Returns
        -------
        list of vtkLight
            One per light.
        """
        pos = self.frame.to_world(lights.position)
        out = []
        for j in range(lights.m):
            light = vtkLight()
            light.SetPositional(True)
            light.SetPosition(*pos[j])
            light.SetFocalPoint(*(pos[j] + self.frame.scale * lights.direction[j]))
            light.SetConeAngle(math.degrees(float(lights.cone[j])))
            light.SetShadowAttenuation(self.shadow_attenuation)
            out.append(light)
        return out

    def _lookup(self, pos, direction, cone_deg, clipping) -> _Column | None:
        for k, col in enumerate(self._cache):
            if (
                np.linalg.norm(col.position - pos) <= self.position_tolerance
                and abs(col.cone_deg - cone_deg) <= self.angle_tolerance_deg
                and max(abs(col.clipping[0] - clipping[0]), abs(col.clipping[1] - clipping[1]))
                <= self.position_tolerance
                and _angle_deg(col.direction, direction) <= self.angle_tolerance_deg
            ):
                self._cache.append(self._cache.pop(k))  # most recently used last
                return col
        return None

    def hold(self) -> None:
        """Keep each light's column as it is next baked, however the light then moves.

        Until :meth:`release`: the solver holds them through one optimisation (a rebake
        mid-way makes f jump, and the optimiser then spends evaluations on the jump).
        """
        self._held = {}

    def release(self) -> None:
        """Bake again as lights move beyond the tolerances (the default)."""
        self._held = None

    def factors(self, lights: LightArrays) -> np.ndarray:
        """The shadow factor of each light of ``lights`` at the points.

        Parameters
        ----------
        lights : LightArrays
            The rig, in the solver's frame.

        Returns
        -------
        (n, m) numpy.ndarray
            In [0, 1]: 1 lit, 0 in full shadow.
        """
        held = self._held
        if held is not None and all(j in held for j in range(lights.m)):
            self.reuses += lights.m
            return np.column_stack([held[j] for j in range(lights.m)]).reshape(-1, lights.m)
        out = self._factors(lights)
        if held is not None:
            for j in range(lights.m):
                held.setdefault(j, out[:, j].copy())
            out = np.column_stack([held[j] for j in range(lights.m)]).reshape(-1, lights.m)
        return out

    def _factors(self, lights: LightArrays) -> np.ndarray:
        placed = self.world_lights(lights)
        out = np.ones((len(self.points), lights.m))
        box = self.maps.scene_bounds(placed + self.scene_lights)
        for j, light in enumerate(placed):
            if not creates_shadow(light):
                continue
            cam = LightCamera.build(light, box)
            pos = np.array(light.GetPosition())
            direction = np.asarray(lights.direction[j], dtype=float)
            cone_deg = light.GetConeAngle()
            col = self._lookup(pos, direction, cone_deg, (cam.near, cam.far))
            if col is None:
                values = self.maps.bake_and_sample(
                    cam, self.points, attenuation=self.shadow_attenuation
                )
                col = _Column(pos, direction.copy(), cone_deg, (cam.near, cam.far), values)
                self._cache.append(col)
                del self._cache[: max(0, len(self._cache) - self.cache_size)]
                self.bakes += 1
            else:
                self.reuses += 1
            out[:, j] = col.values
        return out
