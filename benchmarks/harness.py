"""Ground-truth evaluation harness: what the user "has in mind" is a hidden spotlight rig.

A scenario hides a rig of 1-3 spotlights (the default light moved, plus 0-2 extra
spotlights, all drawn from a seed) and derives from it the strokes a user would paint:
where the hidden rig makes the surface, as seen from the designer's eye, clearly brighter
or darker than the current (default) lighting, a few contiguous patches are painted with the
matching pen. A designer (or the closed-form baseline) turns the strokes into lights, and
the result is scored against both the strokes and the hidden rig:

``compliance``
    mean over the pens used of the fraction of that pen's painted vertices whose clamped
    intensity moved the asked way by at least :data:`COMPLIANCE_MARGIN`.
``change_outside``
    mean ``|c_after - c_before|`` (clamped) over unpainted front-facing vertices.
``rel_gt_error``
    ``mean |clip(c_after) - clip(c_gt)| / mean |clip(c_before) - clip(c_gt)|`` over the whole
    mesh: 1 means no closer to the hidden rig than before, 0 means its exact picture.
``quality``
    ``(compliance + 1 - rel_gt_error) / 2``, the single number the accuracy-vs-time plot uses.

Everything is seeded: the same scenario gives identical metrics except ``seconds``.

Examples
--------
>>> from benchmarks.harness import Scenario, make_case, run_solver   # doctest: +SKIP
>>> case = make_case(Scenario("sacrum_vhf.ply", seed=0, n_extra=1))  # doctest: +SKIP
>>> run_solver(case, method="fast").compliance                       # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pyvista as pv
from scipy import sparse
from scipy.sparse import csgraph

import crayon_vtk as cv

#: Folder of the shared real meshes (never copied into the repository).
MESH_DIR = Path(
    os.environ.get("CRAYON_TEST_MESHES", Path(__file__).resolve().parents[2] / "shared" / "meshes")
)

#: Decimated variants: name -> (source file, target number of triangles).
DECIMATED = {"sacrum_5k": ("sacrum_vhf.ply", 5000)}

#: A painted vertex complies when its clamped intensity moved the asked way by this much.
COMPLIANCE_MARGIN = 0.05
#: A seed vertex of a stroke must differ from the current lighting by at least this much.
SEED_MARGIN = 0.12
#: Vertices around a seed join its patch while they differ the same way by at least this.
PATCH_MARGIN = 0.03
#: Patch radius, as a fraction of the bounding-box diagonal (geodesic-like: connected ball).
PATCH_RADIUS = 0.06
#: Dark patches keep this gap (fraction of the diagonal) from bright ones: a user does not
#: paint the two pens edge to edge (the designer would warn of conflicting input).
PEN_GAP = 0.02
#: Front-facing test: ``n . (eye - x) / |eye - x|`` above this.
FRONT_COS = 0.1
#: Most bright and most dark patches per scenario.
MAX_PATCHES_PER_PEN = 2

_PREPARED: dict = {}


# -- meshes ---------------------------------------------------------------------------------
def read_mesh(name: str, loader=None) -> pv.PolyData:
    """Read a shared mesh (or build a decimated variant listed in :data:`DECIMATED`).

    Parameters
    ----------
    name : str
        A file name in :data:`MESH_DIR` or a key of :data:`DECIMATED`.
    loader : callable (file name) -> pv.PolyData, optional
        Reads a file (tests pass their ``real_mesh`` fixture so a missing folder skips).

    Returns
    -------
    pv.PolyData
    """
    if name in DECIMATED:
        source, n_tri = DECIMATED[name]
        mesh = read_mesh(source, loader).triangulate()
        reduction = 1.0 - n_tri / mesh.n_cells
        return mesh.decimate(reduction) if reduction > 0 else mesh
    if loader is not None:
        return loader(name)
    path = MESH_DIR / name
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} not found: set CRAYON_TEST_MESHES to the shared meshes folder"
        )
    return pv.read(path)


def prepared_mesh(name: str, loader=None) -> cv.PreparedMesh:
    """The :class:`crayon_vtk.PreparedMesh` of ``name``, prepared once per process."""
    if name not in _PREPARED:
        _PREPARED[name] = cv.PreparedMesh(read_mesh(name, loader))
    return _PREPARED[name]


# -- scenario ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    """One evaluation case: a mesh, a seed and the number of extra hidden spotlights."""

    mesh: str
    seed: int
    n_extra: int = 1

    @property
    def label(self) -> str:
        return f"{self.mesh}#s{self.seed}+{self.n_extra}"


@dataclass(frozen=True)
class Patch:
    """A painted patch: contiguous visible vertices and the pen they were painted with."""

    pen: str
    ids: np.ndarray


@dataclass
class Case:
    """A scenario made concrete: hidden rig, starting lights, strokes, reference pictures.

    Attributes
    ----------
    scenario : Scenario
    prepared : crayon_vtk.PreparedMesh
    gt_lights, start_lights : list of Spotlight
    eye : (3,) float, the designer's eye (camera position) the strokes are painted from
    front : (n,) bool, front-facing vertices seen from ``eye``
    c_before, c_gt : (n,) float, clamped intensities of the start and the hidden rig
    patches : list of Patch
    """

    scenario: Scenario
    prepared: cv.PreparedMesh
    gt_lights: list
    start_lights: list
    eye: np.ndarray
    front: np.ndarray
    c_before: np.ndarray
    c_gt: np.ndarray
    patches: list = field(default_factory=list)

    @property
    def painted(self) -> np.ndarray:
        """(n,) int: +1 bright-painted, -1 dark-painted, 0 unpainted."""
        sign = np.zeros(self.prepared.n_points, int)
        for p in self.patches:
            sign[p.ids] = 1 if p.pen == "bright" else -1
        return sign

    def designer(self, backend: str = "numpy") -> cv.LightDesigner:
        """A fresh designer at the start lighting with the strokes painted."""
        d = cv.LightDesigner(
            self.prepared, lights=self.start_lights, seed=self.scenario.seed, backend=backend
        )
        d.eye = self.eye.copy()
        for p in self.patches:
            d.paint(p.ids, pen=p.pen)
        return d


def _random_unit_near(rng: np.random.Generator, axis: np.ndarray, max_deg: float) -> np.ndarray:
    """A random unit vector within ``max_deg`` of ``axis`` (uniform in solid angle)."""
    axis = axis / np.linalg.norm(axis)
    cos_max = math.cos(math.radians(max_deg))
    z = rng.uniform(cos_max, 1.0)
    phi = rng.uniform(0.0, 2.0 * math.pi)
    helper = np.eye(3)[np.argmin(np.abs(axis))]
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    r = math.sqrt(max(0.0, 1.0 - z * z))
    return z * axis + r * (math.cos(phi) * e1 + math.sin(phi) * e2)


def _rotate_away(rng, v: np.ndarray, low_deg: float, high_deg: float) -> np.ndarray:
    """``v`` (unit) rotated by a random angle in [low, high] degrees about a random axis."""
    v = v / np.linalg.norm(v)
    helper = np.eye(3)[np.argmin(np.abs(v))]
    e1 = np.cross(v, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(v, e1)
    phi = rng.uniform(0.0, 2.0 * math.pi)
    perp = math.cos(phi) * e1 + math.sin(phi) * e2
    ang = math.radians(rng.uniform(low_deg, high_deg))
    return math.cos(ang) * v + math.sin(ang) * perp


def ground_truth_rig(prepared, default: cv.Spotlight, eye, front, rng, n_extra: int) -> list:
    """The hidden rig: the default light moved on the sphere of lights, plus extra spots.

    The default light is rotated 15-40 degrees about the centre (still aimed at it, same
    cone) with intensity in [0.6, 1.0]. Each extra spotlight sits on the sphere of lights
    within 70 degrees of the view direction, aims at a random front-facing vertex, has a
    12-25 degree cone and intensity in [0.4, 0.8].

    Returns
    -------
    list of Spotlight
    """
    center, radius = prepared.center, prepared.sphere_radius
    offset = np.asarray(default.position) - center
    moved = center + radius * _rotate_away(rng, offset, 15.0, 40.0)
    rig = [default.replace(position=moved, intensity=float(rng.uniform(0.6, 1.0)))]
    view = (eye - center) / np.linalg.norm(eye - center)
    front_ids = np.flatnonzero(front)
    for _ in range(n_extra):
        position = center + radius * _random_unit_near(rng, view, 70.0)
        focal = prepared.points[int(rng.choice(front_ids))]
        rig.append(
            cv.Spotlight(
                position=position,
                focal_point=focal,
                intensity=float(rng.uniform(0.4, 0.8)),
                cone_angle=float(rng.uniform(12.0, 25.0)),
            )
        )
    return rig


def front_facing(prepared, eye) -> np.ndarray:
    """(n,) bool: vertices whose normal faces ``eye`` (cosine above :data:`FRONT_COS`)."""
    to_eye = eye[None, :] - prepared.points
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    return np.einsum("ij,ij->i", prepared.normals, to_eye) > FRONT_COS


def visible_from(prepared, ids, eye) -> np.ndarray:
    """(len(ids),) bool: the segment from the vertex (nudged along its normal) to the eye is
    free."""
    from crayon_vtk.model.raycast import first_hits

    ids = np.asarray(ids, dtype=int)
    eps = 1e-4 * prepared.diagonal
    starts = prepared.points[ids] + eps * prepared.normals[ids]
    cells, _ = first_hits(prepared.locator, starts, np.asarray(eye, dtype=float))
    return cells < 0


def grow_patch(prepared, seed_vertex: int, allowed: np.ndarray, radius: float) -> np.ndarray:
    """Vertices connected to ``seed_vertex`` through ``allowed`` vertices within ``radius``.

    The Euclidean ball cut to the seed's connected component (mesh edges among allowed
    vertices) approximates a geodesic disc and never jumps across a gap in the surface.

    Returns
    -------
    (k,) int, sorted vertex ids (contains ``seed_vertex``)
    """
    near = np.linalg.norm(prepared.points - prepared.points[seed_vertex], axis=1) < radius
    keep = allowed & near
    keep[seed_vertex] = True
    ids = np.flatnonzero(keep)
    local = np.full(prepared.n_points, -1)
    local[ids] = np.arange(len(ids))
    e = prepared.edges
    inner = e[keep[e[:, 0]] & keep[e[:, 1]]]
    graph = sparse.coo_matrix(
        (np.ones(len(inner)), (local[inner[:, 0]], local[inner[:, 1]])), shape=(len(ids),) * 2
    )
    _, labels = csgraph.connected_components(graph, directed=False)
    return ids[labels == labels[local[seed_vertex]]]


def _near_patches(prepared, patches, gap: float) -> np.ndarray:
    """(n,) bool: vertices within ``gap`` of a vertex of ``patches``."""
    near = np.zeros(prepared.n_points, bool)
    if patches:
        ids = np.concatenate([p.ids for p in patches])
        for hits in prepared.kdtree.query_ball_point(prepared.points[ids] - prepared.center, gap):
            near[hits] = True
    return near


def derive_patches(prepared, c_before, c_gt, eye, front) -> list:
    """The strokes a user with the hidden rig in mind would paint.

    For each pen, up to :data:`MAX_PATCHES_PER_PEN` seeds are taken in order of the largest
    difference ``c_gt - c_before`` (bright) or ``c_before - c_gt`` (dark) among visible
    front-facing vertices, each at least :data:`SEED_MARGIN` and outside earlier patches
    (and at least one patch radius from their seeds). Each seed grows a patch of radius
    :data:`PATCH_RADIUS` times the diagonal over visible front-facing vertices that differ
    the same way by at least :data:`PATCH_MARGIN`. Dark patches stay :data:`PEN_GAP` times
    the diagonal away from bright ones.

    Returns
    -------
    list of Patch
    """
    diff = c_gt - c_before
    radius = PATCH_RADIUS * prepared.diagonal
    patches = []
    for pen, sign in (("bright", 1.0), ("dark", -1.0)):
        signed = sign * diff
        allowed = (
            front
            & (signed >= PATCH_MARGIN)
            & ~_near_patches(prepared, patches, PEN_GAP * prepared.diagonal)
        )
        order = np.flatnonzero(allowed & (signed >= SEED_MARGIN))
        order = order[np.argsort(-signed[order], kind="stable")]
        taken = np.zeros(prepared.n_points, bool)
        seeds = []
        for v in order:
            if len(seeds) == MAX_PATCHES_PER_PEN:
                break
            if taken[v] or any(
                np.linalg.norm(prepared.points[v] - prepared.points[s]) < radius for s in seeds
            ):
                continue
            if not visible_from(prepared, [v], eye)[0]:
                continue
            ids = grow_patch(prepared, int(v), allowed, radius)
            ids = ids[visible_from(prepared, ids, eye)]
            taken[ids] = True
            seeds.append(int(v))
            patches.append(Patch(pen, ids))
    return patches


def make_case(scenario: Scenario, loader=None, max_tries: int = 8) -> Case:
    """Build the hidden rig and the strokes of ``scenario`` (re-drawing until a stroke exists).

    Raises
    ------
    RuntimeError
        If ``max_tries`` hidden rigs in a row give no difference worth painting.
    """
    pm = prepared_mesh(scenario.mesh, loader)
    d = cv.LightDesigner(pm, seed=scenario.seed, backend="numpy")
    start = d.lights
    eye = d.eye.copy()
    front = front_facing(pm, eye)
    c_before = np.clip(d.intensities(), 0.0, 1.0)
    rng = np.random.default_rng([scenario.seed, scenario.n_extra, 6])
    for _ in range(max_tries):
        gt = ground_truth_rig(pm, d.default_light(), eye, front, rng, scenario.n_extra)
        c_gt = np.clip(d.intensities(lights=gt), 0.0, 1.0)
        patches = derive_patches(pm, c_before, c_gt, eye, front)
        if patches:
            return Case(scenario, pm, gt, start, eye, front, c_before, c_gt, patches)
    raise RuntimeError(
        f"{scenario.label}: no hidden rig in {max_tries} tries differs enough to paint"
    )


# -- metrics ----------------------------------------------------------------------------------
@dataclass
class Metrics:
    """Scores of one rig on one case (see the module docstring for definitions)."""

    scenario: str
    solver: str
    compliance: float
    compliance_bright: float
    compliance_dark: float
    change_outside: float
    rel_gt_error: float
    n_lights: int
    seconds: float
    success: bool = False
    accepted: bool = True
    evaluations: int = 0
    added: int = 0
    removed: int = 0
    n_painted: int = 0

    @property
    def quality(self) -> float:
        """``(compliance + 1 - rel_gt_error) / 2``."""
        return 0.5 * (self.compliance + 1.0 - self.rel_gt_error)

    def numbers(self) -> dict:
        """All fields but ``seconds`` (what reproducibility compares)."""
        out = asdict(self)
        out.pop("seconds")
        return out


def _pen_compliance(moved: np.ndarray, painted: np.ndarray, sign: int) -> float:
    sel = painted == sign
    if not sel.any():
        return math.nan
    return float(np.mean(sign * moved[sel] >= COMPLIANCE_MARGIN))


def score(case: Case, lights, seconds: float, solver: str, **extra) -> Metrics:
    """Metrics of ``lights`` on ``case``.

    Parameters
    ----------
    case : Case
    lights : list of Spotlight
    seconds : float, time the method took
    solver : str, a label for the method
    **extra : fields of :class:`Metrics` (success, evaluations, ...)
    """
    d = cv.LightDesigner(case.prepared, lights=case.start_lights, backend="numpy")
    d.eye = case.eye.copy()
    c_after = np.clip(d.intensities(lights=list(lights)), 0.0, 1.0)
    moved = c_after - case.c_before
    painted = case.painted
    cb, cd = _pen_compliance(moved, painted, 1), _pen_compliance(moved, painted, -1)
    comp = float(np.nanmean([cb, cd]))
    outside = case.front & (painted == 0)
    change = float(np.mean(np.abs(moved[outside]))) if outside.any() else 0.0
    err0 = float(np.mean(np.abs(case.c_before - case.c_gt)))
    rel = float(np.mean(np.abs(c_after - case.c_gt)) / err0) if err0 > 0 else 0.0
    return Metrics(
        case.scenario.label,
        solver,
        comp,
        cb,
        cd,
        change,
        rel,
        len(lights),
        float(seconds),
        n_painted=int(np.count_nonzero(painted)),
        **extra,
    )


def run_solver(case: Case, backend: str = "numpy", label: str | None = None, **options) -> Metrics:
    """Solve ``case``'s strokes with a :class:`crayon_vtk.LightDesigner` and score the rig.

    Parameters
    ----------
    case : Case
    backend : {"numpy", "gpu"}
    label : str, optional, name in the metrics (default: the method)
    **options : :class:`crayon_vtk.solve.solver.SolveOptions` fields

    Returns
    -------
    Metrics (``seconds`` is the designer's solve time)
    """
    d = case.designer(backend)
    try:
        res = d.solve(**options)
    finally:
        d.close()
    return score(
        case,
        res.lights,
        res.seconds,
        label or options.get("method", "fast"),
        success=bool(res.success),
        accepted=bool(res.accepted),
        evaluations=int(res.evaluations),
        added=int(res.added),
        removed=int(res.removed),
    )


def run_baseline(case: Case) -> Metrics:
    """Place lights with :func:`benchmarks.baseline.baseline_lights` and score the rig."""
    from .baseline import baseline_lights

    t = time.perf_counter()
    lights = baseline_lights(case.prepared, case.start_lights, case.patches)
    return score(case, lights, time.perf_counter() - t, "baseline")


def cases(mesh: str, seeds, loader=None) -> list:
    """:class:`Case` objects for ``seeds`` on ``mesh``, cycling 0, 1, 2 extra hidden lights."""
    return [make_case(Scenario(mesh, int(s), int(s) % 3), loader) for s in seeds]
