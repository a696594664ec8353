"""Forward model: analytic derivatives, reduced effect paths, scale invariance."""

import dataclasses

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.model.shading import Effects, Frame, LightArrays, shade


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
    c, jac = shade(X, N, lights, mat, eye=eye, softness=softness, jacobian=True)
    h = 1e-6

    def f(l):
        return shade(X, N, l, mat, eye=eye, softness=softness)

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
    _, jac = shade(X, N, lights, mat, eye=np.ones(3) * 3, softness=0.02, jacobian=True)
    _, vjp = shade(X, N, lights, mat, eye=np.ones(3) * 3, softness=0.02, weights=w)
    np.testing.assert_allclose(vjp.position, np.einsum("n,nmk->mk", w, jac.position), atol=1e-12)
    np.testing.assert_allclose(vjp.direction, np.einsum("n,nmk->mk", w, jac.direction), atol=1e-12)
    np.testing.assert_allclose(vjp.intensity, w @ jac.intensity, atol=1e-12)
    np.testing.assert_allclose(vjp.cone, w @ jac.cone, atol=1e-12)


def test_reduced_paths_equal_full_formula_where_effect_absent(rng):
    X, N, lights = random_scene(rng)
    eye = np.array([0.0, 2.0, 2.0])
    # no specular material: skipping the term changes nothing
    mat = cv.Material(specular=0.0)
    full = shade(X, N, lights, mat, eye=eye, effects=Effects.full())
    np.testing.assert_allclose(
        shade(X, N, lights, mat, eye=None, effects=Effects(specular=False)), full, atol=0
    )
    # no spot (cone > 90): no cone test
    omni = dataclasses.replace(
        lights, is_spot=np.zeros(lights.m, bool), cone=np.full(lights.m, np.pi)
    )
    np.testing.assert_allclose(
        shade(X, N, omni, mat, eye=eye, effects=Effects(cone=False)),
        shade(X, N, omni, mat, eye=eye, effects=Effects.full()),
        atol=0,
    )
    # attenuation (1, 0, 0): no distance term
    plain = dataclasses.replace(lights, attenuation=np.tile([1.0, 0, 0], (lights.m, 1)))
    np.testing.assert_allclose(
        shade(X, N, plain, mat, eye=eye, effects=Effects(attenuation=False)),
        shade(X, N, plain, mat, eye=eye, effects=Effects.full()),
        atol=0,
    )
    # and the terms do matter when present
    assert not np.allclose(shade(X, N, lights, cv.Material(specular=0.5), eye=eye), full)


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


# -- closed forms: VTK's per-light formula (DESIGN.md section 4), one light at a time -----------
def vtk_reference(x, n, light, material, eye):
    """VTK's OpenGL2 shader for one vertex and one positional spot, written out plainly."""
    ka, kd, ks, p = material.ambient, material.diffuse, material.specular, material.specular_power
    pos, axis, inten, cone, e, att3, spot = light
    to_x = x - pos
    dist = np.linalg.norm(to_x)
    L = to_x / dist
    att = 1.0 / (att3[0] + att3[1] * dist + att3[2] * dist**2)
    if spot:
        cd = L @ axis
        att *= cd**e if cd >= np.cos(cone) else 0.0
    df = max(0.0, att * (n @ -L))
    reflect = L - 2.0 * (n @ L) * n
    view = (eye - x) / np.linalg.norm(eye - x)
    sf = np.sign(df) * att * max(1e-5, reflect @ view) ** p
    return ka + kd * df * inten + ks * sf * inten


def one_light(pos, axis, inten=0.8, cone_deg=30.0, e=2.0, att=(1.0, 0.1, 0.05), spot=True):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    arrays = LightArrays(
        position=np.array([pos], float),
        direction=axis[None],
        intensity=np.array([inten]),
        cone=np.radians([cone_deg]),
        exponent=np.array([e]),
        attenuation=np.array([att], float),
        is_spot=np.array([spot]),
    )
    return arrays, (np.asarray(pos, float), axis, inten, np.radians(cone_deg), e, att, spot)


CASE_POINTS = np.array(
    [
        [0.0, 0.0, 0.0],  # on the axis
        [0.5, 0.0, 0.0],  # inside the 30 degree cone
        [0.9, 0.3, 0.0],  # inside, off the plane
        [1.5, 0.0, 0.0],  # outside the cone
        [0.2, 0.0, 0.0],  # facing away (normal -z)
        [0.0, 0.3, 0.0],  # grazing (normal along +x: n.L = 0 exactly)
    ]
)
CASE_NORMALS = np.array([[0, 0, 1], [0, 0, 1], [0.3, 0, 1], [0, 0, 1], [0, 0, -1], [1, 0, 0.0]])
CASE_NORMALS = CASE_NORMALS / np.linalg.norm(CASE_NORMALS, axis=1, keepdims=True)


@pytest.mark.parametrize("eye", [(0.3, -0.1, 0.35), (2.0, 1.0, 3.0)])  # near: |E - x| < 1
@pytest.mark.parametrize("e", [0.0, 1.0, 2.5])
def test_shade_equals_vtks_formula(eye, e):
    material = cv.Material(ambient=0.1, diffuse=0.6, specular=0.4, specular_power=12)
    arrays, ref = one_light((0.0, 0.0, 2.0), (0.0, 0.0, -1.0), e=e)
    eye = np.array(eye)
    c = shade(CASE_POINTS, CASE_NORMALS, arrays, material, eye=eye)
    want = [vtk_reference(x, n, ref, material, eye) for x, n in zip(CASE_POINTS, CASE_NORMALS)]
    np.testing.assert_allclose(c, want, rtol=1e-12, atol=1e-12)
    assert c[3] == c[4] == c[5] == 0.1  # outside, facing away, grazing: ambient only
    assert c[0] > 0.1 and c[1] > 0.1 and c[2] > 0.1


def test_omni_light_ignores_its_cone_and_zero_lights_give_ambient():
    material = cv.Material(ambient=0.2, diffuse=0.7, specular=0.0)
    arrays, ref = one_light((0.0, 0.0, 2.0), (0.0, 0.0, -1.0), cone_deg=5.0, spot=False)
    c = shade(
        CASE_POINTS, CASE_NORMALS, arrays, material, eye=None, effects=Effects(specular=False)
    )
    want = [
        vtk_reference(x, n, ref, material, np.ones(3)) for x, n in zip(CASE_POINTS, CASE_NORMALS)
    ]
    np.testing.assert_allclose(c, want, rtol=1e-12)
    assert c[3] > 0.2  # outside the (ignored) 5 degree cone, still lit
    none = LightArrays.from_spotlights([], Frame(np.zeros(3), 1.0))
    assert none.m == 0 and none.position.shape == (0, 3) and none.is_spot.dtype == bool
    assert [a.shape for a in (none.direction, none.attenuation)] == [(0, 3), (0, 3)]
    assert [a.shape for a in (none.intensity, none.cone, none.exponent)] == [(0,)] * 3
    c0 = shade(CASE_POINTS, CASE_NORMALS, none, material, eye=None)
    assert np.all(c0 == 0.2)
    c1, grad = shade(CASE_POINTS, CASE_NORMALS, none, material, eye=None, weights=np.ones(6))
    assert np.all(c1 == 0.2) and grad.position.shape == (0, 3) and grad.intensity.shape == (0,)
    assert grad.direction.shape == (0, 3) and grad.cone.shape == (0,)
    c2, jac = shade(CASE_POINTS, CASE_NORMALS, none, material, eye=None, jacobian=True)
    assert jac.position.shape == (6, 0, 3) and jac.direction.shape == (6, 0, 3)
    assert jac.intensity.shape == (6, 0) and jac.cone.shape == (6, 0)
    with pytest.raises(ValueError, match="eye position"):
        shade(CASE_POINTS, CASE_NORMALS, arrays, cv.Material(specular=0.3), eye=None)


@pytest.mark.parametrize("e", [0.0, 2.0])
def test_soft_cone_edge_is_a_smoothstep_across_the_cut(e):
    """softness w: the spot factor is 1/2 at the cut-off, 1 from w/2 inside it, 0 from w/2
    outside, smoothstep in between (default softness 0: VTK's hard cut)."""
    material = cv.Material(ambient=0.0, diffuse=1.0, specular=0.0)
    cone = np.radians(30.0)
    w = 0.04
    cds = np.cos(cone) + np.array([-0.03, -w / 2, -0.01, 0.0, 0.01, w / 2, 0.03])
    ang = np.arccos(cds)
    pts = np.c_[2 * np.tan(ang), np.zeros(7), np.zeros(7)]  # light at height 2 looking down
    arrays, _ = one_light((0.0, 0.0, 2.0), (0.0, 0.0, -1.0), inten=1.0, e=e, att=(1, 0, 0))
    normals = -(pts - [0, 0, 2]) / np.linalg.norm(pts - [0, 0, 2], axis=1, keepdims=True)
    eff = Effects(specular=False, attenuation=False)
    soft = shade(pts, normals, arrays, material, eye=None, effects=eff, softness=w)
    u = np.clip((cds - np.cos(cone)) / w + 0.5, 0, 1)
    np.testing.assert_allclose(soft, (3 * u**2 - 2 * u**3) * cds**e, rtol=1e-12, atol=1e-15)
    assert abs(soft[1]) < 1e-12 and soft[3] == pytest.approx(0.5 * cds[3] ** e)
    assert soft[5] == pytest.approx(cds[5] ** e)
    hard = shade(pts, normals, arrays, material, eye=None, effects=eff)
    np.testing.assert_allclose(hard, np.where(cds >= np.cos(cone), cds**e, 0.0), rtol=1e-12)
    _, jac = shade(pts, normals, arrays, material, eye=None, effects=eff, jacobian=True)
    assert np.all(jac.cone == 0.0)  # a hard cut has no cone derivative
    _, soft_jac = shade(
        pts, normals, arrays, material, eye=None, effects=eff, softness=w, jacobian=True
    )
    assert soft_jac.cone[3, 0] > 0  # widening the cone brightens the edge


def test_attenuation_and_frame_scaling_match_world_units():
    """The same rig shaded in world units and in a scaled, shifted frame gives the same c."""
    lights = [
        cv.Spotlight(
            position=(3, 1, 4),
            focal_point=(0, 0, 0),
            cone_angle=40,
            exponent=2,
            attenuation=(1.0, 0.2, 0.05),
            intensity=0.9,
        ),
        cv.Spotlight(
            position=(-2, 2, 1),
            focal_point=(0, 0.5, 0),
            cone_angle=120,
            attenuation=(0.5, 0.0, 0.1),
            intensity=0.6,
        ),
    ]
    pm = cv.PreparedMesh(pv.Sphere(radius=1.3, theta_resolution=12, phi_resolution=12))
    material = cv.Material(ambient=0.1, diffuse=0.6, specular=0.3, specular_power=8)
    eye = np.array([4.0, -1.0, 2.0])
    world = Frame(np.zeros(3), 1.0)
    frame = Frame(np.array([0.7, -0.2, 0.1]), 3.7)
    c_world = shade(
        pm.points, pm.normals, LightArrays.from_spotlights(lights, world), material, eye=eye
    )
    arrays = LightArrays.from_spotlights(lights, frame)
    np.testing.assert_array_equal(arrays.is_spot, [True, False])
    c_frame = shade(
        frame.to_local(pm.points), pm.normals, arrays, material, eye=frame.to_local(eye)
    )
    np.testing.assert_allclose(c_frame, c_world, rtol=1e-12)
    params = cv.objective.RigParameters(lights, frame, [set()] * 2)
    from_params, _ = params.arrays(params.x0())
    np.testing.assert_array_equal(from_params.is_spot, [True, False])
    c_params = shade(
        frame.to_local(pm.points), pm.normals, from_params, material, eye=frame.to_local(eye)
    )
    np.testing.assert_allclose(c_params, c_world, rtol=1e-9)
    reference = [
        vtk_reference(
            x,
            n,
            (
                np.array(s.position, float),
                s.direction,
                s.intensity,
                np.radians(s.cone_angle),
                s.exponent,
                s.attenuation,
                s.is_spot,
            ),
            material,
            eye,
        )
        for x, n in zip(pm.points, pm.normals)
        for s in lights[:1]
    ]
    only_first = shade(
        pm.points, pm.normals, LightArrays.from_spotlights(lights[:1], world), material, eye=eye
    )
    np.testing.assert_allclose(only_first, reference, rtol=1e-12)
