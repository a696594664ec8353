"""PreparedMesh: the triangle surface exactly as the solver and the renderer see it."""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np
import pyvista as pv

from ..errors import InvalidMeshError

#: Default geometric score of a vertex (paper section 4.1).
K_DEFAULT = 0.1
_INPUT_IDS = "crayon_input_ids"


def _read(source) -> pv.DataSet:
    if isinstance(source, (str, Path)):
        from ..files.mesh_file import read_mesh_file

        path = Path(source)
        data = read_mesh_file(path)  # checked before and after VTK reads it
        if data is None or isinstance(data, pv.MultiBlock) and data.n_blocks == 0:
            raise InvalidMeshError(f"{path}: not a mesh pyvista can read")
        if isinstance(data, pv.MultiBlock):
            data = data.combine()
        if data.n_points == 0:
            raise InvalidMeshError(f"{path}: not a mesh pyvista can read (it holds no points)")
        return data
    if isinstance(source, pv.MultiBlock):
        raise InvalidMeshError("a MultiBlock is not a single mesh: combine() it or pick one block")
    if isinstance(source, pv.DataSet):
        return source
    try:
        return pv.wrap(source)
    except Exception:
        raise InvalidMeshError(
            f"expected a pyvista/VTK dataset or a file path, got {type(source).__name__}"
        ) from None


def _triangles(data: pv.DataSet) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangulated surface of ``data``: points (n, 3), faces (k, 3), input point ids (n,)."""
    if data.n_points == 0:
        raise InvalidMeshError("mesh has no points")
    data = data.copy(deep=False)
    data.point_data[_INPUT_IDS] = np.arange(data.n_points, dtype=np.int64)
    points = np.asarray(data.points, dtype=float)
    if not np.all(np.isfinite(points)):
        bad = int(np.count_nonzero(~np.isfinite(points).all(axis=1)))
        raise InvalidMeshError(f"mesh has {bad} points with NaN or Inf coordinates")
    surf = (
        data if isinstance(data, pv.PolyData) else data.extract_surface(algorithm="dataset_surface")
    )
    if surf.n_cells == 0 or surf.GetNumberOfPolys() + surf.GetNumberOfStrips() == 0:
        raise InvalidMeshError("mesh has no polygons (only points or lines): nothing to light")
    surf = surf.triangulate()
    faces = surf.regular_faces if surf.n_cells else np.empty((0, 3), int)
    # triangulate() keeps lines and vertices; regular_faces only holds the polygons.
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise InvalidMeshError("mesh has no polygons (only points or lines): nothing to light")
    ids = np.asarray(surf.point_data[_INPUT_IDS], dtype=np.int64)
    return np.asarray(surf.points, dtype=float), faces, ids


def _checked_diagonal(points) -> float:
    extent = points.max(axis=0) - points.min(axis=0)
    diagonal = float(np.linalg.norm(extent))
    if (
        not np.isfinite(diagonal)
        or diagonal == 0.0
        or diagonal < 1e-30 * max(1.0, np.abs(points).max())
    ):
        raise InvalidMeshError("mesh bounds have zero size (all points coincide)")
    return diagonal


def _clean(points, faces, ids, diagonal, *, key=None):
    """Merge coincident points, drop degenerate and duplicate faces and unused points.

    ``key`` (n, k), optional: points merge only where it is equal too (given normals, so a
    surface split along sharp edges stays split).
    """
    # Merge exactly coincident points (duplicate vertices split the surface for normals).
    rows = points if key is None else np.c_[points, key]
    _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    ids = ids[first]
    points = points[first]
    if key is not None:
        key = key[first]
    # Drop faces with repeated vertices or (relative to the model size) zero area.
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    doubled_area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    keep &= doubled_area > 1e-14 * diagonal**2
    faces = faces[keep]
    if len(faces) == 0:
        raise InvalidMeshError("every face of the mesh is degenerate (zero area)")
    # Drop duplicate faces (same vertex set, whatever the winding).
    _, unique_faces = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    faces = faces[np.sort(unique_faces)]
    used = np.zeros(len(points), bool)
    used[faces] = True
    remap = np.cumsum(used) - 1
    return points[used], remap[faces], ids[used]


def _edges(faces):
    """Unique undirected edges (e, 2), and for each face corner edge its index (k, 3)."""
    corner_edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(corner_edges, axis=1)
    edges, edge_of_corner = np.unique(key, axis=0, return_inverse=True)
    return edges, edge_of_corner.reshape(3, -1).T


def _orient(points, faces):
    """Consistent winding per component, then outward-facing.

    Orientation is propagated across manifold edges (VTK's consistency traversal); a
    component is flipped when its signed volume (about the centroid of all points) is
    negative. Returns the faces, the number of components and each face's component.
    """
    from scipy import sparse
    from scipy.sparse import csgraph
    from vtkmodules.vtkFiltersCore import vtkPolyDataNormals

    alg = vtkPolyDataNormals()
    alg.SetInputData(pv.PolyData.from_regular_faces(points, faces))
    alg.ComputePointNormalsOff()
    alg.ComputeCellNormalsOn()
    alg.SplittingOff()
    alg.ConsistencyOn()
    alg.AutoOrientNormalsOff()
    alg.NonManifoldTraversalOff()
    alg.Update()
    fixed = pv.wrap(alg.GetOutput())
    new_faces = np.asarray(fixed.regular_faces, dtype=np.int64)
    if len(new_faces) != len(faces) or fixed.n_points != len(points):
        new_faces = faces  # VTK changed the topology: keep the input winding
    faces = new_faces
    n_faces = len(faces)
    # Connected components over shared edges.
    _, edge_of_face = _edges(faces)
    rows = np.repeat(np.arange(n_faces), 3)
    inc = sparse.csr_matrix((np.ones(3 * n_faces), (rows, edge_of_face.reshape(-1))))
    adjacency = inc @ inc.T
    n_comp, labels = csgraph.connected_components(adjacency, directed=False)
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    centre = points.mean(axis=0)
    signed_volume = np.einsum("ij,ij->i", a - centre, np.cross(b - centre, c - centre)) / 6.0
    comp_volume = np.bincount(labels, signed_volume, minlength=n_comp)
    flip = comp_volume < 0
    faces = faces.copy()
    to_flip = flip[labels]
    faces[to_flip] = faces[to_flip][:, ::-1]
    return faces, n_comp, labels


class PreparedMesh:
    """A validated, cleaned, consistently outward-oriented triangle surface.

    Parameters
    ----------
    source : pyvista.DataSet | str | pathlib.Path
        Any dataset pyvista can turn into a surface (it is triangulated), or a file path.

    Attributes
    ----------
    points : (n, 3) float
        Vertex coordinates.
    faces : (k, 3) int
        Triangles, wound counter-clockwise seen from outside.
    normals : (n, 3) float
        Unit, area-weighted outward vertex normals (the normals the renderer is given).
    input_point_ids : (n,) int
        Index in the input's points of each vertex.
    center, diagonal :
        Bounding-box centre (3,) and body diagonal; the sphere of lights has this centre and
        a radius equal to ``diagonal``.

    Examples
    --------
    >>> import pyvista as pv
    >>> from crayon_vtk import PreparedMesh
    >>> pm = PreparedMesh(pv.Sphere())
    >>> pm.points.shape[1], pm.faces.shape[1]
    (3, 3)
    >>> bool(pm.k.min() >= 0.1)
    True
    """

    def __init__(self, source):
        data = _read(source)
        points, faces, ids = _triangles(data)
        diagonal = _checked_diagonal(points)
        points, faces, ids = _clean(points, faces, ids, diagonal)
        self._setup(points, faces, ids, int(data.n_points))

    @classmethod
    def from_parts(cls, surfaces) -> PreparedMesh:
        """One prepared surface from several (a scene's parts), in world coordinates.

        Parameters
        ----------
        surfaces : sequence of pyvista.PolyData
            Each part. A part with point ``Normals`` keeps them (the normals VTK renders it
            with; coincident points with different normals stay apart); the others get
            area-weighted vertex normals.

        Returns
        -------
        PreparedMesh
            With :attr:`part` (n,) int, the index of each vertex's surface, and
            :attr:`input_point_ids` indexing into that surface's points.

        Examples
        --------
        >>> import pyvista as pv
        >>> from crayon_vtk import PreparedMesh
        >>> pm = PreparedMesh.from_parts([pv.Sphere(), pv.Cube(center=(2, 0, 0))])
        >>> sorted(set(pm.part.tolist())), pm.polydata["crayon_part"].shape == (pm.n_points,)
        ([0, 1], True)
        """
        chunks = []
        for index, surface in enumerate(surfaces):
            data = _read(surface)
            given = data.point_data.get("Normals") if isinstance(data, pv.PolyData) else None
            points, faces, ids = _triangles(data)
            diagonal = _checked_diagonal(points)
            key = None if given is None else np.asarray(given, float)[ids]
            points, faces, ids = _clean(points, faces, ids, diagonal, key=key)
            normals = None if given is None else np.asarray(given, float)[ids]
            chunks.append((points, faces, ids, normals, index))
        if not chunks:
            raise InvalidMeshError("a scene needs at least one surface")
        offsets = np.cumsum([0] + [len(c[0]) for c in chunks])
        points = np.concatenate([c[0] for c in chunks])
        faces = np.concatenate([c[1] + off for c, off in zip(chunks, offsets)])
        ids = np.concatenate([c[2] for c in chunks])
        part = np.concatenate([np.full(len(c[0]), c[4]) for c in chunks])
        given = [c[3] for c in chunks]
        self = cls.__new__(cls)
        self._setup(points, faces, ids, int(len(ids)), part=part, given_normals=given)
        return self

    def _setup(self, points, faces, ids, n_input, *, part=None, given_normals=None):
        diagonal = _checked_diagonal(points)
        faces, self.n_components, components = _orient(points, faces)
        self.points = points
        self.faces = faces
        self.input_point_ids = ids
        self.n_input_points = n_input
        self.part = np.zeros(len(points), dtype=np.int64) if part is None else part
        lo, hi = points.min(axis=0), points.max(axis=0)
        self.bounds = np.array([lo, hi])
        self.center = (lo + hi) / 2.0
        self.diagonal = diagonal
        self.face_normals, self.face_areas = self._face_normals()
        self.normals = self._point_normals()
        if given_normals is not None:
            self._follow_open_parts(given_normals, components)
        for index, normals in enumerate(given_normals or []):
            if normals is None:
                continue
            # the part's own normals, as VTK renders them (zero-length ones keep ours)
            rows = np.flatnonzero(self.part == index)
            length = np.linalg.norm(normals, axis=1)
            ok = np.isfinite(length) & (length > 0)
            unit = normals[ok] / length[ok, None]
            # VTK flips the normal of a back-facing fragment: a part wound inward shows
            # the reverse of its normals from outside, where ours point.
            outward = np.einsum("ij,ij->i", unit, self.normals[rows[ok]]) >= 0
            self.normals[rows[ok]] = np.where(outward[:, None], unit, -unit)
        self.k = self._geometric_score()

    def _follow_open_parts(self, given_normals, components) -> None:
        """Wind each open component of a part the way its own normals point.

        An open surface has no outside: VTK lights the side its normals face (and flips
        them for the other side), so its given normals, not a volume sign, say which side
        is the front.
        """
        flipped = False
        _, edge_of_face = _edges(self.faces)
        uses = np.bincount(edge_of_face.reshape(-1))
        open_face = (uses[edge_of_face] == 1).any(axis=1)
        face_part = self.part[self.faces[:, 0]]
        for index, normals in enumerate(given_normals):
            if normals is None:
                continue
            rows = np.flatnonzero(self.part == index)
            given = np.zeros_like(self.points)
            given[rows] = normals
            for comp in np.unique(components[face_part == index]):
                faces = np.flatnonzero((components == comp) & (face_part == index))
                if not open_face[faces].any():
                    continue
                at_corners = given[self.faces[faces]].sum(axis=1)
                agree = np.einsum("ij,ij->i", at_corners, self.face_normals[faces])
                if np.sum(self.face_areas[faces] * np.sign(agree)) < 0:
                    self.faces[faces] = self.faces[faces][:, ::-1]
                    flipped = True
        if flipped:
            self.face_normals, self.face_areas = self._face_normals()
            self.normals = self._point_normals()

    # -- geometry -----------------------------------------------------------------------
    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def sphere_radius(self) -> float:
        """Radius of the sphere of lights: the bounding-box body diagonal (paper 4.3)."""
        return self.diagonal

    def _face_normals(self):
        # Relative to the centre: a 1e6 offset would otherwise cost digits in the cross product.
        p = self.points - self.center
        a, b, c = p[self.faces[:, 0]], p[self.faces[:, 1]], p[self.faces[:, 2]]
        cross = np.cross(b - a, c - a)
        doubled = np.linalg.norm(cross, axis=1)
        return cross / doubled[:, None], doubled / 2.0

    def _point_normals(self):
        acc = np.zeros_like(self.points)
        weighted = self.face_normals * self.face_areas[:, None]
        for corner in range(3):
            np.add.at(acc, self.faces[:, corner], weighted)
        norm = np.linalg.norm(acc, axis=1)
        # A vertex whose faces cancel (a fold) falls back to its first face's normal.
        flat = norm <= 1e-12 * max(norm.max(), 1e-300)
        if np.any(flat):
            first_face = np.full(self.n_points, -1)
            first_face[self.faces[::-1].reshape(-1)] = np.repeat(np.arange(self.n_faces)[::-1], 3)
            acc[flat] = self.face_normals[first_face[flat]]
            norm[flat] = 1.0
        return acc / norm[:, None]

    @cached_property
    def edges(self) -> np.ndarray:
        """(e, 2) int unique undirected edges."""
        return _edges(self.faces)[0]

    def _geometric_score(self):
        """Paper 4.1: k_v = 0.1 raised per edge by the angle between its two triangles.

        Each interior edge adds ``dihedral / pi`` (0 for flat, 1 for a fold) to both end
        vertices; boundary and non-manifold edges add nothing. The score is clipped to 1.
        Angles are scale-free, so k is the same at any scale of the mesh.
        """
        edges, edge_of_face = _edges(self.faces)
        flat_edges = edge_of_face.reshape(-1)
        faces_of = np.repeat(np.arange(self.n_faces), 3)
        order = np.argsort(flat_edges, kind="stable")
        sorted_edges = flat_edges[order]
        counts = np.bincount(sorted_edges, minlength=len(edges))
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        two = np.flatnonzero(counts == 2)
        f1 = faces_of[order[starts[two]]]
        f2 = faces_of[order[starts[two] + 1]]
        cosang = np.clip(
            np.einsum("ij,ij->i", self.face_normals[f1], self.face_normals[f2]), -1.0, 1.0
        )
        increment = np.arccos(cosang) / np.pi
        k = np.full(self.n_points, K_DEFAULT)
        np.add.at(k, edges[two, 0], increment)
        np.add.at(k, edges[two, 1], increment)
        self.boundary_edge_count = int(np.count_nonzero(counts == 1))
        self.nonmanifold_edge_count = int(np.count_nonzero(counts > 2))
        return np.minimum(k, 1.0)

    # -- views --------------------------------------------------------------------------
    @cached_property
    def polydata(self) -> pv.PolyData:
        """The prepared surface as ``pv.PolyData`` with active point ``Normals``."""
        poly = pv.PolyData.from_regular_faces(self.points, self.faces)
        poly.point_data["Normals"] = self.normals
        poly.point_data.active_normals_name = "Normals"
        poly.point_data["k_v"] = self.k
        poly.point_data["input_point_ids"] = self.input_point_ids
        poly.point_data["crayon_part"] = self.part
        return poly

    @cached_property
    def locator(self):
        """A built ``vtkCellLocator`` over :attr:`polydata` (for ray casts and picking)."""
        from vtkmodules.vtkCommonDataModel import vtkCellLocator

        loc = vtkCellLocator()
        loc.SetDataSet(self.polydata)
        loc.BuildLocator()
        return loc

    @cached_property
    def kdtree(self):
        """A ``scipy.spatial.cKDTree`` over the vertices."""
        from scipy.spatial import cKDTree

        return cKDTree(self.points - self.center)

    def map_input_ids(self, input_ids) -> np.ndarray:
        """Prepared vertex ids for input point ids (``-1`` where the point was dropped/merged)."""
        lookup = np.full(self.n_input_points, -1, dtype=np.int64)
        lookup[self.input_point_ids] = np.arange(self.n_points)
        return lookup[np.asarray(input_ids, dtype=np.int64)]
