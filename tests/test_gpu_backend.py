"""The GPU objective pass (crayon_vtk.solve.backends.gpu) agrees with the numpy reference.

Agreement is checked on real meshes with random rigs, for every combination of the
specular, cone and attenuation terms and for the hard (softness 0) and smoothed spot edge,
on EGL in this process and on OSMesa in a child process (OSMesa has to be chosen before VTK
creates its first window). Float32 cannot decide a hard cut-off within its rounding, so
vertices within 1e-5 (in cosine) of a cone edge, or 1e-6 of the lit/unlit edge when the
specular term jumps there, are given weight 0 and left out of the per-vertex comparison.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import logging
import os
import subprocess
import sys

import numpy as np
import pytest

import crayon_vtk.solve.backends as backends
from crayon_vtk import Material, PreparedMesh
from crayon_vtk.errors import BackendUnavailableError, InvalidArgumentError
from crayon_vtk.model.shading import Effects, Frame, LightArrays
from crayon_vtk.solve.backends import NumpyBackend, make_backend
from crayon_vtk.solve.backends.base import Problem

REL_TERMS = 1e-5  # data terms, relative
#: gradient, per field, relative to its largest |component|: measured <= 9e-6 (pelvis, every
#: combination, 1-20 lights; the smoothstep's (cd - cos) / softness costs most digits)
REL_GRAD = 5e-5
ABS_INTENSITY = 1e-5  # per-vertex intensities, absolute
CONE_MARGIN = 1e-5  # |L.a - cos(cone)| below this: the hard cut is float32-undecidable
LIT_MARGIN = 1e-6  # |att N.(-L)| below this with specular: sf jumps from 0 to att * pw
MESHES = ["pelvis_left_vhf.ply", "stanford_bunny.ply"]
_PREPARED: dict = {}


# -- helpers (also used by the OSMesa child) ----------------------------------------------
def local_geometry(mesh):
    """Points (n, 3) and normals (n, 3) in the designer's normalised frame."""
    pm = PreparedMesh(mesh)
    frame = Frame(pm.center.copy(), pm.diagonal)
    return frame.to_local(pm.points), pm.normals


def random_rig(rng, m: int, cone: bool, attenuation: bool) -> LightArrays:
    """``m`` lights on a unit-distance shell aimed near the centre (frame units)."""
    pos = rng.normal(size=(m, 3))
    pos /= np.linalg.norm(pos, axis=1, keepdims=True)
    pos *= rng.uniform(0.8, 1.3, size=(m, 1))
    aim = 0.15 * rng.normal(size=(m, 3)) - pos
    aim /= np.linalg.norm(aim, axis=1, keepdims=True)
    att = np.tile([1.0, 0.0, 0.0], (m, 1))
    if attenuation:
        att = np.c_[rng.uniform(0.5, 1.0, m), rng.uniform(0.0, 0.5, m), rng.uniform(0.0, 0.5, m)]
    cone_deg = rng.uniform(12.0, 40.0, m) if cone else np.full(m, 180.0)
    exponent = rng.uniform(0.0, 3.0, m)
    exponent[0] = 0.0  # VTK's default and numpy's where(e == 0) branch
    return LightArrays(
        pos, aim, rng.uniform(0.2, 0.7, m), np.radians(cone_deg), exponent, att, cone_deg <= 90.0
    )


def make_problem(points, normals, rng, specular: bool, cone: bool, attenuation: bool) -> Problem:
    n = len(points)
    groups = (rng.uniform(size=n) < 0.2).astype(int) ^ 1  # ~20% hit vertices (group 0)
    n_hit = max(int(np.sum(groups == 0)), 1)
    weights = np.where(groups == 0, 0.7 / n_hit, 0.1 / max(n - n_hit, 1))
    material = Material(
        ambient=0.1, diffuse=0.7, specular=0.3 if specular else 0.0, specular_power=15.0
    )
    targets = rng.uniform(0.0, 1.0, n)
    targets[rng.uniform(size=n) < 0.15] = 1.0  # saturated: c is clamped at 1 against these
    return Problem(
        points,
        normals,
        targets,
        weights,
        groups,
        material,
        np.array([0.9, 0.8, 1.1]),
        Effects(specular=specular, cone=cone, attenuation=attenuation),
    )


def undecidable(problem: Problem, lights: LightArrays, softness: float) -> np.ndarray:
    """(n,) bool: vertices at a float32-undecidable discontinuity of the model."""
    D = problem.points[:, None, :] - lights.position[None, :, :]
    L = D / np.linalg.norm(D, axis=2, keepdims=True)
    near = np.zeros(problem.n, bool)
    if problem.effects.cone and softness == 0.0:
        cd = np.einsum("nmk,mk->nm", L, lights.direction)
        near |= np.any((np.abs(cd - np.cos(lights.cone)) < CONE_MARGIN) & lights.is_spot, axis=1)
    if problem.effects.specular:
        near |= np.any(np.abs(np.einsum("nk,nmk->nm", problem.normals, L)) < LIT_MARGIN, axis=1)
    return near


def compare(
    gpu,
    points,
    normals,
    seed: int,
    specular: bool,
    cone: bool,
    attenuation: bool,
    softness: float,
    m: int = 6,
) -> dict:
    """Evaluate one random rig on both backends; return the worst errors (asserting here)."""
    rng = np.random.default_rng(seed)
    problem = make_problem(points, normals, rng, specular, cone, attenuation)
    lights = random_rig(rng, m, cone, attenuation)
    near = undecidable(problem, lights, softness)
    problem.weights[near] = 0.0
    assert near.mean() < 0.01, "the rig sits on too many discontinuities to be a fair check"
    ref = NumpyBackend()
    ref.set_problem(problem)
    gpu.set_problem(problem)
    want, got = ref.data_terms(lights, softness), gpu.data_terms(lights, softness)
    assert np.all(want > 0)
    np.testing.assert_allclose(got, want, rtol=REL_TERMS, atol=0)
    ci, cn = gpu.intensities(lights, softness), ref.intensities(lights, softness)
    assert ci.shape == (problem.n,)
    err = np.abs(ci - cn)[~near]
    assert err.max() < ABS_INTENSITY, err.max()
    assert 0.05 < np.mean(cn > problem.material.ambient + 1e-3), (
        "the rig should light part of the mesh"
    )
    return {
        "terms_rel": float(np.max(np.abs(got / want - 1))),
        "intensity_abs": float(err.max()),
        "excluded": int(near.sum()),
    }


def gl_error_probe(window):
    """A function returning the pending GL errors of ``window``'s context (list of codes)."""
    lib = "libOSMesa.so.8" if window.IsA("vtkOSOpenGLRenderWindow") else "libOpenGL.so.0"
    get_error = ctypes.CDLL(lib).glGetError

    def errors():
        window.MakeCurrent()
        out = []
        while len(out) < 16 and (code := get_error()) != 0:
            out.append(code)
        return out

    return errors


def assert_probe_sees_errors(errors, window) -> None:
    """The probe itself must be able to fail: provoke GL_INVALID_ENUM and expect it."""
    errors()
    window.GetState().vtkglEnable(0x1234)
    assert errors() == [0x0500]


COMBOS = [
    (s, c, a, soft)
    for s in (False, True)
    for c in (False, True)
    for a in (False, True)
    for soft in ((0.0, 0.05) if c else (0.0,))
]


# -- fixtures ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def gpu():
    from crayon_vtk.solve.backends.gpu import GpuBackend

    try:
        backend = GpuBackend()
    except BackendUnavailableError as exc:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"no GL context: {exc}; CI=true requires one")
        pytest.skip(f"no GL context: {exc}")
    yield backend
    backend.close()


@pytest.fixture
def geometry(real_mesh):
    def get(name):
        if name not in _PREPARED:
            _PREPARED[name] = local_geometry(real_mesh(name))
        return _PREPARED[name]

    return get


# -- agreement ------------------------------------------------------------------------------
@pytest.mark.gl
@pytest.mark.parametrize("specular,cone,attenuation,softness", COMBOS)
@pytest.mark.parametrize("name", MESHES)
def test_agrees_with_numpy_on_real_meshes(
    gpu, geometry, name, specular, cone, attenuation, softness
):
    points, normals = geometry(name)
    seed = 100 * MESHES.index(name) + COMBOS.index((specular, cone, attenuation, softness))
    compare(gpu, points, normals, seed, specular, cone, attenuation, softness)


def compare_gradients(gpu, points, normals, seed, combo, m, abs_eps) -> float:
    """Value and gradient of both backends for one random rig; the worst relative error."""
    specular, cone, attenuation, softness = combo
    rng = np.random.default_rng(seed)
    problem = make_problem(points, normals, rng, specular, cone, attenuation)
    lights = random_rig(rng, m, cone, attenuation)
    problem.weights[undecidable(problem, lights, softness)] = 0.0
    ref = NumpyBackend()
    ref.set_problem(problem)
    gpu.set_problem(problem)
    want, want_grad = ref.data_terms_and_grad(lights, softness, abs_eps)
    got, got_grad = gpu.data_terms_and_grad(lights, softness, abs_eps)
    np.testing.assert_allclose(got, want, rtol=REL_TERMS, atol=0)
    worst = 0.0
    for field in ("position", "direction", "intensity", "cone"):
        a, b = getattr(want_grad, field), getattr(got_grad, field)
        assert a.shape == b.shape == ((m, 3) if field in ("position", "direction") else (m,))
        if field == "cone" and not (cone and softness > 0):
            assert np.all(b == 0.0)  # a hard cut has no cone derivative
            continue
        scale = np.abs(a).max()
        if scale == 0.0:  # e.g. no vertex inside a single light's soft cone edge
            assert np.all(b == 0.0)
            continue
        worst = max(worst, float(np.abs(a - b).max() / scale))
    assert worst < REL_GRAD, worst
    return worst


@pytest.mark.gl
@pytest.mark.parametrize("combo", COMBOS)
@pytest.mark.parametrize("m,abs_eps", [(1, 1e-3), (4, 0.0), (7, 1e-3)])
def test_gradient_agrees_with_numpy(gpu, geometry, combo, m, abs_eps):
    """Several gradient passes (3 lights each) and the exact |r| (abs_eps 0) included."""
    points, normals = geometry("pelvis_left_vhf.ply")
    compare_gradients(gpu, points, normals, 7 * COMBOS.index(combo) + m, combo, m, abs_eps)


@pytest.mark.gl
def test_gradient_with_more_lights_than_one_shading_pass(gpu, geometry):
    from crayon_vtk.solve.backends.gpu import MAX_LIGHTS

    points, normals = geometry("stanford_bunny.ply")
    compare_gradients(gpu, points, normals, 3, (True, True, True, 0.05), MAX_LIGHTS + 4, 1e-3)


@pytest.mark.gl
def test_gradient_matches_finite_differences_of_the_gpu_value(gpu, geometry):
    """The pass's gradient is the derivative of the pass's own value (not only numpy's)."""
    points, normals = geometry("pelvis_left_vhf.ply")
    rng = np.random.default_rng(21)
    problem = make_problem(points, normals, rng, True, True, True)
    lights = random_rig(rng, 2, True, True)
    gpu.set_problem(problem)
    _, grad = gpu.data_terms_and_grad(lights, 0.05, 1e-3)
    h = 1e-3
    for j, k in ((0, 0), (1, 2)):
        shifted = [dataclasses.replace(lights, position=lights.position.copy()) for _ in "+-"]
        shifted[0].position[j, k] += h
        shifted[1].position[j, k] -= h
        up, down = (gpu.data_terms_and_grad(x, 0.05, 1e-3)[0].sum() for x in shifted)
        assert (up - down) / (2 * h) == pytest.approx(grad.position[j, k], rel=2e-2, abs=1e-6)


def soft_spot_rig(rng, cones_deg) -> LightArrays:
    """The solver's soft spots (exponent tied to the cone, up to 128) on a 1.2 shell."""
    from crayon_vtk.model.spotlight import soft_exponent

    m = len(cones_deg)
    pos = rng.normal(size=(m, 3))
    pos *= 1.2 / np.linalg.norm(pos, axis=1, keepdims=True)
    aim = 0.05 * rng.normal(size=(m, 3)) - pos
    aim /= np.linalg.norm(aim, axis=1, keepdims=True)
    exponent = np.array([soft_exponent(c) for c in cones_deg])
    return LightArrays(
        pos,
        aim,
        np.linspace(0.6, 0.4, m),
        np.radians(cones_deg),
        exponent,
        np.tile([1.0, 0.0, 0.0], (m, 1)),
        np.ones(m, bool),
    )


@pytest.mark.gl
def test_high_exponents_keep_float32_digits(gpu, geometry):
    """Spot exponents near 128 and a specular power of 100 amplify the error of ln(cos) just
    below 1; the pass takes it from the cross product and a series (cos_power.glsl).

    With ``pow(cd, e)`` this rig measured 7.4e-6 per vertex, 2.4e-8 of noise on a 9e-9
    change of f and 4.2e-6 on the position gradient (llvmpipe); now 2.3e-7, 1.6e-9, 3.9e-7.
    The solver's stopping test (tol 1e-9) needs f to resolve such changes.
    """
    points, normals = geometry("pelvis_left_vhf.ply")
    rng = np.random.default_rng(3)
    problem = make_problem(points, normals, rng, True, True, False)
    problem.material = Material(ambient=0.1, diffuse=0.7, specular=0.3, specular_power=100.0)
    lights = soft_spot_rig(rng, [16.75, 25.0, 40.0])
    assert lights.exponent[0] > 127.0
    ref = NumpyBackend()
    ref.set_problem(problem)
    gpu.set_problem(problem)
    near = undecidable(problem, lights, 0.0)
    cn = ref.intensities(lights)
    assert np.mean(cn > problem.material.ambient + 1e-3) > 0.5
    assert np.abs(gpu.intensities(lights) - cn)[~near].max() < 1e-6
    # f along a 2e-6 move of the narrowest light: the pass follows numpy's change
    step = rng.normal(size=3)
    step *= 1e-7 / np.linalg.norm(step)
    changes = []
    for backend in (gpu, ref):
        f = [
            backend.data_terms_and_grad(
                dataclasses.replace(
                    lights, position=lights.position + np.outer([1.0, 0.0, 0.0], k * step)
                ),
                0.03,
                1e-3,
            )[0].sum()
            for k in range(21)
        ]
        changes.append(np.subtract(f, f[0]))
    assert abs(changes[1][-1]) > 5e-9  # the move changes f by more than the noise allowed
    assert np.abs(changes[0] - changes[1]).max() < 6e-9
    want = ref.data_terms_and_grad(lights, 0.03, 1e-3)[1]
    got = gpu.data_terms_and_grad(lights, 0.03, 1e-3)[1]
    for field in ("position", "direction", "intensity", "cone"):
        a, b = getattr(want, field), getattr(got, field)
        assert np.abs(a - b).max() < 1.5e-6 * np.abs(a).max(), field


@pytest.mark.gl
def test_agrees_on_osmesa_in_a_child_process(real_mesh, tmp_path):
    path = tmp_path / "pelvis.vtp"
    real_mesh("pelvis_left_vhf.ply").save(path)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path_ = os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))
    # the checkout's crayon_vtk, not an installed copy (the script's folder is tests/)
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkOSOpenGLRenderWindow", PYTHONPATH=path_)
    proc = subprocess.run(
        [sys.executable, __file__, "--child", str(path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["window"] == "vtkOSOpenGLRenderWindow"
    assert report["gl_errors"] == []
    assert len(report["cases"]) == len(COMBOS)
    assert max(c["terms_rel"] for c in report["cases"]) < REL_TERMS
    assert report["grad_rel"] < REL_GRAD


def _child_main(mesh_file: str) -> None:
    """OSMesa child: assert agreement for every combination, print a JSON report."""
    import pyvista as pv

    from crayon_vtk.solve.backends.gpu import GpuBackend

    points, normals = local_geometry(pv.read(mesh_file))
    gpu = GpuBackend()
    errors = gl_error_probe(gpu.window)
    assert_probe_sees_errors(errors, gpu.window)
    cases = [compare(gpu, points, normals, k, *combo) for k, combo in enumerate(COMBOS)]
    grads = [compare_gradients(gpu, points, normals, k, c, 4, 1e-3) for k, c in enumerate(COMBOS)]
    report = {
        "window": gpu.window.GetClassName(),
        "gl_errors": errors(),
        "cases": cases,
        "grad_rel": max(grads),
    }
    gpu.close()
    print(json.dumps(report))


@pytest.mark.gl
@pytest.mark.parametrize("m", [17, 33])
def test_more_lights_than_one_pass_holds(gpu, geometry, m):
    from crayon_vtk.solve.backends.gpu import MAX_LIGHTS

    assert m > MAX_LIGHTS  # 17: two passes, 33: three (ping-pong accumulation)
    points, normals = geometry("pelvis_left_vhf.ply")
    compare(gpu, points, normals, m, True, True, True, 0.05, m=m)


@pytest.mark.gl
@pytest.mark.parametrize("n", [1, 2, 16, 17, 1024, 1025, 1000, 4096 + 5])
def test_sizes_and_padding_sum_exactly(gpu, n):
    """No lights: c = ambient. With ambient 0.25, weights 1 and targets 0 every texel adds
    exactly 0.25, so float32 sums are exact: each vertex counted once, padding adds 0."""
    rng = np.random.default_rng(n)
    groups = (np.arange(n) % 3 == 0).astype(int)
    pts = rng.normal(size=(n, 3))
    problem = Problem(
        pts,
        pts / np.linalg.norm(pts, axis=1, keepdims=True),
        np.zeros(n),
        np.ones(n),
        groups,
        Material(ambient=0.25, diffuse=0.5),
        None,
        Effects(False, False, False),
    )
    gpu.set_problem(problem)
    none = LightArrays.from_spotlights([], Frame(np.zeros(3), 1.0))
    assert gpu.data_terms(none).tolist() == [0.25 * np.sum(groups == 0), 0.25 * np.sum(groups == 1)]
    np.testing.assert_array_equal(gpu.intensities(none), np.full(n, 0.25))
    # and with lights, against numpy
    problem.targets[:] = rng.uniform(size=n)
    problem.weights[:] = rng.uniform(size=n)
    gpu.set_problem(problem)
    ref = NumpyBackend()
    ref.set_problem(problem)
    lights = random_rig(rng, 3, cone=False, attenuation=False)
    np.testing.assert_allclose(
        gpu.data_terms(lights), ref.data_terms(lights), rtol=REL_TERMS, atol=1e-12
    )


@pytest.mark.gl
def test_a_smaller_problem_of_the_same_size_class_leaves_no_stale_sums(gpu):
    """Passes only touch the rows holding vertices: rows a larger earlier problem wrote
    (same 64x64 texture) must not leak into a later, smaller problem's sums."""
    none = LightArrays.from_spotlights([], Frame(np.zeros(3), 1.0))
    for n in (4000, 1100):
        pts = np.random.default_rng(n).normal(size=(n, 3))
        problem = Problem(
            pts,
            pts,
            np.zeros(n),
            np.ones(n),
            np.zeros(n, int),
            Material(ambient=0.25),
            None,
            Effects(False, False, False),
        )
        gpu.set_problem(problem)
        assert gpu.data_terms(none).tolist() == [0.25 * n, 0.0]


# -- resources, window sharing ----------------------------------------------------------------
def _handles(backend):
    return [t.GetHandle() for t in backend.textures]


@pytest.mark.gl
def test_textures_are_reused_and_released(geometry):
    from crayon_vtk.solve.backends.gpu import GpuBackend

    points, normals = geometry("pelvis_left_vhf.ply")
    rng = np.random.default_rng(3)
    backend = GpuBackend()
    errors = gl_error_probe(backend.window)
    assert_probe_sees_errors(errors, backend.window)
    problem = make_problem(points, normals, rng, True, True, False)
    lights = random_rig(rng, 4, True, False)
    backend.set_problem(problem)
    first = _handles(backend)
    assert len(first) == 4 + 8 and all(first)  # 4 data textures, levels 128 .. 1 for 14896 vertices
    values = [backend.data_terms(lights).tolist() for _ in range(3)]
    assert values[0] == values[1] == values[2] and backend.evaluations == 3
    backend.intensities(lights)
    assert _handles(backend) == first
    backend.set_problem(
        make_problem(points[::-1].copy(), normals[::-1].copy(), rng, True, True, False)
    )
    assert _handles(backend) == first  # same size: uploaded into the same textures
    backend.set_problem(make_problem(points[:4000], normals[:4000], rng, True, True, False))
    assert len(backend.textures) == 4 + 8 - 1  # 128 -> 64 texels a side: new, smaller pyramid
    assert errors() == []
    old = backend.textures
    backend.close()
    assert all(t.GetHandle() == 0 for t in old) and backend.textures == []
    with pytest.raises(BackendUnavailableError):
        backend.data_terms(lights)


def _lit_plotter(plotter, points_mesh):
    import crayon_vtk as cv

    d = cv.LightDesigner(points_mesh, material=cv.Material(specular=0.3))
    d.add_to(plotter)
    plotter.render()
    return d


@pytest.mark.gl
def test_in_plotter_window_leaves_the_picture_unchanged(plotter, real_mesh, geometry, gpu):
    from crayon_vtk.solve.backends.gpu import GpuBackend

    _lit_plotter(plotter, real_mesh("pelvis_left_vhf.ply"))
    before = plotter.screenshot(return_img=True)
    backend = GpuBackend(render_window=plotter.ren_win)
    assert backend.window is plotter.ren_win and not backend.owns_window
    errors = gl_error_probe(plotter.ren_win)
    points, normals = geometry("pelvis_left_vhf.ply")
    rng = np.random.default_rng(11)
    problem = make_problem(points, normals, rng, True, True, True)
    lights = random_rig(rng, 6, True, True)
    backend.set_problem(problem)
    gpu.set_problem(problem)
    for _ in range(3):
        in_plotter = backend.data_terms(lights, 0.05)
        c = backend.intensities(lights)
        value, grad = backend.data_terms_and_grad(lights, 0.05, 1e-3)
    np.testing.assert_array_equal(in_plotter, gpu.data_terms(lights, 0.05))  # same GL, same numbers
    np.testing.assert_array_equal(c, gpu.intensities(lights))
    own_value, own_grad = gpu.data_terms_and_grad(lights, 0.05, 1e-3)
    np.testing.assert_array_equal(value, own_value)
    np.testing.assert_array_equal(grad.position, own_grad.position)
    np.testing.assert_array_equal(grad.cone, own_grad.cone)
    assert errors() == []
    after = plotter.screenshot(return_img=True)
    assert before.shape == after.shape and np.array_equal(before, after)
    backend.close()
    assert plotter.ren_win.GetInitialized()  # closing the backend leaves the plotter's window alone
    assert np.array_equal(plotter.screenshot(return_img=True), before)


@pytest.mark.gl
def test_plotter_close_releases_the_backend(real_mesh, geometry):
    import pyvista as pv

    from crayon_vtk.solve.backends.gpu import GpuBackend

    points, normals = geometry("pelvis_left_vhf.ply")
    rng = np.random.default_rng(5)
    lights = random_rig(rng, 2, True, False)
    plotters = [pv.Plotter(off_screen=True, window_size=(64, 64)) for _ in range(2)]
    # Neither is registered with pyvista: closing the window frees their GL objects with its
    # context, and they refuse to evaluate afterwards.
    with_hook = GpuBackend(render_window=plotters[0])
    bare = GpuBackend(render_window=plotters[1].ren_win)
    assert with_hook.window is plotters[0].ren_win
    assert not any(c is with_hook for c in getattr(plotters[0], "_components", []))
    for b in (with_hook, bare):
        b.set_problem(make_problem(points, normals, rng, False, True, False))
        assert b.data_terms(lights)[0] > 0
    textures = with_hook.textures + bare.textures
    for p in plotters:
        p.close()
    assert all(t.GetHandle() == 0 for t in textures)
    for b in (with_hook, bare):
        with pytest.raises(BackendUnavailableError):
            b.data_terms(lights)
        b.close()  # after the window: a no-op that raises nothing


# -- choice of backend -------------------------------------------------------------------------
@pytest.fixture
def auto_cache(tmp_path, monkeypatch):
    """An empty "auto" cache (file and process) for one test; its file's path."""
    monkeypatch.setenv("CRAYON_VTK_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(backends, "_AUTO_CACHE", {})
    return backends.cache_file()


def test_make_backend_by_name():
    assert make_backend("numpy", 10**6).name == "numpy"
    with pytest.raises(InvalidArgumentError):
        make_backend("cuda", 10)


def _store(path, size, numpy_s, gpu_s):
    entry = {"n": size, "numpy_s": numpy_s, "gpu_s": gpu_s}
    entry["choice"] = "gpu" if numpy_s > backends.AUTO_MARGIN * gpu_s else "numpy"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({backends._machine(): {str(size): entry}}))


@pytest.mark.gl
def test_auto_measures_once_per_size_class_and_logs_why(gpu, auto_cache, caplog, monkeypatch):
    with caplog.at_level(logging.INFO, logger="crayon_vtk"):
        first = make_backend("auto", 3000)
    record = json.loads(auto_cache.read_text())[backends._machine()]["4096"]
    assert record["numpy_s"] > 0 and record["gpu_s"] > 0
    faster = "gpu" if record["numpy_s"] > backends.AUTO_MARGIN * record["gpu_s"] else "numpy"
    assert first.name == record["choice"] == faster
    assert f"auto -> {first.name}" in caplog.text and "measured" in caplog.text
    first.close()

    def no_measuring(*args, **kwargs):
        raise AssertionError("measured twice")

    monkeypatch.setattr(backends, "measure", no_measuring)
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="crayon_vtk"):
        again = make_backend("auto", 4000)  # same size class, from the process cache
    assert again.name == first.name and "cache" in caplog.text
    again.close()
    backends._AUTO_CACHE.clear()  # a new process: the file answers
    assert make_backend("auto", 2100).name == first.name


@pytest.mark.gl
def test_auto_times_the_smallest_problem_of_the_class(gpu, auto_cache, monkeypatch):
    """A class's choice is timed where the GPU is least ahead: its smallest problem, on the
    default (specular-free) material; a measurement of an older kind is not reused."""
    timed = []
    real = backends.measure

    def spy(n, gpu_backend, *args, **kwargs):
        timed.append(n)
        problem, _ = backends._timing_problem(n)
        assert not problem.effects.specular
        return real(n, gpu_backend, *args, **kwargs)

    monkeypatch.setattr(backends, "measure", spy)
    old = {"n": 4096, "numpy_s": 9.0, "gpu_s": 1.0, "choice": "gpu"}
    key = backends._machine().rsplit("|v", 1)[0]  # the unversioned key of the older cache
    auto_cache.parent.mkdir(parents=True, exist_ok=True)
    auto_cache.write_text(json.dumps({key: {"4096": old}}))
    make_backend("auto", 3000).close()
    assert timed == [2049] == [backends.timed_size(4096)]


@pytest.mark.gl
def test_auto_follows_the_measurement_not_the_size(gpu, auto_cache, monkeypatch, caplog):
    _store(auto_cache, 256, numpy_s=2e-3, gpu_s=1e-3)  # tiny problem, GPU measured 2x faster
    with caplog.at_level(logging.INFO, logger="crayon_vtk"):
        small = make_backend("auto", 200)
    assert small.name == "gpu" and small.has_gradient and "numpy 2 ms, gpu 1 ms" in caplog.text
    small.close()

    def no_context(*args):
        raise AssertionError("a GL context was made for a numpy choice")

    _store(auto_cache, 2**20, numpy_s=1e-3, gpu_s=2e-3)  # huge problem, numpy measured faster
    monkeypatch.setattr(backends, "_gpu", no_context)
    assert make_backend("auto", 10**6).name == "numpy"


@pytest.mark.gl
def test_make_backend_gpu_has_gradients(gpu):
    backend = make_backend("gpu", 10)
    assert backend.name == "gpu" and backend.has_gradient
    backend.close()


@pytest.mark.gl
def test_available_backends_lists_gpu(gpu):
    from crayon_vtk.solve.backends import available_backends

    assert available_backends() == ["numpy", "gpu"]


@pytest.mark.gl
def test_the_context_belongs_to_its_thread(gpu):
    import threading

    pts = np.eye(3)
    gpu.set_problem(
        Problem(
            pts,
            pts,
            np.zeros(3),
            np.ones(3),
            np.zeros(3, int),
            Material(),
            None,
            Effects(False, False, False),
        )
    )
    none = LightArrays.from_spotlights([], Frame(np.zeros(3), 1.0))
    raised = []

    def evaluate():
        try:
            gpu.data_terms(none)
        except BackendUnavailableError as exc:
            raised.append(str(exc))

    worker = threading.Thread(target=evaluate)
    worker.start()
    worker.join()
    assert raised and "thread" in raised[0]
    assert gpu.data_terms(none)[0] == pytest.approx(3 * Material().ambient, rel=1e-6)


@pytest.mark.gl
def test_old_gl_context_is_refused_with_the_reason(tmp_path):
    """Mesa reporting OpenGL 3.1: "gpu" raises naming the version, "auto" falls back."""
    code = (
        "import logging, sys\n"
        "logging.basicConfig(level=logging.INFO, stream=sys.stdout)\n"
        "from crayon_vtk.solve.backends import make_backend\n"
        "from crayon_vtk.errors import BackendUnavailableError\n"
        "try:\n"
        "    make_backend('gpu', 10**6)\n"
        "except BackendUnavailableError as exc:\n"
        "    print('REFUSED', exc)\n"
        "print('AUTO', make_backend('auto', 10**6).name)\n"
    )
    env = dict(os.environ, MESA_GL_VERSION_OVERRIDE="3.1", CRAYON_VTK_CACHE_DIR=str(tmp_path))
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    refused = [line for line in proc.stdout.splitlines() if line.startswith("REFUSED")]
    assert refused and "OpenGL 3.1" in refused[0] and ">= 3.2" in refused[0]
    assert "AUTO numpy" in proc.stdout and "GPU backend unavailable" in proc.stdout


@pytest.mark.gl
def test_set_problem_needs_an_eye_for_specular(gpu):
    pts = np.eye(3)
    problem = Problem(
        pts,
        pts,
        np.zeros(3),
        np.ones(3),
        np.zeros(3, int),
        Material(specular=0.5),
        None,
        Effects(True, False, False),
    )
    with pytest.raises(InvalidArgumentError, match="eye"):
        gpu.set_problem(problem)


if __name__ == "__main__" and sys.argv[1:2] == ["--child"]:
    _child_main(sys.argv[2])


@pytest.mark.gl
@pytest.mark.parametrize("softness", [0.0, 0.03])
def test_soft_subtractive_lights_and_exposure_agree_with_numpy(gpu, softness):
    """The look's terms in the pass: soft spots (exponent tied to the cone, with its chain
    rule), a subtractive light and the over-exposure penalty on V_other."""
    import crayon_vtk as cv

    rng = np.random.default_rng(5)
    n = 3000
    X = rng.normal(size=(n, 3))
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    N, X = X.copy(), 0.3 * X
    targets = np.clip(rng.random(n) * 0.8, 0.0, 1.0)
    targets[:200] = 1.0
    groups = (np.arange(n) >= 500).astype(int)
    gain = np.where(groups == 1, 10.0, 0.0)
    cap = np.maximum(1.0, 1.1 * rng.random(n))
    problem = Problem(
        X,
        N,
        targets,
        rng.random(n) / n,
        groups,
        Material(specular=0.3),
        np.array([0.0, 0.0, 3.0]),
        Effects.full(),
        exposure_gain=gain,
        exposure_cap=cap,
    )
    rig = [
        cv.Spotlight.soft(position=(0.3, 0.2, 1.2), intensity=0.9, cone_angle=35.0),
        cv.Spotlight.soft(position=(-1, 0.2, 0.5), intensity=-0.4, cone_angle=25.0),
        cv.Spotlight(position=(0, -1, 0.5), intensity=0.7, cone_angle=40.0),
    ]
    lights = LightArrays.from_spotlights(rig, Frame(np.zeros(3), 1.0))
    assert np.count_nonzero(lights.exponent_slope) == 2
    ref = NumpyBackend()
    ref.set_problem(problem)
    gpu.set_problem(problem)
    want, got = ref.data_terms(lights, softness), gpu.data_terms(lights, softness)
    np.testing.assert_allclose(got, want, rtol=REL_TERMS * 10)
    (sw, gw), (sg, gg) = (b.data_terms_and_grad(lights, softness, 1e-3) for b in (ref, gpu))
    np.testing.assert_allclose(sg, sw, rtol=REL_TERMS * 10)
    for name in ("position", "direction", "intensity", "cone"):
        a, b = getattr(gw, name), getattr(gg, name)
        assert np.max(np.abs(a - b)) <= REL_GRAD * np.max(np.abs(a)), name
    # the penalty is really on: without it the sums differ
    off = dataclasses.replace(problem, exposure_gain=None)
    ref.set_problem(off)
    assert not np.allclose(ref.data_terms(lights, softness), want)


class _FixedShadows:
    """``Problem.shadows`` with given factors: the pass must multiply exactly these in."""

    def __init__(self, factors):
        self.values = np.asarray(factors, dtype=float)

    def factors(self, lights):
        return self.values[:, : lights.m]


@pytest.mark.gl
@pytest.mark.parametrize("m", [3, 5, 18])  # one gradient pass; two; two shading passes
def test_shadow_factors_in_the_pass_agree_with_numpy(gpu, geometry, m):
    """VTK's shadow factor on the GPU: value, intensities and gradients as numpy's."""
    import dataclasses

    points, normals = geometry("pelvis_left_vhf.ply")
    rng = np.random.default_rng(40 + m)
    problem = make_problem(points, normals, rng, True, True, False)
    lights = random_rig(rng, m, True, False)
    problem.weights[undecidable(problem, lights, 0.05)] = 0.0
    factors = np.where(
        rng.uniform(size=(problem.n, m)) < 0.3, rng.uniform(0, 0.2, (problem.n, m)), 1.0
    )
    shadowed = dataclasses.replace(
        problem,
        effects=dataclasses.replace(problem.effects, shadows=True),
        shadows=_FixedShadows(factors),
    )
    from .conftest import assert_backends_agree  # here: this file also runs as a script

    want = assert_backends_agree(gpu, shadowed, lights, grad_rel=REL_GRAD, terms_rel=REL_TERMS)
    # and the factors matter: without them both backends give another value
    ref = NumpyBackend()
    ref.set_problem(problem)
    assert abs(ref.data_terms(lights, 0.05).sum() - want.sum()) > 1e-3 * want.sum()


@pytest.mark.gl
@pytest.mark.parametrize("m", [2, 5, 18])
def test_per_vertex_colours_in_the_pass_agree_with_numpy(gpu, geometry, m):
    """A user's scene (crayon_vtk.model.appearance.Appearance: per-vertex colours, base and
    specular power) under coloured lights: the pass gives numpy's luminance and gradient."""
    import dataclasses

    from crayon_vtk.model.appearance import Appearance

    points, normals = geometry("pelvis_left_vhf.ply")
    rng = np.random.default_rng(60 + m)
    problem = make_problem(points, normals, rng, True, True, True)
    n = problem.n
    appearance = Appearance(
        ambient=rng.uniform(0.0, 0.15, (n, 3)),
        diffuse=rng.uniform(0.2, 0.9, (n, 3)),
        specular=rng.uniform(0.0, 0.4, (n, 3)),
        specular_power=rng.uniform(5.0, 40.0, n),
        emission=rng.uniform(0.0, 0.1, (n, 3)),
        albedo=np.ones(n),
    )
    coloured = dataclasses.replace(problem, material=appearance)
    lights = random_rig(rng, m, True, True)
    lights.chroma = rng.uniform(0.6, 1.4, (m, 3))
    coloured.weights[undecidable(coloured, lights, 0.05)] = 0.0
    from .conftest import assert_backends_agree  # here: this file also runs as a script

    assert_backends_agree(gpu, coloured, lights, grad_rel=REL_GRAD, terms_rel=REL_TERMS)
    # the colours matter: under the uniform material the vertices shade otherwise
    coloured_c = gpu.intensities(lights, 0.05)
    gpu.set_problem(problem)
    assert np.abs(gpu.intensities(lights, 0.05) - coloured_c).max() > 0.05


# -- lights the float32 pass cannot shade ------------------------------------------------------
def _sphere_problem(n=300, seed=3):
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return make_problem(0.5 * normals, normals, rng, False, True, False)


@pytest.mark.gl
@pytest.mark.parametrize(
    "field,index,value,message",
    [
        ("position", (1, 0), np.nan, "non-finite position"),
        ("position", (1, 2), np.inf, "non-finite position"),
        ("position", (1, 1), 4.7e23, "beyond"),  # a light merged 4.7e23 diagonals away
        ("direction", (1, 0), np.nan, "non-finite direction"),
        ("intensity", (1,), np.nan, "non-finite intensity"),
        ("cone", (1,), np.inf, "non-finite cone"),
        ("exponent", (1,), np.nan, "non-finite exponent"),
    ],
)
def test_the_gpu_pass_refuses_lights_it_cannot_shade_by_name(gpu, field, index, value, message):
    """Non-finite light parameters, or a position whose square overflows float32, are
    refused naming the light and the field, by every entry point (not shaded to NaN)."""
    from crayon_vtk.errors import InvalidLightError

    problem = _sphere_problem()
    lights = random_rig(np.random.default_rng(0), 3, True, False)
    gpu.set_problem(problem)
    assert np.all(np.isfinite(gpu.data_terms(lights)))  # the rig as made shades fine
    getattr(lights, field)[index] = value
    calls = [
        lambda: gpu.data_terms(lights),
        lambda: gpu.intensities(lights),
        lambda: gpu.data_terms_and_grad(lights, 0.05, 1e-3),
    ]
    for call in calls:
        with pytest.raises(InvalidLightError, match=f"light 1 .*{message}|{message}"):
            call()


# -- auto's choice in the test suite -------------------------------------------------------------
def test_the_suite_pins_autos_choice_by_size_class(pinned_auto_choice, monkeypatch):
    """conftest points auto's cache at fixed choices: no test depends on timing this
    machine. Below the pinned class auto takes numpy without timing or making a context."""
    from tests.conftest import PINNED_AUTO_GPU_FROM

    assert backends.cache_file().parent == pinned_auto_choice

    def no_timing(*args, **kwargs):
        raise AssertionError("auto timed the backends inside the test suite")

    monkeypatch.setattr(backends, "measure", no_timing)
    monkeypatch.setattr(backends, "_AUTO_CACHE", {})
    choice, record, made = backends.auto_choice(PINNED_AUTO_GPU_FROM // 2)
    assert (choice, record["source"], made) == ("numpy", "cache", None)
    _, record, made = backends.auto_choice(PINNED_AUTO_GPU_FROM)
    assert record["choice"] == "gpu" or record["source"] == "unavailable"  # no GL context
    if made is not None:
        made.close()
