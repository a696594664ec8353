"""The look of a solved rig, scored on VTK's own pixels: cone seams, new saturation, contrast.

Compliance and the error to a hidden rig say whether the strokes were met; they do not say
whether the picture is one a visualization scientist would keep. These metrics do, on the
pixels VTK draws (issue 12, item 4).

Rendering
    Exactly as the project renders: an offscreen ``pv.Plotter`` of :data:`WINDOW` pixels with
    multisampling and anti-aliasing off, the prepared mesh through
    :func:`crayon_vtk.model.render.mesh_actor` with the material, the lights through
    :func:`crayon_vtk.model.render.set_scene_lights`, a black background, and the camera at the
    designer's ``eye`` looking at the prepared mesh's centre with pyvista's default view up
    ``(0, 0, 1)``, the view angle of :func:`view_angle_to_fit` (30 degrees or wider, so the
    whole model is in the picture), clipping range reset to the model. The
    luminance ``Y`` of a pixel is the mean of its 8-bit R, G, B over 255 (the surface and the
    designed lights are white, so R = G = B). The model mask is depth-buffer < 1.

Strokes mask
    The painted vertices are rasterised by VTK itself: the same surface, same camera, unlit,
    with per-vertex colours (bright pen red, dark pen blue, others black) interpolated across
    the triangles; a model pixel belongs to a pen where that channel is >= 128 (nearer to
    painted vertices than to unpainted ones), and the pen's mask is then dilated by
    :data:`STROKE_DILATE_PX` pixels (8-neighbourhood) so the painted region's own border is
    not scored. Occlusion comes with the depth test.

Seam length (``seam``, in model diameters)
    The rig is rendered a second time with every spotlight's cone widened by
    :data:`WIDEN_DEG` degrees (capped at 90; positional lights of more than 90 degrees have no
    cone and are left alone). Widening a cone changes nothing inside it and lights the band
    just outside it, so a model pixel ``p`` outside the strokes is a *seam pixel* when

    * widening adds at least :data:`SEAM_STEP` (4/255) at ``p`` (``p`` lies just outside a
      cone that reaches it with visible light), and
    * a 4-neighbour ``q`` on the model is lit: widening adds less than :data:`SEAM_STEP` at
      ``q`` (``q`` is already inside that cone) and ``Y(q) - Y(p) >= SEAM_STEP`` in the rig's
      own image (the step across the edge is visible).

    Seam pixels form the 1-pixel-wide outer rim of each visible hard cone edge. A curve of
    length ``L`` pixels at angle ``t`` to the pixel grid has ``L max(|cos t|, |sin t|)`` rim
    pixels (one per column or per row), ``L 2 sqrt(2) / pi`` (0.90 L) on average over ``t``,
    so the seam length in pixels is ``pi / (2 sqrt(2))`` times the number of seam pixels. It
    is divided by the *model diameter in pixels*, the diameter of the disc with the model
    mask's area: ``2 sqrt(area / pi)``
    (independent of the model's orientation in the window). A soft spot whose light has faded
    below 4/255 at its cone has no seam pixels.

New saturated area (``new_saturation_pct``, % of the model's pixels)
    Model pixels with ``Y >= 254/255`` under the rig that were below ``254/255`` under the
    starting lights, outside the (dilated) bright strokes, in percent of all model pixels.

Shape contrast kept (``contrast_kept``, a ratio)
    The local contrast of a model pixel is the standard deviation of ``Y`` over the model
    pixels of its 5x5 window (:data:`CONTRAST_WINDOW`; pixels whose window holds fewer than
    half model pixels are skipped, so silhouettes do not count). Its mean over model pixels
    outside both pens' (dilated) strokes is the picture's shape contrast; ``contrast_kept`` is
    that of the rig over that of the starting lights (1: as much surface detail as before;
    blown-out or unlit areas lower it, since a clipped pixel has no contrast).

``seam_start`` and ``saturated_start_pct`` (all model pixels at ``>= 254/255``, bright
strokes included) describe the starting rig on the same terms; ``seam_incl_strokes`` is the
rig's seam length counted on the strokes too.

Examples
--------
>>> import pyvista as pv
>>> import crayon_vtk as cv
>>> from benchmarks.look import look_metrics
>>> pm = cv.PreparedMesh(pv.Sphere(theta_resolution=60, phi_resolution=60))
>>> eye = pm.center + 1.5 * pm.diagonal * np.ones(3) / np.sqrt(3)
>>> start = [cv.Spotlight(position=tuple(eye), focal_point=tuple(pm.center), intensity=0.7,
...                       cone_angle=60)]
>>> m = look_metrics(pm, cv.Material(), start, start, eye, [], [])
>>> m["seam"], m["new_saturation_pct"], round(m["contrast_kept"], 6)
(0.0, 0.0, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyvista as pv

from crayon_vtk.errors import InvalidArgumentError
from crayon_vtk.model.material import Material
from crayon_vtk.model.render import mesh_actor, set_scene_lights

#: Render size (width, height) in pixels.
WINDOW = (400, 400)
#: A step a viewer sees on a smooth grey surface (the issue's 4/255).
SEAM_STEP = 4.0 / 255.0
#: How far every cone is widened to find the pixels just outside it, in degrees.
WIDEN_DEG = 2.0
#: A pixel at or above this luminance is saturated (8-bit 254 and 255).
SATURATED = 254.0 / 255.0
#: Width of the window of the local standard deviation, in pixels.
CONTRAST_WINDOW = 5
#: The strokes' rasterised region is grown by this many pixels before it is excluded.
STROKE_DILATE_PX = 2
#: Length in pixels of a curve per pixel of its rim (mean over directions, see above).
PX_TO_LENGTH = math.pi / (2.0 * math.sqrt(2.0))
#: Names of the metrics :func:`look_metrics` returns, in table order.
FIELDS = (
    "seam",
    "seam_start",
    "seam_incl_strokes",
    "new_saturation_pct",
    "saturated_start_pct",
    "contrast_kept",
)


def view_angle_to_fit(prepared, eye) -> float:
    """Pyvista's 30-degree view angle, or wider so that every vertex is in the picture.

    At the designer's eye (1.5 diagonals away) 30 degrees shows 0.8 diagonal across, which
    can crop the model: a wider lens at the same eye keeps every painted vertex and the
    shading (specular included) exactly as designed and shows the whole model. The angle is
    twice the largest angle between a vertex and the view axis, plus 3 %.
    """
    eye = np.asarray(eye, dtype=float)
    axis = prepared.center - eye
    axis /= np.linalg.norm(axis)
    rays = prepared.points - eye
    cos = (rays @ axis) / np.linalg.norm(rays, axis=1)
    widest = math.degrees(math.acos(float(np.clip(cos.min(), -1.0, 1.0))))
    return float(min(120.0, max(30.0, 2.06 * widest)))


def widened(lights, degrees: float = WIDEN_DEG) -> list:
    """``lights`` with every spotlight's cone widened by ``degrees`` (at most 90).

    Examples
    --------
    >>> import crayon_vtk as cv
    >>> [s.cone_angle for s in widened([cv.Spotlight(cone_angle=30), cv.Spotlight(cone_angle=89),
    ...                                 cv.Spotlight(cone_angle=120)])]
    [32.0, 90.0, 120.0]
    """
    return [
        s.replace(cone_angle=min(90.0, s.cone_angle + degrees)) if s.is_spot else s for s in lights
    ]


class LookRenderer:
    """One offscreen plotter showing a prepared mesh from an eye; renders rigs to luminance.

    Parameters
    ----------
    prepared : crayon_vtk.PreparedMesh
    material : crayon_vtk.Material
    eye : (3,) float, camera position (it looks at ``prepared.center``, view up +z)
    window_size : (2,) int

    Attributes
    ----------
    mask : (h, w) bool, model pixels (depth < 1), row 0 at the bottom (VTK's y-up)
    """

    def __init__(self, prepared, material, eye, window_size=WINDOW):
        eye = np.asarray(eye, dtype=float).reshape(-1)
        if eye.shape != (3,) or not np.all(np.isfinite(eye)):
            raise InvalidArgumentError(f"eye must be three finite numbers, got {eye.tolist()}")
        self.prepared = prepared
        self.window_size = (int(window_size[0]), int(window_size[1]))
        p = pv.Plotter(off_screen=True, window_size=self.window_size)
        p.ren_win.SetMultiSamples(0)
        p.disable_anti_aliasing()
        p.set_background("black")
        self.actor = mesh_actor(prepared.polydata, Material.coerce(material))
        p.add_actor(self.actor, reset_camera=False)
        p.camera_position = [tuple(eye), tuple(prepared.center), (0.0, 0.0, 1.0)]
        p.camera.view_angle = view_angle_to_fit(prepared, eye)
        p.reset_camera_clipping_range()
        self.plotter = p
        self._pen_actor = None
        self._rgb()  # pyvista's render() does nothing before the first screenshot or show
        self.mask = self._depth() < 1.0

    def _depth(self) -> np.ndarray:
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkFloatArray

        w, h = self.window_size
        arr = vtkFloatArray()
        self.plotter.ren_win.GetZbufferData(0, 0, w - 1, h - 1, arr)
        return vtk_to_numpy(arr).reshape(h, w)

    def _rgb(self) -> np.ndarray:
        self.plotter.render()
        img = np.asarray(self.plotter.screenshot(return_img=True), dtype=float)
        return img[::-1, :, :3]  # row 0 = bottom, as VTK's display coordinates

    def luminance(self, lights) -> np.ndarray:
        """(h, w) float in [0, 1]: the mean of R, G, B / 255 of the model under ``lights``."""
        set_scene_lights(self.plotter, list(lights))
        return self._rgb().mean(axis=2) / 255.0

    def pen_masks(self, bright_ids, dark_ids, dilate: int = STROKE_DILATE_PX):
        """``(bright, dark)`` (h, w) bool: the painted vertices' rasterised regions, dilated."""
        from vtkmodules.vtkRenderingCore import vtkPolyDataMapper

        n = self.prepared.n_points
        colours = np.zeros((n, 3), np.uint8)
        colours[np.asarray(bright_ids, dtype=int), 0] = 255
        colours[np.asarray(dark_ids, dtype=int), 2] = 255
        if not colours.any():
            empty = np.zeros(self.mask.shape, bool)
            return empty, empty.copy()
        if self._pen_actor is None:
            poly = pv.PolyData()
            poly.copy_structure(self.prepared.polydata)
            mapper = vtkPolyDataMapper()
            mapper.SetInputData(poly)
            mapper.SetColorModeToDirectScalars()
            mapper.SetScalarModeToUsePointData()
            self._pen_actor = pv.Actor(mapper=mapper)
            self._pen_actor.GetProperty().LightingOff()
            self.plotter.add_actor(self._pen_actor, reset_camera=False)
        poly = self._pen_actor.GetMapper().GetInput()
        poly.GetPointData().SetScalars(pv.convert_array(colours, name="pen"))
        poly.Modified()
        self.actor.SetVisibility(False)
        self._pen_actor.SetVisibility(True)
        rgb = self._rgb()
        self._pen_actor.SetVisibility(False)
        self.actor.SetVisibility(True)
        bright = (rgb[..., 0] >= 128) & self.mask
        dark = (rgb[..., 2] >= 128) & self.mask
        return _dilate(bright, dilate), _dilate(dark, dilate)

    def close(self):
        self.plotter.close()


def _dilate(mask: np.ndarray, steps: int) -> np.ndarray:
    """``mask`` grown by ``steps`` pixels in the 8-neighbourhood."""
    from scipy import ndimage

    if steps <= 0 or not mask.any():
        return mask
    return ndimage.binary_dilation(mask, structure=np.ones((3, 3), bool), iterations=steps)


def _shifted(a: np.ndarray, dy: int, dx: int, fill) -> np.ndarray:
    """``a`` moved so that ``out[y, x] = a[y + dy, x + dx]`` (``fill`` beyond the border)."""
    out = np.full_like(a, fill)
    h, w = a.shape
    ys, yd = (slice(dy, h), slice(0, h - dy)) if dy >= 0 else (slice(0, h + dy), slice(-dy, h))
    xs, xd = (slice(dx, w), slice(0, w - dx)) if dx >= 0 else (slice(0, w + dx), slice(-dx, w))
    out[yd, xd] = a[ys, xs]
    return out


def seam_mask(base: np.ndarray, wide: np.ndarray, model: np.ndarray) -> np.ndarray:
    """(h, w) bool: seam pixels of the image ``base`` (see the module docstring).

    Parameters
    ----------
    base, wide : (h, w) float, luminance of the rig and of the rig with cones widened
    model : (h, w) bool, model pixels

    Examples
    --------
    A lit disc of radius 40 on a dark model: its rim is a seam of about ``2 pi 40`` pixels
    (a little more: the rim lies just outside the disc).

    >>> yy, xx = np.mgrid[:100, :100]
    >>> inside = (yy - 50) ** 2 + (xx - 50) ** 2 <= 40**2
    >>> base = np.where(inside, 0.6, 0.1)
    >>> m = seam_mask(base, np.full((100, 100), 0.6), np.ones((100, 100), bool))
    >>> round(float(m.sum() * PX_TO_LENGTH / (2 * np.pi * 40)), 2)
    1.01
    """
    gain = wide - base
    gained = (gain >= SEAM_STEP) & model
    seam = np.zeros(base.shape, bool)
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        q_model = _shifted(model, dy, dx, False)
        q_inside = _shifted(gain, dy, dx, np.inf) < SEAM_STEP
        q_step = _shifted(base, dy, dx, -np.inf) - base >= SEAM_STEP
        seam |= q_model & q_inside & q_step
    return seam & gained


def local_contrast(lum: np.ndarray, model: np.ndarray, size: int = CONTRAST_WINDOW) -> np.ndarray:
    """(h, w) float: std of ``lum`` over the model pixels of each ``size`` x ``size`` window.

    NaN off the model and where fewer than half of the window's pixels are model pixels.

    Examples
    --------
    >>> lum = np.tile([0.2, 0.4], (8, 4))
    >>> float(np.nanmean(local_contrast(lum, np.ones((8, 8), bool))).round(2))
    0.1
    """
    from scipy import ndimage

    m = model.astype(float)
    x = np.where(model, lum, 0.0)
    area = size * size
    count = ndimage.uniform_filter(m, size, mode="constant") * area
    s1 = ndimage.uniform_filter(x, size, mode="constant") * area
    s2 = ndimage.uniform_filter(x * x, size, mode="constant") * area
    ok = model & (count >= 0.5 * area)
    with np.errstate(invalid="ignore", divide="ignore"):
        var = s2 / count - (s1 / count) ** 2
    return np.where(ok, np.sqrt(np.clip(var, 0.0, None)), np.nan)


def _seam_length(seam: np.ndarray, diameter_px: float) -> float:
    return float(np.count_nonzero(seam) * PX_TO_LENGTH / diameter_px) if diameter_px else 0.0


@dataclass(frozen=True)
class LookReference:
    """What a case's look is measured against: its pixels under the starting lights.

    Attributes
    ----------
    model, bright, dark : (h, w) bool, model pixels and the pens' dilated strokes
    start : (h, w) float, luminance under the starting lights
    seam_start : (h, w) bool, the starting rig's seam pixels outside the strokes
    contrast_start : float, mean local contrast under the starting lights outside the strokes
    """

    model: np.ndarray
    bright: np.ndarray
    dark: np.ndarray
    start: np.ndarray
    seam_start: np.ndarray
    contrast_start: float

    @property
    def outside(self) -> np.ndarray:
        """(h, w) bool: model pixels outside both pens' strokes."""
        return self.model & ~self.bright & ~self.dark


def _reference(r: LookRenderer, start_lights, bright_ids, dark_ids) -> LookReference:
    model = r.mask
    bright, dark = r.pen_masks(bright_ids, dark_ids)
    outside = model & ~bright & ~dark
    start = r.luminance(start_lights)
    seam0 = seam_mask(start, r.luminance(widened(start_lights)), model) & outside
    c_start = local_contrast(start, model)[outside]
    before = float(np.nanmean(c_start)) if np.isfinite(c_start).any() else math.nan
    return LookReference(model, bright, dark, start, seam0, before)


def look_reference(
    prepared, material, start_lights, eye, bright_ids, dark_ids, *, window_size=WINDOW
) -> LookReference:
    """The :class:`LookReference` of a case (four renders), to pass to :func:`look_metrics`."""
    r = LookRenderer(prepared, material, eye, window_size)
    try:
        return _reference(r, start_lights, bright_ids, dark_ids)
    finally:
        r.close()


def look_metrics(
    prepared,
    material,
    start_lights,
    lights,
    eye,
    bright_ids,
    dark_ids,
    *,
    window_size=WINDOW,
    images: bool = False,
    reference: LookReference | None = None,
) -> dict:
    """Seam length, new saturation and kept contrast of ``lights`` against ``start_lights``.

    Parameters
    ----------
    prepared : crayon_vtk.PreparedMesh
    material : crayon_vtk.Material | dict | None
    start_lights, lights : list of crayon_vtk.Spotlight, the rig before and after the solve
    eye : (3,) float, the designer's eye (camera position)
    bright_ids, dark_ids : (k,) int, prepared vertex ids painted with each pen
    window_size : (2,) int
    images : bool
        Also return the pictures under ``"images"``: a dict of (h, w) arrays ``start``,
        ``after`` (luminance), ``seam``, ``seam_start``, ``model``, ``bright``, ``dark``
        (bool), row 0 at the top (image order).
    reference : LookReference, optional
        :func:`look_reference` of the same prepared mesh, material, starting lights, eye,
        strokes and window: saves three of the six renders when one case scores many rigs.

    Returns
    -------
    dict
        ``seam``, ``seam_start``, ``seam_incl_strokes`` (model diameters), ``new_saturation_pct``,
        ``saturated_start_pct`` (% of model pixels), ``contrast_kept`` (ratio),
        ``model_px`` and ``diameter_px``; see the module docstring.

    Raises
    ------
    InvalidArgumentError
        If ``reference`` was made for another window size.
    """
    r = LookRenderer(prepared, material, eye, window_size)
    try:
        if reference is None:
            reference = _reference(r, start_lights, bright_ids, dark_ids)
        elif reference.model.shape != r.mask.shape:
            raise InvalidArgumentError(
                f"reference is {reference.model.shape[::-1]} pixels, the window {r.window_size}"
            )
        after = r.luminance(lights)
        seam_all = seam_mask(after, r.luminance(widened(lights)), reference.model)
    finally:
        r.close()
    ref = reference
    model, start = ref.model, ref.start
    seam = seam_all & ref.outside
    n_model = int(np.count_nonzero(model))
    diameter = 2.0 * math.sqrt(n_model / math.pi)
    new_sat = (after >= SATURATED) & (start < SATURATED) & model & ~ref.bright
    c_after = local_contrast(after, model)[ref.outside]
    before = ref.contrast_start
    kept = float(np.nanmean(c_after)) / before if before > 0 else math.nan
    out = {
        "seam": _seam_length(seam, diameter),
        "seam_start": _seam_length(ref.seam_start, diameter),
        "seam_incl_strokes": _seam_length(seam_all, diameter),
        "new_saturation_pct": 100.0 * float(np.count_nonzero(new_sat)) / max(n_model, 1),
        "saturated_start_pct": 100.0
        * float(np.count_nonzero((start >= SATURATED) & model))
        / max(n_model, 1),
        "contrast_kept": kept,
        "model_px": n_model,
        "diameter_px": diameter,
    }
    if images:
        flip = {
            "start": start,
            "after": after,
            "seam": seam,
            "seam_start": ref.seam_start,
            "model": model,
            "bright": ref.bright,
            "dark": ref.dark,
        }
        out["images"] = {k: v[::-1] for k, v in flip.items()}
    return out


#: References of the cases :func:`case_look` scored last: id -> (case, reference).
_CASE_REFERENCES: dict = {}
#: How many cases' references :func:`case_look` keeps (about 1.5 MB each at 400x400).
CASE_CACHE = 32


def case_look(case, lights, *, window_size=WINDOW, images: bool = False) -> dict:
    """:func:`look_metrics` of ``lights`` on a :class:`benchmarks.harness.Case`.

    The harness's designers use the default :class:`crayon_vtk.Material`. The case's
    :class:`LookReference` is kept for the last :data:`CASE_CACHE` cases, so scoring more
    rigs on a case costs two renders each.
    """
    painted = case.painted
    bright, dark = np.flatnonzero(painted > 0), np.flatnonzero(painted < 0)
    key = (id(case), tuple(window_size))
    hit = _CASE_REFERENCES.get(key)
    if hit is None or hit[0] is not case:
        ref = look_reference(
            case.prepared,
            Material(),
            case.start_lights,
            case.eye,
            bright,
            dark,
            window_size=window_size,
        )
        _CASE_REFERENCES[key] = (case, ref)  # holding the case keeps its id unique
        while len(_CASE_REFERENCES) > CASE_CACHE:
            _CASE_REFERENCES.pop(next(iter(_CASE_REFERENCES)))
        hit = _CASE_REFERENCES[key]
    return look_metrics(
        case.prepared,
        Material(),
        case.start_lights,
        lights,
        case.eye,
        bright,
        dark,
        window_size=window_size,
        images=images,
        reference=hit[1],
    )
