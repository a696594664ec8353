"""Hard cases stay numerically stable; bad input gets a named error and loses nothing.

Property-based parts use hypothesis. Profiles (select with CRAYON_HYPOTHESIS_PROFILE):
``ci`` (default) generates 60 cases for each of the two cheap properties (shading of any
light, hostile light files) and 12 for the whole-pipeline solve property: 132 generated
cases, besides the named ones. ``thorough`` generates 1000 and 100.
"""

import json
import os

import numpy as np
import pytest
import pyvista as pv
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crayon_vtk as cv
from crayon_vtk.exchange.light_file import lights_to_json
from crayon_vtk.model.shading import Effects, LightArrays, shade
from crayon_vtk.solve.solver import PRUNE_TOLERANCE

settings.register_profile(
    "ci",
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.register_profile(
    "thorough",
    max_examples=1000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile(os.environ.get("CRAYON_HYPOTHESIS_PROFILE", "ci"))
SOLVE_EXAMPLES = 100 if os.environ.get("CRAYON_HYPOTHESIS_PROFILE") == "thorough" else 12

SPHERE = cv.PreparedMesh(pv.Sphere(theta_resolution=24, phi_resolution=24))


def state(d):
    """Everything a failed solve must leave untouched, as comparable values."""
    return (
        lights_to_json(d.lights),
        [(s.pen, s.ids.tolist(), s.strength.tolist()) for s in d.pending_strokes],
        d.can_undo,
        d.can_redo,
        [d.dofs(i) for i in range(len(d.lights))],
    )


def assert_finite_rig(lights, objective=0.0):
    """Every light's numbers finite and in range, and the solve's objective finite."""
    assert np.isfinite(objective), objective
    for s in lights:
        values = np.r_[s.position, s.focal_point, s.intensity, s.cone_angle, s.exponent]
        assert np.all(np.isfinite(values))
        assert abs(s.intensity) <= cv.spotlight.MAX_INTENSITY
        assert 0 < s.cone_angle <= 180


def assert_never_increases(history, tol=PRUNE_TOLERANCE):
    """f after each accepted stage is at most the one before, within pruning's allowance
    (``staged_solve`` keeps a pruned rig when f rises by at most ``PRUNE_TOLERANCE``)."""
    rises = np.diff(np.asarray(history, float))
    assert np.all(rises <= tol), history


# -- lights and parameters --------------------------------------------------------------------
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
unit_ish = st.tuples(finite, finite, finite).filter(lambda v: np.linalg.norm(v) > 1e-3)


@given(
    pos=unit_ish,
    aim=unit_ish,
    cone=st.floats(1e-3, 180.0),
    inten=st.floats(0.0, 100.0),
    exponent=st.floats(0.0, 128.0),
    spec=st.floats(0.0, 1.0),
    softness=st.sampled_from([0.0, 0.03]),
)
def test_shading_and_gradients_finite_for_any_light(
    pos, aim, cone, inten, exponent, spec, softness
):
    s = cv.Spotlight(
        position=pos,
        focal_point=np.add(pos, aim),
        cone_angle=cone,
        intensity=inten,
        exponent=exponent,
    )
    d = cv.LightDesigner(SPHERE, lights=[s], material=cv.Material(specular=spec))
    c = d.intensities()
    assert np.all(np.isfinite(c)) and np.all(c >= 0)
    arrays = LightArrays.from_spotlights([s], d.frame)
    _, grad = shade(
        d.frame.to_local(SPHERE.points),
        SPHERE.normals,
        arrays,
        d.material,
        eye=d.frame.to_local(d.eye),
        effects=Effects.full(),
        softness=softness,
        weights=np.ones(SPHERE.n_points),
    )
    for g in (grad.position, grad.direction, grad.intensity, grad.cone):
        assert np.all(np.isfinite(g))


@pytest.mark.parametrize("cone", [1e-6, 0.01, 89.99, 90.0, 90.01, 179.9])
def test_cone_edge_angles(cone):
    s = cv.Spotlight(position=(0, 0, 3), focal_point=(0, 0, 0), cone_angle=cone)
    c = cv.LightDesigner(SPHERE, lights=[s]).intensities()
    assert np.all(np.isfinite(c))


def test_light_on_a_vertex_and_inside_the_model():
    on_vertex = cv.Spotlight(position=SPHERE.points[0], focal_point=(0, 0, 0), cone_angle=60)
    inside = cv.Spotlight(position=(0.01, 0, 0), focal_point=(1, 0, 0), cone_angle=45)
    d = cv.LightDesigner(SPHERE, lights=[on_vertex, inside])
    assert np.all(np.isfinite(d.intensities()))
    d.paint(np.arange(40), "bright")
    res = d.solve()
    assert_finite_rig(d.lights, res.objective)


def bright_patch(d, frac=0.3):
    pm = d.prepared
    c = d.intensities()
    facing = pm.normals @ (d.eye - pm.center) > 0
    v = int(np.argmin(np.where(facing, c, np.inf)))
    return np.flatnonzero(np.linalg.norm(pm.points - pm.points[v], axis=1) < frac * pm.diagonal)


@pytest.mark.parametrize("pole", [(0, 0, 1), (0, 0, -1)])
@pytest.mark.parametrize("method", ["fast", "paper"])
def test_lights_at_the_poles_still_move(pole, method):
    center, r = SPHERE.center, SPHERE.sphere_radius
    pos = center + r * np.array(pole, float)
    d = cv.LightDesigner(
        SPHERE,
        lights=[cv.Spotlight(position=pos, focal_point=center, cone_angle=40, intensity=0.8)],
    )
    d.paint(bright_patch(d), "bright")
    start = d.lights[0]
    res = d.solve(method=method, max_new_lights=0)
    assert_finite_rig(d.lights)
    assert res.accepted and d.lights[0].position != start.position  # the azimuth is not stuck


def test_direction_pointing_away_and_five_lights_at_one_spot():
    away = cv.Spotlight(position=(0, 0, 3), focal_point=(0, 0, 6), cone_angle=20)
    stack = [
        cv.Spotlight(position=(2, 1, 1), focal_point=(0, 0, 0), cone_angle=30, intensity=0.2)
    ] * 5
    d = cv.LightDesigner(SPHERE, lights=[away] + stack)
    d.paint(bright_patch(d), "bright")
    res = d.solve()
    assert_finite_rig(d.lights, res.objective)
    d.lights = stack
    d.paint(bright_patch(d), "bright")
    d.solve(max_lights=2)
    assert len(d.lights) <= 2 and all(np.all(np.isfinite(s.position)) for s in d.lights)


@pytest.mark.parametrize("intensity", [0.0, 1.0, 1.5, 50.0])
@pytest.mark.parametrize("method", ["fast", "paper"])
def test_intensities_at_and_beyond_the_barrier(intensity, method):
    s = cv.Spotlight(
        position=(1.5, 1.5, 1.5), focal_point=(0, 0, 0), cone_angle=40, intensity=intensity
    )
    d = cv.LightDesigner(SPHERE, lights=[s])
    d.paint(bright_patch(d), "bright")
    res = d.solve(method=method)
    assert_finite_rig(d.lights, res.objective)
    assert_never_increases(res.history)
    # the barrier (paper 4.2) brings every intensity back into [0, 1]: exactly for "fast"
    # (bounds), within 0.02 for "paper", whose barrier is a penalty (measured: 1.0115 from 50)
    top = 1.0 if method == "fast" else 1.02
    assert res.accepted and all(abs(s.intensity) <= top for s in d.lights), d.lights


# -- geometry ---------------------------------------------------------------------------------
def single_triangle():
    return pv.PolyData(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), faces=[3, 0, 1, 2])


def messy_mesh():
    """Duplicates, a zero-area face, a sliver, a non-manifold fin, an isolated point,
    a quad and a strip, two components and a flipped face."""
    sphere = pv.Sphere(theta_resolution=12, phi_resolution=12).triangulate()
    pts = np.vstack([sphere.points, sphere.points[:5], [[5, 5, 5]], [[0, 0, 0.5], [0, 0.001, 0.5]]])
    faces = sphere.regular_faces.copy()
    faces[::5] = faces[::5, ::-1]
    n = len(sphere.points)
    extra = np.array(
        [
            [0, 1, n],
            [n + 1, n + 2, n + 3],
            [faces[0, 0], faces[0, 1], n + 6],
            [n + 6, n + 7, faces[0, 0]],
        ]
    )
    tri = pv.PolyData.from_regular_faces(pts, np.vstack([faces, extra]))
    quad = pv.Plane(center=(3, 0, 0), i_resolution=2, j_resolution=2)
    strip = pv.PolyData(
        np.array([[3, 3, 0], [4, 3, 0], [3, 4, 0], [4, 4, 0]], float), strips=[4, 0, 1, 2, 3]
    )
    return tri.merge(quad).merge(strip)


@pytest.mark.parametrize("make", [single_triangle, messy_mesh], ids=["single-triangle", "messy"])
def test_hard_geometry_prepares_and_solves(make):
    d = cv.LightDesigner(make())
    pm = d.prepared
    assert np.all(np.isfinite(pm.normals)) and np.allclose(np.linalg.norm(pm.normals, axis=1), 1)
    assert np.all((pm.k >= 0.1) & (pm.k <= 1))
    d.paint(np.arange(min(3, pm.n_points)), "bright")
    res = d.solve()
    assert_finite_rig(d.lights, res.objective)


@pytest.mark.parametrize("scale,offset", [(1e-6, 0.0), (1e6, 0.0), (1.0, 1e6), (1e-6, 1e6 * 1e-6)])
def test_solve_is_scale_and_offset_invariant(scale, offset):
    base = pv.Sphere(theta_resolution=24, phi_resolution=24)
    base.points = base.points.astype(np.float64)
    ids = np.arange(0, 80)
    ref = cv.LightDesigner(base, seed=3)
    ref.paint(ids, "bright")
    ref.solve()
    moved = base.copy()
    moved.points = base.points * scale + offset
    d = cv.LightDesigner(moved, seed=3)
    d.paint(ids, "bright")
    d.solve()
    assert len(d.lights) == len(ref.lights)
    for a, b in zip(ref.lights, d.lights):
        np.testing.assert_allclose((np.asarray(b.position) - offset) / scale, a.position, atol=1e-4)
        assert abs(a.intensity - b.intensity) < 1e-4 and abs(a.cone_angle - b.cone_angle) < 1e-3
    np.testing.assert_allclose(d.intensities(), ref.intensities(), atol=1e-4)


# -- strokes ----------------------------------------------------------------------------------
@pytest.fixture
def view():
    d = cv.LightDesigner(SPHERE)
    p = pv.Plotter(off_screen=True, window_size=(300, 300))
    d.add_to(p)
    p.camera_position = "xy"
    p.reset_camera()
    yield d, p
    p.close()


@pytest.mark.gl
@pytest.mark.parametrize(
    "xy,message",
    [
        (np.zeros((0, 2)), "shape"),
        (np.array([[np.nan, 10.0]]), "NaN"),
        (np.array([[1.0, 2.0, 3.0]]), "shape"),
        (np.array([[-50.0, -50.0], [-40.0, -60.0]]), "misses the model"),
        ("not pixels", "pixel"),
    ],
)
def test_bad_strokes_raise_named_errors(view, xy, message):
    d, p = view
    before = state(d)
    with pytest.raises(cv.InvalidStrokeError, match=message):
        d.stroke(xy, camera=p.camera, window_size=(300, 300))
    assert state(d) == before


@pytest.mark.gl
def test_one_pixel_stroke_and_stroke_over_everything(view):
    d, p = view
    ids = d.stroke([[150, 150]], camera=p.camera, window_size=(300, 300), radius_px=1)
    assert 1 <= len(ids) <= 6
    d.clear_strokes()
    zigzag = np.array([[x, y] for y in range(0, 300, 20) for x in (0, 300)], float)
    ids = d.stroke(zigzag, camera=p.camera, window_size=(300, 300), radius_px=15)
    facing = SPHERE.normals @ (np.asarray(p.camera.position) - SPHERE.center) > 0.2
    assert np.mean(np.isin(np.flatnonzero(facing), ids)) > 0.8  # the visible side (rims are grazed)
    res = d.solve()
    assert_finite_rig(d.lights, res.objective)


def test_retraced_100_times_is_stable():
    d = cv.LightDesigner(SPHERE)
    ids = bright_patch(d, 0.2)
    for _ in range(100):
        d.paint(ids, "bright")
    res = d.solve()
    assert_finite_rig(d.lights, res.objective)
    assert max(s.strength.max() for s in d._history[-1].input) <= cv.strokes.MAX_STRENGTH


def test_bright_and_dark_on_adjacent_vertices_is_reported():
    d = cv.LightDesigner(SPHERE)
    e = SPHERE.edges[:30]
    d.paint(e[:, 0], "bright")
    d.paint(np.setdiff1d(e[:, 1], e[:, 0]), "dark")
    res = d.solve()
    assert any("conflicting" in w or "both" in w for w in res.warnings)
    assert_finite_rig(d.lights)


def test_all_conflict_input_fails_cleanly():
    d = cv.LightDesigner(SPHERE)
    d.paint([1, 2, 3], "bright")
    d.paint([1, 2, 3], "dark")
    before = state(d)
    with pytest.raises(cv.SolveError, match="both bright and dark"):
        d.solve()
    assert state(d) == before


@pytest.mark.gl
def test_stroke_through_a_hole_onto_back_faces():
    cup = pv.Sphere(theta_resolution=30, phi_resolution=30).clip(
        "z", value=0.3, invert=True
    )  # open top
    d = cv.LightDesigner(cup)
    p = pv.Plotter(off_screen=True, window_size=(300, 300))
    d.add_to(p)
    p.camera_position = [(0, 0, 3), (0, 0, 0), (0, 1, 0)]  # looking down through the opening
    p.reset_camera_clipping_range()
    try:
        with pytest.raises(cv.InvalidStrokeError, match="back faces"):
            d.stroke([[145, 150], [155, 150]], camera=p.camera, window_size=(300, 300), radius_px=3)
    finally:
        p.close()


# -- API and files ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "call,message",
    [
        (lambda d: d.paint("abc"), "integers"),
        (lambda d: d.paint([[1, 2], [3, 4]]), "1-D"),
        (lambda d: d.paint([10**9]), "lie in"),
        (lambda d: d.paint([-1]), "lie in"),
        (lambda d: d.paint([1.5]), "integers"),
        (lambda d: d.paint([1], pen="green"), "pen"),
        (lambda d: d.paint([1], strength=float("nan")), "strength"),
        (lambda d: d.paint([1], strength=-2), "strength"),
        (lambda d: d.stroke([[1, 1]], camera="cam", window_size=(10, 10)), "camera"),
        (lambda d: d.stroke([[1, 1]], camera=pv.Camera(), window_size=(0, 10)), "window_size"),
        (lambda d: d.stroke([[1, 1]], camera=pv.Camera(), window_size="big"), "window_size"),
        (
            lambda d: d.stroke([[1, 1]], camera=pv.Camera(), window_size=(10, 10), radius_px=-1),
            "radius_px",
        ),
        (lambda d: d.intensities(camera=42), "camera"),
        (lambda d: d.intensities(lights=[42]), "Spotlight"),
        (lambda d: d.set_dofs(7, cone=False), "light index"),
        (lambda d: d.set_dofs(0, cone="no"), "True or False"),
        (lambda d: d.solve(), "nothing to solve"),
        (lambda d: (d.paint([1]), d.solve(method="magic")), "method"),
        (lambda d: (d.paint([1]), d.solve(wobble=3)), "unknown solve option"),
        (lambda d: (d.paint([1]), d.solve(n_bins=-4)), "n_bins"),
        (lambda d: (d.paint([1]), d.solve(threshold=float("inf"))), "threshold"),
        (lambda d: d.repeat_last(), "no earlier input"),
    ],
)
def test_bad_api_calls_raise_named_crayon_errors(call, message):
    d = cv.LightDesigner(SPHERE)
    with pytest.raises(cv.CrayonError, match=message):
        call(d)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        (dict(backend="cuda"), "backend"),
        (dict(seed=1.5), "seed"),
        (dict(material={"shininess": 3}), "unknown material"),
        (dict(material=cv.Material.__new__(cv.Material) if False else {"ambient": -1}), "ambient"),
        (dict(material="shiny"), "material"),
        (dict(lights=42), "lights"),
        (dict(lights=["spot"]), "Spotlight"),
    ],
)
def test_bad_constructor_arguments(kwargs, message):
    with pytest.raises(cv.CrayonError, match=message):
        cv.LightDesigner(SPHERE, **kwargs)


@given(
    st.one_of(
        st.binary(max_size=300),
        st.text(max_size=300),
        st.recursive(
            st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
            lambda kids: (
                st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4)
            ),
            max_leaves=20,
        ).map(json.dumps),
    )
)
def test_hostile_light_files_raise_only_light_file_error(tmp_path_factory, payload):
    path = tmp_path_factory.mktemp("files") / "rig.json"
    path.write_bytes(
        payload if isinstance(payload, bytes) else payload.encode("utf-8", "surrogatepass")
    )
    with pytest.raises(cv.LightFileError):
        cv.load_lights(path)


# -- the whole pipeline under random input ------------------------------------------------------
@settings(max_examples=SOLVE_EXAMPLES)
@given(
    seed=st.integers(0, 2**16),
    n_strokes=st.integers(1, 3),
    method=st.sampled_from(["fast", "paper"]),
    spec=st.sampled_from([0.0, 0.3]),
)
def test_random_inputs_solve_stably_and_deterministically(seed, n_strokes, method, spec):
    rng = np.random.default_rng(seed)
    results = []
    for _ in range(2):
        d = cv.LightDesigner(SPHERE, seed=seed, material=cv.Material(specular=spec))
        r = np.random.default_rng(seed)
        for _ in range(n_strokes):
            center = r.integers(SPHERE.n_points)
            ids = np.flatnonzero(
                np.linalg.norm(SPHERE.points - SPHERE.points[center], axis=1) < r.uniform(0.05, 0.4)
            )
            d.paint(ids, r.choice(["bright", "dark"]), strength=float(r.uniform(0.5, 3)))
        before = state(d)
        try:
            res = d.solve(method=method, max_new_lights=2)
        except cv.SolveError:
            assert state(d) == before  # e.g. every painted vertex in conflict
            results.append(None)
            continue
        assert np.isfinite(res.objective) and all(np.isfinite(res.history))
        assert_never_increases(res.history)
        assert_finite_rig(d.lights)
        if not res.accepted:
            assert state(d) == before
        results.append(lights_to_json(d.lights))
    assert results[0] == results[1]
    del rng


@pytest.mark.slow
def test_a_million_triangles_stays_bounded(real_mesh):
    """1.2M triangles: everything finite, traced numpy/Python memory under 1.5 GB (measured
    about 540 MB; benchmarks/results/memory.md has the peaks)."""
    import tracemalloc

    mesh = real_mesh("mount_st_helens_dem.ply").subdivide(1, "linear")
    assert mesh.n_cells > 1_000_000
    tracemalloc.start()
    try:
        d = cv.LightDesigner(mesh)
        d.paint(bright_patch(d, 0.05), "bright")
        res = d.solve()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert res.accepted and np.isfinite(res.objective)
    assert_finite_rig(d.lights)
    assert peak < 1.5 * 2**30, f"peak {peak / 2**20:.0f} MB"


def test_new_spotlights_are_modelled_with_their_cone_in_an_omni_scene():
    omni = cv.Spotlight(position=(2, 2, 2), focal_point=(0, 0, 0), cone_angle=180, intensity=0.6)
    d = cv.LightDesigner(SPHERE, lights=[omni])
    assert not d.effects().cone
    d.paint(bright_patch(d, 0.2), "bright")
    res = d.solve(max_new_lights=1)
    assert res.effects.cone  # the solve's objective models the cone a new light has


def test_a_missing_gl_context_fails_under_ci(monkeypatch):
    from crayon_vtk.errors import BackendUnavailableError

    from .conftest import skip_without_gl

    exc = BackendUnavailableError("no OpenGL context could be created (vtkEGLRenderWindow)")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true requires an OpenGL context"):
        skip_without_gl(exc)
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception, match="no GL context"):
        skip_without_gl(exc)
