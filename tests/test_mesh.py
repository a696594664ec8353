"""PreparedMesh: validation errors, cleaning, outward orientation, k_v, id map."""

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk import InvalidMeshError, PreparedMesh


def signed_volume(pm):
    p = pm.points - pm.center
    a, b, c = (p[pm.faces[:, i]] for i in range(3))
    return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6


@pytest.mark.parametrize("name", ["pelvis_left_vhf.ply", "femur_left_vhf.ply"])
def test_inward_facing_meshes_come_out_outward(real_mesh, name):
    mesh = real_mesh(name)
    pts = np.asarray(mesh.points, float)
    f = mesh.regular_faces
    a, b, c = (pts[f[:, i]] - pts.mean(0) for i in range(3))
    assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() < 0  # the file is inward-facing
    pm = PreparedMesh(mesh)
    assert signed_volume(pm) > 0
    # at the extremes of each axis the normals point outwards along that axis
    for axis in range(3):
        order = np.argsort(pm.points[:, axis])
        tail = max(5, pm.n_points // 200)
        assert pm.normals[order[-tail:], axis].mean() > 0.3
        assert pm.normals[order[:tail], axis].mean() < -0.3


def test_mixed_winding_is_made_consistent():
    sphere = pv.Sphere(theta_resolution=20, phi_resolution=20).triangulate()
    faces = sphere.regular_faces.copy()
    faces[::3] = faces[::3, ::-1]  # flip every third triangle
    pm = PreparedMesh(pv.PolyData.from_regular_faces(sphere.points, faces))
    centroid_dir = pm.points[pm.faces].mean(axis=1) - pm.center
    assert np.all(np.einsum("ij,ij->i", pm.face_normals, centroid_dir) > 0)


def test_multiple_components_each_outward(real_mesh):
    pm = PreparedMesh(real_mesh("iron_protein_iso64p5.ply"))
    assert pm.n_components == 31
    assert signed_volume(pm) > 0


def test_open_mesh_with_holes(real_mesh):
    pm = PreparedMesh(real_mesh("stanford_bunny.ply"))
    assert pm.boundary_edge_count > 0
    assert pm.n_points == 34834  # unused vertices dropped
    assert np.all(np.isfinite(pm.normals)) and np.allclose(np.linalg.norm(pm.normals, axis=1), 1)


def test_cleaning_merges_duplicates_and_drops_degenerate_faces():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [5, 5, 5], [2, 0, 0]], float)
    faces = np.array([[0, 1, 2], [0, 3, 2], [1, 3, 2], [0, 1, 5]])  # dup, degenerate, collinear
    pm = PreparedMesh(pv.PolyData.from_regular_faces(pts, faces))
    assert pm.n_faces == 1 and pm.n_points == 3
    assert sorted(pm.input_point_ids.tolist()) == [0, 1, 2]
    assert pm.map_input_ids([0, 3, 4]).tolist()[2] == -1  # isolated point dropped


def test_quads_and_strips_are_triangulated():
    plane = pv.Plane(i_resolution=3, j_resolution=3)  # quads
    pm = PreparedMesh(plane)
    assert pm.n_faces == 18
    strip = pv.PolyData(
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float), strips=[4, 0, 1, 2, 3]
    )
    assert PreparedMesh(strip).n_faces == 2


def test_volume_dataset_uses_its_surface():
    pm = PreparedMesh(pv.ImageData(dimensions=(4, 4, 4)))
    assert pm.n_faces == 6 * 9 * 2


def test_k_default_and_raised_at_creases():
    cube = pv.Cube().triangulate().subdivide(2, "linear")
    pm = PreparedMesh(cube)
    assert pm.k.min() == pytest.approx(0.1)
    corner = np.argmax(np.abs(pm.points - pm.center).sum(axis=1))
    assert pm.k[corner] > 0.5  # three 90-degree creases meet here
    flat = np.argmin(
        np.abs(pm.points - pm.center).max(axis=1) - 0.5 + np.abs(pm.points).sum(axis=1) * 0
    )
    assert pm.k.max() <= 1.0 and pm.k[flat] >= 0.1


def test_reads_a_path(real_mesh):
    from tests.conftest import mesh_path

    pm = PreparedMesh(mesh_path("sacrum_vhf.ply"))
    assert pm.n_faces == 13778


@pytest.mark.parametrize(
    "make,message",
    [
        (lambda: pv.PolyData(), "no points"),
        (lambda: pv.PolyData(np.random.default_rng(0).random((5, 3))), "no polygons"),
        (
            lambda: pv.PolyData(
                np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]]), faces=[3, 0, 1, 2]
            ),
            "NaN or Inf",
        ),
        (
            lambda: pv.PolyData(
                np.array([[0, 0, 0], [1, 0, 0], [np.inf, 1, 0]]), faces=[3, 0, 1, 2]
            ),
            "NaN or Inf",
        ),
        (
            lambda: pv.PolyData(
                np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float), faces=[3, 0, 1, 2]
            ),
            "degenerate",
        ),
        (lambda: pv.PolyData(np.zeros((3, 3)), faces=[3, 0, 1, 2]), "zero size"),
        (lambda: pv.MultiBlock([pv.Sphere()]), "MultiBlock"),
        (lambda: "definitely/not/a/file.ply", "no such mesh file"),
        (lambda: 42, "expected a pyvista"),
    ],
)
def test_bad_meshes_raise_named_errors(make, message):
    with pytest.raises(InvalidMeshError, match=message):
        PreparedMesh(make())


def test_non_mesh_file_raises(tmp_path):
    path = tmp_path / "notes.ply"
    path.write_text("this is not a mesh")
    with pytest.raises(InvalidMeshError, match="not a mesh"):
        PreparedMesh(path)


def test_errors_are_value_errors():
    assert issubclass(InvalidMeshError, cv.CrayonError) and issubclass(cv.CrayonError, ValueError)


def test_face_areas_and_area_weighted_vertex_normals():
    # a unit right triangle (area 1/2) and a folded neighbour of area 1/4 on the edge x
    t = np.radians(70.0)
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, -0.5 * np.cos(t), 0.5 * np.sin(t)]])
    pm = PreparedMesh(pv.PolyData.from_regular_faces(pts, np.array([[0, 1, 2], [1, 0, 3]])))
    np.testing.assert_allclose(sorted(pm.face_areas), [0.25, 0.5])
    v = int(np.argmin(np.linalg.norm(pm.points, axis=1)))  # the origin, on both faces
    want = (pm.face_areas[:, None] * pm.face_normals).sum(axis=0)
    np.testing.assert_allclose(pm.normals[v], want / np.linalg.norm(want), atol=1e-12)


def test_a_vertex_whose_faces_cancel_takes_its_first_faces_normal():
    # a bow-tie: two flat triangles of equal area meet at one vertex with opposite windings
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    pm = PreparedMesh(pv.PolyData.from_regular_faces(pts, np.array([[0, 1, 2], [0, 4, 3]])))
    v = int(np.argmin(np.linalg.norm(pm.points, axis=1)))
    first = int(np.flatnonzero((pm.faces == v).any(axis=1))[0])
    np.testing.assert_allclose(pm.normals[v], pm.face_normals[first], atol=1e-12)
    assert np.all(np.isfinite(pm.normals))


def test_a_flat_open_sheet_keeps_its_winding():
    plane = pv.Plane(i_resolution=3, j_resolution=3).triangulate()
    pm = PreparedMesh(plane)
    np.testing.assert_allclose(pm.normals, np.tile([0, 0, 1.0], (pm.n_points, 1)), atol=1e-12)
    flipped = pv.PolyData.from_regular_faces(plane.points, plane.regular_faces[:, ::-1])
    np.testing.assert_allclose(PreparedMesh(flipped).normals[:, 2], -1.0, atol=1e-12)


def test_input_ids_map_back():
    mesh = pv.Sphere(theta_resolution=8, phi_resolution=8)
    pm = PreparedMesh(mesh)
    ids = pm.map_input_ids(pm.input_point_ids)
    assert ids.dtype == np.int64 and ids.tolist() == list(range(pm.n_points))
    np.testing.assert_allclose(mesh.points[pm.input_point_ids], pm.points)
