"""Lights JSON files: a versioned list of spotlights, validated whole before anything changes.

The file's JSON Schema (draft 2020-12) ships beside this module (:data:`SCHEMA_FILE`,
:func:`light_schema`): every file :func:`save_lights` writes validates against it, and every
field the schema refuses the loaders refuse too, naming the field.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..errors import CrayonError, LightFileError
from ..files.safe_io import atomic_write, read_regular
from ..model.material import Material
from ..model.spotlight import Spotlight

FORMAT = "crayon-vtk-lights"
VERSION = 1
#: A lights file larger than this is refused unread (a rig is a few hundred bytes a light).
MAX_FILE_BYTES = 1 << 20
#: Most spotlights, and most fixed lights, a file holds: save and load share the limit.
MAX_LIGHTS = 64
#: The JSON Schema of the file, for this file's :data:`VERSION`.
SCHEMA_FILE = Path(__file__).with_name("light_file.schema.json")
#: Longest ``name`` a light may carry (a label for people, read and ignored).
MAX_NAME_CHARS = 200
#: Keys a light may carry that the loader reads and drops: a :class:`Spotlight` has no name.
_IGNORED_KEYS = {"name"}
_LIGHT_KEYS = {
    "position",
    "focal_point",
    "intensity",
    "cone_angle",
    "exponent",
    "attenuation",
    "color",
    "on",
    "specular_color",
    "shadow_attenuation",
} | _IGNORED_KEYS
_REQUIRED = {"position", "focal_point", "intensity", "cone_angle"}
_FIXED_KEYS = _LIGHT_KEYS | {"kind", "positional"}
_FIXED_REQUIRED = {"kind", "position", "focal_point", "positional", "intensity", "color"}
_TOP_KEYS = {"$schema", "format", "version", "lights", "fixed_lights", "material"}
#: The JSON type each light field must have (the schema's ``type``); ``None`` where null is
#: allowed too.
_VECTORS = {"position", "focal_point", "attenuation", "color", "specular_color"}
_NUMBERS = {"intensity", "cone_angle", "exponent", "shadow_attenuation"}
_BOOLEANS = {"on", "positional"}
_NULLABLE = {"specular_color"}


def light_schema() -> dict:
    """The JSON Schema (draft 2020-12) of the lights file this build reads and writes.

    Returns
    -------
    dict
        The schema; its ``$id`` and title name the file :data:`VERSION` it describes.

    Examples
    --------
    >>> from crayon_vtk.exchange.light_file import light_schema, VERSION
    >>> schema = light_schema()
    >>> schema["properties"]["version"]["const"] == VERSION
    True
    """
    return json.loads(SCHEMA_FILE.read_text(encoding="utf-8"))


def lights_to_json(lights, material=None, extra: dict | None = None) -> str:
    """Spotlights (and optionally the material) as the JSON text :func:`load_lights` reads.

    Parameters
    ----------
    lights : iterable of Spotlight
        The rig.
    material : Material, optional
        Saved beside the lights.
    extra : dict, optional
        More top-level keys (``fixed_lights``).

    Returns
    -------
    str
        The JSON document, indented.
    """
    doc = {"format": FORMAT, "version": VERSION, "lights": [s.to_dict() for s in lights]}
    if material is not None:
        doc["material"] = material.to_dict()
    if extra:
        doc.update(extra)
    return json.dumps(doc, indent=2, allow_nan=False)


def save_lights(path, lights, material=None, *, fixed_lights=()) -> Path:
    """Write ``lights`` to ``path`` atomically (:func:`crayon_vtk.files.safe_io.atomic_write`).

    The text is checked as :func:`load_lights` and :func:`load_fixed_lights` check it before
    anything is written, so a saved file always loads.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write (replaced if it exists).
    lights : iterable of Spotlight
        The spotlights.
    material : Material, optional
        Saved beside the lights.
    fixed_lights : iterable of FixedLight, optional
        The scene's fixed lights (:func:`load_fixed_lights` reads them back).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    LightFileError
        For a rig the loaders would refuse (more than :data:`MAX_LIGHTS` spotlights or fixed
        lights, a malformed fixed light, a file over :data:`MAX_FILE_BYTES`); the file on
        disk is then left as it was.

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
    lights, fixed_lights = list(lights), list(fixed_lights)
    for count, what in ((len(lights), "lights"), (len(fixed_lights), "fixed lights")):
        if count > MAX_LIGHTS:
            raise LightFileError(f"{path}: {count} {what} exceed the limit of {MAX_LIGHTS}")
    extra = {"fixed_lights": [f.to_dict() for f in fixed_lights]} if fixed_lights else None
    try:
        text = lights_to_json(lights, material, extra)
    except ValueError as exc:  # a NaN in a fixed light or the material
        raise LightFileError(f"{path}: not writable as JSON ({exc})") from None
    data = text.encode("utf-8")
    if len(data) > MAX_FILE_BYTES:
        raise LightFileError(f"{path}: {len(data)} bytes exceed the limit of {MAX_FILE_BYTES}")
    _parse_fixed(text, str(path))  # what the loaders would refuse, refused before writing
    return atomic_write(path, data)


def _reject_constant(value):
    raise LightFileError(f"non-finite number {value} in lights file")


def parse_lights(text: str, source: str = "<string>") -> list[Spotlight]:
    """Parse and validate a lights JSON document; :class:`LightFileError` names the problem.

    Parameters
    ----------
    text : str
        The document.
    source : str, optional
        Where it came from, named in the error.

    Returns
    -------
    list of Spotlight
        The spotlights, in the file's order.

    Raises
    ------
    LightFileError
        Malformed JSON, a wrong format or version, too many lights, a light with missing,
        unknown or out-of-range fields.
    """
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
    unknown_top = set(doc) - _TOP_KEYS
    if unknown_top:
        raise LightFileError(f"{source}: unknown top-level keys {sorted(unknown_top)}")
    entries = doc.get("lights")
    if not isinstance(entries, list):
        raise LightFileError(f"{source}: 'lights' must be a list")
    if len(entries) > MAX_LIGHTS:
        raise LightFileError(f"{source}: {len(entries)} lights exceed the limit of {MAX_LIGHTS}")
    _check_material(doc, source)
    lights = []
    for i, entry in enumerate(entries):
        what = f"{source}: light {i}"
        _check_entry(entry, what, _REQUIRED, _LIGHT_KEYS)
        fields = {k: v for k, v in entry.items() if k not in _IGNORED_KEYS}
        try:
            lights.append(Spotlight(**fields))
        except (CrayonError, TypeError) as exc:  # TypeError: a field this build lacks
            raise LightFileError(f"{what}: {exc}") from None
    return lights


def _short(value) -> str:
    """``repr(value)``, cut to a readable length (a hostile file's value may be huge)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(value) -> bool:
    """A finite JSON number (not a boolean, not an integer beyond a float's range)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _field_error(key: str, value) -> str | None:
    """Why ``value`` cannot be light field ``key`` (its JSON type), or None."""
    if key in _NULLABLE and value is None:
        return None
    if key in _VECTORS:
        ok = isinstance(value, list) and len(value) == 3 and all(map(_is_number, value))
        return None if ok else f"must be three finite numbers, got {_short(value)}"
    if key in _NUMBERS:
        return None if _is_number(value) else f"must be a finite number, got {_short(value)}"
    if key in _BOOLEANS:
        return None if isinstance(value, bool) else f"must be true or false, got {_short(value)}"
    if key == "name" and not (isinstance(value, str) and len(value) <= MAX_NAME_CHARS):
        return f"must be a string of at most {MAX_NAME_CHARS} characters"
    return None


def _check_entry(entry, what: str, required: set, allowed: set) -> None:
    """Refuse a light entry that is not an object, lacks or adds keys, or has a field of the
    wrong JSON type; the message names ``what`` and the field."""
    if not isinstance(entry, dict):
        raise LightFileError(f"{what} must be an object")
    missing = required - set(entry)
    if missing:
        raise LightFileError(f"{what} lacks {sorted(missing)}")
    unknown = set(entry) - allowed
    if unknown:
        raise LightFileError(f"{what} has unknown keys {sorted(unknown)}")
    for key, value in entry.items():
        why = _field_error(key, value)
        if why is not None:
            raise LightFileError(f"{what} {key} {why}")


def _check_material(doc: dict, source: str) -> None:
    """Refuse a ``material`` entry that :class:`Material` would not take."""
    if "material" not in doc:
        return
    material = doc["material"]
    if not isinstance(material, dict):
        raise LightFileError(f"{source}: 'material' must be an object")
    try:
        Material.coerce(material)
    except CrayonError as exc:
        raise LightFileError(f"{source}: material: {exc}") from None


def load_lights(path) -> list[Spotlight]:
    """Read a lights file written by :func:`save_lights` or ``LightDesigner.save``.

    Parameters
    ----------
    path : str or os.PathLike
        The lights file.

    Returns
    -------
    list of Spotlight
        The spotlights, in the file's order.

    Raises
    ------
    LightFileError
        Missing, unreadable, oversized, malformed, wrong-version or out-of-range files.
    """
    return parse_lights(_read_text(path), str(path))


def load_fixed_lights(path) -> list:
    """The fixed lights saved beside a design's spotlights by ``LightDesigner.save``.

    ``FixedLight``: the plotter's camera lights, headlight and directional lights, fixed in
    the scene by a solve; ``[]`` for a file without them.

    Parameters
    ----------
    path : str or os.PathLike
        The lights file.

    Returns
    -------
    list of FixedLight
        In the file's order.

    Raises
    ------
    LightFileError
        As :func:`load_lights`, and for a malformed fixed light.

    Examples
    --------
    >>> import os, tempfile
    >>> import pyvista as pv, crayon_vtk as cv
    >>> from crayon_vtk.exchange.light_file import load_fixed_lights
    >>> p = pv.Plotter(off_screen=True)
    >>> _ = p.add_mesh(pv.Sphere(), smooth_shading=True)
    >>> d = cv.LightDesigner(p)
    >>> path = d.save(os.path.join(tempfile.mkdtemp(), "rig.json"))
    >>> [f.kind for f in load_fixed_lights(path)]
    ['headlight', 'camera', 'camera', 'camera', 'camera']
    >>> p.close()
    """
    return _parse_fixed(_read_text(path), str(path))


def _parse_fixed(text: str, source: str) -> list:
    """The fixed lights of a lights document, after the checks of :func:`parse_lights`."""
    from ..model.scene_lights import KINDS, FixedLight

    parse_lights(text, source)  # the same checks as load_lights
    entries = json.loads(text).get("fixed_lights", [])
    if not isinstance(entries, list) or len(entries) > MAX_LIGHTS:
        raise LightFileError(f"{source}: 'fixed_lights' must be a list of at most {MAX_LIGHTS}")
    out = []
    for i, entry in enumerate(entries):
        what = f"{source}: fixed light {i} is malformed:"  # the field's name follows
        _check_entry(entry, what, _FIXED_REQUIRED, _FIXED_KEYS)
        if entry["kind"] not in KINDS:
            raise LightFileError(
                f"{what} kind must be one of {list(KINDS)}, got {_short(entry['kind'])}"
            )
        fields: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v
            for k, v in entry.items()
            if k not in _IGNORED_KEYS
        }
        try:
            out.append(FixedLight(**fields))
        except (TypeError, ValueError) as exc:  # a field this build's FixedLight lacks
            raise LightFileError(f"{what} {exc}") from None
    return out


def _read_text(path) -> str:
    """The text of a lights file: a regular file of at most MAX_FILE_BYTES, in UTF-8."""
    data = read_regular(path, MAX_FILE_BYTES, LightFileError)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise LightFileError(f"{path}: cannot read ({exc})") from None
