"""Lights JSON files: a versioned list of spotlights, validated whole before anything changes."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from .errors import CrayonError, LightFileError
from .spotlight import Spotlight

FORMAT = "crayon-vtk-lights"
VERSION = 1
#: A lights file larger than this is refused unread (a rig is a few hundred bytes a light).
MAX_FILE_BYTES = 1 << 20
MAX_LIGHTS = 64
_LIGHT_KEYS = {
    "position",
    "focal_point",
    "intensity",
    "cone_angle",
    "exponent",
    "attenuation",
    "color",
}
_REQUIRED = {"position", "focal_point", "intensity", "cone_angle"}


def lights_to_json(lights, material=None, extra: dict | None = None) -> str:
    """Spotlights (and optionally the material) as the JSON text :func:`load_lights` reads."""
    doc = {"format": FORMAT, "version": VERSION, "lights": [s.to_dict() for s in lights]}
    if material is not None:
        doc["material"] = material.to_dict()
    if extra:
        doc.update(extra)
    return json.dumps(doc, indent=2, allow_nan=False)


def save_lights(path, lights, material=None, *, fixed_lights=()) -> Path:
    """Write ``lights`` to ``path`` atomically (a temporary file renamed into place).

    Examples
    --------
    >>> import tempfile, os
    >>> from crayon_vtk import Spotlight, save_lights, load_lights
    >>> path = os.path.join(tempfile.mkdtemp(), "rig.json")
    >>> _ = save_lights(path, [Spotlight(position=(0, 0, 3), focal_point=(0, 0, 0))])
    >>> load_lights(path)[0].position
    (0.0, 0.0, 3.0)
    """
    path = Path(path)
    extra = {"fixed_lights": [f.to_dict() for f in fixed_lights]} if fixed_lights else None
    text = lights_to_json(lights, material, extra)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
    return path


def _reject_constant(value):
    raise LightFileError(f"non-finite number {value} in lights file")


def parse_lights(text: str, source: str = "<string>") -> list[Spotlight]:
    """Parse and validate a lights JSON document; :class:`LightFileError` names the problem."""
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except LightFileError:
        raise
    except (ValueError, RecursionError) as exc:
        raise LightFileError(f"{source}: not valid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise LightFileError(f"{source}: top level must be an object, got {type(doc).__name__}")
    if doc.get("format") != FORMAT:
        raise LightFileError(f"{source}: 'format' must be {FORMAT!r}, got {doc.get('format')!r}")
    version = doc.get("version")
    if version != VERSION or isinstance(version, bool):
        raise LightFileError(
            f"{source}: unsupported version {version!r} (this build reads version {VERSION})"
        )
    entries = doc.get("lights")
    if not isinstance(entries, list):
        raise LightFileError(f"{source}: 'lights' must be a list")
    if len(entries) > MAX_LIGHTS:
        raise LightFileError(f"{source}: {len(entries)} lights exceed the limit of {MAX_LIGHTS}")
    lights = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise LightFileError(f"{source}: light {i} must be an object")
        missing = _REQUIRED - set(entry)
        if missing:
            raise LightFileError(f"{source}: light {i} lacks {sorted(missing)}")
        unknown = set(entry) - _LIGHT_KEYS
        if unknown:
            raise LightFileError(f"{source}: light {i} has unknown keys {sorted(unknown)}")
        for key, value in entry.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise LightFileError(f"{source}: light {i} {key} is not finite")
        try:
            lights.append(Spotlight(**entry))
        except CrayonError as exc:
            raise LightFileError(f"{source}: light {i}: {exc}") from None
    return lights


def load_lights(path) -> list[Spotlight]:
    """Read a lights file written by :func:`save_lights` or ``LightDesigner.save``.

    Raises
    ------
    LightFileError
        Missing, unreadable, oversized, malformed, wrong-version or out-of-range files.
    """
    return parse_lights(_read_text(path), str(path))


def load_fixed_lights(path) -> list:
    """The fixed lights of a scene's design (``FixedLight``: the plotter's camera lights,
    headlight and directional lights, fixed in the scene by a solve) saved beside its
    spotlights by ``LightDesigner.save``; ``[]`` for a file without them.

    Examples
    --------
    >>> import os, tempfile
    >>> import pyvista as pv, crayon_vtk as cv
    >>> from crayon_vtk.light_file import load_fixed_lights
    >>> p = pv.Plotter(off_screen=True)
    >>> _ = p.add_mesh(pv.Sphere(), smooth_shading=True)
    >>> d = cv.LightDesigner(p)
    >>> path = d.save(os.path.join(tempfile.mkdtemp(), "rig.json"))
    >>> [f.kind for f in load_fixed_lights(path)]
    ['headlight', 'camera', 'camera', 'camera', 'camera']
    >>> p.close()
    """
    from .scene_lights import KINDS, FixedLight

    text = _read_text(path)
    parse_lights(text, str(path))  # the same checks as load_lights
    entries = json.loads(text).get("fixed_lights", [])
    if not isinstance(entries, list) or len(entries) > MAX_LIGHTS:
        raise LightFileError(f"{path}: 'fixed_lights' must be a list of at most {MAX_LIGHTS}")
    out = []
    for i, entry in enumerate(entries):
        try:
            light = FixedLight(
                **{k: tuple(v) if isinstance(v, list) else v for k, v in entry.items()}
            )
            numbers = [*light.position, *light.focal_point, light.intensity, *light.color]
            ok = light.kind in KINDS and all(math.isfinite(float(v)) for v in numbers)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise LightFileError(f"{path}: fixed light {i} is malformed: {entry!r}")
        out.append(light)
    return out


def _read_text(path) -> str:
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise LightFileError(f"{path}: cannot read ({exc.strerror})") from None
    if size > MAX_FILE_BYTES:
        raise LightFileError(f"{path}: {size} bytes is too large for a lights file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LightFileError(f"{path}: cannot read ({exc})") from None
    return text
