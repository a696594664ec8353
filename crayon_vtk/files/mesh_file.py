"""Mesh files from outside: checked before VTK reads them, and what VTK returns checked.

VTK's readers trust a file's header: a truncated binary ``.ply`` (a partial download) crashes
the process in ``vtkPLYReader``, a truncated legacy ``.vtk`` gives a short or garbage mesh.
:func:`read_mesh_file` reads the file once, bounded (:func:`crayon_vtk.files.safe_io.read_regular`),
checks that the body of a ``.ply`` or legacy ``.vtk`` holds what its header declares, hands
VTK those same bytes (no second open that could see another file), and checks the dataset
VTK returns: finite points, cell point ids in range, declared counts met, attribute arrays
as long as the points or cells they belong to. Other formats are opened and checked for
being a regular file of bounded size, read by pyvista, and their result checked.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyvista as pv

from ..errors import InvalidMeshError
from .safe_io import open_regular, read_regular

#: Largest mesh file read (a 1M-triangle binary PLY is about 19 MB).
MAX_MESH_BYTES = 1 << 30
#: A PLY header longer than this is not a mesh header.
MAX_PLY_HEADER = 1 << 16
#: Most corners of one PLY face: vtkPLYReader keeps a face's count in an unsigned char.
MAX_FACE_SIDES = 255

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
_FACE_LISTS = ("vertex_indices", "vertex_index")


def _refuse(path, why: str) -> InvalidMeshError:
    return InvalidMeshError(f"{path}: {why}")


# -- PLY ------------------------------------------------------------------------------------
@dataclass
class PlyProperty:
    """One property of a PLY element: a scalar (``count`` None) or a list.

    Parameters
    ----------
    name : str
        The property's name (``x``, ``vertex_indices``, ...).
    code : str
        numpy type code of the value(s), without byte order.
    count : str, optional
        numpy type code of a list's count; ``None`` for a scalar.
    """

    name: str
    code: str  # numpy type code of the value(s), without byte order
    count: str | None = None  # numpy type code of a list's count


@dataclass
class PlyElement:
    """One element of a PLY header: its name, how many it holds, its properties.

    Parameters
    ----------
    name : str
        ``vertex``, ``face``, ...
    n : int
        How many the body holds.
    properties : list of PlyProperty
        In the order of the header.
    """

    name: str
    n: int
    properties: list


@dataclass
class PlyHeader:
    """A PLY header, parsed: byte order, elements, where the body starts.

    Parameters
    ----------
    order : str or None
        ``"<"`` or ``">"`` for binary bodies, ``None`` for ascii.
    elements : list of PlyElement
        In the order of the header.
    body_start : int
        Offset of the body's first byte (after ``end_header``).
    """

    order: str | None  # "<", ">" or None for ascii
    elements: list
    body_start: int


def _ply_type(path, word: str) -> str:
    if word not in _PLY_TYPES:
        raise _refuse(path, f"unknown PLY property type {word!r}")
    return _PLY_TYPES[word]


def _ply_header_lines(data: bytes, path) -> tuple[list[str], int]:
    """The header's lines (without ``ply``) and the offset of the body after ``end_header``."""
    if not data.startswith(b"ply") or data[3:4] not in (b"\n", b"\r"):
        raise _refuse(path, "not a mesh: not a PLY file (no 'ply' first line)")
    lines: list[str] = []
    pos = 0
    while True:
        end = data.find(b"\n", pos, MAX_PLY_HEADER)
        if end < 0:
            raise _refuse(path, f"no 'end_header' in the first {MAX_PLY_HEADER} bytes")
        try:
            line = data[pos:end].decode("ascii").strip()
        except UnicodeDecodeError:
            raise _refuse(path, "PLY header is not ASCII text") from None
        pos = end + 1
        if line == "end_header":
            return lines[1:], pos
        lines.append(line)


def _ply_property(path, words: list[str]) -> PlyProperty:
    if len(words) == 3 and words[1] != "list":
        return PlyProperty(words[2], _ply_type(path, words[1]))
    if len(words) == 5 and words[1] == "list":
        count = _ply_type(path, words[2])
        if count[0] == "f":
            raise _refuse(path, f"list {words[4]!r} has a floating-point count type")
        return PlyProperty(words[4], _ply_type(path, words[3]), count)
    raise _refuse(path, f"malformed PLY property line {' '.join(words)!r}")


def parse_ply_header(data: bytes, path) -> PlyHeader:
    """The format, elements and properties of a PLY file's header, checked.

    Parameters
    ----------
    data : bytes
        The whole file.
    path : str or os.PathLike
        Where it came from, named in the error.

    Returns
    -------
    PlyHeader
        The header's byte order, elements and body offset.

    Raises
    ------
    InvalidMeshError
        No ``ply`` magic or ``end_header``, an unknown format, keyword or type, a property
        before any element, a negative or huge count, no ``vertex`` element with x, y, z.
    """
    lines, body_start = _ply_header_lines(data, path)
    order, seen_format, elements = None, False, []
    for line in lines:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) == 3 and words[1] in _PLY_FORMATS:
            order, seen_format = _PLY_FORMATS[words[1]], True
        elif words[0] == "element" and len(words) == 3:
            if not words[2].isdigit() or int(words[2]) >= 2**31:
                raise _refuse(path, f"element {words[1]!r} has a bad count {words[2]!r}")
            elements.append(PlyElement(words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            elements[-1].properties.append(_ply_property(path, words))
        else:
            raise _refuse(path, f"unexpected PLY header line {line!r}")
    if not seen_format:
        raise _refuse(path, "PLY header has no valid 'format' line")
    vertex = next((e for e in elements if e.name == "vertex"), None)
    names = {p.name for p in vertex.properties if p.count is None} if vertex else set()
    if not {"x", "y", "z"} <= names:
        raise _refuse(path, "PLY header declares no vertex element with x, y, z")
    return PlyHeader(order, elements, body_start)


def _truncated(path, element: PlyElement, holds: int) -> InvalidMeshError:
    noun = "vertices" if element.name == "vertex" else f"{element.name} elements"
    if element.name == "face":
        noun = "faces"
    return _refuse(path, f"truncated: header declares {element.n} {noun}, file holds {holds}")


def _face_list_index(element: PlyElement) -> int | None:
    for i, prop in enumerate(element.properties):
        if prop.count is not None and prop.name in _FACE_LISTS:
            return i
    return None


def _check_face_ids(path, element: PlyElement, counts, ids, n_vertices: int) -> None:
    """Face corner counts within what VTK keeps, corner ids within the vertices."""
    if counts.size and (counts.min() < 0 or counts.max() > MAX_FACE_SIDES):
        bad = int(counts.min() if counts.min() < 0 else counts.max())
        raise _refuse(path, f"a {element.name} with {bad} corners (at most {MAX_FACE_SIDES})")
    if ids.size and (ids.min() < 0 or ids.max() >= n_vertices):
        bad = int(ids.min() if ids.min() < 0 else ids.max())
        raise _refuse(path, f"a {element.name} uses vertex {bad}; there are {n_vertices}")


def _binary_strided(body, pos: int, element: PlyElement, order: str):
    """The leading run of records whose single list has the first record's count.

    Returns ``(run, stride, counts (run,), ids (run, c))``: for an all-triangle (or
    all-quad) face element ``run`` is every record the body holds.
    """
    props = element.properties
    lists = [i for i, p in enumerate(props) if p.count is not None]
    if len(lists) != 1:
        return 0, 0, None, None
    li = lists[0]
    size = {i: np.dtype(p.code).itemsize for i, p in enumerate(props) if p.count is None}
    pre, post = sum(size[i] for i in range(li)), sum(size[i] for i in range(li + 1, len(props)))
    count_type = np.dtype(order + props[li].count)
    item_type = np.dtype(order + props[li].code)
    if len(body) - pos < pre + count_type.itemsize:
        return 0, 0, None, None
    c = int(np.frombuffer(body, count_type, 1, pos + pre)[0])
    if c < 0:
        return 0, 0, None, None
    stride = pre + count_type.itemsize + c * item_type.itemsize + post
    k = min(element.n, (len(body) - pos) // stride)
    counts = np.ndarray((k,), count_type, body, pos + pre, (stride,))
    wrong = np.flatnonzero(counts != c)
    run = k if wrong.size == 0 else int(wrong[0])
    ids = np.ndarray((run, c), item_type, body, pos + pre + count_type.itemsize,
                     (stride, item_type.itemsize))  # fmt: skip
    return run, stride, counts[:run], ids


def _binary_walk(body, pos: int, element: PlyElement, order: str, first: int, path):
    """Walk records ``first..n`` one by one (mixed face sizes, several lists).

    Returns the end offset, and the (offset, count) of each face list it passed.
    """
    face = _face_list_index(element)
    types = []
    for p in element.properties:
        count = None if p.count is None else np.dtype(order + p.count)
        types.append((np.dtype(p.code).itemsize, count))
    starts, counts, size = [], [], len(body)
    for record in range(first, element.n):
        for i, (itemsize, count_type) in enumerate(types):
            if count_type is None:
                pos += itemsize
                continue
            end = pos + count_type.itemsize
            if end > size:
                raise _truncated(path, element, record)
            c = int(np.frombuffer(body, count_type, 1, pos)[0])
            if i == face:
                starts.append(end)
                counts.append(c)
            pos = end + max(c, 0) * itemsize
        if pos > size:
            raise _truncated(path, element, record)
    return pos, np.asarray(starts, np.int64), np.asarray(counts, np.int64)


def _gather_ids(body, starts, counts, item_type: np.dtype) -> np.ndarray:
    """The list items of each (start, count) as one flat array."""
    counts = np.maximum(counts, 0)
    total = int(counts.sum())
    first = np.repeat(starts - item_type.itemsize * (np.cumsum(counts) - counts), counts)
    at = first + item_type.itemsize * np.arange(total)
    raw = np.frombuffer(body, np.uint8)
    picked = raw[at[:, None] + np.arange(item_type.itemsize)]
    return picked.reshape(-1).view(item_type)


def _check_binary_element(body, pos, element, order, n_vertices, path) -> int:
    """Check one element of a binary body; the offset where the next one starts."""
    props = element.properties
    if all(p.count is None for p in props):
        record = sum(np.dtype(p.code).itemsize for p in props)
        if len(body) - pos < element.n * record:
            raise _truncated(path, element, (len(body) - pos) // max(record, 1))
        return pos + element.n * record
    face = _face_list_index(element)
    run, stride, counts, ids = _binary_strided(body, pos, element, order)
    if face is not None and run:
        _check_face_ids(path, element, counts, ids, n_vertices)
    pos += run * stride
    if run == element.n:
        return pos
    if run and stride and (len(body) - pos) < stride and counts is not None:
        # the same record size throughout, and the body ends before the next record
        raise _truncated(path, element, run)
    pos, starts, counts = _binary_walk(body, pos, element, order, run, path)
    if face is not None and len(starts):
        item_type = np.dtype(order + props[face].code)
        _check_face_ids(path, element, counts, _gather_ids(body, starts, counts, item_type),
                        n_vertices)  # fmt: skip
    return pos


def _check_ascii_element(lines, line_no, element, n_vertices, path) -> int:
    """Check one element of an ASCII body (one record a line); the next line's index."""
    props = element.properties
    if len(lines) - line_no < element.n:
        holds = len(lines) - line_no
        raise _truncated(path, element, max(holds, 0))
    face = _face_list_index(element)
    counts, ids = [], []
    for record in range(element.n):
        words = lines[line_no + record].split()
        at = 0
        try:
            for i, p in enumerate(props):
                if p.count is None:
                    float(words[at])
                    at += 1
                    continue
                c = int(words[at])
                items = words[at + 1 : at + 1 + max(c, 0)]
                if len(items) < c:
                    raise IndexError
                if i == face:
                    counts.append(c)
                    ids.extend(items)
                at += 1 + max(c, 0)
        except (IndexError, ValueError):
            raise _truncated(path, element, record) from None
        if at != len(words):
            raise _refuse(path, f"{element.name} {record}: {len(words)} values, expected {at}")
    if face is not None:
        try:
            id_array = np.array(ids, dtype=np.int64)
        except ValueError:
            raise _refuse(path, f"a {element.name} corner id is not an integer") from None
        _check_face_ids(path, element, np.array(counts, np.int64), id_array, n_vertices)
    return line_no + element.n


def check_ply(data: bytes, path) -> dict:
    """Check that a PLY file's body holds what its header declares.

    Parameters
    ----------
    data : bytes
        The whole file.
    path : str or pathlib.Path
        Named in errors.

    Returns
    -------
    dict
        ``{"points": n_vertices, "cells": n_faces}`` as declared (``cells`` 0 without faces).

    Raises
    ------
    InvalidMeshError
        A malformed header, a body shorter than declared ("truncated: header declares 1000
        vertices, file holds 612"), a face with more than 255 corners or a corner id that is
        not a vertex.
    """
    header = parse_ply_header(data, path)
    n_vertices = next(e.n for e in header.elements if e.name == "vertex")
    body = memoryview(data)[header.body_start :]
    if header.order is None:
        lines = bytes(body).splitlines()
        at = 0
        for element in header.elements:
            at = _check_ascii_element(lines, at, element, n_vertices, path)
    else:
        pos = 0
        for element in header.elements:
            pos = _check_binary_element(body, pos, element, header.order, n_vertices, path)
    faces = next((e.n for e in header.elements if e.name == "face"), 0)
    return {"points": n_vertices, "cells": faces}


# -- legacy VTK -----------------------------------------------------------------------------
_LEGACY_TYPES = {
    "unsigned_char": "u1",
    "char": "i1",
    "unsigned_short": "u2",
    "short": "i2",
    "unsigned_int": "u4",
    "int": "i4",
    "float": "f4",
    "double": "f8",
    "vtktypeint64": "i8",
    "vtktypeuint64": "u8",
    "vtktypeint32": "i4",
    "vtktypeuint32": "u4",
}
_CELL_SECTIONS = ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS", "CELLS")


class _Unchecked(Exception):
    """The walk met something it does not check up front (the dataset is checked after)."""


class _LegacyCursor:
    """Keyword lines and data blocks of a legacy VTK file, in order."""

    def __init__(self, data: bytes, binary: bool, pos: int, path):
        self.data, self.binary, self.pos, self.path = data, binary, pos, path

    def words(self) -> list[str] | None:
        """The next non-blank line's words; None at the end of the file."""
        while self.pos < len(self.data):
            end = self.data.find(b"\n", self.pos)
            end = len(self.data) if end < 0 else end
            raw, self.pos = self.data[self.pos : end], end + 1
            if raw.strip():
                try:
                    return raw.decode("ascii").split()
                except UnicodeDecodeError:
                    raise _refuse(self.path, "expected a keyword line, found binary data") from None
        return None

    def values(self, count: int, type_name: str, what: str) -> np.ndarray:
        """``count`` values of ``type_name`` (big-endian in a binary file)."""
        code = _LEGACY_TYPES.get(type_name.lower())
        if code is None:
            raise _Unchecked(type_name)
        if self.binary:
            dtype = np.dtype(">" + code)  # the keyword line's newline is behind us
            have = (len(self.data) - self.pos) // dtype.itemsize
            if have < count:
                raise _refuse(self.path, f"truncated: header declares {what}, file holds {have}")
            out = np.frombuffer(self.data, dtype, count, self.pos)
            self.pos += count * dtype.itemsize
            return out
        tokens: list[bytes] = []
        while len(tokens) < count and self.pos < len(self.data):
            end = self.data.find(b"\n", self.pos)
            end = len(self.data) if end < 0 else end
            tokens += self.data[self.pos : end].split()
            self.pos = end + 1
        if len(tokens) < count:
            raise _refuse(self.path, f"truncated: header declares {what}, file holds {len(tokens)}")
        try:
            return np.array(tokens[:count], dtype=float)
        except ValueError:
            raise _refuse(self.path, f"{what}: a value is not a number") from None


def _int_arg(path, words: list[str], i: int) -> int:
    try:
        value = int(words[i])
    except (IndexError, ValueError):
        raise _refuse(path, f"malformed line {' '.join(words)!r}") from None
    if value < 0:
        raise _refuse(path, f"negative count in {' '.join(words)!r}")
    return value


def _legacy_cells(cur: _LegacyCursor, words, version: float, path) -> tuple[int, np.ndarray]:
    """One cell section: its number of cells and its point ids."""
    key = words[0].upper()
    a, b = _int_arg(path, words, 1), _int_arg(path, words, 2)
    if version < 5.0:  # n cells, then b ints: each cell's count and its ids
        flat = cur.values(b, "int", f"{b} {key} values").astype(np.int64)
        c = int(flat[0]) if b else 0
        if a and c >= 0 and b == a * (1 + c) and np.all(flat[:: 1 + c] == c):
            return a, flat.reshape(a, 1 + c)[:, 1:].reshape(-1)  # all cells of one size
        ids, at = [], 0
        for cell in range(a):  # the counts are interleaved: walk them
            if at >= b:
                raise _refuse(path, f"truncated: header declares {a} {key} cells, holds {cell}")
            n = int(flat[at])
            if n < 0 or at + 1 + n > b:
                raise _refuse(path, f"{key} cell {cell} has a bad size {n}")
            ids.append(flat[at + 1 : at + 1 + n])
            at += 1 + n
        if at != b:
            raise _refuse(path, f"{key}: {a} cells use {at} of the declared {b} values")
        return a, np.concatenate(ids) if ids else np.empty(0, np.int64)
    offsets_line, offsets = cur.words(), None
    if not offsets_line or offsets_line[0].upper() != "OFFSETS" or len(offsets_line) < 2:
        raise _refuse(path, f"{key}: no OFFSETS line")
    offsets = cur.values(a, offsets_line[1], f"{a} {key} offsets").astype(np.int64)
    conn_line = cur.words()
    if not conn_line or conn_line[0].upper() != "CONNECTIVITY" or len(conn_line) < 2:
        raise _refuse(path, f"{key}: no CONNECTIVITY line")
    conn = cur.values(b, conn_line[1], f"{b} {key} point ids").astype(np.int64)
    if a and (offsets[0] != 0 or offsets[-1] != b or np.any(np.diff(offsets) < 0)):
        raise _refuse(path, f"{key}: offsets do not run from 0 to {b}")
    return max(a - 1, 0), conn


def _skip_field(cur: _LegacyCursor, words, path) -> None:
    """A FIELD block: ``FIELD name n`` then n arrays ``name components tuples type``."""
    for _ in range(_int_arg(path, words, 2)):
        array = cur.words()
        if not array or len(array) < 4:
            raise _refuse(path, "FIELD: a malformed array line")
        if array[0].upper() == "METADATA":
            raise _Unchecked("METADATA")
        comps, tuples = _int_arg(path, array, 1), _int_arg(path, array, 2)
        cur.values(comps * tuples, array[3], f"{comps * tuples} values of {array[0]}")


_ATTRIBUTES = (
    "SCALARS",
    "COLOR_SCALARS",
    "LOOKUP_TABLE",
    "VECTORS",
    "NORMALS",
    "TEXTURE_COORDINATES",
    "TENSORS",
    "GLOBAL_IDS",
    "PEDIGREE_IDS",
)


def _skip_attribute(cur: _LegacyCursor, words, tuples: int, path) -> None:
    """One attribute of a POINT_DATA / CELL_DATA section of ``tuples`` points or cells."""
    key, name = words[0].upper(), words[1] if len(words) > 1 else "?"
    if len(words) < 3 and key != "LOOKUP_TABLE":
        raise _refuse(path, f"malformed line {' '.join(words)!r}")
    if key == "SCALARS":
        comps = _int_arg(path, words, 3) if len(words) > 3 else 1
        table = cur.words()
        if not table or table[0].upper() != "LOOKUP_TABLE":
            raise _refuse(path, f"SCALARS {name}: no LOOKUP_TABLE line")
        cur.values(comps * tuples, words[2], f"{comps * tuples} values of {name}")
    elif key == "LOOKUP_TABLE":
        size = _int_arg(path, words, 2)
        cur.values(4 * size, "unsigned_char" if cur.binary else "float", f"{size} colours")
    elif key == "COLOR_SCALARS":
        comps = _int_arg(path, words, 2)
        kind = "unsigned_char" if cur.binary else "float"
        cur.values(comps * tuples, kind, f"{comps * tuples} values of {name}")
    elif key == "TEXTURE_COORDINATES":
        comps = _int_arg(path, words, 2)
        if len(words) < 4:
            raise _refuse(path, f"malformed line {' '.join(words)!r}")
        cur.values(comps * tuples, words[3], f"{comps * tuples} values of {name}")
    else:
        comps = {"VECTORS": 3, "NORMALS": 3, "TENSORS": 9}.get(key, 1)
        cur.values(comps * tuples, words[2], f"{comps * tuples} values of {name}")


def _skip_metadata(cur: _LegacyCursor) -> None:
    """A METADATA block ends at a blank line."""
    while cur.pos < len(cur.data):
        end = cur.data.find(b"\n", cur.pos)
        end = len(cur.data) if end < 0 else end
        line, cur.pos = cur.data[cur.pos : end], end + 1
        if not line.strip():
            return


def _legacy_preamble(data: bytes, path) -> tuple[float, bool, str, int]:
    """Version, binary, dataset type and the offset after the DATASET line."""
    lines, pos = [], 0
    for _ in range(4):
        end = data.find(b"\n", pos, pos + 1024)
        if end < 0:
            raise _refuse(path, "not a mesh: not a legacy VTK file (no 4-line header)")
        lines.append(data[pos:end].decode("ascii", "replace").strip())
        pos = end + 1
    magic = "# vtk DataFile Version"
    if not lines[0].startswith(magic):
        raise _refuse(path, "not a mesh: not a legacy VTK file (no '# vtk DataFile Version' line)")
    try:
        version = float(lines[0][len(magic) :].split()[0])
    except (IndexError, ValueError):
        raise _refuse(path, f"bad version line {lines[0]!r}") from None
    mode = lines[2].upper()
    if mode not in ("ASCII", "BINARY"):
        raise _refuse(path, f"third line must be ASCII or BINARY, got {lines[2]!r}")
    dataset = lines[3].split()
    if len(dataset) != 2 or dataset[0].upper() != "DATASET":
        raise _refuse(path, f"fourth line must be 'DATASET type', got {lines[3]!r}")
    return version, mode == "BINARY", dataset[1].upper(), pos


def check_legacy_vtk(data: bytes, path) -> dict:
    """Check a legacy ``.vtk`` file's POINTS and cell sections against the bytes it holds.

    For POLYDATA and UNSTRUCTURED_GRID files the walk reads every section: POINTS, VERTICES,
    LINES, POLYGONS, TRIANGLE_STRIPS, CELLS (both the pre-5.0 interleaved layout and 5.x
    OFFSETS/CONNECTIVITY), CELL_TYPES, FIELD, METADATA and the POINT_DATA / CELL_DATA
    attributes. Other dataset types, and a section with a type it does not size (``bit``,
    ``string``, ``vtkIdType``, ``long``), are checked after VTK reads them
    (:func:`check_dataset`) only.

    Parameters
    ----------
    data : bytes
        The whole file.
    path : str or os.PathLike
        Where it came from, named in the error.

    Returns
    -------
    dict
        The declared ``points`` and ``cells`` (absent where the walk stopped early).

    Raises
    ------
    InvalidMeshError
        A malformed header, a section shorter than declared, cell sizes that do not add up
        to the declared size, offsets out of order, point ids out of range.
    """
    version, binary, dataset, pos = _legacy_preamble(data, path)
    if dataset not in ("POLYDATA", "UNSTRUCTURED_GRID"):
        return {}
    cur = _LegacyCursor(data, binary, pos, path)
    n_points, n_cells, ids = None, 0, []
    tuples = None  # the points or cells of the POINT_DATA / CELL_DATA section we are in
    try:
        while (words := cur.words()) is not None:
            key = words[0].upper()
            if key == "POINTS":
                n_points = _int_arg(path, words, 1)
                if len(words) < 3:
                    raise _refuse(path, "POINTS line has no type")
                cur.values(3 * n_points, words[2], f"{n_points} points ({3 * n_points} values)")
            elif key in _CELL_SECTIONS:
                count, section_ids = _legacy_cells(cur, words, version, path)
                n_cells += count
                ids.append(section_ids)
            elif key == "CELL_TYPES":
                n = _int_arg(path, words, 1)
                cur.values(n, "int", f"{n} cell types")
            elif key == "FIELD":
                _skip_field(cur, words, path)
            elif key == "METADATA":
                _skip_metadata(cur)
            elif key in ("POINT_DATA", "CELL_DATA"):
                tuples = _int_arg(path, words, 1)
            elif key in _ATTRIBUTES and tuples is not None:
                _skip_attribute(cur, words, tuples, path)
            else:
                raise _refuse(path, f"unexpected keyword {words[0]!r} in a {dataset} file")
    except _Unchecked:
        return {} if n_points is None else {"points": n_points}
    if n_points is None:
        raise _refuse(path, "no POINTS section")
    used = np.concatenate(ids) if ids else np.empty(0, np.int64)
    if used.size and (used.min() < 0 or used.max() >= n_points):
        bad = int(used.min() if used.min() < 0 else used.max())
        raise _refuse(path, f"a cell uses point {bad}; there are {n_points}")
    return {"points": n_points, "cells": n_cells}


# -- reading and checking the result --------------------------------------------------------
def _vtk_read_bytes(reader, data: bytes) -> pv.DataSet | None:
    reader.ReadFromInputStringOn()
    if hasattr(reader, "SetBinaryInputString"):
        reader.SetBinaryInputString(data, len(data))
    else:
        reader.SetInputString(data)
    reader.Update()
    out = reader.GetOutputDataObject(0)
    return None if out is None else pv.wrap(out)


def _read_ply(data: bytes):
    from vtkmodules.vtkIOPLY import vtkPLYReader

    return _vtk_read_bytes(vtkPLYReader(), data)


def _read_legacy(data: bytes):
    from vtkmodules.vtkIOLegacy import vtkDataSetReader

    reader = vtkDataSetReader()
    for read_all in ("Scalars", "ColorScalars", "Normals", "TCoords", "Vectors", "Fields"):
        getattr(reader, f"ReadAll{read_all}On")()  # what pyvista's reader reads too
    return _vtk_read_bytes(reader, data)


def _cell_arrays(mesh) -> list:
    """(offsets, connectivity) arrays of each cell array of ``mesh``."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    if isinstance(mesh, pv.PolyData):
        arrays = [mesh.GetVerts(), mesh.GetLines(), mesh.GetPolys(), mesh.GetStrips()]
    elif isinstance(mesh, pv.UnstructuredGrid):
        arrays = [mesh.GetCells()]
    else:
        return []
    out = []
    for cells in arrays:
        if cells is None or cells.GetNumberOfCells() == 0:
            continue
        out.append(
            (vtk_to_numpy(cells.GetOffsetsArray()), vtk_to_numpy(cells.GetConnectivityArray()))
        )
    return out


def check_dataset(mesh, path, declared: dict | None = None) -> None:
    """Check a dataset read from ``path``: what VTK returned is a usable mesh.

    Finite points; every cell's point ids in range and its offsets in order; the declared
    ``points`` and ``cells`` counts met (``declared`` from :func:`check_ply` or
    :func:`check_legacy_vtk`); every point (cell) array as long as the points (cells).
    A MultiBlock's blocks are checked each.

    Parameters
    ----------
    mesh : pyvista.DataSet or pyvista.MultiBlock
        What VTK read.
    path : str or os.PathLike
        Where it came from, named in the error.
    declared : dict, optional
        The ``points`` and ``cells`` counts the file declared.

    Raises
    ------
    InvalidMeshError
        Naming ``path`` and what is wrong.
    """
    if isinstance(mesh, pv.MultiBlock):
        for block in mesh:
            if block is not None:
                check_dataset(block, path)
        return
    declared = declared or {}
    n = mesh.n_points
    if "points" in declared and n != declared["points"]:
        raise _refuse(path, f"header declares {declared['points']} points, VTK read {n}")
    if "cells" in declared and mesh.n_cells != declared["cells"]:
        raise _refuse(path, f"header declares {declared['cells']} cells, VTK read {mesh.n_cells}")
    if n and not np.all(np.isfinite(np.asarray(mesh.points))):
        bad = int(np.count_nonzero(~np.isfinite(np.asarray(mesh.points)).all(axis=1)))
        raise _refuse(path, f"{bad} points with NaN or Inf coordinates")
    for offsets, conn in _cell_arrays(mesh):
        if np.any(np.diff(offsets) < 0) or (offsets.size and offsets[-1] != conn.size):
            raise _refuse(path, "cell offsets out of order")
        if conn.size and (conn.min() < 0 or conn.max() >= n):
            raise _refuse(path, f"a cell uses point {int(conn.max())}; there are {n}")
    for where, length in ((mesh.point_data, n), (mesh.cell_data, mesh.n_cells)):
        for name in where.keys():
            tuples = where.GetAbstractArray(name).GetNumberOfTuples()
            if tuples != length:
                raise _refuse(path, f"array {name!r} holds {tuples} values for {length}")


def _read_other(path: Path):
    """Any other format: a bounded regular file, then pyvista's reader."""
    os.close(open_regular(path, MAX_MESH_BYTES, InvalidMeshError))
    try:
        return pv.read(path)
    except Exception as exc:  # pyvista/VTK raise many types for unreadable files
        raise _refuse(path, f"not a mesh pyvista can read ({exc})") from None


def read_mesh_file(path) -> pv.DataSet | pv.MultiBlock:
    """Read a mesh file from outside, checked before and after VTK reads it.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    pyvista.DataSet or pyvista.MultiBlock
        As ``pyvista.read`` would return it.

    Raises
    ------
    InvalidMeshError
        A missing path, a FIFO, device or directory, a file over :data:`MAX_MESH_BYTES`, a
        truncated or malformed ``.ply`` / legacy ``.vtk``, or a result that is not a mesh.

    Examples
    --------
    >>> import os, tempfile
    >>> import pyvista as pv
    >>> from crayon_vtk.files.mesh_file import read_mesh_file
    >>> path = os.path.join(tempfile.mkdtemp(), "ball.ply")
    >>> pv.Sphere().save(path)
    >>> read_mesh_file(path).n_points == pv.Sphere().n_points
    True
    """
    path = Path(path)
    if not os.path.exists(path):
        raise _refuse(path, "no such mesh file")
    suffix = path.suffix.lower()
    declared = {}
    if suffix in (".ply", ".vtk"):
        data = read_regular(path, MAX_MESH_BYTES, InvalidMeshError)
        check = check_ply if suffix == ".ply" else check_legacy_vtk
        declared = check(data, path)
        mesh = (_read_ply if suffix == ".ply" else _read_legacy)(data)
    else:
        mesh = _read_other(path)
    if mesh is None:
        raise _refuse(path, "not a mesh pyvista can read")
    check_dataset(mesh, path, declared)
    return mesh
