"""PreparedMesh: the triangle surface exactly as the solver and the renderer see it."""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property
from pathlib import Path

import numpy as np
import pyvista as pv

from ..errors import InvalidArgumentError, InvalidMeshError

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


def _merge_points(rows):
    """Group equal rows, in lexicographic order of their values (``np.unique(axis=0)``'s).

    Each column is ranked on its own (a 1-D sort), then the ranks are packed two at a time into
    one int64 key, so no sort of structured rows is needed (2-5x faster at 1M rows).

    Parameters
    ----------
    rows : (n, m) float
        Finite values (``-0.0`` equals ``0.0``; a NaN never equals anything).

    Returns
    -------
    first : (u,) int
        Index of the first row of each group, groups in lexicographic order.
    inverse : (n,) int
        Group of each row.
    """
    key = np.zeros(len(rows), dtype=np.int64)
    for column in np.asarray(rows, dtype=float).T:
        values, rank = np.unique(column, return_inverse=True)
        rank = rank.reshape(-1)
        nan = np.isnan(values)
        if nan.any():  # each NaN row is its own group, after every number (sort order)
            is_nan = np.isnan(column)
            rank = rank.copy()
            rank[is_nan] = np.flatnonzero(~nan).size + np.arange(np.count_nonzero(is_nan))
        size = int(rank.max()) + 1
        # key * size + rank stays below 2**63 as long as both are below 3e9 (n rows < 3e9)
        _, key = np.unique(key * size + rank, return_inverse=True)
        key = key.reshape(-1)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return first, inverse.reshape(-1)


def _unique_faces(faces, n_points):
    """Index (u,) of the first of each set of faces with the same vertices, in input order.

    Parameters
    ----------
    faces : (k, 3) int
        Triangles over ``n_points`` vertices; the winding does not matter.
    """
    s = np.sort(faces, axis=1)
    n = np.int64(n_points)
    if n_points < 2_000_000:  # n**3 fits in an int64: one key per face
        _, first = np.unique((s[:, 0] * n + s[:, 1]) * n + s[:, 2], return_index=True)
    else:
        order = np.lexsort((s[:, 2], s[:, 0] * n + s[:, 1]))
        t = s[order]
        new = np.ones(len(t), bool)
        new[1:] = np.any(t[1:] != t[:-1], axis=1)
        first = order[new]
    return np.sort(first)


def _clean(points, faces, ids, diagonal, *, key=None, progress=None):
    """Merge coincident points, drop degenerate and duplicate faces and unused points.

    ``key`` (n, k), optional: points merge only where it is equal too (given normals, so a
    surface split along sharp edges stays split).
    """
    # Merge exactly coincident points (duplicate vertices split the surface for normals).
    rows = points if key is None else np.c_[points, key]
    first, inverse = _merge_points(rows)
    faces = inverse[faces]
    ids = ids[first]
    points = points[first]
    _report(progress, "cleaning: faces", 0.25)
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
    faces = faces[_unique_faces(faces, len(points))]
    used = np.zeros(len(points), bool)
    used[faces] = True
    remap = np.cumsum(used) - 1
    return points[used], remap[faces], ids[used]


class _EdgeTable:
    """The undirected edges of a triangle surface, computed once (one int64 key per edge).

    Flipping a face's winding keeps its edges, so the table stays valid through orientation.

    Attributes
    ----------
    edges : (e, 2) int
        Unique edges ``(lo, hi)``, ``lo < hi``, in lexicographic order.
    edge_of_face : (k, 3) int
        The edge of each face's corners ``(0, 1)``, ``(1, 2)``, ``(2, 0)`` (input winding).
    forward : (k, 3) bool
        Whether that corner runs ``lo -> hi`` in the input winding.
    counts : (e,) int
        Faces on each edge (1 on a boundary, 2 inside, more where non-manifold).
    pair : (p, 2) int
        For each edge with exactly two faces (``two``, (p,) edge ids), its faces, lower first.
    """

    def __init__(self, faces, n_points):
        start = faces
        end = np.roll(faces, -1, axis=1)
        lo, hi = np.minimum(start, end), np.maximum(start, end)
        self.forward = start < end
        keys = (lo * np.int64(n_points) + hi).reshape(-1)  # face-major: corner 3 * f + j
        order = np.argsort(keys, kind="stable")
        sorted_keys = keys[order]
        new = np.ones(len(keys), bool)
        new[1:] = sorted_keys[1:] != sorted_keys[:-1]
        starts = np.flatnonzero(new)
        unique = sorted_keys[starts]
        self.edges = np.stack([unique // n_points, unique % n_points], axis=1)
        edge = np.empty(len(keys), dtype=np.int64)
        edge[order] = np.cumsum(new) - 1
        self.edge_of_face = edge.reshape(-1, 3)
        self.counts = np.diff(np.append(starts, len(keys)))
        self.two = np.flatnonzero(self.counts == 2)
        # the stable sort lists an edge's corners by face: the lower face first
        corners = order[starts[self.two]], order[starts[self.two] + 1]
        self.pair_corners = np.stack(corners, axis=1)
        self.pair = self.pair_corners // 3


def _winding_flips(table, n_faces):
    """Which faces to reverse so that faces across each two-face edge wind consistently.

    VTK's consistency traversal (``vtkPolyDataNormals``, non-manifold traversal off) done at
    once: over the graph of faces linked by their two-face edges, each region keeps the
    winding of its lowest face and every other face takes the parity of its path to it in a
    breadth-first tree. Two faces agree when they run their shared edge in opposite
    directions. Where a region cannot be oriented (a Moebius strip) some pair stays
    inconsistent, as with VTK (which pair may differ).

    Returns
    -------
    reverse : (k,) bool
        Faces whose winding is reversed.
    n_regions : int
    region : (k,) int
        Each face's region, numbered in order of their lowest face.
    """
    from scipy import sparse
    from scipy.sparse import csgraph

    forward = table.forward.reshape(-1)[table.pair_corners]
    # 2 where the faces run the edge the same way (one of them must flip), else 1
    link = np.where(forward[:, 0] == forward[:, 1], 2.0, 1.0)
    f1, f2 = table.pair[:, 0], table.pair[:, 1]
    graph = sparse.csr_matrix((link, (f1, f2)), shape=(n_faces, n_faces))
    n_regions, region = csgraph.connected_components(graph, directed=False)
    seeds = np.full(n_regions, n_faces)
    np.minimum.at(seeds, region, np.arange(n_faces))
    # one tree over all regions: a virtual root (node n_faces) above each region's seed
    rows = np.concatenate([f1, np.full(n_regions, n_faces)])
    cols = np.concatenate([f2, seeds])
    data = np.concatenate([link, np.ones(n_regions)])
    both = sparse.csr_matrix((data, (rows, cols)), shape=(n_faces + 1,) * 2)
    tree = csgraph.breadth_first_tree(both, n_faces, directed=False).tocoo()
    # parity of each face to its parent; then to the root by pointer jumping (log2 depth)
    step = np.zeros(n_faces + 1, bool)
    step[tree.col] = tree.data == 2.0
    up = np.full(n_faces + 1, n_faces)
    up[tree.col] = tree.row
    while np.any(up != n_faces):
        step ^= step[up]
        up = up[up]
    return step[:n_faces], n_regions, region


def _components(table, n_faces, regions):
    """Connected components of faces over shared edges (non-manifold ones too).

    ``regions`` (n, labels): the components over two-face edges (:func:`_winding_flips`),
    which are the answer when no edge has more than two faces. Returns the number of
    components and each face's component (k,), numbered in order of their lowest face.
    """
    from scipy import sparse
    from scipy.sparse import csgraph

    many = np.flatnonzero(table.counts > 2)
    if len(many) == 0:
        return regions
    # faces and edges as one bipartite graph: the same components as faces sharing edges
    rows = np.repeat(np.arange(n_faces), 3)
    cols = n_faces + table.edge_of_face.reshape(-1)
    size = n_faces + len(table.edges)
    graph = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(size, size))
    n_comp, labels = csgraph.connected_components(graph, directed=False)
    return n_comp, labels[:n_faces]


def _orient(points, faces, table=None):
    """Consistent winding per component, then outward-facing.

    Orientation is propagated across two-face edges (:func:`_winding_flips`); a component is
    flipped when its signed volume (about the centroid of all points) is negative. Returns
    the faces, the number of components and each face's component.
    """
    if table is None:
        table = _EdgeTable(faces, len(points))
    n_faces = len(faces)
    faces = faces.copy()
    reverse, n_regions, region = _winding_flips(table, n_faces)
    faces[reverse] = faces[reverse][:, ::-1]
    n_comp, labels = _components(table, n_faces, (n_regions, region))
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    centre = points.mean(axis=0)
    signed_volume = np.einsum("ij,ij->i", a - centre, np.cross(b - centre, c - centre)) / 6.0
    comp_volume = np.bincount(labels, signed_volume, minlength=n_comp)
    flip = comp_volume < 0
    to_flip = flip[labels]
    faces[to_flip] = faces[to_flip][:, ::-1]
    return faces, n_comp, labels


#: A progress callback: ``progress(stage, fraction)``, fraction in [0, 1].
Progress = Callable[[str, float], object]


def _report(progress: Progress | None, stage: str, fraction: float) -> None:
    if progress is not None:
        progress(stage, float(fraction))


def checked_progress(progress: object) -> Progress | None:
    """Check a progress callback before any work starts.

    Parameters
    ----------
    progress : callable (stage: str, fraction: float) or None
        What the caller gave as ``progress``.

    Returns
    -------
    callable or None
        ``progress`` itself.

    Raises
    ------
    InvalidArgumentError
        When ``progress`` is neither None nor callable.
    """
    if progress is not None and not callable(progress):
        raise InvalidArgumentError(
            f"progress must be a callable (stage: str, fraction: float), got "
            f"{type(progress).__name__}"
        )
    return progress


class PreparedMesh:
    """A validated, cleaned, consistently outward-oriented triangle surface.

    Parameters
    ----------
    source : pyvista.DataSet | str | pathlib.Path
        Any dataset pyvista can turn into a surface (it is triangulated), or a file path.
    progress : callable (stage: str, fraction: float), optional
        Called as each step starts (``"reading"`` at 0.0 first, ``"done"`` at 1.0 last;
        fractions rise with the expected share of the time). An exception it raises stops
        the preparation and propagates (a way to cancel).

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

    def __init__(self, source, *, progress=None):
        progress = checked_progress(progress)
        _report(progress, "reading", 0.0)
        data = _read(source)
        _report(progress, "triangulating", 0.02)
        points, faces, ids = _triangles(data)
        diagonal = _checked_diagonal(points)
        _report(progress, "cleaning", 0.1)
        points, faces, ids = _clean(points, faces, ids, diagonal, progress=progress)
        self._setup(points, faces, ids, int(data.n_points), progress=progress)

    @classmethod
    def from_parts(cls, surfaces, *, progress=None) -> PreparedMesh:
        """One prepared surface from several (a scene's parts), in world coordinates.

        Parameters
        ----------
        surfaces : sequence of pyvista.PolyData
            Each part. A part with point ``Normals`` keeps them (the normals VTK renders it
            with; coincident points with different normals stay apart); the others get
            area-weighted vertex normals.
        progress : callable (stage: str, fraction: float), optional
            As for :class:`PreparedMesh`.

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
        progress = checked_progress(progress)
        _report(progress, "reading", 0.0)
        chunks = []
        for index, surface in enumerate(surfaces):
            if index:
                _report(progress, "reading", 0.0)  # a report per part: none waits for all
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
        per_part = [c[3] for c in chunks]  # each part's own normals (n_i, 3), or None
        self = cls.__new__(cls)
        self._setup(
            points, faces, ids, int(len(ids)), part=part, given_normals=per_part, progress=progress
        )
        return self

    def _setup(self, points, faces, ids, n_input, *, part=None, given_normals=None, progress=None):
        diagonal = _checked_diagonal(points)
        _report(progress, "edges", 0.3)
        self._edge_table = _EdgeTable(faces, len(points))
        _report(progress, "orienting", 0.45)
        faces, self.n_components, components = _orient(points, faces, self._edge_table)
        self.points = points
        self.faces = faces
        self.input_point_ids = ids
        self.n_input_points = n_input
        self.part = np.zeros(len(points), dtype=np.int64) if part is None else part
        lo, hi = points.min(axis=0), points.max(axis=0)
        self.bounds = np.array([lo, hi])
        self.center = (lo + hi) / 2.0
        self.diagonal = diagonal
        _report(progress, "normals", 0.75)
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
        _report(progress, "k_v", 0.9)
        self.k = self._geometric_score()
        _report(progress, "done", 1.0)

    def _follow_open_parts(self, given_normals, components) -> None:
        """Wind each open component of a part the way its own normals point.

        An open surface has no outside: VTK lights the side its normals face (and flips
        them for the other side), so its given normals, not a volume sign, say which side
        is the front.
        """
        flipped = False
        table = self._edge_table  # flips keep each face's edges
        open_face = (table.counts[table.edge_of_face] == 1).any(axis=1)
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
        """Number of prepared vertices (rows of :attr:`points`)."""
        return len(self.points)

    @property
    def n_faces(self) -> int:
        """Number of prepared triangles (rows of :attr:`faces`)."""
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
        weighted = self.face_normals * self.face_areas[:, None]
        # corner 0 of every face, then corner 1, then 2: np.add.at's order, in one pass each
        corners = self.faces.T.reshape(-1)
        acc = np.stack(
            [
                np.bincount(corners, np.tile(weighted[:, j], 3), minlength=self.n_points)
                for j in range(3)
            ],
            axis=1,
        )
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
        return self._edge_table.edges

    def _geometric_score(self):
        """Paper 4.1: k_v = 0.1 raised per edge by the angle between its two triangles.

        Each interior edge adds ``dihedral / pi`` (0 for flat, 1 for a fold) to both end
        vertices; boundary and non-manifold edges add nothing. The score is clipped to 1.
        Angles are scale-free, so k is the same at any scale of the mesh.
        """
        table = self._edge_table
        edges, counts, two = table.edges, table.counts, table.two
        f1, f2 = table.pair[:, 0], table.pair[:, 1]
        cosang = np.clip(
            np.einsum("ij,ij->i", self.face_normals[f1], self.face_normals[f2]), -1.0, 1.0
        )
        increment = np.arccos(cosang) / np.pi
        # K_DEFAULT, then the increments at each edge's first vertex, then at its second
        # (np.add.at's order, so the sums round alike), in one bincount
        n = self.n_points
        at = np.concatenate([np.arange(n), edges[two, 0], edges[two, 1]])
        add = np.concatenate([np.full(n, K_DEFAULT), increment, increment])
        k = np.bincount(at, add, minlength=n)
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
        """Prepared vertex ids for input point ids.

        Parameters
        ----------
        input_ids : (m,) int array_like
            Point ids of the input dataset (``0 <= id < n_input_points``).

        Returns
        -------
        (m,) int64
            The prepared vertex id of each, ``-1`` where the point was dropped or merged
            into another.
        """
        lookup = np.full(self.n_input_points, -1, dtype=np.int64)
        lookup[self.input_point_ids] = np.arange(self.n_points)
        return lookup[np.asarray(input_ids, dtype=np.int64)]
