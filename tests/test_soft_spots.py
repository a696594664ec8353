"""Soft spots, subtractive lights and exposure: the look of a designed rig (issue 12)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.exchange.light_file import lights_to_json, parse_lights
from crayon_vtk.model.render import mesh_actor, set_scene_lights
from crayon_vtk.model.spotlight import (
    MAX_EXPONENT,
    MIN_SOFT_CONE_DEG,
    SOFT_EDGE,
    soft_cone,
    soft_exponent,
    soft_exponent_slope,
)


@pytest.mark.parametrize("cone", [MIN_SOFT_CONE_DEG + 0.01, 20.0, 45.0, 70.0, 88.0])
def test_soft_exponent_fades_to_the_edge_value(cone):
    e = soft_exponent(cone)
    assert 0 < e <= MAX_EXPONENT
    assert math.cos(math.radians(cone)) ** e == pytest.approx(SOFT_EDGE, rel=1e-9)
    h = 1e-6
    fd = (soft_exponent(cone + h) - soft_exponent(cone - h)) / math.radians(2 * h)
    assert soft_exponent_slope(cone) == pytest.approx(fd, rel=1e-5)


def test_soft_exponent_is_clipped_below_the_narrowest_soft_cone():
    assert soft_exponent(10.0) == MAX_EXPONENT
    assert soft_exponent_slope(10.0) == 0.0
    assert math.cos(math.radians(MIN_SOFT_CONE_DEG)) ** MAX_EXPONENT == pytest.approx(SOFT_EDGE)


@pytest.mark.parametrize("spread,keep", [(5.0, 0.5), (20.0, 0.5), (30.0, 0.75)])
def test_soft_cone_keeps_the_asked_fraction_at_the_spread(spread, keep):
    cone = soft_cone(spread, keep=keep)
    got = math.cos(math.radians(spread)) ** soft_exponent(cone)
    if cone > MIN_SOFT_CONE_DEG:
        assert got == pytest.approx(keep, rel=1e-6)
    else:  # clipped: at least as much light as asked
        assert got >= keep


def _render_plane(lights, size=240):
    """Luminance (h, w) of a unit-diffuse plane facing +z, seen head-on, under ``lights``."""
    plane = pv.Plane(i_size=4, j_size=4, i_resolution=160, j_resolution=160).triangulate()
    prepared = cv.PreparedMesh(plane)
    p = pv.Plotter(off_screen=True, window_size=(size, size))
    p.ren_win.SetMultiSamples(0)
    p.disable_anti_aliasing()
    p.add_actor(mesh_actor(prepared.polydata, cv.Material(ambient=0.0, diffuse=1.0)))
    set_scene_lights(p, lights)
    p.camera_position = [(0, 0, 6), (0, 0, 0), (0, 1, 0)]
    p.camera.parallel_projection = True
    p.camera.parallel_scale = 2.0
    img = p.screenshot(return_img=True).astype(float)[..., :3].mean(axis=2) / 255.0
    p.close()
    return img


def _edge_step(img, radius):
    """Largest step between horizontal neighbours across the circle of ``radius`` (world
    units on the 4x4 plane, centred): the cone's edge."""
    h, w = img.shape
    x = (np.arange(w) + 0.5) / w * 4.0 - 2.0
    y = (np.arange(h) + 0.5) / h * 4.0 - 2.0
    r = np.hypot(*np.meshgrid(x, y))
    step = np.abs(np.diff(img, axis=1))
    inner, outer = r[:, :-1], r[:, 1:]
    across = (np.minimum(inner, outer) <= radius) & (np.maximum(inner, outer) >= radius)
    return step[across].max()


def test_soft_spot_edge_is_invisible_in_vtk_pixels_and_hard_edge_is_not():
    kw = dict(position=(0, 0, 3), focal_point=(0, 0, 0), intensity=1.0, cone_angle=30.0)
    soft = _render_plane([cv.Spotlight.soft(**kw)])
    hard = _render_plane([cv.Spotlight(**kw)])
    # The disc of a 30 degree cone at distance 3 has radius 1.73: inside the 4x4 plane.
    edge = 3.0 * math.tan(math.radians(30.0))
    assert _edge_step(hard, edge) > 60 / 255
    assert _edge_step(soft, edge) <= 2 / 255


def test_subtractive_light_darkens_in_vtk_and_round_trips():
    key = cv.Spotlight.soft(
        position=(0, 0, 3), focal_point=(0, 0, 0), intensity=0.8, cone_angle=80.0
    )
    sink = cv.Spotlight.soft(
        position=(0.5, 0, 3), focal_point=(0.5, 0, 0), intensity=-0.5, cone_angle=20.0
    )
    assert sink.is_subtractive and not key.is_subtractive
    vtk_light = sink.to_vtk()
    assert vtk_light.GetIntensity() == -0.5
    assert cv.Spotlight.from_vtk(vtk_light) == sink
    assert parse_lights(lights_to_json([key, sink])) == [key, sink]
    lit, darkened = _render_plane([key]), _render_plane([key, sink])
    h, w = lit.shape
    x_sink = int(round((0.5 + 2.0) / 4.0 * w))
    assert lit[h // 2, x_sink] - darkened[h // 2, x_sink] > 0.3
    assert abs(lit[h // 2, w // 8] - darkened[h // 2, w // 8]) < 2 / 255  # far side untouched
    # the model predicts the darkening: centre pixel against the model at the plane's centre
    d = cv.LightDesigner(
        pv.Plane(i_size=4, j_size=4, i_resolution=160, j_resolution=160).triangulate(),
        lights=[key, sink],
        material=cv.Material(ambient=0.0, diffuse=1.0),
    )
    c = d.intensities()
    centre = int(np.argmin(np.linalg.norm(d.mesh.points - [0.5, 0, 0], axis=1)))
    assert c[centre] == pytest.approx(darkened[h // 2, x_sink], abs=3 / 255)


def _sphere_designer(**kw):
    return cv.LightDesigner(pv.Sphere(theta_resolution=40, phi_resolution=40), seed=0, **kw)


def test_default_rig_is_soft_with_headroom_and_hard_switch_keeps_the_papers_spot():
    soft = _sphere_designer()
    assert soft.lights[0].is_soft
    assert soft.intensities().max() < 0.9  # no clipped vertex before any stroke
    hard = _sphere_designer(spots="hard")
    assert hard.lights[0].exponent == 1.0 and not hard.lights[0].is_soft
    with pytest.raises(cv.InvalidArgumentError, match="spots"):
        _sphere_designer(spots="theatrical")


@pytest.mark.parametrize("spots", ["soft", "hard"])
def test_solved_lights_keep_their_style(spots):
    d = _sphere_designer(spots=spots, backend="numpy")
    pm = d.prepared
    away = pm.normals @ (d.eye - pm.center) / np.linalg.norm(d.eye - pm.center)
    d.paint(np.flatnonzero(away < -0.7), pen="bright")
    res = d.solve(subtractive=False)
    assert res.accepted and res.added >= 1
    for s in d.lights:
        assert s.is_soft == (spots == "soft")


def test_dark_stroke_gets_a_subtractive_light_that_keeps_the_rest():
    d = _sphere_designer(backend="numpy")
    pm = d.prepared
    c0 = d.intensities()
    lit = int(np.argmax(c0))
    near = np.linalg.norm(pm.points - pm.points[lit], axis=1) < 0.12 * pm.diagonal
    d.paint(np.flatnonzero(near), pen="dark")
    res = d.solve()
    assert res.success
    assert any(s.is_subtractive for s in d.lights)
    c1 = d.intensities()
    assert np.median(c1[near] - c0[near]) < -0.05
    far = np.linalg.norm(pm.points - pm.points[lit], axis=1) > 0.4 * pm.diagonal
    assert np.mean(np.abs(c1[far] - c0[far])) < 0.03
    additive = _sphere_designer(backend="numpy")
    additive.paint(np.flatnonzero(near), pen="dark")
    additive.solve(subtractive=False)
    assert not any(s.is_subtractive for s in additive.lights)


def test_exposure_penalty_limits_new_saturation_outside_the_strokes():
    def saturated_after(gain):
        d = _sphere_designer(backend="numpy")
        pm = d.prepared
        view = (d.eye - pm.center) / np.linalg.norm(d.eye - pm.center)
        side = np.flatnonzero(np.abs(pm.normals @ view) < 0.3)[:80]
        d.paint(side, pen="bright", strength=3.0)
        c0 = d.intensities()
        d.solve(exposure_gain=gain)
        c1 = d.intensities()
        outside = np.ones(pm.n_points, bool)
        outside[side] = False
        return np.mean((c1[outside] >= 254 / 255) & (c0[outside] < 254 / 255))

    without, with_penalty = saturated_after(0.0), saturated_after(10.0)
    assert with_penalty <= without
    assert with_penalty < 0.02


@pytest.mark.parametrize("cone_to", [25.0, 60.0])
def test_the_optimisers_model_follows_a_soft_spots_moved_cone(cone_to):
    """While the optimiser moves a soft spot's cone, the model it minimises uses the
    exponent of the new cone (soft_exponent), the one the exported light carries: the
    shading of RigParameters.arrays equals the shading of the exported spotlight."""
    from crayon_vtk.model.shading import Effects, Frame, LightArrays, shade
    from crayon_vtk.solve.objective import RigParameters

    frame = Frame(np.zeros(3), 1.0)
    start = cv.Spotlight.soft(position=(0.0, 0.3, 2.0), focal_point=(0.0, 0.0, 0.0), cone_angle=40)
    params = RigParameters([start], frame, [{"cone"}])
    x = params.x0()
    x[0] = math.radians(cone_to)
    arrays, _ = params.arrays(x)
    exported = params.spotlights(x)[0]
    assert exported.is_soft and exported.cone_angle == pytest.approx(cone_to)
    assert arrays.exponent[0] == pytest.approx(soft_exponent(cone_to), rel=1e-12)
    assert arrays.exponent[0] != pytest.approx(start.exponent, rel=1e-3)  # it did change
    sphere = pv.Sphere(radius=0.5, theta_resolution=30, phi_resolution=30)
    pts, nrm = np.asarray(sphere.points), np.asarray(sphere.point_normals)
    kw = dict(effects=Effects(specular=False, cone=True, attenuation=False))
    material = cv.Material(ambient=0.0, diffuse=1.0)
    model = shade(pts, nrm, arrays, material, **kw)
    vtk_side = shade(pts, nrm, LightArrays.from_spotlights([exported], frame), material, **kw)
    lit = vtk_side > 1e-3
    assert lit.sum() > 50  # the spot lights part of the sphere
    np.testing.assert_allclose(model, vtk_side, rtol=1e-9, atol=1e-12)
