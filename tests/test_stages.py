"""Each stage of the paper's method against independent expectations on small hand-made cases.

No rendering and no real meshes: these run in seconds and drive the mutation tests
(docs/mutation.md). Each test computes its expectation a different way from the code under
test (geometry by hand, a closed form, a Monte-Carlo frequency or finite differences).
"""

from types import SimpleNamespace

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.model.shading import Effects, Frame, LightArrays, shade
from crayon_vtk.model.strokes import Stroke
from crayon_vtk.solve.backends.base import Problem
from crayon_vtk.solve.backends.numpy_backend import NumpyBackend
from crayon_vtk.solve.light_sphere import LightSphere, equal_area_bins
from crayon_vtk.solve.objective import Objective, RigParameters
from crayon_vtk.solve.sampling import hit_regions, srn_sample
from crayon_vtk.solve.solver import SolveOptions, paper_gradient
from crayon_vtk.solve.target import build_target
from crayon_vtk.solve.visibility import bin_visibility


# -- k_v (paper 4.1) ----------------------------------------------------------------------------
def folded_pair(fold_deg):
    """Two triangles on the edge (0,0,0)-(1,0,0); the second folded by ``fold_deg`` out of the
    plane, so the angle between their normals is ``fold_deg``."""
    t = np.radians(fold_deg)
    pts = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -np.cos(t), np.sin(t)]], float)
    return pv.PolyData.from_regular_faces(pts, np.array([[0, 1, 2], [1, 0, 3]]))


def by_position(pm, xyz):
    return int(np.argmin(np.linalg.norm(pm.points - np.asarray(xyz, float), axis=1)))


@pytest.mark.parametrize("fold_deg", [0.0, 30.0, 60.0, 90.0, 135.0])
def test_k_on_a_fold_of_known_angle(fold_deg):
    pm = cv.PreparedMesh(folded_pair(fold_deg))
    n1, n2 = pm.face_normals
    assert np.degrees(np.arccos(np.clip(n1 @ n2, -1, 1))) == pytest.approx(fold_deg, abs=1e-6)
    on_edge = 0.1 + fold_deg / 180.0
    for xyz, want in [((0, 0, 0), on_edge), ((1, 0, 0), on_edge), ((0.5, 1, 0), 0.1)]:
        assert pm.k[by_position(pm, xyz)] == pytest.approx(want, abs=1e-9)
    assert pm.boundary_edge_count == 4 and pm.nonmanifold_edge_count == 0


def test_k_sums_over_edges_and_clips_at_one():
    # a fan of 4 triangles round the apex (0,0,h): every spoke edge has the same fold
    h = 0.2
    base = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    pts = np.vstack([[0, 0, h], base])
    faces = np.array([[0, 1 + i, 1 + (i + 1) % 4] for i in range(4)])
    pm = cv.PreparedMesh(pv.PolyData.from_regular_faces(pts, faces))
    n = np.cross(base[0] - [0, 0, h], base[1] - [0, 0, h])
    m = np.cross(base[1] - [0, 0, h], base[2] - [0, 0, h])
    fold = np.arccos(n @ m / np.linalg.norm(n) / np.linalg.norm(m)) / np.pi
    assert pm.k[by_position(pm, (0, 0, h))] == pytest.approx(min(1.0, 0.1 + 4 * fold), abs=1e-9)
    assert pm.k[by_position(pm, base[0])] == pytest.approx(0.1 + fold, abs=1e-9)
    # a cube corner: three 90-degree edges give 0.1 + 1.5, clipped to 1; the flat diagonals
    # of its triangulated faces add nothing
    cube = cv.PreparedMesh(pv.Cube().triangulate())
    assert np.all(cube.k == 1.0)
    assert np.all(cv.PreparedMesh(pv.Plane(i_resolution=4, j_resolution=4)).k == 0.1)


def test_k_ignores_boundary_and_nonmanifold_edges():
    # three triangles on one edge (a fin): non-manifold, so nothing is added
    pts = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0.3], [0.5, 0, 1]], float)
    pm = cv.PreparedMesh(
        pv.PolyData.from_regular_faces(pts, np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]))
    )
    assert pm.nonmanifold_edge_count == 1
    assert np.allclose(pm.k, 0.1)


def test_k_is_scale_free():
    a = cv.PreparedMesh(folded_pair(50.0))
    big = folded_pair(50.0)
    big.points = big.points * 1e4 + 7.0
    np.testing.assert_allclose(cv.PreparedMesh(big).k, a.k, atol=1e-12)


# -- target field (paper 4.1) -------------------------------------------------------------------
def line_mesh(n=101, k=None):
    """A stand-in PreparedMesh: ``n`` vertices on the unit x segment (diagonal 1)."""
    pts = np.c_[np.linspace(0.0, 1.0, n), np.zeros(n), np.zeros(n)]
    edges = np.c_[np.arange(n - 1), np.arange(1, n)]
    return SimpleNamespace(
        points=pts,
        n_points=n,
        center=np.array([0.5, 0.0, 0.0]),
        diagonal=1.0,
        edges=edges,
        k=np.full(n, 0.1) if k is None else k,
        part=np.zeros(n, dtype=np.int64),  # one surface
    )


def stroke(pen, ids, strength=1.0):
    ids = np.atleast_1d(ids)
    return Stroke(pen, ids, np.full(len(ids), float(strength)))


@pytest.mark.parametrize("k_v", [0.1, 0.6, 1.0])
@pytest.mark.parametrize("strength", [1.0, 2.0])
def test_target_step_at_a_hit(k_v, strength):
    pm = line_mesh(k=np.full(101, k_v))
    current = np.full(101, 0.4)
    field = build_target(current, [stroke("bright", 50, strength)], pm, falloff=0.0)
    step = (0.15 + 0.5 * k_v) * np.sqrt(strength)
    assert field.target[50] == pytest.approx(min(1.0, 0.4 + step))
    assert np.all(np.delete(field.target, 50) == 0.4)  # no falloff: nothing else moves
    dark = build_target(current, [stroke("dark", 50, strength)], pm, falloff=0.0)
    assert dark.target[50] == pytest.approx(max(0.0, 0.4 - step))
    assert dark.hit_sign.tolist() == [-1.0] and field.hit_sign.tolist() == [1.0]
    assert field.requested[0] == pytest.approx(field.target[50] - 0.4)


def test_target_is_clipped_and_strength_capped():
    pm = line_mesh(k=np.full(101, 1.0))
    field = build_target(np.full(101, 0.9), [stroke("bright", 10, 1.0)], pm, falloff=0.0)
    assert field.target[10] == 1.0
    capped = build_target(np.full(101, 0.0), [stroke("bright", 10, 9.0)], pm, falloff=0.0)
    assert capped.target[10] == 1.0  # 0.65 * sqrt(3) > 1
    weak = build_target(
        np.zeros(101), [stroke("bright", 10, 9.0)], line_mesh(), falloff=0.0, max_strength=3.0
    )
    assert weak.target[10] == pytest.approx(0.2 * np.sqrt(3.0))


def test_target_falloff_shape():
    pm = line_mesh()
    current = np.full(101, 0.3)
    field = build_target(current, [stroke("bright", 50)], pm, falloff=0.05)
    delta = field.target[50] - 0.3
    assert delta == pytest.approx(0.2)
    for j in range(1, 8):
        d = j / 100.0
        want = 0.3 + (delta * (1 - (d / 0.05) ** 2) ** 2 if d < 0.05 else 0.0)
        assert field.target[50 + j] == pytest.approx(want, abs=1e-12)
        assert field.target[50 - j] == pytest.approx(want, abs=1e-12)
    # strictly decreasing inside the radius, untouched outside it
    inside = field.target[50:55]
    assert np.all(np.diff(inside) < 0) and np.all(field.target[55:] == 0.3)


def test_target_falloff_follows_the_nearest_hit_and_skips_conflicts():
    pm = line_mesh()
    strokes = [stroke("bright", 20), stroke("dark", 30), stroke("bright", 70), stroke("dark", 70)]
    field = build_target(np.full(101, 0.5), strokes, pm, falloff=0.04)
    assert field.conflicts.tolist() == [70] and field.target[70] == 0.5
    assert sorted(field.hit_ids.tolist()) == [20, 30]
    assert field.target[22] > 0.5 and field.target[28] < 0.5  # each follows its nearest hit
    assert field.target[25] == 0.5  # 0.05 from both: outside the radius
    assert np.all(field.target[66:75] == 0.5)  # a conflict spreads nothing
    assert field.adjacent_conflicts == 0
    touching = build_target(np.full(101, 0.5), [stroke("bright", 5), stroke("dark", 6)], pm)
    assert touching.adjacent_conflicts == 1


# -- SRN sampling of V_other (paper 5.2) --------------------------------------------------------
def srn_frequencies(n=401, hits=(0, 1, 2), n_samples=60, repeats=300, **kw):
    pm = line_mesh(n)
    rng = np.random.default_rng(0)
    counts = np.zeros(n)
    sizes = []
    for _ in range(repeats):
        ids = srn_sample(pm.points, np.array(hits), pm.edges, n_samples, rng, **kw)
        counts[ids] += 1
        sizes.append(len(ids))
    return counts / repeats, np.array(sizes)


def test_srn_is_denser_near_the_hits_and_spreads_the_uniform_share():
    freq, sizes = srn_frequencies()
    assert abs(sizes.mean() - 60) < 2  # the budget
    assert np.all(freq[:3] == 0)  # hit vertices are never sampled
    # expected p(s) = (n_samples / N)(0.3 + 0.7 * 2 (1 - s)), s = distance / max distance
    s = np.abs(np.arange(401) - 1) / 399.0
    want = 60 / 398 * (0.3 + 1.4 * (1 - s))
    for lo in range(3, 401, 50):
        band = slice(lo, lo + 50)
        assert freq[band].mean() == pytest.approx(want[band].mean(), rel=0.12)
    near, far = freq[3:53].mean(), freq[-50:].mean()
    assert near > 3.5 * far  # nearer the hits is denser ...
    assert far > 0.2 * 60 / 398  # ... and the far end keeps the uniform share


def test_srn_uniform_share_is_a_floor():
    freq, _ = srn_frequencies(uniform_share=1.0)
    assert freq[3:53].mean() == pytest.approx(freq[-50:].mean(), rel=0.15)
    no_floor, _ = srn_frequencies(uniform_share=0.0)
    assert no_floor[-10:].mean() < 0.02 * no_floor[3:13].mean()


def test_srn_excludes_and_handles_tiny_budgets():
    pm = line_mesh(50)
    rng = np.random.default_rng(1)
    ids = srn_sample(pm.points, np.array([0]), pm.edges, 10_000, rng, exclude=np.arange(40, 50))
    assert ids.tolist() == list(range(1, 40))  # a budget above the candidates takes them all
    assert len(srn_sample(pm.points, np.array([0]), pm.edges, 0, rng)) == 0
    assert len(srn_sample(pm.points, np.arange(50), pm.edges, 5, rng)) == 0


def test_srn_centroids_are_per_hit_region():
    pm = line_mesh(401)
    regions = hit_regions(np.array([0, 1, 2, 398, 399, 400]), pm.edges, 401)
    assert sorted(r.tolist() for r in regions) == [[0, 1, 2], [398, 399, 400]]
    freq, _ = srn_frequencies(hits=(0, 1, 2, 398, 399, 400))
    middle, ends = freq[180:220].mean(), np.r_[freq[3:40], freq[360:398]].mean()
    assert ends > 2.5 * middle  # both regions attract samples, the middle is farthest


# -- the sphere of lights (paper 4.3) -----------------------------------------------------------
@pytest.mark.parametrize("n_bins", [100, 400, 1000])
def test_bins_are_unit_and_of_equal_area(n_bins):
    d = equal_area_bins(n_bins)
    assert abs(len(d) - n_bins) <= 0.1 * n_bins
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    # Monte-Carlo areas: uniform points on the sphere land evenly in the bins' cells
    rng = np.random.default_rng(0)
    u = rng.normal(size=(400 * len(d), 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    z_levels = np.unique(np.round(d[:, 2], 12))
    n_z, n_phi = len(z_levels), len(d) // len(z_levels)
    band = np.minimum(((u[:, 2] + 1) / 2 * n_z).astype(int), n_z - 1)
    sl = np.minimum((np.arctan2(u[:, 1], u[:, 0]) % (2 * np.pi) / (2 * np.pi) * n_phi), n_phi - 1)
    counts = np.bincount(band * n_phi + sl.astype(int), minlength=len(d))
    assert counts.std() / counts.mean() < 0.08  # Poisson noise alone is 0.05
    # and each cell's centre is the listed direction (nearest centre of its own points)
    cell_of = band * n_phi + sl.astype(int)
    mean_dir = np.array([u[cell_of == b].mean(axis=0) for b in range(0, len(d), 7)])
    mean_dir /= np.linalg.norm(mean_dir, axis=1, keepdims=True)
    assert np.min(np.einsum("ij,ij->i", mean_dir, d[::7])) > 0.99


def test_bright_and_dark_scores_without_visibility():
    # one vertex at the sphere's centre facing +z: q is each bin's own direction
    s = LightSphere.score(np.zeros(3), 5.0, np.zeros((1, 3)), np.array([[0, 0, 1.0]]), np.ones(1))
    np.testing.assert_allclose(s.scores, np.maximum(s.directions[:, 2], 0.0), atol=1e-12)
    assert s.best() == int(np.argmax(s.directions[:, 2]))
    dark = LightSphere.score(
        np.zeros(3), 5.0, np.zeros((1, 3)), np.array([[0, 0, 1.0]]), -np.ones(1)
    )
    assert np.all(dark.scores == 0.0)  # w = 1: every bin lights it, no bin can darken it


def test_scores_with_visibility_and_weights():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(4, 3)) * 0.2
    nrm = rng.normal(size=(4, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    sign = np.array([1.0, 1.0, -1.0, -1.0])
    dirs = equal_area_bins(60)
    w = rng.uniform(size=(4, len(dirs)))
    weights = np.array([1.0, 0.5, 2.0, 1.0])
    s = LightSphere.score(
        np.zeros(3), 2.0, pts, nrm, sign, n_bins=60, visibility=w, weights=weights
    )
    want = np.zeros(len(dirs))
    for i in range(4):
        for b, q_dir in enumerate(dirs):
            q = 2.0 * q_dir - pts[i]
            nq = nrm[i] @ q / np.linalg.norm(q)
            add = w[i, b] * max(nq, 0.0) if sign[i] > 0 else (1 - w[i, b]) * (1 - nq)
            want[b] += weights[i] * add
    np.testing.assert_allclose(s.scores, want, atol=1e-12)
    np.testing.assert_allclose(s.contributions.sum(axis=0), s.scores)


def test_initial_light_aims_at_the_hits_or_the_centre():
    pts = np.array([[0.4, 0.0, 0.0], [0.5, 0.0, 0.0], [0.45, 0.05, 0.0]])
    nrm = np.tile([0, 0, 1.0], (3, 1))
    s = LightSphere.score(np.zeros(3), 3.0, pts, nrm, np.ones(3), n_bins=100)
    b = s.best()
    paper = s.initial_light(b, aim="center", intensity=0.3, spots="hard")
    np.testing.assert_allclose(paper.position, 3.0 * s.directions[b])
    np.testing.assert_allclose(paper.focal_point, 0.0, atol=1e-12)
    assert paper.cone_angle == 10.0 and paper.intensity == 0.3
    aimed = s.initial_light(b, spots="hard")
    np.testing.assert_allclose(aimed.focal_point, pts.mean(axis=0), atol=1e-12)
    to = pts - aimed.position
    ang = np.degrees(np.arccos(to @ aimed.direction / np.linalg.norm(to, axis=1)))
    assert ang.max() < aimed.cone_angle <= 1.3 * ang.max() + 5.0 + 1e-9  # just covers them
    assert aimed.cone_angle >= 5.0


def test_attenuation_zeroes_the_pick_and_damps_its_neighbours():
    d = equal_area_bins(400)
    s = LightSphere(np.zeros(3), 1.0, d, np.ones(len(d)))
    b = 123
    s.attenuate(b, width_deg=40.0)
    ang = np.degrees(np.arccos(np.clip(d @ d[b], -1, 1)))
    np.testing.assert_allclose(s.scores, 1 - np.exp(-((ang / 40.0) ** 2)), atol=1e-12)
    assert s.scores[b] == 0.0 and s.scores[ang > 150].min() > 0.99


# -- hot spots (paper 4.4) ----------------------------------------------------------------------
def sphere_with(scores):
    d = equal_area_bins(400)
    return LightSphere(np.zeros(3), 1.0, d, np.asarray(scores(d), float))


def test_an_exhausted_sphere_has_no_bin_to_offer():
    assert sphere_with(lambda d: np.zeros(len(d))).exhausted
    assert sphere_with(lambda d: -np.ones(len(d))).exhausted
    assert not sphere_with(lambda d: np.maximum(d[:, 2], 0.0)).exhausted


# -- the paper's one-sided differences (4.4) ----------------------------------------------------
def one_d(fun):
    return lambda x: float(fun(x[0]))


@pytest.mark.parametrize("step", [1e-3, 0.5])
def test_paper_gradient_is_central_on_smooth_functions(step):
    fun = one_d(lambda x: x**2 + 3 * x)
    x = np.array([0.25])
    assert paper_gradient(fun, x, fun(x), step)[0] == pytest.approx(2 * 0.25 + 3, abs=1e-9)


def test_paper_gradient_takes_the_lesser_side_at_a_step():
    # a jump of 1 between x and x + h (the barrier's or a cone's discontinuity) on slope 1
    h = 1e-3
    fun = one_d(lambda x: x + (x > 0.5))
    x = np.array([0.5 - h / 2])
    g = paper_gradient(fun, x, fun(x), h)[0]
    assert g == pytest.approx(1.0, abs=1e-6)  # central differences give about 500
    rev = one_d(lambda x: -x + (x < 0.5))
    g = paper_gradient(rev, np.array([0.5 + h / 2]), rev(np.array([0.5 + h / 2])), h)[0]
    assert g == pytest.approx(-1.0, abs=1e-6)


def test_paper_gradient_is_zero_at_a_kink_minimum_only():
    fun = one_d(lambda x: max(2 * x, -x))  # minimum at 0, slopes -1 and 2
    assert paper_gradient(fun, np.zeros(1), 0.0, 1e-3)[0] == 0.0  # central: 0.5
    peak = one_d(lambda x: -max(2 * x, -x))  # a maximum: central differences stay
    assert paper_gradient(peak, np.zeros(1), 0.0, 1e-3)[0] == pytest.approx(-0.5)


@pytest.mark.parametrize("ratio,one_sided", [(9.0, False), (10.0, False), (11.0, True)])
def test_paper_gradient_jump_rule_is_ten_times(ratio, one_sided):
    # slopes `ratio` ahead and 1 behind, in exact binary arithmetic (step 0.5)
    fun = one_d(lambda x: ratio * x if x > 0 else x)
    g = paper_gradient(fun, np.zeros(1), 0.0, 0.5)[0]
    assert g == (1.0 if one_sided else (ratio + 1) / 2)
    back = one_d(lambda x: x if x > 0 else ratio * x)
    assert paper_gradient(back, np.zeros(1), 0.0, 0.5)[0] == (1.0 if one_sided else (ratio + 1) / 2)


def test_paper_gradient_per_component():
    def fun(x):
        return float(x[0] ** 2 + max(2 * x[1], -x[1]) + 5 * x[2])

    x = np.array([0.5, 0.0, 1.0])
    np.testing.assert_allclose(paper_gradient(fun, x, fun(x), 1e-4), [1.0, 0.0, 5.0], atol=1e-6)


# -- the objective: barrier, value and gradient (paper 4.2) -------------------------------------
SPHERE = cv.PreparedMesh(pv.Sphere(theta_resolution=16, phi_resolution=16))
FRAME = Frame(origin=SPHERE.center, scale=SPHERE.diagonal)


def small_problem(seed=0):
    rng = np.random.default_rng(seed)
    n = SPHERE.n_points
    groups = (rng.uniform(size=n) < 0.7).astype(int)
    weights = np.where(groups == 0, 0.7 / max((groups == 0).sum(), 1), 0.1 / groups.sum())
    backend = NumpyBackend()
    backend.set_problem(
        Problem(
            FRAME.to_local(SPHERE.points),
            SPHERE.normals,
            rng.uniform(0.1, 1.0, n),
            weights,
            groups,
            cv.Material(ambient=0.1, diffuse=0.7, specular=0.3, specular_power=10),
            FRAME.to_local(np.array([2.0, 1.0, 3.0])),
            Effects.full(),
        )
    )
    return backend


RIG = [
    cv.Spotlight(position=(1.5, 0.4, 1.0), focal_point=(0, 0, 0), cone_angle=35, intensity=0.7),
    cv.Spotlight(position=(0.0, 0.0, 1.7), focal_point=(0.1, 0, 0), cone_angle=60, intensity=0.4),
    cv.Spotlight(position=(-1.2, 1, 0), focal_point=(0, 0.2, 0), cone_angle=120, intensity=0.5),
]
ALL_DOFS = [set(cv.objective.DOF_KINDS)] * len(RIG)


@pytest.mark.parametrize(
    "intensities,want",
    [((0.5, 0.5, 0.5), 0.0), ((0.0, 1.0, 0.2), 0.0), ((-0.3, 0.5, 1.4), 0.7), ((2, -1, 1), 2.0)],
)
def test_barrier_values(intensities, want):
    lights = [s.replace(intensity=0.5) for s in RIG]
    params = RigParameters(lights, FRAME, [{"intensity"}] * 3)
    obj = Objective(small_problem(), params)
    x = np.array(intensities, float)
    assert obj.barrier(x) == pytest.approx(want, abs=1e-12)
    inside = obj.terms(np.full(3, 0.5))
    terms = obj.terms(x)
    assert terms[2] == pytest.approx(0.2 * want, abs=1e-12)
    assert obj(x) == pytest.approx(terms.sum())
    # the data terms see intensities clipped at 0: a negative one lights like 0
    if intensities == (-0.3, 0.5, 1.4):
        clipped = obj.terms(np.array([0.0, 0.5, 1.4]))
        assert terms[:2] == pytest.approx(clipped[:2]) and inside[2] == 0.0


def finite_diff(fun, x, h=1e-6):
    g = np.empty_like(x)
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (fun(x + e) - fun(x - e)) / (2 * h)
    return g


@pytest.mark.parametrize("seed", [0, 1])
def test_value_and_grad_match_finite_differences(seed):
    obj = Objective(small_problem(seed), RigParameters(RIG, FRAME, ALL_DOFS))
    x = obj.params.x0()
    x += np.random.default_rng(seed).normal(scale=0.05, size=x.shape)
    inten = [i for i, (_, kind, _) in enumerate(obj.params.slots) if kind == "intensity"]
    x[inten[0]] = 1.2  # beyond the barrier: its gradient counts too
    f, g = obj.value_and_grad(x, 0.03, 1e-3)
    fd = finite_diff(lambda z: obj.value_and_grad(z, 0.03, 1e-3)[0], x)
    np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-7)
    assert g[inten[0]] > 0.2 - 1e-9 + fd[inten[0]] - fd[inten[0]]  # barrier slope is +0.2
    # with no smoothing the value is the exact objective
    exact, _ = obj.value_and_grad(x, 0.0, 0.0)
    assert exact == pytest.approx(obj(x), rel=1e-12)
    assert f != pytest.approx(exact, rel=1e-9)  # the smoothed one differs


def test_barrier_gradient_signs():
    lights = [s.replace(intensity=0.5) for s in RIG]
    obj = Objective(small_problem(), RigParameters(lights, FRAME, [{"intensity"}] * 3))

    def data_only(z):
        return obj.value_and_grad(z, 0.0, 1e-3)[0] - 0.2 * obj.barrier(z)

    for i, value, slope in [(0, -0.2, -0.2), (1, 1.3, 0.2), (2, 0.5, 0.0)]:
        x = np.full(3, 0.5)
        x[i] = value
        _, g = obj.value_and_grad(x, 0.0, 1e-3)
        assert g[i] - finite_diff(data_only, x, 1e-7)[i] == pytest.approx(slope, abs=1e-6)
    # below zero the data terms see an unlit light: the only slope left is the barrier's
    _, g = obj.value_and_grad(np.array([-0.2, 0.5, 0.5]), 0.0, 1e-3)
    assert g[0] == pytest.approx(-0.2, abs=1e-12)


@pytest.mark.parametrize("pole", [(0, 0, 1), (0, 0, -1), (1, 0, 0)])
def test_chain_matches_finite_differences(pole, rng):
    light = cv.Spotlight(
        position=SPHERE.center + 1.5 * np.array(pole), focal_point=(0.1, 0.05, 0), cone_angle=50
    )
    params = RigParameters([light, RIG[0]], FRAME, [set(cv.objective.DOF_KINDS)] * 2)
    X, N = FRAME.to_local(SPHERE.points), SPHERE.normals
    weights = rng.uniform(size=len(X))
    mat = cv.Material(ambient=0.1, diffuse=0.7, specular=0.3, specular_power=10)
    eye = np.array([2.0, 1.0, 3.0])

    def f(x):
        return float(weights @ shade(X, N, params.arrays(x)[0], mat, eye=eye, softness=0.05))

    x = params.x0() + 0.02
    arrays, extra = params.arrays(x)
    _, grad = shade(X, N, arrays, mat, eye=eye, softness=0.05, weights=weights)
    g = params.chain(grad, extra)
    np.testing.assert_allclose(g, finite_diff(f, x), rtol=1e-4, atol=1e-8)
    # at the chart's start both position angles move the light (no pole)
    moved = [params.spotlights(x + 0.1 * e)[0].position for e in np.eye(2, params.size)]
    assert all(
        np.linalg.norm(np.subtract(p, params.spotlights(x)[0].position)) > 0.05 for p in moved
    )


def test_parameters_round_trip_the_rig():
    params = RigParameters(RIG, FRAME, ALL_DOFS)
    back = params.spotlights(params.x0())
    for a, b in zip(RIG, back):
        np.testing.assert_allclose(b.position, a.position, atol=1e-12)
        np.testing.assert_allclose(b.direction, a.direction, atol=1e-12)
        assert b.intensity == pytest.approx(a.intensity) and b.cone_angle == pytest.approx(
            a.cone_angle
        )
    # an omnidirectional light (cone >= 90) has no cone DOF; intensity bounds are [0, 1]
    kinds = [kind for j, kind, _ in params.slots if j == 2]
    assert "cone" not in kinds and len(params.slots) == 6 + 6 + 5
    assert all(
        b == (0.0, 1.0) for b, (_, k, _) in zip(params.bounds(), params.slots) if k == "intensity"
    )


# -- bin visibility (paper 4.3) ------------------------------------------------------------------
def segment_hits_box(a, b, lo, hi):
    """Whether the segment a->b meets the axis-aligned box [lo, hi] (slab method)."""
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - a) / d, (hi - a) / d
    t_near = np.nanmax(np.minimum(t1, t2))
    t_far = np.nanmin(np.maximum(t1, t2))
    return t_near <= t_far and t_far >= 0 and t_near <= 1


def test_bin_visibility_with_a_known_occluder():
    receiver = pv.Cube(center=(0, 0, 0), x_length=0.2, y_length=0.2, z_length=0.2)
    receiver = receiver.triangulate().subdivide(2, "linear")
    roof = pv.Cube(center=(0, 0, 0.425), x_length=1.0, y_length=1.0, z_length=0.05).triangulate()
    pm = cv.PreparedMesh(receiver.merge(roof))
    v = by_position(pm, (0, 0, 0.1))  # top face centre, normal +z, under the roof
    np.testing.assert_allclose(pm.normals[v], [0, 0, 1], atol=1e-9)
    n_bins = 200
    w = bin_visibility(pm, [v], n_bins)[0]
    bins = pm.center + pm.sphere_radius * equal_area_bins(n_bins)
    start = pm.points[v] + 1e-4 * pm.diagonal * pm.normals[v]
    lo, hi = np.array([-0.5, -0.5, 0.4]), np.array([0.5, 0.5, 0.45])
    decided = 0
    for b, end in enumerate(bins):
        into_receiver = end[2] < start[2]  # it starts 1e-4 above the receiver's top face
        verdicts = set()
        for grow in (-0.02, 0.02):  # skip rays that graze the roof's edge
            verdicts.add(into_receiver or segment_hits_box(start, end, lo - grow, hi + grow))
        if len(verdicts) == 1:
            decided += 1
            assert w[b] == (0.0 if verdicts.pop() else 1.0), b
    assert decided > 0.8 * n_bins
    assert 0 < w.sum() < n_bins  # both kinds happen


# -- the staged solver (paper 4.4) ---------------------------------------------------------------
MATERIAL = cv.Material(ambient=0.1, diffuse=0.9)
KEY = cv.Spotlight(position=(-1.5, 0.3, 0.4), focal_point=(0, 0, 0), cone_angle=50, intensity=0.8)


def patch_problem(rig, target=0.8, patch_axis=(1.0, 0.0, 0.0)):
    """A bright stroke on the sphere's cap around ``patch_axis`` (dark under ``rig``); every
    other vertex keeps its current intensity. Returns (backend, hit ids, make_sphere, comply)."""
    X = FRAME.to_local(SPHERE.points)
    hits = np.flatnonzero(SPHERE.normals @ np.asarray(patch_axis) > 0.8)
    other = np.setdiff1d(np.arange(SPHERE.n_points), hits)
    ids = np.r_[hits, other]
    effects = Effects(specular=False, cone=True, attenuation=False)
    current = shade(
        X,
        SPHERE.normals,
        LightArrays.from_spotlights(rig, FRAME),
        MATERIAL,
        eye=None,
        effects=effects,
    )
    targets = np.r_[np.full(len(hits), target), current[other]]
    backend = NumpyBackend()
    backend.set_problem(
        Problem(
            X[ids],
            SPHERE.normals[ids],
            targets,
            np.r_[np.full(len(hits), 0.7 / len(hits)), np.full(len(other), 0.1 / len(other))],
            np.r_[np.zeros(len(hits), int), np.ones(len(other), int)],
            MATERIAL,
            None,
            effects,
        )
    )

    def make_sphere(rig_):
        return LightSphere.score(
            SPHERE.center,
            SPHERE.sphere_radius,
            SPHERE.points[hits],
            SPHERE.normals[hits],
            np.ones(len(hits)),
            n_bins=100,
        )

    def comply(rig_):
        c = shade(
            X[hits],
            SPHERE.normals[hits],
            LightArrays.from_spotlights(rig_, FRAME),
            MATERIAL,
            eye=None,
            effects=effects,
        )
        share = float(np.mean(c >= current[hits] + 0.25 * (target - current[hits])))
        return {"bright": share}, share >= 0.8

    return backend, hits, make_sphere, comply


class _Problem:
    """The two hooks ``staged_solve`` asks of a ``SolveProblem``, over hand-made pieces."""

    prepared = SPHERE

    def __init__(self, make_sphere, comply):
        self.make_sphere, self.comply = make_sphere, comply

    def score_sphere(self, backend, rig):
        return self.make_sphere(rig)

    def compliance(self, backend, rig):
        return self.comply(rig)


def solve(rig, options=None, make_sphere=None, **kw):
    """``staged_solve`` on the patch problem; its StagedResult's fields as a dict."""
    backend, hits, sphere, comply = patch_problem(rig, **kw)
    dofs = [{k: True for k in cv.objective.DOF_KINDS} for _ in rig]
    out = cv.solver.staged_solve(
        rig,
        dofs,
        frame=FRAME,
        backend=backend,
        problem=_Problem(make_sphere or sphere, comply),
        options=options or SolveOptions(spots="hard"),
    )
    return vars(out), hits


def test_greedy_adds_a_light_that_faces_the_stroke():
    out, hits = solve([KEY])
    assert out["added"] >= 1 and out["success"] and out["f"] < 0.5 * out["history"][0]
    new = out["lights"][-1]
    toward = np.asarray(new.position) - SPHERE.center
    assert toward @ [1, 0, 0] > 0.5 * np.linalg.norm(toward)  # on the stroke's side
    assert np.all(np.diff(out["history"]) <= 1e-6)
    assert out["f"] == pytest.approx(out["history"][-1])
    assert any(s.name.startswith("new lights: add light") and s.accepted for s in out["stages"])


def test_no_greedy_stage_without_new_lights():
    out, _ = solve([KEY], SolveOptions(max_new_lights=0))
    assert out["added"] == 0 and len(out["lights"]) == 1
    assert not any("add light" in s.name for s in out["stages"])
    assert not out["success"] and any("threshold" in w or "strokes" in w for w in out["warnings"])


def test_greedy_stops_when_no_bin_scores():
    dirs = equal_area_bins(100)
    empty = LightSphere(SPHERE.center, SPHERE.sphere_radius, dirs, np.zeros(len(dirs)))
    out, _ = solve([KEY], make_sphere=lambda rig: empty)
    assert out["added"] == 0
    stops = [s for s in out["stages"] if s.name.endswith("sphere exhausted")]
    assert stops and stops[0].f_after == stops[0].f_before


def test_greedy_deletes_useless_lights_and_stops_thrashing():
    # every pick sits behind the model, aimed at the centre with a 10 degree cone: no light
    # there reaches the stroke, so each one is deleted and the loop stops after two
    dirs = equal_area_bins(100)
    behind = LightSphere(SPHERE.center, SPHERE.sphere_radius, dirs, np.maximum(-dirs[:, 0], 0) ** 8)
    opts = SolveOptions(aim="center", max_new_lights=5)
    out, _ = solve([KEY], opts, make_sphere=lambda rig: behind)
    tries = [s for s in out["stages"] if "add light" in s.name]
    assert out["added"] == 0 and len(tries) == opts.max_deletions_in_a_row
    assert all(not s.accepted and "deleted" in s.note for s in tries)
    assert "stopped after 2 deletions in a row" in tries[-1].note


def test_greedy_respects_max_new_lights():
    opts = SolveOptions(max_new_lights=1, threshold=0.0)  # never succeeds: tries to the cap
    out, _ = solve([KEY], opts)
    assert out["added"] <= 1 and len(out["lights"]) <= 2
    assert sum("add light" in s.name for s in out["stages"] if s.name.startswith("new")) <= 3


def test_pruning_drops_lights_switched_off():
    dead = KEY.replace(position=(0, 1.6, 0), intensity=0.0)
    out, _ = solve([KEY, dead])
    assert out["removed"] >= 1 and all(s.intensity >= 0.01 for s in out["lights"])


def moved_key_problem():
    """Targets at the lit cap: what the key light gives when moved a little."""
    moved = KEY.replace(position=(-1.4, 0.6, 0.5))
    backend, hits, make_sphere, _ = patch_problem([KEY], patch_axis=(-1.0, 0.0, 0.0))
    X = FRAME.to_local(SPHERE.points)
    effects = backend.problem.effects
    goal = shade(
        X,
        SPHERE.normals,
        LightArrays.from_spotlights([moved], FRAME),
        MATERIAL,
        eye=None,
        effects=effects,
    )
    backend.problem.targets[: len(hits)] = goal[hits]
    return backend, make_sphere


def test_stage_one_alone_when_it_keeps_the_rest():
    backend, make_sphere = moved_key_problem()
    dofs = [{k: True for k in cv.objective.DOF_KINDS}]
    opts = SolveOptions(threshold=0.02)
    problem = _Problem(make_sphere, lambda r: ({}, True))
    out = cv.solver.staged_solve(
        [KEY], dofs, frame=FRAME, backend=backend, problem=problem, options=opts
    )
    first = out.stages[0]
    assert first.name == "move existing lights" and first.accepted
    assert first.f_after < 0.5 * first.f_before and out.added == 0
    assert out.lights[0].position != KEY.position and out.success


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_minimize_stage_decreases_f_and_returns_the_best_point(method):
    backend, _ = moved_key_problem()
    obj = Objective(backend, RigParameters([KEY], FRAME, [{"intensity", "position"}]))
    f0 = obj(obj.params.x0())
    x, f = cv.solver.minimize_stage(obj, SolveOptions(method=method, max_iter=15))
    assert f < 0.7 * f0 and f == pytest.approx(obj(x))
    ticks = []
    cv.solver.minimize_stage(obj, SolveOptions(method=method, max_iter=3), lambda: ticks.append(1))
    assert 1 <= len(ticks) <= 3 * len(SolveOptions().softness_schedule)
    empty = Objective(backend, RigParameters([KEY], FRAME, [set()]))
    x, f = cv.solver.minimize_stage(empty, SolveOptions())
    assert len(x) == 0 and f == pytest.approx(empty(x))


def test_stall_stop_waits_for_a_window_of_small_steps():
    """One iteration gaining less than the resolution does not stop a stage (flat valleys
    take such steps on the way down); three in a row do."""
    stop = cv.solver.StallStop(1e-3, window=3)
    for f in (1.0, 0.9995, 0.8, 0.7995, 0.7994, 0.6):  # small steps between big ones
        stop.record(f)
    for f in (0.5999, 0.5998):
        stop.record(f)
    with pytest.raises(StopIteration):
        stop.record(0.5997)  # 0.6 -> 0.5997 over three iterations: less than 3e-3
    assert cv.solver.StallStop(1e-3).window == cv.solver.STALL_WINDOW == 3


def test_minimize_stage_stops_no_finer_than_the_backend_resolves():
    """A backend's ``f_resolution`` coarsens the stage's stop (the float32 GPU pass
    declares 1e-8): a coarse resolution stops sooner, and never below the fine stop's f."""
    from crayon_vtk.solve.backends.numpy_backend import NumpyBackend

    class Coarse(NumpyBackend):
        f_resolution = 1e-3

    backend, _ = moved_key_problem()
    coarse = Coarse()
    coarse.set_problem(backend.problem)
    evaluations = {}
    for b in (backend, coarse):
        obj = Objective(b, RigParameters([KEY], FRAME, [{"intensity", "position"}]))
        e0 = b.evaluations
        _, f = cv.solver.minimize_stage(obj, SolveOptions())
        evaluations[b is coarse] = (b.evaluations - e0, f)
    (fine_evals, fine_f), (coarse_evals, coarse_f) = evaluations[False], evaluations[True]
    assert coarse_evals < fine_evals
    assert fine_f <= coarse_f < fine_f + 0.05


@pytest.mark.parametrize(
    "field,value",
    [
        ("method", "magic"),
        ("visibility", "sometimes"),
        ("aim", "up"),
        ("max_new_lights", -1),
        ("n_bins", 5),
        ("n_other", 2.5),
        ("max_hits", 0),
        ("max_iter", True),
        ("min_gain", -1.0),
        ("min_gain", float("nan")),
        ("stage1_dofs", ("position", "colour")),
        ("threshold", -0.1),
        ("fd_step", "small"),
    ],
)
def test_solve_options_reject_bad_values(field, value):
    with pytest.raises(cv.errors.InvalidArgumentError, match=field):
        SolveOptions(**{field: value})


def test_solve_options_defaults_are_the_papers():
    o = SolveOptions()
    assert (o.threshold, o.max_new_lights, o.n_bins) == (0.2, 5, 400)
    assert o.aim == "hits" and o.method == "fast" and not hasattr(o, "hot_spot_k")


#: Sphere radius for merge_lights: 1 makes its distance the plain |p_i - p_j| + (1 - cos).
R_MERGE = 1.0


def test_merge_lights_pairs_the_closest_and_keeps_their_sum():
    a = cv.Spotlight(position=(1, 0, 0), focal_point=(0, 0, 0), intensity=0.3, cone_angle=20)
    b = cv.Spotlight(position=(1, 0.2, 0), focal_point=(0, 0, 0), intensity=0.1, cone_angle=35)
    far = cv.Spotlight(position=(-1, 0, 0), focal_point=(0, 0, 0), intensity=0.5, cone_angle=10)
    out = cv.solver.merge_lights([a, far, b], 2, radius=R_MERGE)
    assert len(out) == 2 and far in out
    m = out[-1]
    np.testing.assert_allclose(
        m.position, (0.75 * np.array(a.position) + 0.25 * np.array(b.position))
    )
    assert m.intensity == pytest.approx(0.4) and m.cone_angle == 35
    one = cv.solver.merge_lights([a, far, b], 1, radius=R_MERGE)
    assert len(one) == 1 and one[0].intensity == pytest.approx(0.9)
    strong = [a.replace(intensity=80.0), b.replace(intensity=80.0)]
    assert (
        cv.solver.merge_lights(strong, 1, radius=R_MERGE)[0].intensity == cv.spotlight.MAX_INTENSITY
    )
    assert cv.solver.merge_lights([a, b], 0, radius=R_MERGE) != [a, b] and cv.solver.merge_lights(
        [a], 3, radius=R_MERGE
    ) == [a]


# -- edge cases the mutation run found untested ---------------------------------------------------
def test_bin_counts_for_tiny_spheres():
    assert len(equal_area_bins(6)) == 6  # 2 bands x 3 slices, the least the solver allows
    assert len(equal_area_bins(2)) == 6
    assert len(equal_area_bins(400)) == 11 * 36


def test_attenuation_is_finite_for_directions_rounded_past_unit():
    d = np.array([[1.0, 0, 0], [-1.0000000000000002, 0, 0], [1.0000000000000002, 0, 0]])
    s = LightSphere(np.zeros(3), 1.0, d, np.ones(3))
    s.attenuate(0)
    np.testing.assert_allclose(s.scores, [0.0, 1 - np.exp(-((180 / 40) ** 2)), 0.0], atol=1e-12)


def test_initial_light_covers_the_half_share_vertices():
    center = np.array([1.0, -2.0, 0.5])
    dirs = equal_area_bins(100)
    pts = center + np.array([[0.1, 0, 0], [0, 0.1, 0], [-0.3, 0, 0.2]])
    contrib = np.zeros((3, len(dirs)))
    contrib[:, 7] = [1.0, 0.5, 0.2]  # exactly half counts as a main contributor
    s = LightSphere(center, 2.0, dirs, contrib.sum(axis=0), pts, contrib)
    light = s.initial_light(7, intensity=0.35, spots="hard")
    np.testing.assert_allclose(light.position, center + 2.0 * dirs[7])
    np.testing.assert_allclose(light.focal_point, pts[:2].mean(axis=0), atol=1e-12)
    assert light.intensity == 0.35
    to = pts[:2] - light.position
    spread = np.degrees(np.arccos(to @ light.direction / np.linalg.norm(to, axis=1))).max()
    assert light.cone_angle == pytest.approx(max(5.0, 1.3 * spread + 2.0))
    paper = s.initial_light(7, aim="center", spots="hard")
    np.testing.assert_allclose(paper.focal_point, center)
    # nobody scored the bin: aim at all the points; a single point gets the 5 degree floor
    contrib[:, 7] = 0.0
    nobody = LightSphere(center, 2.0, dirs, contrib.sum(axis=0), pts, contrib)
    np.testing.assert_allclose(
        nobody.initial_light(7, spots="hard").focal_point, pts.mean(axis=0), atol=1e-12
    )
    one = LightSphere(center, 2.0, dirs, np.ones(len(dirs)), pts[:1], np.ones((1, len(dirs))))
    assert one.initial_light(7, spots="hard").cone_angle == 5.0
    # hits spread wide around a near light: the cone stops at 60 degrees
    ring = center + 1.9 * np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
    wide = LightSphere(center, 2.0, dirs, np.ones(len(dirs)), ring, np.ones((4, len(dirs))))
    assert wide.initial_light(int(np.argmax(dirs[:, 2])), spots="hard").cone_angle == 60.0


def test_charts_are_orthonormal_and_a_light_at_the_centre_keeps_its_place():
    params = RigParameters(RIG, FRAME, ALL_DOFS)
    for light in params.lights:
        for chart in (light.pos_chart, light.dir_chart):
            np.testing.assert_allclose(chart @ chart.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(light.dir_chart[0], light.source.direction, atol=1e-12)
    centre = cv.Spotlight(position=SPHERE.center, focal_point=(1, 0, 0), cone_angle=40)
    p = RigParameters([centre], FRAME, ALL_DOFS[:1])
    assert [k for _, k, _ in p.slots] == ["direction", "direction", "intensity", "cone"]
    x = p.x0() + 0.1
    moved = p.spotlights(x)[0]
    np.testing.assert_allclose(moved.position, SPHERE.center, atol=1e-12)
    assert moved.direction @ centre.direction < 0.9999


def test_barrier_slope_is_zero_on_its_boundary_and_softness_reaches_the_backend():
    lights = [s.replace(intensity=0.5) for s in RIG]
    obj = Objective(small_problem(), RigParameters(lights, FRAME, [{"intensity"}] * 3))

    def data_only(z):
        return obj.value_and_grad(z, 0.0, 1e-3)[0] - 0.2 * obj.barrier(z)

    x = np.array([0.0, 1.0, 0.5])
    _, g = obj.value_and_grad(x, 0.0, 1e-3)
    fd = finite_diff(data_only, np.array([1e-6 * 2, 1.0 - 2e-6, 0.5]), 1e-6)
    np.testing.assert_allclose(g[:2], fd[:2], rtol=1e-3, atol=1e-6)  # the data terms' only
    narrow = [RIG[0].replace(cone_angle=10.0)]  # its edge crosses the sphere
    cone = Objective(small_problem(), RigParameters(narrow, FRAME, ALL_DOFS[:1]))
    x = cone.params.x0()
    assert cone(x, 0.05) != cone(x)
    assert cone(x, 0.05) == pytest.approx(cone.value_and_grad(x, 0.05, 0.0)[0], rel=1e-12)
    np.testing.assert_allclose(
        cone.terms(x, 0.05)[:2], cone.backend.data_terms(cone.params.arrays(x)[0], 0.05)
    )
