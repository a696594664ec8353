"""Forward model: analytic derivatives, reduced effect paths, scale invariance."""

import dataclasses

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.shading import Effects, Frame, LightArrays, shade


def random_scene(rng, n=60, m=3, spot=True):
    X = rng.normal(size=(n, 3)) * 0.3
    N = rng.normal(size=(n, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    P = rng.normal(size=(m, 3))
    P *= 1.2 / np.linalg.norm(P, axis=1, keepdims=True)
    A = -P + 0.2 * rng.normal(size=(m, 3))
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    lights = LightArrays(
        position=P,
        direction=A,
        intensity=rng.uniform(0.2, 1.0, m),
        cone=np.radians(rng.uniform(25, 70, m)),
        exponent=rng.uniform(0.5, 3.0, m),
        attenuation=np.c_[np.ones(m), rng.uniform(0, 0.3, m), rng.uniform(0, 0.3, m)],
        is_spot=np.full(m, spot),
    )
    return X, N, lights


def perturbed(lights, attr, j, k, h):
    arr = getattr(lights, attr).copy()
    if arr.ndim == 2:
        arr[j, k] += h
    else:
        arr[j] += h
    return dataclasses.replace(lights, **{attr: arr})


@pytest.mark.parametrize("softness", [0.0, 0.05])
@pytest.mark.parametrize("seed", range(4))
def test_analytic_derivatives_match_central_differences(seed, softness):
    rng = np.random.default_rng(seed)
    X, N, lights = random_scene(rng)
    mat = cv.Material(ambient=0.1, diffuse=0.7, specular=0.4, specular_power=12)
    eye = np.array([2.0, 1.0, 3.0])
    c, jac = shade(X, N, lights, mat, eye, softness=softness, jacobian=True)
    h = 1e-6

    def f(l):
        return shade(X, N, l, mat, eye, softness=softness)

    # A hard cut-off is not differentiable at the cone edge: leave out vertices within a
    # finite-difference step of it (their derivative is a delta, not a number).
    cd = np.einsum(
        "nmk,mk->nm",
        (X[:, None] - lights.position)
        / np.linalg.norm(X[:, None] - lights.position, axis=2)[..., None],
        lights.direction,
    )
    safe = (
        np.all(np.abs(cd - np.cos(lights.cone)) > 1e-4, axis=1)
        if softness == 0
        else np.ones(len(X), bool)
    )
    checked = 0
    for j in range(lights.m):
        for attr, grad in (("position", jac.position), ("direction", jac.direction)):
            for k in range(3):
                fd = (
                    f(perturbed(lights, attr, j, k, h)) - f(perturbed(lights, attr, j, k, -h))
                ) / (2 * h)
                an = grad[:, j, k]
                np.testing.assert_allclose(
                    an[safe], fd[safe], rtol=1e-5, atol=1e-5 * max(1.0, np.abs(an).max())
                )
                checked += 1
        for attr, grad in (("intensity", jac.intensity), ("cone", jac.cone)):
            fd = (f(perturbed(lights, attr, j, 0, h)) - f(perturbed(lights, attr, j, 0, -h))) / (
                2 * h
            )
            np.testing.assert_allclose(
                grad[safe, j], fd[safe], rtol=1e-5, atol=1e-5 * max(1.0, np.abs(grad[:, j]).max())
            )
    assert checked == 6 * lights.m
    assert np.abs(jac.position).max() > 0.01  # the scene is lit: derivatives are not trivially zero


def test_vector_jacobian_product_equals_jacobian_contraction(rng):
    X, N, lights = random_scene(rng)
    mat = cv.Material(specular=0.3)
    w = rng.normal(size=len(X))
    _, jac = shade(X, N, lights, mat, np.ones(3) * 3, softness=0.02, jacobian=True)
    _, vjp = shade(X, N, lights, mat, np.ones(3) * 3, softness=0.02, weights=w)
    np.testing.assert_allclose(vjp.position, np.einsum("n,nmk->mk", w, jac.position), atol=1e-12)
    np.testing.assert_allclose(vjp.direction, np.einsum("n,nmk->mk", w, jac.direction), atol=1e-12)
    np.testing.assert_allclose(vjp.intensity, w @ jac.intensity, atol=1e-12)
    np.testing.assert_allclose(vjp.cone, w @ jac.cone, atol=1e-12)


def test_reduced_paths_equal_full_formula_where_effect_absent(rng):
    X, N, lights = random_scene(rng)
    eye = np.array([0.0, 2.0, 2.0])
    # no specular material: skipping the term changes nothing
    mat = cv.Material(specular=0.0)
    full = shade(X, N, lights, mat, eye, Effects.full())
    np.testing.assert_allclose(
        shade(X, N, lights, mat, None, Effects(specular=False)), full, atol=0
    )
    # no spot (cone > 90): no cone test
    omni = dataclasses.replace(
        lights, is_spot=np.zeros(lights.m, bool), cone=np.full(lights.m, np.pi)
    )
    np.testing.assert_allclose(
        shade(X, N, omni, mat, eye, Effects(cone=False)),
        shade(X, N, omni, mat, eye, Effects.full()),
        atol=0,
    )
    # attenuation (1, 0, 0): no distance term
    plain = dataclasses.replace(lights, attenuation=np.tile([1.0, 0, 0], (lights.m, 1)))
    np.testing.assert_allclose(
        shade(X, N, plain, mat, eye, Effects(attenuation=False)),
        shade(X, N, plain, mat, eye, Effects.full()),
        atol=0,
    )
    # and the terms do matter when present
    assert not np.allclose(shade(X, N, lights, cv.Material(specular=0.5), eye), full)


def test_effects_follow_the_scene():
    wide = cv.Spotlight(cone_angle=120)
    spot = cv.Spotlight(cone_angle=30)
    att = cv.Spotlight(attenuation=(1, 0.1, 0))
    assert Effects.for_scene([wide], cv.Material()) == Effects(
        specular=False, cone=False, attenuation=False
    )
    assert Effects.for_scene([spot, att], cv.Material(specular=0.2)) == Effects(
        specular=True, cone=True, attenuation=True
    )
    assert Effects.for_scene([spot], cv.Material()).names() == ["diffuse", "cone"]


@pytest.mark.parametrize("scale", [1e-4, 1.0, 1e4])
def test_intensities_scale_invariant(scale):
    base = pv.Sphere(theta_resolution=24, phi_resolution=24)
    base.points = base.points.astype(np.float64)  # float32 would round the offset copy
    ref = cv.LightDesigner(base, material=cv.Material(specular=0.3))
    ref_lights = ref.lights + [
        cv.Spotlight(position=(0.2, 1.5, 0.3), focal_point=(0, 0, 0), cone_angle=25)
    ]
    c_ref = ref.intensities(ref_lights)
    scaled = base.scale(scale, inplace=False).translate((scale * 3, 0, 0), inplace=False)
    d = cv.LightDesigner(scaled, material=cv.Material(specular=0.3))
    moved = [
        s.replace(
            position=np.multiply(s.position, scale) + (scale * 3, 0, 0),
            focal_point=np.multiply(s.focal_point, scale) + (scale * 3, 0, 0),
        )
        for s in ref_lights
    ]
    np.testing.assert_allclose(d.prepared.k, ref.prepared.k, atol=1e-9)
    np.testing.assert_allclose(d.intensities(moved), c_ref, atol=1e-9)


def test_frame_round_trip():
    f = Frame(np.array([1e6, 2.0, -3.0]), 250.0)
    x = np.array([[1e6 + 1, 5, 6]])
    np.testing.assert_allclose(f.to_world(f.to_local(x)), x)
