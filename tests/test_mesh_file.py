"""Mesh files from outside: truncated or malformed files are refused by name, never crash."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading

import numpy as np
import pytest
import pyvista as pv

from crayon_vtk import InvalidMeshError, PreparedMesh
from crayon_vtk.files.mesh_file import check_ply, read_mesh_file
from crayon_vtk.model.scene import read_parts

from .conftest import ROOT, mesh_path

# A unit tetrahedron split as one quad-less solid: 4 vertices, faces of 3 corners.
POINTS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
FACES = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]


def ply_bytes(fmt="binary_little_endian", faces=FACES, points=POINTS, header_faces=None):
    """A PLY file of ``points`` and ``faces`` (lists of any length) written here."""
    n_faces = len(faces) if header_faces is None else header_faces
    head = (
        f"ply\nformat {fmt} 1.0\ncomment written by the test\nelement vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        f"element face {n_faces}\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode()
    if fmt == "ascii":
        body = "".join(" ".join(str(v) for v in p) + "\n" for p in points)
        body += "".join(" ".join(str(v) for v in [len(f), *f]) + "\n" for f in faces)
        return head + body.encode()
    order = "<" if fmt == "binary_little_endian" else ">"
    body = np.asarray(points, order + "f4").tobytes()
    for f in faces:
        body += np.uint8(len(f)).tobytes() + np.asarray(f, order + "i4").tobytes()
    return head + body


def write(tmp_path, name, data: bytes):
    path = tmp_path / name
    path.write_bytes(data)
    return path


@pytest.fixture(scope="module")
def sacrum(tmp_path_factory):
    """A writable copy of the real sacrum .ply and its bytes."""
    path = tmp_path_factory.mktemp("mesh") / "sacrum.ply"
    shutil.copyfile(mesh_path("sacrum_vhf.ply"), path)
    return path, path.read_bytes()


# -- PLY --------------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", ["binary_little_endian", "binary_big_endian", "ascii"])
def test_an_intact_ply_reads_as_pyvista_reads_it(tmp_path, fmt):
    path = write(tmp_path, "tet.ply", ply_bytes(fmt, faces=FACES[:3] + [[1, 2, 3, 3]]))
    mesh = read_mesh_file(path)
    np.testing.assert_array_equal(mesh.points, POINTS)
    assert mesh.n_cells == 4 and mesh.faces.tolist() == pv.read(path).faces.tolist()


def test_the_real_mesh_reads_unchanged(sacrum):
    path, _ = sacrum
    mesh, reference = read_mesh_file(path), pv.read(path)
    np.testing.assert_array_equal(mesh.points, reference.points)
    np.testing.assert_array_equal(mesh.faces, reference.faces)


TRUNCATED_CHILD = r"""
import sys
from crayon_vtk import InvalidMeshError, PreparedMesh
from crayon_vtk.model.scene import read_parts
for reader in (PreparedMesh, read_parts):
    try:
        reader(sys.argv[1])
        print("read")
    except InvalidMeshError as exc:
        print("refused:", exc)
"""


def test_a_truncated_binary_ply_is_refused_not_a_crash(sacrum, tmp_path):
    """The partial download that made vtkPLYReader segfault, in a child process."""
    path, data = sacrum
    cut = write(tmp_path, "cut.ply", data[: len(data) * 6 // 10])
    out = subprocess.run(
        [sys.executable, "-c", TRUNCATED_CHILD, str(cut)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert out.returncode == 0, f"the reader died (status {out.returncode})"
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 2 and all("truncated: header declares 13778 faces" in x for x in lines)


def test_truncation_in_the_vertices_and_in_the_faces_says_how_much_is_there(sacrum, tmp_path):
    _, data = sacrum
    start = data.index(b"end_header\n") + len(b"end_header\n")
    cut = write(tmp_path, "cut.ply", data[: start + 612 * 12 + 5])
    with pytest.raises(InvalidMeshError, match="truncated: header declares 6891 vertices, file "):
        PreparedMesh(cut)
    with pytest.raises(InvalidMeshError, match="file holds 612$"):
        PreparedMesh(cut)
    faces_at = start + 6891 * 12
    cut = write(tmp_path, "cut.ply", data[: faces_at + 100 * 13 + 7])
    with pytest.raises(InvalidMeshError, match="header declares 13778 faces, file holds 100$"):
        PreparedMesh(cut)


@pytest.mark.parametrize("fmt", ["binary_little_endian", "binary_big_endian", "ascii"])
def test_a_tiny_truncated_ply_is_refused_in_every_encoding(tmp_path, fmt):
    whole = ply_bytes(fmt, faces=FACES + [[0, 1, 2, 3]])
    cut = write(tmp_path, "tet.ply", whole[: len(whole) - 6])
    with pytest.raises(InvalidMeshError, match="tet.ply: truncated: header declares 5 faces"):
        PreparedMesh(cut)
    more = write(tmp_path, "more.ply", ply_bytes(fmt, header_faces=40))
    with pytest.raises(InvalidMeshError, match="declares 40 faces, file holds 4"):
        PreparedMesh(more)


def test_mixed_face_sizes_are_walked_one_by_one(tmp_path):
    faces = [[0, 1, 2, 3]] * 3 + FACES + [[0, 1, 2, 3]]  # a run of quads, then triangles
    path = write(tmp_path, "mixed.ply", ply_bytes(faces=faces))
    assert check_ply(path.read_bytes(), path) == {"points": 4, "cells": 8}
    whole = path.read_bytes()
    cut = write(tmp_path, "cut.ply", whole[:-3])
    with pytest.raises(InvalidMeshError, match="declares 8 faces, file holds 7"):
        PreparedMesh(cut)
    bad = write(tmp_path, "bad.ply", ply_bytes(faces=faces[:-1] + [[0, 1, 2, 99]]))
    with pytest.raises(InvalidMeshError, match="uses vertex 99; there are 4"):
        PreparedMesh(bad)


@pytest.mark.parametrize("fmt", ["binary_little_endian", "ascii"])
def test_a_face_using_a_missing_vertex_is_refused(tmp_path, fmt):
    path = write(tmp_path, "tet.ply", ply_bytes(fmt, faces=FACES[:3] + [[1, 2, 4]]))
    with pytest.raises(InvalidMeshError, match="uses vertex 4; there are 4"):
        PreparedMesh(path)
    path = write(tmp_path, "neg.ply", ply_bytes(fmt, faces=FACES[:3] + [[1, -2, 3]]))
    with pytest.raises(InvalidMeshError, match="uses vertex -2"):
        PreparedMesh(path)


@pytest.mark.parametrize(
    "edit,message",
    [
        (lambda h: h.replace(b"end_header\n", b"end_headr\n"), "no 'end_header'"),
        (lambda h: h.replace(b"property float y", b"property quad y"), "unknown PLY property"),
        (lambda h: h.replace(b"format binary_little_endian", b"format zip"), "unexpected PLY"),
        (lambda h: h.replace(b"element vertex 4", b"element vertex -4"), "bad count"),
        (lambda h: h.replace(b"property float z", b"property float w"), "no vertex element"),
        (lambda h: b"plyx" + h[3:], "not a PLY file"),
        (lambda h: h.replace(b"list uchar int", b"list float int"), "floating-point count"),
    ],
)
def test_a_malformed_ply_header_is_refused_by_name(tmp_path, edit, message):
    with pytest.raises(InvalidMeshError, match=message):
        PreparedMesh(write(tmp_path, "tet.ply", edit(ply_bytes())))


def test_non_finite_points_are_refused_naming_the_file(tmp_path):
    points = POINTS.copy()
    points[2, 1] = np.nan
    with pytest.raises(InvalidMeshError, match="tet.ply: 1 points with NaN or Inf"):
        PreparedMesh(write(tmp_path, "tet.ply", ply_bytes(points=points)))


# -- legacy VTK -------------------------------------------------------------------------------
def legacy_file(tmp_path, binary: bool, version: int | None = None):
    """The sacrum (with point normals) as a legacy .vtk file: 5.1, or ``version`` (42)."""
    from vtkmodules.vtkIOLegacy import vtkPolyDataWriter

    mesh = pv.read(mesh_path("sacrum_vhf.ply"))
    mesh.point_data["Normals"] = mesh.point_normals
    path = tmp_path / f"sacrum_{'b' if binary else 'a'}{version or ''}.vtk"
    writer = vtkPolyDataWriter()
    writer.SetInputData(mesh)
    writer.SetFileName(str(path))
    writer.SetFileTypeToBinary() if binary else writer.SetFileTypeToASCII()
    if version:
        writer.SetFileVersion(version)
    writer.Write()
    return path, mesh


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("version", [None, 42])
def test_a_truncated_legacy_vtk_is_refused_where_it_was_read_short(tmp_path, binary, version):
    path, mesh = legacy_file(tmp_path, binary, version)
    np.testing.assert_allclose(read_mesh_file(path).points, mesh.points)  # intact: as written
    data = path.read_bytes()
    for fraction, where in ((0.2, "points|POLYGONS"), (0.5, "POLYGONS"), (0.97, "Normals")):
        cut = write(tmp_path, "cut.vtk", data[: int(len(data) * fraction)])
        with pytest.raises(
            InvalidMeshError, match=f"cut.vtk: truncated: header declares .*({where})"
        ):
            PreparedMesh(cut)


def test_a_legacy_cell_using_a_missing_point_is_refused(tmp_path):
    text = (
        "# vtk DataFile Version 4.2\ntet\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n"
        "0 0 0 1 0 0 0 1 0 0 0 1\nPOLYGONS 2 8\n3 0 2 1\n3 0 1 7\n"
    )
    with pytest.raises(InvalidMeshError, match="a cell uses point 7; there are 4"):
        PreparedMesh(write(tmp_path, "tet.vtk", text.encode()))
    sizes = text.replace("POLYGONS 2 8", "POLYGONS 2 9")
    with pytest.raises(InvalidMeshError, match="header declares 9 POLYGONS values, file holds 8"):
        PreparedMesh(write(tmp_path, "tet.vtk", sizes.encode()))
    wrong = text.replace("3 0 1 7", "5 0 1 7")
    with pytest.raises(InvalidMeshError, match="POLYGONS cell 1 has a bad size 5"):
        PreparedMesh(write(tmp_path, "tet.vtk", wrong.encode()))


# -- every format, and files that are not files ------------------------------------------------
def test_an_obj_face_past_the_vertices_is_refused_after_reading(tmp_path):
    path = write(tmp_path, "bad.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\nf 1 2 3\n")
    with pytest.raises(InvalidMeshError, match="bad.obj: a cell uses point 98; there are 3"):
        PreparedMesh(path)


def test_read_parts_refuses_a_truncated_part(sacrum, tmp_path):
    _, data = sacrum
    cut = write(tmp_path, "cut.ply", data[: len(data) // 2])
    with pytest.raises(InvalidMeshError, match="cut.ply: truncated"):
        read_parts([pv.Sphere(), cut])


def test_a_fifo_or_folder_named_like_a_mesh_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "mesh.ply"
    os.mkfifo(fifo)
    errors: list = []
    thread = threading.Thread(target=lambda: _catch(errors, fifo), daemon=True)
    thread.start()
    thread.join(timeout=10)
    if thread.is_alive():
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("reading a FIFO mesh blocked")
    assert len(errors) == 1 and "not a regular file" in str(errors[0])
    (tmp_path / "mesh.stl").mkdir()
    with pytest.raises(InvalidMeshError, match="mesh.stl: not a regular file"):
        PreparedMesh(tmp_path / "mesh.stl")


def _catch(errors: list, path) -> None:
    try:
        PreparedMesh(path)
    except InvalidMeshError as exc:
        errors.append(exc)
