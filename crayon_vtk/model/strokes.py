"""Strokes (paper section 3): screen polylines or point ids -> hit vertices with strength."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidStrokeError
from .camera import display_to_rays
from .raycast import first_hits

PENS = ("bright", "dark")
#: Strength one vertex may accumulate from retracing (keeps 100 retraces stable).
MAX_STRENGTH = 3.0


@dataclass(frozen=True)
class Stroke:
    """One input stroke.

    Attributes
    ----------
    pen : {"bright", "dark"}
    ids : (h,) int, prepared-mesh vertex ids it touched (unique, sorted)
    strength : (h,) float, > 0; one pass over a vertex gives about 1, retracing adds up
    """

    pen: str
    ids: np.ndarray
    strength: np.ndarray

    @property
    def sign(self) -> float:
        return 1.0 if self.pen == "bright" else -1.0


def check_pen(pen) -> str:
    if pen not in PENS:
        raise InvalidStrokeError(f"pen must be 'bright' or 'dark', got {pen!r}")
    return pen


def stroke_from_ids(point_ids, pen: str, strength: float, n_points: int) -> Stroke:
    """A stroke from prepared-mesh point ids (scripts). Repeated ids count repeatedly."""
    check_pen(pen)
    if isinstance(strength, bool) or not isinstance(
        strength, (int, float, np.integer, np.floating)
    ):
        raise InvalidStrokeError(f"strength must be a number, got {strength!r}")
    if not np.isfinite(strength) or strength <= 0:
        raise InvalidStrokeError(f"strength must be finite and > 0, got {strength}")
    try:
        ids = np.asarray(point_ids)
    except Exception:
        raise InvalidStrokeError("point_ids must be a sequence of integers") from None
    if ids.ndim == 0:
        ids = ids.reshape(1)
    if ids.ndim != 1 or ids.size == 0:
        raise InvalidStrokeError(
            f"point_ids must be a non-empty 1-D sequence, got shape {ids.shape}"
        )
    if ids.dtype.kind not in "iu":
        if ids.dtype.kind == "f" and np.all(np.isfinite(ids)) and np.all(ids == np.round(ids)):
            ids = ids.astype(np.int64)
        else:
            raise InvalidStrokeError(f"point_ids must be integers, got dtype {ids.dtype}")
    if ids.min() < 0 or ids.max() >= n_points:
        raise InvalidStrokeError(
            f"point ids must lie in [0, {n_points}), got range [{ids.min()}, {ids.max()}]"
        )
    uniq, counts = np.unique(ids, return_counts=True)
    return Stroke(pen, uniq, np.minimum(counts * float(strength), MAX_STRENGTH))


def _resample(xy: np.ndarray, spacing: float) -> np.ndarray:
    """Points along the polyline at most ``spacing`` pixels apart (vertices kept)."""
    if len(xy) == 1:
        return xy
    out = [xy[:1]]
    for a, b in zip(xy[:-1], xy[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + (b - a) * t)
    return np.concatenate(out)


def stroke_from_screen(prepared, xy, *, camera, window_size, pen: str, radius_px: float) -> Stroke:
    """Cast the stroke's pixels into the scene and paint the visible surface under the brush.

    Rays go from the camera through samples of the polyline (at most a third of the brush
    radius apart) and keep their first hit (``vtkCellLocator``, the paper's C_ray). Each hit
    paints front-facing vertices within the brush radius (measured in pixels at the hit's
    depth) with weight ``1 - (d/r)^2``; weights add along the stroke and are normalised so
    one straight pass gives the vertices on its centre line a strength of about 1.

    Raises
    ------
    InvalidStrokeError
        Empty or non-finite polyline, bad window size or radius, or no sample hits the model.
    """
    check_pen(pen)
    try:
        xy = np.asarray(xy, dtype=float)
    except (TypeError, ValueError):
        raise InvalidStrokeError("stroke xy must be an (k, 2) array of pixel coordinates") from None
    if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) == 0:
        raise InvalidStrokeError(f"stroke xy must have shape (k, 2) with k >= 1, got {xy.shape}")
    if not np.all(np.isfinite(xy)):
        raise InvalidStrokeError("stroke xy contains NaN or Inf pixel coordinates")
    try:
        w, h = (int(v) for v in window_size)
    except (TypeError, ValueError):
        raise InvalidStrokeError(
            f"window_size must be (width, height), got {window_size!r}"
        ) from None
    if w <= 0 or h <= 0:
        raise InvalidStrokeError(f"window_size must be positive, got {(w, h)}")
    if not np.isfinite(radius_px) or radius_px <= 0:
        raise InvalidStrokeError(f"radius_px must be > 0, got {radius_px}")
    if not hasattr(camera, "GetCompositeProjectionTransformMatrix"):
        raise InvalidStrokeError(
            f"camera must be a pv.Camera or vtkCamera, got {type(camera).__name__}"
        )

    spacing = max(radius_px / 3.0, 0.5)
    samples = _resample(xy, spacing)
    near, far = display_to_rays(samples, camera, (w, h))
    eye = np.asarray(camera.GetPosition(), dtype=float)
    cells, points = first_hits(prepared.locator, near, far)
    hit = cells >= 0
    # A back face seen through a hole: VTK shades it with the flipped normal, which no
    # outward-normal light model reproduces, so such samples paint nothing.
    facing = np.zeros(len(cells), bool)
    facing[hit] = np.einsum("ij,ij->i", prepared.face_normals[cells[hit]], eye - points[hit]) >= 0
    back = int(np.count_nonzero(hit & ~facing))
    hits = points[facing]
    if not len(hits):
        if back:
            raise InvalidStrokeError(
                f"the stroke only touches back faces seen through a hole ({back} samples): "
                "paint the outside of the surface"
            )
        raise InvalidStrokeError(
            "the stroke misses the model entirely (no sample hits the surface)"
        )
    # Brush radius in world units at each hit's distance (perspective: grows with depth).
    angle = np.radians(camera.GetViewAngle())
    world_per_px = 2.0 * np.linalg.norm(hits - eye, axis=1) * np.tan(angle / 2.0) / h
    if camera.GetParallelProjection():
        world_per_px = np.full(len(hits), 2.0 * camera.GetParallelScale() / h)
    radius = radius_px * world_per_px
    local = hits - prepared.center
    weights = np.zeros(prepared.n_points)
    to_eye = eye[None, :] - prepared.points
    for hit, r, ids in zip(local, radius, prepared.kdtree.query_ball_point(local, radius)):
        if not ids:
            continue
        ids = np.asarray(ids)
        front = np.einsum("ij,ij->i", prepared.normals[ids], to_eye[ids]) > 0
        ids = ids[front]
        d = np.linalg.norm(prepared.points[ids] - prepared.center - hit, axis=1)
        weights[ids] += 1.0 - (d / r) ** 2
    # A straight pass deposits about (4 r / 3) / spacing on its centre line.
    weights *= spacing / (4.0 * radius_px / 3.0)
    ids = np.flatnonzero(weights > 1e-3)
    if len(ids) == 0:
        # The brush hit the surface but caught no vertex (a huge triangle): paint its corners.
        nearest = prepared.kdtree.query(local)[1]
        ids = np.unique(nearest)
        weights[ids] = 1.0
    return Stroke(pen, ids, np.minimum(weights[ids], MAX_STRENGTH))
