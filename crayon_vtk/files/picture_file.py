"""Picture files from outside: checked before VTK decodes them.

VTK's image readers trust a file: a truncated PNG (a partial download) crashes the process in
libpng, and a truncated JPEG, BMP or TIFF decodes to a picture whose missing part is garbage,
with no error. :func:`read_picture_file` reads the file once, bounded
(:func:`crayon_vtk.files.safe_io.read_regular`), tells the format by its first bytes (not its name),
checks that the file holds what its header declares and that the picture is of a bounded size,
and only then lets VTK decode those same bytes. Whatever VTK reports as an error refuses the
file too.
"""

from __future__ import annotations

import os
import struct
import tempfile
import zlib

import numpy as np

from ..errors import InvalidPictureError
from .safe_io import read_regular

#: Largest picture file read.
MAX_PICTURE_BYTES = 1 << 28
#: Most pixels a picture may have (an 8K frame is 33M; 3 float64 channels of it are 0.8 GB).
MAX_PICTURE_PIXELS = 40_000_000

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_TIFF_SIGNATURES = (b"II*\x00", b"MM\x00*")


def _refuse(path, why: str) -> InvalidPictureError:
    return InvalidPictureError(f"{path}: {why}")


def picture_format(data: bytes) -> str | None:
    """``"png"``, ``"jpeg"``, ``"bmp"``, ``"tiff"`` from a file's first bytes, else ``None``.

    Parameters
    ----------
    data : bytes
        The file's bytes (the first eight are enough).

    Returns
    -------
    str or None
        The format's name, or ``None`` for any other file.

    Examples
    --------
    >>> from crayon_vtk.files.picture_file import picture_format
    >>> picture_format(b"\\x89PNG\\r\\n\\x1a\\n...."), picture_format(b"GIF89a")
    ('png', None)
    """
    if data.startswith(_PNG_SIGNATURE):
        return "png"
    if data.startswith(b"\xff\xd8\xff"):
        return "jpeg"
    if data.startswith(b"BM"):
        return "bmp"
    if data[:4] in _TIFF_SIGNATURES:
        return "tiff"
    return None


def _check_pixels(path, width: int, height: int) -> tuple[int, int]:
    if width < 1 or height < 1:
        raise _refuse(path, f"the picture is {width} x {height} pixels")
    if width * height > MAX_PICTURE_PIXELS:
        raise _refuse(
            path, f"{width} x {height} pixels exceed the limit of {MAX_PICTURE_PIXELS} pixels"
        )
    return width, height


def check_png(data: bytes, path) -> tuple[int, int]:
    """Walk a PNG's chunks (lengths and CRCs) to ``IEND``; its (width, height).

    Parameters
    ----------
    data : bytes
        The whole file.
    path : str or os.PathLike
        Where it came from, named in the error.

    Returns
    -------
    tuple of int
        ``(width, height)`` in pixels, from ``IHDR``.

    Raises
    ------
    InvalidPictureError
        A chunk past the end of the file (truncated), a CRC mismatch, no ``IHDR`` first, no
        ``IDAT``, no ``IEND``, or too many pixels.
    """
    pos, size, chunks = len(_PNG_SIGNATURE), None, set()
    while True:
        if pos + 8 > len(data):
            raise _refuse(path, f"truncated: the file ends at byte {len(data)} before IEND")
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        end = pos + 12 + length
        if end > len(data):
            raise _refuse(path, f"truncated: chunk {kind!r} at byte {pos} runs past the end")
        body = data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : end])
        if zlib.crc32(kind + body) != crc:
            raise _refuse(path, f"chunk {kind!r} at byte {pos} is damaged (CRC mismatch)")
        if size is None:
            if kind != b"IHDR" or length != 13:
                raise _refuse(path, "a PNG must start with its IHDR chunk")
            size = _check_pixels(path, *struct.unpack(">II", body[:8]))
        chunks.add(kind)
        pos = end
        if kind == b"IEND":
            break
    if b"IDAT" not in chunks:
        raise _refuse(path, "the PNG holds no image data (no IDAT chunk)")
    return size


def check_jpeg(data: bytes, path) -> tuple[int, int]:
    """Walk a JPEG's marker segments to its scan, check it ends with ``EOI``; (width, height).

    Parameters
    ----------
    data : bytes
        The whole file.
    path : str or os.PathLike
        Where it came from, named in the error.

    Returns
    -------
    tuple of int
        ``(width, height)`` in pixels, from the frame (SOF) segment.

    Raises
    ------
    InvalidPictureError
        No end-of-image marker (truncated), a segment past the end, no frame, too many pixels.
    """
    if not data.rstrip(b"\x00").endswith(b"\xff\xd9"):
        raise _refuse(path, "truncated: the JPEG does not end with its end-of-image marker")
    pos, size = 2, None
    while pos + 4 <= len(data):
        if data[pos] != 0xFF:
            raise _refuse(path, f"not a JPEG marker at byte {pos}")
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        (length,) = struct.unpack(">H", data[pos + 2 : pos + 4])
        if length < 2 or pos + 2 + length > len(data):
            raise _refuse(path, f"truncated: segment at byte {pos} runs past the end")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC) and length >= 7:
            height, width = struct.unpack(">HH", data[pos + 5 : pos + 9])
            size = _check_pixels(path, width, height)
        if marker == 0xDA:  # start of scan: entropy-coded data follows
            break
        pos += 2 + length
    if size is None:
        raise _refuse(path, "the JPEG declares no frame (no SOF segment before its scan)")
    return size


def check_bmp(data: bytes, path) -> tuple[int, int]:
    """Check an uncompressed BMP holds the rows its header declares; (width, height).

    Parameters
    ----------
    data : bytes
        The whole file.
    path : str or os.PathLike
        Where it came from, named in the error.

    Returns
    -------
    tuple of int
        ``(width, height)`` in pixels, from the header.

    Raises
    ------
    InvalidPictureError
        A short header, a compressed or unusual bit depth, fewer bytes than the rows need.
    """
    if len(data) < 34:
        raise _refuse(path, "truncated: the BMP header is incomplete")
    (offset,) = struct.unpack("<I", data[10:14])
    width, height = struct.unpack("<ii", data[18:26])
    bits, compression = struct.unpack("<HI", data[28:34])
    if compression not in (0, 3) or bits not in (8, 24, 32):
        raise _refuse(path, f"a BMP of {bits} bits, compression {compression}, is not supported")
    width, height = _check_pixels(path, width, abs(height))
    need = offset + ((width * bits + 31) // 32) * 4 * height
    if len(data) < need:
        raise _refuse(path, f"truncated: the header declares {need} bytes, file holds {len(data)}")
    return width, height


def check_tiff(data: bytes, path) -> tuple[int, int]:
    """Check a TIFF's first image directory and its strips or tiles lie in the file.

    Parameters
    ----------
    data : bytes
        The whole file.
    path : str or os.PathLike
        Where it came from, named in the error.

    Returns
    -------
    tuple of int
        ``(width, height)`` in pixels, from the first image directory.

    Raises
    ------
    InvalidPictureError
        A short header or directory, data past the end, no strips or tiles, too many pixels.
    """
    order = "<" if data[:2] == b"II" else ">"
    if len(data) < 8:
        raise _refuse(path, "truncated: the TIFF header is incomplete")
    (ifd,) = struct.unpack(order + "I", data[4:8])
    if ifd + 2 > len(data):
        raise _refuse(path, "truncated: the image directory lies past the end")
    (n,) = struct.unpack(order + "H", data[ifd : ifd + 2])
    if ifd + 2 + 12 * n > len(data):
        raise _refuse(path, "truncated: the image directory runs past the end")
    tags = {}
    for i in range(n):
        tag, kind, count, value = struct.unpack(
            order + "HHI4s", data[ifd + 2 + 12 * i : ifd + 14 + 12 * i]
        )
        tags[tag] = _tiff_values(data, order, kind, count, value, path)
    width, height = (int(tags.get(t, [0])[0]) for t in (256, 257))
    size = _check_pixels(path, width, height)
    for offsets_tag, counts_tag in ((273, 279), (324, 325)):  # strips, tiles
        offsets, counts = tags.get(offsets_tag), tags.get(counts_tag)
        if offsets is None:
            continue
        if counts is None or len(counts) != len(offsets):
            raise _refuse(path, "the TIFF's data offsets and byte counts do not match")
        if int(np.max(np.asarray(offsets) + np.asarray(counts))) > len(data):
            raise _refuse(path, "truncated: the TIFF's image data runs past the end")
        return size
    raise _refuse(path, "the TIFF declares no image data (no strips or tiles)")


_TIFF_KINDS = {3: "H", 4: "I"}  # SHORT, LONG: what sizes, offsets and counts use


def _tiff_values(data: bytes, order: str, kind: int, count: int, value: bytes, path):
    code = _TIFF_KINDS.get(kind)
    if code is None:
        return None
    width = struct.calcsize(code) * count
    if width <= 4:
        return struct.unpack(order + code * count, value[:width])
    (at,) = struct.unpack(order + "I", value)
    if at + width > len(data):
        raise _refuse(path, "truncated: a TIFF field lies past the end")
    return np.frombuffer(data, np.dtype(order + code), count, at)


_CHECKS = {"png": check_png, "jpeg": check_jpeg, "bmp": check_bmp, "tiff": check_tiff}
_SUFFIXES = {"png": ".png", "jpeg": ".jpg", "bmp": ".bmp", "tiff": ".tif"}


def _decode(data: bytes, kind: str, path) -> np.ndarray:
    """VTK decodes the checked bytes (a private copy: the file cannot change in between)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkCommand
    from vtkmodules.vtkIOImage import vtkImageReader2Factory

    with tempfile.TemporaryDirectory(prefix="crayon-picture-") as folder:
        copy = os.path.join(folder, "picture" + _SUFFIXES[kind])
        with open(copy, "wb") as f:
            f.write(data)
        reader = vtkImageReader2Factory.CreateImageReader2(copy)
        errors = []
        reader.AddObserver(vtkCommand.ErrorEvent, lambda *_: errors.append(True))
        reader.GetExecutive().AddObserver(vtkCommand.ErrorEvent, lambda *_: errors.append(True))
        reader.SetFileName(copy)
        reader.Update()
        image = reader.GetOutput()
        if errors:
            raise _refuse(path, f"VTK cannot decode this {kind.upper()} file")
        w, h, _ = image.GetDimensions()
        scalars = image.GetPointData().GetScalars()
        if scalars is None or w * h == 0:
            raise _refuse(path, "the image is empty")
        arr = vtk_to_numpy(scalars).reshape(h, w, -1)
        if kind != "tiff":  # VTK's images start at the bottom row; its TIFF reader keeps the top
            arr = arr[::-1]
        return (arr if arr.shape[2] > 1 else arr[:, :, 0]).copy()


def read_picture_file(path) -> np.ndarray:
    """The pixels of a PNG, JPEG, BMP or TIFF file, row 0 at the top.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    (h, w) or (h, w, c) ndarray
        As the file stores them (usually uint8).

    Raises
    ------
    InvalidPictureError
        Missing, unreadable, non-regular or oversized files, other formats, truncated or
        damaged files, pictures of more than :data:`MAX_PICTURE_PIXELS` pixels.

    Examples
    --------
    >>> import os, tempfile, zlib, struct
    >>> import crayon_vtk as cv
    >>> from crayon_vtk.files.picture_file import read_picture_file
    >>> def chunk(kind, body):
    ...     crc = struct.pack(">I", zlib.crc32(kind + body))
    ...     return struct.pack(">I", len(body)) + kind + body + crc
    >>> rows = b"".join(b"\\x00" + bytes([200, 100, 50]) * 4 for _ in range(3))  # 4 x 3 RGB
    >>> header = struct.pack(">IIBBBBB", 4, 3, 8, 2, 0, 0, 0)
    >>> png = b"\\x89PNG\\r\\n\\x1a\\n" + chunk(b"IHDR", header)
    >>> png += chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b"")
    >>> path = os.path.join(tempfile.mkdtemp(), "p.png")
    >>> _ = open(path, "wb").write(png)
    >>> read_picture_file(path)[0, 0].tolist()
    [200, 100, 50]
    >>> _ = open(path, "wb").write(png[:40])  # a partial download
    >>> try:
    ...     read_picture_file(path)
    ... except cv.InvalidPictureError as exc:
    ...     print(str(exc).split(": ", 1)[1])
    truncated: the file ends at byte 40 before IEND
    """
    data = read_regular(path, MAX_PICTURE_BYTES, InvalidPictureError)
    kind = picture_format(data)
    if kind is None:
        raise _refuse(path, "not a PNG, JPEG, BMP or TIFF file")
    _CHECKS[kind](data, path)
    return _decode(data, kind, path)
