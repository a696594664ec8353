"""The rig in Mitsuba 3 (issue 30): mitsuba_scene loads, renders and lights where VTK does."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.errors import ExportError, InvalidArgumentError
from crayon_vtk.exchange.mitsuba import (
    mitsuba_falloff,
    mitsuba_scene,
    path_traced,
    spot_fit,
    to_vtk_pixels,
)
from crayon_vtk.model.spotlight import soft_exponent

try:
    import mitsuba as mi
except ImportError:  # pragma: no cover - depends on the environment
    if os.environ.get("CI") == "true":
        raise  # CI installs the test extra: a missing Mitsuba is a broken environment
    mi = None

needs_mitsuba = pytest.mark.skipif(
    mi is None, reason="mitsuba is not installed (pip install mitsuba)"
)

SIZE = 64


def _camera(z: float = 4.0) -> pv.Camera:
    camera = pv.Camera()
    camera.position = (0.0, 0.0, z)
    camera.focal_point = (0.0, 0.0, 0.0)
    camera.up = (0.0, 1.0, 0.0)
    camera.view_angle = 30.0
    return camera


@pytest.fixture(scope="module")
def sphere_designer():
    return cv.LightDesigner(pv.Sphere(theta_resolution=48, phi_resolution=48), seed=0)


def _side_spot(distance=20.0, x=1.0):
    """A spot from the +x side (and in front), aimed at the sphere's centre."""
    return cv.Spotlight(
        position=(x * distance * 0.7, 0.0, distance * 0.7),
        focal_point=(0.0, 0.0, 0.0),
        intensity=0.8,
        cone_angle=40.0,
        exponent=1.0,
    )


# -- the fall-off fit (no Mitsuba needed) ------------------------------------------------------
@pytest.mark.parametrize("cone", [20.0, 45.0, 86.4])
def test_soft_spot_fit_follows_vtk_falloff(cone):
    """A soft spot's cos^e is matched to rms 0.035; a ramp to VTK's cone edge cannot (0.14+)."""
    e = soft_exponent(cone)
    cutoff, beam, rms = spot_fit(cone, e)
    assert 0.0 <= beam < cutoff <= cone + 1e-9
    assert rms < 0.035
    theta = np.radians(np.linspace(0.0, cone, 200, endpoint=False))
    w = np.sin(theta)
    ramp = mitsuba_falloff(theta, math.radians(cone), 0.0)  # cut-off at the cone, no beam
    ramp_rms = math.sqrt(np.sum(w * (ramp - np.cos(theta) ** e) ** 2) / w.sum())
    assert ramp_rms > 2.5 * rms or cone > 80


# -- refusals (no Mitsuba needed: they come first) ---------------------------------------------
def test_subtractive_rig_refused_by_name(sphere_designer):
    d = sphere_designer
    saved = d.lights
    try:
        d.lights = [_side_spot(), _side_spot(x=-1.0).replace(intensity=-0.3)]
        with pytest.raises(
            ExportError, match=r"Mitsuba cannot carry subtractive.*light 2 \(-0\.3\)"
        ):
            mitsuba_scene(d, camera=_camera(), window_size=(SIZE, SIZE))
    finally:
        d.lights = saved


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(window_size=(0, 64)), "window width"),
        (dict(window_size="64x64"), "window_size"),
        (dict(window_size=(64, 64), spp=0), "spp"),
        (dict(window_size=(64, 64), spp=2.5), "spp"),
        (dict(window_size=(64, 64), max_depth=10**6), "max_depth"),
    ],
)
def test_bad_arguments_refused_by_name(sphere_designer, kwargs, match):
    with pytest.raises(InvalidArgumentError, match=match):
        mitsuba_scene(sphere_designer, camera=_camera(), **kwargs)


@needs_mitsuba
def test_bad_camera_refused(sphere_designer):
    with pytest.raises(InvalidArgumentError, match="camera must be"):
        mitsuba_scene(sphere_designer, camera="front", window_size=(SIZE, SIZE))


# -- loads and renders -------------------------------------------------------------------------
@needs_mitsuba
def test_scene_loads_and_renders_a_small_picture(sphere_designer):
    d = sphere_designer
    scene = mitsuba_scene(d, camera=_camera(), window_size=(SIZE, 48), spp=8)
    assert scene["integrator"] == {"type": "path", "max_depth": 8, "hide_emitters": True}
    assert scene["sensor"]["fov"] == pytest.approx(30.0)
    loaded = mi.load_dict(scene)
    image = np.array(mi.render(loaded))
    assert image.shape == (48, SIZE, 4)
    assert np.all(np.isfinite(image))
    # the sphere covers the middle, the background is empty
    assert image[24, 32, 3] > 0.99 and image[0, 0, 3] == 0.0
    assert image[24, 32, :3].max() > 0.05


@needs_mitsuba
def test_lit_side_brighter_where_the_spot_points(sphere_designer):
    """A spot from +x lights the sphere's right half in the picture, one from -x the left."""
    d = sphere_designer
    saved = d.lights
    try:
        sides = {}
        for x in (1.0, -1.0):
            d.lights = [_side_spot(x=x)]
            img = path_traced(d, camera=_camera(), window_size=(SIZE, SIZE), spp=16)
            lum, seen = img[..., :3].mean(axis=2), img[..., 3] > 0.99
            right, left = seen.copy(), seen.copy()
            right[:, : SIZE // 2 + 8] = left[:, SIZE // 2 - 8 :] = False
            sides[x] = lum[right].mean() - lum[left].mean()
    finally:
        d.lights = saved
    assert sides[1.0] > 0.2 and sides[-1.0] < -0.2, sides


@needs_mitsuba
def test_direct_light_matches_vtk_irradiance_at_the_model(sphere_designer):
    """Light far away (d >> r: 1/d^2 nearly flat), no ambient: Mitsuba's direct light is VTK's
    diffuse * I * cos to 6/255 median on the sphere (max_depth 2: no bounce)."""
    from crayon_vtk.model.render import set_scene_lights

    d = cv.LightDesigner(
        pv.Sphere(theta_resolution=48, phi_resolution=48), seed=0, material=dict(ambient=0.0)
    )
    d.lights = [_side_spot(distance=60.0).replace(cone_angle=5.0, exponent=0.0)]
    camera = _camera()
    p = pv.Plotter(off_screen=True, window_size=(SIZE, SIZE))
    d.add_to(p)
    set_scene_lights(p, d.lights)
    p.camera.DeepCopy(camera)
    p.renderer.camera_set = True
    p.renderer.ResetCameraClippingRange()
    vtk_img = np.asarray(p.screenshot(return_img=True))[:, :, :3].astype(int)
    p.close()
    img = path_traced(d, camera=camera, window_size=(SIZE, SIZE), spp=16, max_depth=2)
    ours = to_vtk_pixels(img).astype(int)
    lit = (img[..., 3] > 0.999) & (vtk_img.max(axis=2) > 20)  # the sphere's lit side
    assert lit.sum() > 300
    diff = np.abs(ours - vtk_img)[lit]
    assert np.median(diff) <= 6, np.median(diff)
