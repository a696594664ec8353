"""Picture files from outside (match_image, crayon-vtk match): checked before VTK decodes them.

Before the check, a truncated PNG crashed the process in libpng (SIGSEGV) and a truncated JPEG,
BMP or TIFF decoded to a picture whose missing part was garbage, with no error.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import textwrap
import zlib

import numpy as np
import pytest

from crayon_vtk.errors import InvalidArgumentError, InvalidPictureError
from crayon_vtk.files.picture_file import MAX_PICTURE_PIXELS, read_picture_file
from crayon_vtk.session.match import read_camera_file

Image = pytest.importorskip("PIL.Image")
FORMATS = ("png", "jpeg", "bmp", "tiff")
SUFFIX = {"png": "png", "jpeg": "jpg", "bmp": "bmp", "tiff": "tif"}


@pytest.fixture(scope="module")
def pixels():
    rng = np.random.default_rng(7)
    img = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    img[:24] = (200, 120, 40)  # a flat half, so JPEG's decode can be compared
    return img


def _save(folder, pixels, kind):
    path = folder / f"pic.{SUFFIX[kind]}"
    Image.fromarray(pixels).save(path, quality=95) if kind == "jpeg" else Image.fromarray(
        pixels
    ).save(path)
    return path


def _cut(path, fraction):
    data = path.read_bytes()
    out = path.with_name(f"cut{int(fraction * 100)}{path.suffix}")
    out.write_bytes(data[: int(len(data) * fraction)])
    return out


@pytest.mark.parametrize("kind", FORMATS)
def test_intact_pictures_read_as_saved(tmp_path, pixels, kind):
    path = _save(tmp_path, pixels, kind)
    got = read_picture_file(path)
    assert got.shape == pixels.shape and got.dtype == np.uint8
    if kind == "jpeg":  # lossy: as Pillow's libjpeg decodes it, within rounding
        assert np.abs(got.astype(int) - np.asarray(Image.open(path))).max() <= 2
    else:
        assert np.array_equal(got, pixels)


@pytest.mark.parametrize("kind", FORMATS)
@pytest.mark.parametrize("fraction", [0.05, 0.5, 0.97])
def test_truncated_pictures_are_refused_by_name(tmp_path, pixels, kind, fraction):
    cut = _cut(_save(tmp_path, pixels, kind), fraction)
    with pytest.raises(InvalidPictureError, match="truncated") as info:
        read_picture_file(cut)
    assert str(cut) in str(info.value)


def test_a_truncated_png_does_not_take_the_process_down(tmp_path, pixels):
    """In a child process: before the check, libpng ended it with SIGSEGV."""
    cut = _cut(_save(tmp_path, pixels, "png"), 0.5)
    code = textwrap.dedent(
        f"""
        import crayon_vtk as cv
        from crayon_vtk.session.match import read_picture
        try:
            read_picture({str(cut)!r})
        except cv.InvalidPictureError as exc:
            print("refused:", exc)
        """
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "refused:" in run.stdout and "truncated" in run.stdout


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def test_a_damaged_png_chunk_is_refused(tmp_path, pixels):
    path = _save(tmp_path, pixels, "png")
    data = bytearray(path.read_bytes())
    data[60] ^= 0xFF  # inside the first IDAT
    path.write_bytes(bytes(data))
    with pytest.raises(InvalidPictureError, match="CRC mismatch"):
        read_picture_file(path)


def test_a_picture_too_large_to_decode_is_refused_from_its_header(tmp_path):
    """A 100,000 x 100,000 PNG header (a decompression bomb) is refused before decoding."""
    header = struct.pack(">IIBBBBB", 100_000, 100_000, 8, 2, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(b""))
    path = tmp_path / "bomb.png"
    path.write_bytes(png + _chunk(b"IEND", b""))
    with pytest.raises(InvalidPictureError, match=f"limit of {MAX_PICTURE_PIXELS}"):
        read_picture_file(path)


def test_other_formats_are_refused_by_their_bytes_not_their_name(tmp_path, pixels):
    gif = tmp_path / "pic.gif"
    Image.fromarray(pixels).save(gif)
    renamed = tmp_path / "gif_named.png"
    renamed.write_bytes(gif.read_bytes())
    for path in (gif, renamed):
        with pytest.raises(InvalidPictureError, match="not a PNG, JPEG, BMP or TIFF"):
            read_picture_file(path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_fifos_and_devices_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)
    with pytest.raises(InvalidPictureError, match="not a regular file"):
        read_picture_file(fifo)
    with pytest.raises(InvalidPictureError, match="not a regular file"):
        read_picture_file("/dev/zero")
    camera = tmp_path / "camera.json"
    os.mkfifo(camera)
    with pytest.raises(InvalidArgumentError, match="not a regular file"):
        read_camera_file(camera)
    big = tmp_path / "big.json"
    big.write_text(" " * (1 << 17))
    with pytest.raises(InvalidArgumentError, match="exceed the limit"):
        read_camera_file(big)
