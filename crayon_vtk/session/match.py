"""Match a picture: derive bright and dark strokes from a reference image of the model.

The paper's Figure 5 reverse-engineers the lighting of a pre-rendered picture by painting, by
hand, where the picture is lighter or darker than the model. :func:`match_image` does it
automatically through the designer's public API: each round compares the model with the
picture at the visible vertices, paints where they differ, and solves, while the error to the
picture falls.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import sparse

from ..errors import InvalidArgumentError, InvalidPictureError
from ..files.picture_file import read_picture_file
from ..files.safe_io import read_regular
from ..model.camera import world_to_display
from ..model.raycast import first_hits
from .working_copy import SolveTicket

log = logging.getLogger(__name__)

#: Largest camera file read (a camera is a few hundred bytes).
MAX_CAMERA_FILE_BYTES = 1 << 16
#: Rec. 709 luminance weights (the designer's colours are compared by their luminance).
LUMA = np.array([0.2126, 0.7152, 0.0722])
#: A pixel belongs to the background when every channel is this close to the border colour.
BACKGROUND_TOLERANCE = 4.0 / 255.0
#: Vertices seen at a grazing angle (cosine below this) are left out: their pixel mixes in
#: the silhouette and its neighbours.
GRAZING_COS = 0.2
#: Soft spots that cut the error to this fraction already match the picture: no hard trial.
SOFT_GOOD_ENOUGH = 0.1
#: Hard spots are used for a picture when their first round ends below this fraction of the
#: soft spots' error (soft spots keep a rig free of cone seams; heptoroid: 0.73 -> 0.96).
HARD_SPOT_MARGIN = 0.8
#: Each round's new strokes start where model and picture differ by at least this much.
STROKE_THRESHOLD = 0.05
#: ... and, in later rounds, at least this much (what is left is smaller and wider).
LATER_THRESHOLD = 0.015
#: Strength levels of the painted strokes (one paint call per level and pen).
STRENGTH_LEVELS = np.array([0.01, 0.03, 0.1, 0.25, 0.5, 1.0, 2.0, 3.0])
#: A round is kept only if it lowers the error by at least this fraction of the error.
MIN_RELATIVE_GAIN = 0.02
#: A floor-only picture is read as a gamma only when its match ends below this fraction of
#: the gain reading's error (on 5 benchmark cases: a gamma 1.4 ended at 0.1-0.2 times the
#: gain reading's error, an exposure of 0.8 at 0.85-3.1 times it).
GAMMA_MARGIN = 0.8
#: Rounds when ``rounds=None``.
MAX_ROUNDS = 6


@dataclass(frozen=True)
class ToneCurve:
    """The picture's tone relative to the renderer: ``picture = gain * render ** gamma``.

    Attributes
    ----------
    gain, gamma : float
        Exposure (global scale) and gamma; ``(1, 1)`` for a picture of this renderer.
    background : (3,) float
        Background colour in [0, 1], the median of the picture's border pixels.
    """

    gain: float = 1.0
    gamma: float = 1.0
    background: tuple = (0.0, 0.0, 0.0)

    def __call__(self, render) -> np.ndarray:
        """Picture values (n,) for renderer luminance ``render`` (n,) in [0, 1]."""
        return self.gain * np.clip(render, 0.0, 1.0) ** self.gamma

    def inverse(self, picture) -> np.ndarray:
        """Renderer luminance (n,) in [0, 1] that shows as ``picture`` (n,)."""
        base = np.clip(np.asarray(picture, dtype=float) / self.gain, 0.0, None)
        return np.clip(base ** (1.0 / self.gamma), 0.0, 1.0)


@dataclass
class MatchRound:
    """One round: the strokes it painted and the error to the picture after its solve."""

    error: float
    n_bright: int
    n_dark: int
    n_lights: int
    seconds: float
    kept: bool
    solve: object = None  # the round's SolveResult


@dataclass(frozen=True)
class MatchAttempt:
    """One whole match that :func:`match_image` tried on a working copy of the designer.

    Attributes
    ----------
    tone : ToneCurve, the reading of the picture it matched
    spots : str, the style of its new lights ("soft" or "hard")
    solves : int, the rounds it solved (one solve each)
    error : float, its error to the picture at the end (picture units)
    kept : bool, whether the designer took its rig (one attempt of a match is kept)
    """

    tone: ToneCurve
    spots: str
    solves: int
    error: float
    kept: bool


@dataclass
class MatchResult:
    """What :func:`match_image` did.

    Attributes
    ----------
    lights : list of Spotlight, the designer's rig at the end
    history : list of float, mean |tone(model) - picture| over the compared vertices before
        the first round and after every kept round (picture units, [0, 1])
    rounds : list of MatchRound, every round tried (a last one that did not help is undone)
    tone : ToneCurve, the estimated tone of the picture
    n_compared : int, visible vertices compared with the picture
    seconds : float
    stopped : str, why the loop ended
    attempts : list of MatchAttempt, every whole match tried (tone readings, hard spots), in
        order; the kept one's rounds are ``rounds``
    """

    lights: list
    history: list
    rounds: list
    tone: ToneCurve
    n_compared: int
    seconds: float
    stopped: str = ""
    attempts: list = field(default_factory=list)

    @property
    def reduction(self) -> float:
        """``1 - history[-1] / history[0]``: the fraction of the start's error removed."""
        return 1.0 - self.history[-1] / self.history[0] if self.history[0] > 0 else 0.0


# -- pictures and cameras --------------------------------------------------------------------
def read_picture(picture) -> np.ndarray:
    """An (h, w, 3) float picture in [0, 1], row 0 at the top.

    Parameters
    ----------
    picture : array or str or pathlib.Path
        (h, w) or (h, w, 3|4) uint8 or float in [0, 1] as ``plotter.screenshot()`` returns
        it, or a PNG, JPEG, TIFF or BMP file (checked before VTK decodes it,
        :func:`crayon_vtk.files.picture_file.read_picture_file`).

    Examples
    --------
    >>> import numpy as np
    >>> from crayon_vtk.session.match import read_picture
    >>> read_picture(np.full((4, 6), 255, np.uint8)).shape
    (4, 6, 3)
    """
    if isinstance(picture, (str, Path)):
        path, picture = Path(picture), read_picture_file(Path(picture))
        log.info("read picture %s: %s pixels", path, "x".join(map(str, np.shape(picture)[1::-1])))
    try:
        img = np.asarray(picture)
    except Exception:
        raise InvalidPictureError("picture must be an array or an image file path") from None
    if img.ndim == 2:
        img = img[:, :, None].repeat(3, axis=2)
    if img.ndim != 3 or img.shape[2] not in (3, 4) or min(img.shape[:2]) < 3:
        raise InvalidPictureError(
            f"picture must have shape (h, w), (h, w, 3) or (h, w, 4), got {img.shape}"
        )
    img = img[:, :, :3]
    if img.dtype.kind in "iu":
        if img.dtype != np.uint8 and (img.min() < 0 or img.max() > 255):
            raise InvalidPictureError("integer pictures must hold 8-bit values in [0, 255]")
        return img.astype(float) / 255.0
    if img.dtype.kind != "f":
        raise InvalidPictureError(f"picture must be uint8 or float, got dtype {img.dtype}")
    img = img.astype(float)
    if not np.all(np.isfinite(img)):
        raise InvalidPictureError(
            f"picture holds {int(np.count_nonzero(~np.isfinite(img)))} NaN or Inf values"
        )
    if img.min() < 0.0 or img.max() > 1.0:
        raise InvalidPictureError(
            f"float pictures must lie in [0, 1], got [{img.min():.3g}, {img.max():.3g}]"
        )
    return img


def camera_from_position(camera_position, *, view_angle=30.0, parallel_scale=None):
    """A ``vtkCamera`` from pyvista's ``camera_position`` ``[position, focal_point, view_up]``.

    Parameters
    ----------
    camera_position : (3, 3) float
        What ``plotter.camera_position`` gives (a ``pv.CameraPosition`` or three triples).
    view_angle : float, default: 30.0
        Vertical view angle in degrees (VTK's and pyvista's default).
    parallel_scale : float, optional
        Set for a parallel projection (half the view's height in world units).

    Examples
    --------
    >>> from crayon_vtk.session.match import camera_from_position
    >>> cam = camera_from_position([(0, 0, 5), (0, 0, 0), (0, 1, 0)])
    >>> cam.GetPosition(), cam.GetViewAngle()
    ((0.0, 0.0, 5.0), 30.0)
    """
    from vtkmodules.vtkRenderingCore import vtkCamera

    try:
        pos, focal, up = (np.asarray(v, dtype=float).reshape(3) for v in camera_position)
    except (TypeError, ValueError):
        raise InvalidArgumentError(
            "camera_position must be [position, focal_point, view_up], three (x, y, z) triples"
        ) from None
    if not np.all(np.isfinite(np.r_[pos, focal, up])) or np.allclose(pos, focal):
        raise InvalidArgumentError("camera position and focal point must be finite and distinct")
    cam = vtkCamera()
    cam.SetPosition(*pos)
    cam.SetFocalPoint(*focal)
    cam.SetViewUp(*up)
    cam.SetViewAngle(float(view_angle))
    if parallel_scale is not None:
        cam.ParallelProjectionOn()
        cam.SetParallelScale(float(parallel_scale))
    cam.OrthogonalizeViewUp()
    return cam


def read_camera_file(path):
    """A ``vtkCamera`` and ``window_size`` from a camera file: crayon-vtk's JSON or ParaView's.

    crayon-vtk's JSON holds ``{"camera_position": [[x, y, z], [fx, fy, fz], [ux, uy, uz]],
    "window_size": [w, h]}`` (pyvista's ``plotter.camera_position`` and
    ``plotter.window_size``), optionally ``"view_angle"`` (degrees, default 30) and
    ``"parallel_scale"`` (for a parallel projection). A ParaView ``.pvcc`` file (View >
    Camera > Save Camera: the XML ``PVCameraConfiguration``, version 1.0) gives
    ``CameraPosition``, ``CameraFocalPoint``, ``CameraViewUp``, ``CameraViewAngle`` and,
    when ``CameraParallelProjection`` is 1, ``CameraParallelScale``; it holds no window size.
    The kind is read from the content (XML starts with ``<``), not the file's name.

    Parameters
    ----------
    path : str or pathlib.Path
        The camera file (at most :data:`MAX_CAMERA_FILE_BYTES`, a regular file).

    Returns
    -------
    camera : vtkCamera
        The camera.
    window_size : tuple of int or None
        ``(w, h)``; None when the file has none (every ``.pvcc`` file).

    Raises
    ------
    InvalidArgumentError
        An unreadable or oversized file, malformed JSON or XML, a DOCTYPE (refused: no entity
        is ever expanded), a missing or malformed field (named).

    Examples
    --------
    >>> import os, tempfile
    >>> from crayon_vtk.session.match import read_camera_file
    >>> path = os.path.join(tempfile.mkdtemp(), "cam.json")
    >>> _ = open(path, "w").write('{"camera_position": [[0, 0, 5], [0, 0, 0], [0, 1, 0]]}')
    >>> cam, size = read_camera_file(path)
    >>> cam.GetPosition(), size
    ((0.0, 0.0, 5.0), None)
    """
    data = read_regular(path, MAX_CAMERA_FILE_BYTES, InvalidArgumentError)
    is_xml = data.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"<")
    spec = _pvcc_spec(data, path) if is_xml else _json_spec(data, path)
    view_angle = spec.get("view_angle", 30.0)
    if not _finite_number(view_angle) or not 0.0 < view_angle < 180.0:
        raise InvalidArgumentError(
            f"camera file {path}: view angle must be a number in (0, 180) degrees, "
            f"got {view_angle!r}"
        )
    scale = spec.get("parallel_scale")
    if scale is not None and (not _finite_number(scale) or scale <= 0):
        raise InvalidArgumentError(
            f"camera file {path}: parallel scale must be a positive number, got {scale!r}"
        )
    try:
        cam = camera_from_position(
            spec["camera_position"], view_angle=view_angle, parallel_scale=scale
        )
    except InvalidArgumentError as exc:
        raise InvalidArgumentError(f"camera file {path}: {exc}") from None
    return cam, _window_size(spec.get("window_size"), path)


#: Largest window side a camera file may ask for (pixels).
MAX_WINDOW_SIDE = 16384
#: The ``.pvcc`` properties read, and their element counts.
PVCC_PROPERTIES = {
    "CameraPosition": 3,
    "CameraFocalPoint": 3,
    "CameraViewUp": 3,
    "CameraViewAngle": 1,
    "CameraParallelScale": 1,
    "CameraParallelProjection": 1,
}
_PVCC_REQUIRED = ("CameraPosition", "CameraFocalPoint", "CameraViewUp")


def _finite_number(value) -> bool:
    """A finite int or float (not a boolean)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return bool(np.isfinite(float(value)))
    except OverflowError:
        return False


def _window_size(size, path) -> tuple[int, int] | None:
    """``(w, h)`` from a camera file's ``window_size``, each an integer in [1, 16384]."""
    if size is None:
        return None
    ok = isinstance(size, list) and len(size) == 2
    ok = ok and all(isinstance(v, int) and not isinstance(v, bool) for v in size)
    if not ok or not all(1 <= v <= MAX_WINDOW_SIDE for v in size):
        raise InvalidArgumentError(
            f"camera file {path}: window_size must be [width, height], integers in "
            f"[1, {MAX_WINDOW_SIDE}], got {str(size)[:60]}"
        )
    return int(size[0]), int(size[1])


def _json_spec(data: bytes, path) -> dict:
    """The fields of crayon-vtk's JSON camera file."""
    try:
        spec = json.loads(data)
    except (ValueError, RecursionError) as exc:  # UnicodeDecodeError too
        raise InvalidArgumentError(f"cannot read camera file {path}: {exc}") from None
    if not isinstance(spec, dict) or "camera_position" not in spec:
        raise InvalidArgumentError(f"camera file {path} needs a 'camera_position' entry")
    return spec


def _pvcc_spec(data: bytes, path) -> dict:
    """The fields of a ParaView ``.pvcc`` camera file, in :func:`_json_spec`'s names."""
    import xml.etree.ElementTree as ET

    # A DOCTYPE is where entities are declared (expat expands internal ones): none is read.
    if b"<!doctype" in data.lower() or b"<!entity" in data.lower():
        raise InvalidArgumentError(f"camera file {path}: a DOCTYPE or ENTITY is not allowed")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise InvalidArgumentError(f"camera file {path}: not well-formed XML ({exc})") from None
    if root.tag != "PVCameraConfiguration":
        raise InvalidArgumentError(
            f"camera file {path}: the root element must be PVCameraConfiguration "
            f"(ParaView's Save Camera), got {root.tag[:60]!r}"
        )
    if root.get("version") != "1.0":
        raise InvalidArgumentError(
            f"camera file {path}: unsupported PVCameraConfiguration version "
            f"{root.get('version')!r} (this build reads 1.0)"
        )
    values = _pvcc_values(root, path)
    missing = [name for name in _PVCC_REQUIRED if name not in values]
    if missing:
        raise InvalidArgumentError(f"camera file {path} lacks {', '.join(missing)}")
    spec: dict = {"camera_position": [values[name] for name in _PVCC_REQUIRED]}
    if "CameraViewAngle" in values:
        spec["view_angle"] = values["CameraViewAngle"][0]
    if values.get("CameraParallelProjection", [0.0])[0] not in (0.0, 1.0):
        raise InvalidArgumentError(f"camera file {path}: CameraParallelProjection must be 0 or 1")
    if values.get("CameraParallelProjection", [0.0])[0] == 1.0:
        if "CameraParallelScale" not in values:
            raise InvalidArgumentError(
                f"camera file {path}: a parallel projection needs CameraParallelScale"
            )
        spec["parallel_scale"] = values["CameraParallelScale"][0]
    return spec


def _pvcc_values(root, path) -> dict[str, list[float]]:
    """``{property name: [values]}`` of the view proxy's camera properties in a ``.pvcc``."""
    proxies = [p for p in root.iter("Proxy") if p.get("group") == "views"]
    if len(proxies) != 1:
        raise InvalidArgumentError(
            f"camera file {path}: needs one view Proxy (group 'views'), found {len(proxies)}"
        )
    values: dict[str, list[float]] = {}
    for prop in proxies[0].iter("Property"):
        name = prop.get("name")
        if name not in PVCC_PROPERTIES:
            continue  # CenterOfRotation, RotationFactor: not the camera's
        count = PVCC_PROPERTIES[name]
        elements = {e.get("index"): e.get("value") for e in prop.iter("Element")}
        try:
            numbers = [float(elements[str(i)]) for i in range(count)]
        except (KeyError, TypeError, ValueError):
            numbers = []
        if len(elements) != count or len(numbers) != count or not np.all(np.isfinite(numbers)):
            raise InvalidArgumentError(
                f"camera file {path}: {name} must hold {count} finite number(s) "
                f"(Element index 0..{count - 1})"
            )
        values[name] = numbers
    return values


def write_camera_file(path, plotter) -> None:
    """Write ``plotter``'s camera and window size in the format :func:`read_camera_file` reads."""
    cam = plotter.camera
    spec = {
        "camera_position": [list(map(float, v)) for v in plotter.camera_position],
        "window_size": [int(v) for v in plotter.window_size],
        "view_angle": float(cam.GetViewAngle()),
    }
    if cam.GetParallelProjection():
        spec["parallel_scale"] = float(cam.GetParallelScale())
    Path(path).write_text(json.dumps(spec, indent=2) + "\n")


def _as_camera(camera):
    if hasattr(camera, "camera") and hasattr(camera.camera, "GetPosition"):
        camera = camera.camera  # a plotter
    if not hasattr(camera, "GetCompositeProjectionTransformMatrix"):
        raise InvalidArgumentError(
            f"camera must be a pv.Camera or vtkCamera, got {type(camera).__name__}"
        )
    return camera


# -- what the picture shows at each vertex ---------------------------------------------------
@dataclass
class PictureSamples:
    """The picture read at the model's visible vertices.

    Attributes
    ----------
    ids : (m,) int, compared vertices (visible, front-facing, away from silhouettes)
    value : (m,) float, picture luminance there (bilinear between pixel centres)
    background : (3,) float, the border colour
    """

    ids: np.ndarray
    value: np.ndarray
    background: np.ndarray


def sample_picture(prepared, image, *, camera, window_size) -> PictureSamples:
    """Read ``image`` (h, w, 3) at the vertices of ``prepared`` that ``camera`` sees.

    A vertex is compared when it projects inside the picture, faces the eye at more than a
    grazing angle, no incident triangle faces away (a fold), the segment from it to the eye
    hits nothing (:func:`crayon_vtk.model.raycast.first_hits`), and the 3x3 pixels around it are not
    background (the border's median colour; skipped when that would drop most vertices, i.e.
    the model has the background's colour).

    Raises
    ------
    InvalidPictureError
        The picture's size is not ``window_size``, or it shows no model where the model is.
    """
    from vtkmodules.vtkRenderingCore import vtkRenderer

    w, h = (int(v) for v in window_size)
    if image.shape[:2] != (h, w):
        raise InvalidPictureError(
            f"picture is {image.shape[1]}x{image.shape[0]} pixels but window_size is {w}x{h}"
        )
    renderer = vtkRenderer()
    renderer.SetActiveCamera(camera)
    pts, nrm = prepared.points, prepared.normals
    disp = world_to_display(pts, renderer, (w, h))
    eye = np.asarray(camera.GetPosition(), dtype=float)
    if camera.GetParallelProjection():
        dop = np.asarray(camera.GetDirectionOfProjection(), dtype=float)
        to_eye = np.broadcast_to(-dop, pts.shape)
        ends = pts - dop * 2.0 * (prepared.diagonal + np.linalg.norm(eye - prepared.center))
    else:
        to_eye = eye[None, :] - pts
        to_eye = to_eye / np.linalg.norm(to_eye, axis=1, keepdims=True)
        ends = np.broadcast_to(eye, pts.shape)
    cos = np.einsum("ij,ij->i", nrm, to_eye)
    faces = prepared.faces
    a, b, c = (pts[faces[:, i]] for i in range(3))
    face_eye = -dop[None, :] if camera.GetParallelProjection() else eye[None, :] - a
    back = np.einsum("ij,ij->i", np.cross(b - a, c - a), face_eye) <= 0
    folded = np.zeros(len(pts), bool)
    folded[faces[back].reshape(-1)] = True
    # In front of the eye, whatever the camera's clipping range (a camera read from a file
    # has VTK's default one, which a large model lies beyond).
    view_dir = np.asarray(camera.GetDirectionOfProjection(), dtype=float)
    inside = ((pts - eye) @ view_dir > 0) & (disp[:, 0] >= 1.5) & (disp[:, 0] < w - 1.5)
    inside &= (disp[:, 1] >= 1.5) & (disp[:, 1] < h - 1.5)
    cand = np.flatnonzero(inside & (cos > GRAZING_COS) & ~folded)
    eps = 1e-4 * prepared.diagonal
    cells, _ = first_hits(prepared.locator, pts[cand] + eps * nrm[cand], ends[cand])
    seen = cand[cells < 0]
    if len(seen) == 0:
        raise InvalidPictureError("the camera sees none of the model: check camera and mesh")

    up = image[::-1]  # VTK display rows start at the bottom
    border = np.concatenate([up[0], up[-1], up[:, 0], up[:, -1]])
    background = np.median(border, axis=0)
    fg = np.any(np.abs(up - background) > BACKGROUND_TOLERANCE, axis=2)
    px = np.floor(disp[seen, :2]).astype(int)
    ok = np.ones(len(seen), bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            ok &= fg[px[:, 1] + dy, px[:, 0] + dx]
    if np.count_nonzero(fg[px[:, 1], px[:, 0]]) < 0.05 * len(seen):
        raise InvalidPictureError(
            "the picture shows background where the model is (at "
            f"{100 * np.mean(~fg[px[:, 1], px[:, 0]]):.0f}% of its visible vertices): "
            "wrong picture, camera or window size?"
        )
    if np.count_nonzero(ok) >= 0.5 * len(seen):
        seen = seen[ok]
    lum = up @ LUMA
    fx, fy = disp[seen, 0] - 0.5, disp[seen, 1] - 0.5
    x0, y0 = np.floor(fx).astype(int), np.floor(fy).astype(int)
    tx, ty = fx - x0, fy - y0
    value = (
        lum[y0, x0] * (1 - tx) * (1 - ty)
        + lum[y0, x0 + 1] * tx * (1 - ty)
        + lum[y0 + 1, x0] * (1 - tx) * ty
        + lum[y0 + 1, x0 + 1] * tx * ty
    )
    return PictureSamples(seen, value, background)


# -- tone --------------------------------------------------------------------------------------
#: A plateau (the unlit floor or the saturated top) holds values within this of its end.
PLATEAU_WIDTH = 0.75 / 255.0
#: Fraction of the compared vertices a floor or top plateau needs, and how many times more
#: values it holds than the band of the same width next to it (a smooth tail is no plateau).
PLATEAU_SHARE, PLATEAU_SPIKE = 0.01, 2.0
#: A floor this close to the ambient level (or a top this close to 1) is this renderer's.
TONE_TOLERANCE = 1.5 / 255.0


def _plateau(values, *, top: bool):
    """(level, found): the median of the values at the lowest (or highest) end and whether
    they form a plateau (:data:`PLATEAU_SHARE`, :data:`PLATEAU_SPIKE`)."""
    v = -values if top else values
    end = float(v.min())
    first = v <= end + PLATEAU_WIDTH
    second = (v > end + PLATEAU_WIDTH) & (v <= end + 2 * PLATEAU_WIDTH)
    found = first.mean() >= PLATEAU_SHARE and first.sum() >= PLATEAU_SPIKE * second.sum()
    level = float(np.median(v[first]))
    return (-level if top else level), bool(found)


def estimate_tone(picture, *, ambient: float, background=(0.0, 0.0, 0.0)) -> ToneCurve:
    """The picture's gain and gamma from its two fixed points, the unlit floor and saturation.

    This renderer draws every surface point no light reaches at exactly the ambient level
    (8-bit: ``round(255 * ambient) / 255``) and clamps at 1, so a picture of it has a floor
    plateau at ``ambient`` and, where lights add up, a top plateau at 1. A picture with a
    floor at ``f`` and a top at ``t`` has ``gain = t`` and ``gamma = log(f / t) / log(ambient)``.
    With a floor but no top the change is taken as a gamma (``gain = 1``); with no floor (a
    picture without unlit surface, e.g. under a light kit) the tone is the identity. The
    estimate uses the picture alone, so the lights never absorb an exposure change (and a
    lighting change never becomes a tone change).

    Parameters
    ----------
    picture : (m,) float
        Picture luminance at the compared vertices.
    ambient : float
        The material's ambient coefficient.

    Examples
    --------
    >>> import numpy as np
    >>> from crayon_vtk.session.match import estimate_tone
    >>> render = np.r_[np.full(50, 26 / 255), np.linspace(0.2, 0.9, 900), np.ones(50)]
    >>> t = estimate_tone(0.8 * render ** 1.4, ambient=0.1)
    >>> round(t.gain, 3), round(t.gamma, 3)
    (0.8, 1.4)
    >>> estimate_tone(render, ambient=0.1).gamma
    1.0
    """
    p = np.asarray(picture, dtype=float)
    bg = tuple(float(v) for v in background)
    floor_level = round(255.0 * ambient) / 255.0
    if len(p) == 0 or not 0.0 < floor_level < 1.0:
        return ToneCurve(background=bg)
    floor, has_floor = _plateau(p, top=False)
    top, has_top = _plateau(p, top=True)
    has_floor &= floor > 0.0
    has_top &= top > floor + 0.1 and top < 1.0 - TONE_TOLERANCE
    gain = top if has_top else 1.0
    if not has_floor or abs(floor - floor_level * gain) <= TONE_TOLERANCE:
        return ToneCurve(gain=gain, background=bg)
    gamma = float(np.log(floor / gain) / np.log(floor_level))
    return ToneCurve(gain=float(gain), gamma=float(np.clip(gamma, 0.25, 4.0)), background=bg)


def tone_candidates(picture, *, ambient: float, background=(0.0, 0.0, 0.0)) -> list:
    """The tones the picture allows: :func:`estimate_tone`'s, and where it saw a floor that is
    not the ambient level but no saturated top (one fixed point for two unknowns), also the
    pure gain ``floor / ambient`` that explains the same floor (second in the list)."""
    first = estimate_tone(picture, ambient=ambient, background=background)
    if first.gain != 1.0 or first.gamma == 1.0:
        return [first]
    floor_level = round(255.0 * ambient) / 255.0
    gain = floor_level**first.gamma / floor_level
    return [first, ToneCurve(gain=float(gain), background=first.background)]


# -- strokes -----------------------------------------------------------------------------------
def _neighbour_mean(prepared, ids, values) -> np.ndarray:
    """Average of ``values`` over each compared vertex and its compared 1-ring neighbours."""
    n = prepared.n_points
    e = prepared.edges
    pos = np.full(n, -1)
    pos[ids] = np.arange(len(ids))
    both = (pos[e[:, 0]] >= 0) & (pos[e[:, 1]] >= 0)
    i, j = pos[e[both, 0]], pos[e[both, 1]]
    m = len(ids)
    adj = sparse.coo_matrix(
        (np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])), shape=(m, m)
    ).tocsr() + sparse.identity(m, format="csr")
    return (adj @ values) / np.asarray(adj.sum(axis=1)).ravel()


def derive_strokes(prepared, ids, difference, *, threshold: float = STROKE_THRESHOLD):
    """Bright and dark strokes asking for ``difference`` (m,) at vertices ``ids`` (m,).

    The difference (picture in renderer luminance minus model, clamped) is averaged over each
    vertex's 1-ring (pixel noise and 8-bit steps do not paint); vertices beyond ``threshold``
    are painted with the pen of its sign and the strength for which the designer's target
    rule (a change of ``(0.15 + 0.5 k_v) sqrt(strength)``,
    :func:`crayon_vtk.solve.target.build_target`)
    asks for that change, rounded to :data:`STRENGTH_LEVELS`.

    Returns
    -------
    list of (pen, ids, strength)
    """
    smooth = _neighbour_mean(prepared, ids, difference)
    out = []
    for pen, sign in (("bright", 1.0), ("dark", -1.0)):
        sel = sign * smooth > threshold
        if not sel.any():
            continue
        v = ids[sel]
        strength = (sign * smooth[sel] / (0.15 + 0.5 * prepared.k[v])) ** 2
        level = np.abs(np.log(strength)[:, None] - np.log(STRENGTH_LEVELS)[None, :]).argmin(1)
        for k in np.unique(level):
            out.append((pen, v[level == k], float(STRENGTH_LEVELS[k])))
    return out


# -- the loop ----------------------------------------------------------------------------------
def match_image(
    designer,
    picture,
    *,
    camera,
    window_size,
    rounds=None,
    progress=None,
    tone: str = "fit",
    **solve_options,
) -> MatchResult:
    """Derive strokes from ``picture`` and solve, round by round, while its error falls.

    Parameters
    ----------
    designer : LightDesigner
    picture : array or str or pathlib.Path
        (h, w) or (h, w, 3|4) uint8 or float in [0, 1] (row 0 at the top), as
        ``plotter.screenshot()`` returns it, or an image file; taken through ``camera``.
    camera : pv.Camera | vtkCamera | pv.Plotter
    window_size : (w, h) int
        Must equal the picture's size.
    rounds : int, optional
        Most rounds (default :data:`MAX_ROUNDS`); the loop also stops when a round does not
        lower the error by :data:`MIN_RELATIVE_GAIN`, and undoes such a round.
    progress : callable (stage: str, fraction: float), optional
    tone : {"fit", "none"}
        ``"fit"``: estimate the picture's gain and gamma from its unlit floor and saturated
        top (:func:`estimate_tone`) and compare in renderer luminance; ``"none"``: the
        picture is taken as this renderer's.
    **solve_options
        Fields of :class:`crayon_vtk.solve.solver.SolveOptions` for every round's solve. By default
        a round may add one light (two in the first) and the rig is merged down to four.
        Checked first (:meth:`LightDesigner.solve_options`): an unknown or bad option
        raises :class:`~crayon_vtk.errors.InvalidOptionError` with the designer unchanged.

    The designer's pending strokes are set aside while the rounds paint and solve, and are
    pending again afterwards, whatever the outcome (as :meth:`LightDesigner.repeat_last`
    keeps them): the match never solves them nor throws them away.

    Returns
    -------
    MatchResult

    Raises
    ------
    InvalidPictureError
        Unreadable picture, wrong size, NaN/Inf, values out of range, or background where
        the model is; nothing is painted or solved then.

    Examples
    --------
    >>> import pyvista as pv, crayon_vtk as cv
    >>> from crayon_vtk.session.match import match_image, render_view
    >>> d = cv.LightDesigner(pv.Sphere(theta_resolution=24, phi_resolution=24), seed=0)
    >>> cam = pv.Camera()
    >>> cam.position, cam.focal_point = (0.0, 0.0, 3.0), (0.0, 0.0, 0.0)
    >>> side = d.default_light().replace(position=(2.0, 0.0, 1.0), focal_point=(0, 0, 0))
    >>> picture = render_view(d, cam, (96, 96), lights=[side])
    >>> res = match_image(d, picture, camera=cam, window_size=(96, 96))
    >>> res.history[-1] < 0.5 * res.history[0]
    True
    """
    t0 = time.perf_counter()
    if tone not in ("fit", "none"):
        raise InvalidArgumentError(f"tone must be 'fit' or 'none', got {tone!r}")
    if rounds is None:
        rounds = MAX_ROUNDS
    if isinstance(rounds, bool) or not isinstance(rounds, (int, np.integer)) or rounds < 1:
        raise InvalidArgumentError(f"rounds must be a positive integer, got {rounds!r}")
    try:
        w, h = (int(v) for v in window_size)
    except (TypeError, ValueError):
        raise InvalidArgumentError(
            f"window_size must be (width, height), got {window_size!r}"
        ) from None
    camera = _as_camera(camera)
    for r in (0, 1):  # refused by name before anything changes
        designer.solve_options(**_options(r, solve_options))
    # the user's own pending strokes wait: the rounds paint and solve the picture's only
    saved = list(designer.pending_strokes)
    designer.clear_strokes()
    try:
        return _match(designer, picture, camera, (w, h), rounds, progress, tone, solve_options, t0)
    finally:
        designer.pending_strokes = saved


def _match(designer, picture, camera, size, rounds, progress, tone, solve_options, t0):
    """:func:`match_image` once its arguments are checked and the pending strokes put by."""
    w, h = size
    report = progress or (lambda stage, fraction: None)
    image = read_picture(picture)
    report("reading the picture", 0.0)
    samples = sample_picture(designer.prepared, image, camera=camera, window_size=(w, h))
    ids, seen = samples.ids, samples.value
    designer.eye = np.asarray(camera.GetPosition(), dtype=float)  # specular as the picture sees
    ambient = designer.material.ambient
    bg = tuple(samples.background)

    curves = (
        tone_candidates(seen, ambient=ambient, background=bg)
        if tone == "fit"
        else [ToneCurve(background=bg)]
    )
    look = (ids, seen, camera, rounds)
    tried = []
    if len(curves) > 1:
        # One fixed point, two readings (gamma or gain): a whole match on a copy for each.
        for k, cand in enumerate(curves):
            report(f"trying tone gain {cand.gain:.3f} gamma {cand.gamma:.3f}", 0.05 + 0.3 * k)
            tried.append(_attempt(designer, cand, look, solve_options))
        # an exposure change is the common case: a gamma must explain the picture clearly better
        best = tried[0] if tried[0].final < GAMMA_MARGIN * tried[1].final else tried[1]
    else:
        report("matching", 0.05)
        best = _attempt(designer, curves[0], look, solve_options)
        tried.append(best)
    if "spots" not in solve_options and best.final > SOFT_GOOD_ENOUGH * best.history[0]:
        # The picture's spots may be hard-edged (VTK's default exponent 1), which soft spots
        # cannot draw: hard spots are tried from the same start, and are kept only when they
        # end clearly closer to the picture (soft keeps the rig free of cone seams).
        report("trying hard spots", 0.7)
        tried.append(_attempt(designer, best.curve, look, {**solve_options, "spots": "hard"}))
        if tried[-1].final < HARD_SPOT_MARGIN * best.final:
            best = tried[-1]
    for attempt in tried:
        if attempt is not best:
            attempt.ticket.discard()
    best.ticket.commit()  # the designer takes the kept attempt's rig and history, not a rerun
    report("done", 1.0)
    return MatchResult(
        lights=designer.lights,
        history=best.history,
        rounds=best.done,
        tone=best.curve,
        n_compared=len(ids),
        seconds=time.perf_counter() - t0,
        stopped=best.stopped,
        attempts=[a.summary(a is best) for a in tried],
    )


@dataclass
class _Attempt:
    """One whole match on a working copy of the designer (committed only if it is kept)."""

    ticket: SolveTicket
    curve: ToneCurve
    spots: str
    history: list
    done: list
    stopped: str

    @property
    def final(self) -> float:
        """The error to the picture it ends at."""
        return self.history[-1]

    def summary(self, kept: bool) -> MatchAttempt:
        """What the result reports of it."""
        return MatchAttempt(self.curve, self.spots, len(self.done), self.final, kept)


def _attempt(designer, curve, look, solve_options) -> _Attempt:
    """The rounds of ``look`` (ids, seen, camera, rounds) for ``curve`` on a working copy.

    Every attempt of a match starts from the designer's own state, and the kept one is
    committed rather than run again; the designer keeps the backend the copy made, so the
    attempts after it share it."""
    ticket = SolveTicket(designer)
    ids, seen, camera, rounds = look
    try:
        out = _rounds(ticket.work, ids, seen, curve, camera, rounds, solve_options)
    except BaseException:
        ticket.discard()
        raise
    ticket.keep_caches()
    spots = designer.solve_options(**solve_options).spots
    return _Attempt(ticket, curve, spots, *out)


def _rounds(designer, ids, seen, curve, camera, rounds, solve_options):
    """The loop: paint and solve while the error falls; a round that does not help is undone.

    Returns (history, rounds tried, why it stopped)."""
    history = [float(np.mean(np.abs(curve(_model(designer, ids, camera)) - seen)))]
    done, stopped = [], f"{rounds} rounds"
    for r in range(int(rounds)):
        tr = time.perf_counter()
        out = _round(designer, ids, seen, curve, camera, r, _options(r, solve_options))
        if out is None:
            stopped = "the model matches the picture (no difference above the stroke threshold)"
            break
        err, n_b, n_d, res = out
        kept = res.accepted and err < history[-1] * (1.0 - MIN_RELATIVE_GAIN)
        done.append(
            MatchRound(err, n_b, n_d, len(designer.lights), time.perf_counter() - tr, kept, res)
        )
        if not kept:
            if res.accepted:
                designer.undo()
            stopped = (
                f"round {r + 1} did not lower the error by {MIN_RELATIVE_GAIN:.0%} "
                f"({history[-1]:.4f} -> {err:.4f}): undone"
            )
            break
        history.append(err)
    return history, done, stopped


def _model(designer, ids, camera) -> np.ndarray:
    return np.clip(designer.intensities(camera=camera)[ids], 0.0, 1.0)


def _options(round_index: int, user: dict) -> dict:
    """Solve options of a round: few new lights (two in the first round, one later), merged
    down to four; the caller's options win."""
    return {"max_new_lights": 2 if round_index == 0 else 1, "max_lights": 4, **user}


def _round(designer, ids, seen, curve, camera, round_index, options):
    """Paint where the model differs from the picture and solve: (error, n_bright, n_dark,
    SolveResult), or None when nothing differs enough to paint."""
    strokes = derive_strokes(
        designer.prepared,
        ids,
        curve.inverse(seen) - _model(designer, ids, camera),
        threshold=STROKE_THRESHOLD if round_index == 0 else LATER_THRESHOLD,
    )
    if not strokes:
        return None
    designer.clear_strokes()
    for pen, v, s in strokes:
        designer.paint(v, pen=pen, strength=s)
    res = designer._solve_transaction(None, options)  # the match judges the rounds
    designer.clear_strokes()
    err = float(np.mean(np.abs(curve(_model(designer, ids, camera)) - seen)))
    n_b = sum(len(v) for p, v, _ in strokes if p == "bright")
    n_d = sum(len(v) for p, v, _ in strokes if p == "dark")
    return err, n_b, n_d, res


# -- pictures of the result (command line, demo) ----------------------------------------------
def render_view(designer, camera, window_size, *, lights=None, background=None) -> np.ndarray:
    """(h, w, 3) uint8: ``designer``'s mesh under ``lights`` (default its own) through ``camera``.

    An offscreen plotter renders exactly what the model shows (:meth:`LightDesigner.add_to`:
    the prepared mesh, its normals and material, no light kit), on ``background`` (any colour
    pyvista takes; default the theme's).
    """
    import pyvista as pv

    from ..model.render import set_scene_lights

    p = pv.Plotter(off_screen=True, window_size=[int(v) for v in window_size])
    try:
        ren_win = p.ren_win
        assert ren_win is not None, "a new plotter has its render window"
        ren_win.SetMultiSamples(0)
        if background is not None:
            p.set_background(background)
        designer.add_to(p)
        if lights is not None:
            set_scene_lights(p, lights)
        p.camera.DeepCopy(_as_camera(camera))
        p.renderer.camera_set = True
        p.renderer.ResetCameraClippingRange()
        p.render()
        return np.asarray(p.screenshot(return_img=True))[:, :, :3].copy()
    finally:
        p.close()


def side_by_side(images, labels, path) -> Path:
    """Write ``images`` (each (h, w, 3) uint8) left to right, a label above each, as a PNG.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from crayon_vtk.session.match import side_by_side
    >>> out = side_by_side([np.zeros((8, 8, 3), np.uint8)] * 2, ["a", "b"],
    ...                    pathlib.Path(tempfile.mkdtemp()) / "x.png")
    >>> out.is_file()
    True
    """
    from PIL import Image, ImageDraw, ImageFont  # pillow comes with pyvista

    h = max(img.shape[0] for img in images)
    band = 22
    sheet = Image.new("RGB", (sum(img.shape[1] for img in images), h + band), "white")
    draw = ImageDraw.Draw(sheet)
    try:
        font = ImageFont.load_default(size=14)
    except TypeError:  # Pillow < 10.1 has only its small bitmap font
        font = ImageFont.load_default()
    x = 0
    for img, label in zip(images, labels):
        sheet.paste(Image.fromarray(np.asarray(img, dtype=np.uint8)[:, :, :3]), (x, band))
        draw.text((x + 6, 3), label, fill="black", font=font)
        x += img.shape[1]
    path = Path(path)
    sheet.save(path)
    return path
