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


# -- the fast preparation (issue 28) against a plain reference ------------------------------
def _reference_winding(faces):
    """VTK's documented consistency traversal, one face at a time: each unvisited face (in
    order) seeds a breadth-first walk over two-face edges; a neighbour that runs the shared
    edge the same way as the current face is reversed."""
    from collections import defaultdict, deque

    faces = faces.copy()
    on_edge = defaultdict(list)
    for f, (a, b, c) in enumerate(faces.tolist()):
        for u, v in ((a, b), (b, c), (c, a)):
            on_edge[min(u, v), max(u, v)].append(f)
    seen = np.zeros(len(faces), bool)
    for seed in range(len(faces)):
        if seen[seed]:
            continue
        seen[seed] = True
        wave = deque([seed])
        while wave:
            f = wave.popleft()
            a, b, c = faces[f].tolist()
            for u, v in ((a, b), (b, c), (c, a)):
                users = on_edge[min(u, v), max(u, v)]
                if len(users) != 2:
                    continue
                g = users[0] if users[1] == f else users[1]
                if seen[g]:
                    continue
                ga, gb, gc = faces[g].tolist()
                if (u, v) in ((ga, gb), (gb, gc), (gc, ga)):  # same direction: reverse it
                    faces[g] = faces[g][::-1]
                seen[g] = True
                wave.append(g)
    return faces


def _reference_prepare(mesh):
    """PreparedMesh as it was written before issue 28: np.unique(axis=0) for points and
    faces, components over a face-edge product, np.add.at sums, and the winding from a plain
    breadth-first walk (:func:`_reference_winding`: what vtkPolyDataNormals' consistency pass
    does). Returns points, faces, normals, k, input ids, number of components."""
    from scipy import sparse
    from scipy.sparse import csgraph

    from crayon_vtk.model.mesh import _checked_diagonal, _read, _triangles

    def edges_of(faces):
        corner = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
        e, inv = np.unique(np.sort(corner, axis=1), axis=0, return_inverse=True)
        return e, inv.reshape(3, -1).T

    points, faces, ids = _triangles(_read(mesh))
    diagonal = _checked_diagonal(points)
    _, first, inverse = np.unique(points, axis=0, return_index=True, return_inverse=True)
    faces, ids, points = inverse.reshape(-1)[faces], ids[first], points[first]
    a, b, c = (points[faces[:, i]] for i in range(3))
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    faces = faces[keep & (np.linalg.norm(np.cross(b - a, c - a), axis=1) > 1e-14 * diagonal**2)]
    _, unique = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    faces = faces[np.sort(unique)]
    used = np.zeros(len(points), bool)
    used[faces] = True
    points, faces, ids = points[used], (np.cumsum(used) - 1)[faces], ids[used]
    faces = _reference_winding(faces)
    n = len(faces)
    _, edge_of_face = edges_of(faces)
    inc = sparse.csr_matrix((np.ones(3 * n), (np.repeat(np.arange(n), 3), edge_of_face.ravel())))
    n_comp, labels = csgraph.connected_components(inc @ inc.T, directed=False)
    o = points.mean(axis=0)
    a, b, c = (points[faces[:, i]] - o for i in range(3))
    volume = np.bincount(labels, np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0, minlength=n_comp)
    flip = (volume < 0)[labels]
    faces[flip] = faces[flip][:, ::-1]
    p = points - (points.min(axis=0) + points.max(axis=0)) / 2.0
    cross = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    doubled = np.linalg.norm(cross, axis=1)
    face_normals = cross / doubled[:, None]
    acc = np.zeros_like(points)
    for corner in range(3):
        np.add.at(acc, faces[:, corner], face_normals * doubled[:, None] / 2.0)
    norm = np.linalg.norm(acc, axis=1)
    fold = norm <= 1e-12 * norm.max()  # faces cancel: the first face's normal
    first_face = np.full(len(points), -1)
    first_face[faces[::-1].reshape(-1)] = np.repeat(np.arange(n)[::-1], 3)
    acc[fold], norm[fold] = face_normals[first_face[fold]], 1.0
    normals = acc / norm[:, None]
    edges, edge_of_face = edges_of(faces)
    flat = edge_of_face.reshape(-1)
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=len(edges))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    two = np.flatnonzero(counts == 2)
    f1, f2 = order[starts[two]] // 3, order[starts[two] + 1] // 3
    cos = np.clip(np.einsum("ij,ij->i", face_normals[f1], face_normals[f2]), -1.0, 1.0)
    k = np.full(len(points), cv.model.mesh.K_DEFAULT)
    np.add.at(k, edges[two, 0], np.arccos(cos) / np.pi)
    np.add.at(k, edges[two, 1], np.arccos(cos) / np.pi)
    return points, faces, normals, np.minimum(k, 1.0), ids, n_comp


def _messy_mesh():
    """Two spheres (one wound inward), a long ribbon with every third face flipped, duplicate
    points (each ribbon face has its own corners), degenerate and duplicate faces, a fin."""
    big = pv.Sphere(radius=1.0, theta_resolution=30, phi_resolution=30).triangulate()
    small = pv.Sphere(radius=0.3, center=(3, 0, 0), theta_resolution=12, phi_resolution=12)
    small = small.triangulate()
    x = np.linspace(0.0, 40.0, 401)
    grid = np.array([[xi, y, 0.2 * np.sin(xi)] for xi in x for y in (0.0, 1.0)]) + (0, 3, 0)
    quads = np.arange(0, 2 * 400, 2)
    ribbon = np.concatenate(
        [np.c_[quads, quads + 2, quads + 1], np.c_[quads + 1, quads + 2, quads + 3]]
    )
    ribbon[::3] = ribbon[::3, ::-1]
    soup = grid[ribbon.reshape(-1)]  # every corner its own point: merging stitches it
    parts = [
        (np.asarray(big.points), big.regular_faces),
        (np.asarray(small.points), small.regular_faces[:, ::-1]),
        (soup, np.arange(len(soup)).reshape(-1, 3)),
        (
            np.array([[0, 0, 2.0], [1, 0, 2], [2, 0, 2], [0, 1, 2]]),
            np.array([[0, 1, 2], [0, 3, 1]]),
        ),
    ]
    points, faces, offset = [], [], 0
    for p, f in parts:
        points.append(p)
        faces.append(f + offset)
        offset += len(p)
    first = faces[0]
    fin = np.array([[first[0, 0], first[0, 1], offset]])  # a third face on an edge
    faces = np.concatenate(faces + [first[:5], first[7:9, ::-1]])  # duplicates, both ways
    points = np.concatenate(points + [np.array([[0.0, 0.0, 5.0]])])
    return pv.PolyData.from_regular_faces(points, np.concatenate([faces, fin]))


@pytest.mark.parametrize("name", ["pelvis_left_vhf.ply", "angel_sfm_scan.ply", "messy"])
def test_preparation_equals_the_plain_reference(real_mesh, name):
    mesh = _messy_mesh() if name == "messy" else real_mesh(name)
    points, faces, normals, k, ids, n_comp = _reference_prepare(mesh)
    pm = PreparedMesh(mesh)
    assert pm.n_faces < mesh.n_cells or name != "messy"  # the mess was cleaned
    np.testing.assert_array_equal(pm.points, points)
    np.testing.assert_array_equal(pm.faces, faces)
    np.testing.assert_array_equal(pm.input_point_ids, ids)
    np.testing.assert_allclose(pm.normals, normals, rtol=0, atol=1e-14)
    np.testing.assert_allclose(pm.k, k, rtol=0, atol=1e-14)
    assert pm.n_components == n_comp
    assert pm.nonmanifold_edge_count == (1 if name == "messy" else pm.nonmanifold_edge_count)


def test_merging_points_orders_them_as_numpy_unique_does():
    from crayon_vtk.model.mesh import _merge_points

    rng = np.random.default_rng(3)
    rows = rng.integers(-3, 3, (5000, 3)).astype(float) * 0.5
    rows[rng.random(5000) < 0.1, 1] = -0.0  # -0.0 and 0.0 are one value
    first, inverse = _merge_points(rows)
    _, want_first, want_inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    np.testing.assert_array_equal(first, want_first)
    np.testing.assert_array_equal(inverse, want_inverse.reshape(-1))


def test_unique_faces_agree_above_the_one_key_limit():
    from crayon_vtk.model.mesh import _unique_faces

    rng = np.random.default_rng(4)
    faces = rng.integers(0, 30, (4000, 3))
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2])]
    one_key = _unique_faces(faces, 30)
    np.testing.assert_array_equal(_unique_faces(faces, 3_000_000), one_key)  # the lexsort path
    _, want = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    np.testing.assert_array_equal(one_key, np.sort(want))


def test_progress_reports_every_step_from_zero_to_one(real_mesh):
    from tests.conftest import mesh_path

    reports = []
    pm = PreparedMesh(mesh_path("pelvis_left_vhf.ply"), progress=lambda *r: reports.append(r))
    stages = [stage for stage, _ in reports]
    fractions = [fraction for _, fraction in reports]
    assert stages[0] == "reading" and reports[-1] == ("done", 1.0) and fractions[0] == 0.0
    assert fractions == sorted(fractions) and all(isinstance(f, float) for f in fractions)
    for stage in ("triangulating", "cleaning", "edges", "orienting", "normals", "k_v"):
        assert stage in stages
    assert pm.n_faces == 29792
    parts = []
    PreparedMesh.from_parts([pv.Sphere(), pv.Cube()], progress=lambda *r: parts.append(r))
    assert [s for s, _ in parts].count("reading") == 2 and parts[-1] == ("done", 1.0)


def test_a_raising_progress_stops_the_preparation():
    class Stop(Exception):
        pass

    def stop_at_orienting(stage, fraction):
        if stage == "orienting":
            raise Stop

    with pytest.raises(Stop):
        PreparedMesh(pv.Sphere(), progress=stop_at_orienting)


@pytest.mark.parametrize("progress", [42, "print", [print]])
def test_progress_must_be_callable(progress):
    with pytest.raises(cv.InvalidArgumentError, match="progress must be a callable"):
        PreparedMesh(pv.Sphere(), progress=progress)


def _same_direction_edges(faces):
    """Directed edges that two faces run the same way (inconsistent winding)."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    _, counts = np.unique(directed, axis=0, return_counts=True)
    return int(np.count_nonzero(counts > 1))


def test_an_open_strip_with_flipped_faces_comes_out_consistent():
    # an 800-face chain: the parity walks 400 faces deep from the seed
    x = np.linspace(0.0, 40.0, 401)
    points = np.array([[xi, y, 0.2 * np.sin(xi)] for xi in x for y in (0.0, 1.0)])
    q = np.arange(0, 800, 2)
    faces = np.concatenate([np.c_[q, q + 2, q + 1], np.c_[q + 1, q + 2, q + 3]])
    assert _same_direction_edges(faces) == 0
    faces[::3] = faces[::3, ::-1]
    assert _same_direction_edges(faces) == 267
    pm = PreparedMesh(pv.PolyData.from_regular_faces(points, faces))
    assert pm.n_faces == 800 and _same_direction_edges(pm.faces) == 0
