"""The look metrics (benchmarks/look.py) on hand-made scenes with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from benchmarks import look
from crayon_vtk.errors import InvalidArgumentError
from crayon_vtk.model.camera import world_to_display

#: Eye above and in front of the unit plane z = 0 (x, y in [-1, 1]).
EYE = np.array([0.0, -1.5, 2.5])
#: A dim light with no cone (positional, 120 degrees), high above the plane.
FILL = cv.Spotlight(position=(0, 0, 3), focal_point=(0, 0, 0), intensity=0.4, cone_angle=120)


def _spot(cone=20.0, exponent=1.0, intensity=0.4, x=0.0) -> cv.Spotlight:
    """A spot 1 above the plane at ``(x, 0)``, aimed straight down."""
    return cv.Spotlight(
        position=(x, 0, 1),
        focal_point=(x, 0, 0),
        intensity=intensity,
        cone_angle=cone,
        exponent=exponent,
    )


@pytest.fixture(scope="module")
def plane():
    return cv.PreparedMesh(pv.Plane(i_size=2, j_size=2, i_resolution=160, j_resolution=160))


def _metrics(prepared, lights, bright=(), dark=(), start=(FILL,), eye=EYE, **kw):
    return look.look_metrics(
        prepared, cv.Material(), list(start), list(lights), eye, bright, dark, **kw
    )


def _edge_length_px(prepared, spot, eye) -> tuple:
    """``(visible length in pixels of the spot's edge on the plane, model diameter px)``."""
    r = look.LookRenderer(prepared, cv.Material(), eye)
    try:
        t = np.linspace(0.0, 2.0 * math.pi, 2001)
        radius = math.tan(math.radians(spot.cone_angle))
        x0 = spot.position[0]
        ring = np.c_[x0 + radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)]
        on = (np.abs(ring[:, 0]) <= 1) & (np.abs(ring[:, 1]) <= 1)
        xy = world_to_display(ring, r.plotter.renderer, r.window_size)[:, :2]
        steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        length = float(steps[on[1:] & on[:-1]].sum())
        diameter = 2.0 * math.sqrt(np.count_nonzero(r.mask) / math.pi)
    finally:
        r.close()
    return length, diameter


def test_hard_spot_seam_is_its_visible_edge_length(plane):
    spot = _spot(cone=20.0)
    m = _metrics(plane, [FILL, spot])
    length, diameter = _edge_length_px(plane, spot, EYE)
    assert m["diameter_px"] == pytest.approx(diameter)
    assert m["seam"] == pytest.approx(length / diameter, rel=0.03)
    assert m["seam"] > 0.5
    assert m["seam_start"] == 0.0
    assert m["seam_incl_strokes"] == m["seam"]


def test_half_visible_spot_counts_only_the_edge_on_the_model(plane):
    spot = _spot(cone=20.0, x=1.0)  # centred on the plane's border: half the disc is off it
    m = _metrics(plane, [FILL, spot])
    length, diameter = _edge_length_px(plane, spot, EYE)
    full, _ = _edge_length_px(plane, _spot(cone=20.0), EYE)
    assert length < 0.6 * full
    assert m["seam"] == pytest.approx(length / diameter, rel=0.03)


def test_soft_spot_has_no_seam(plane):
    hard = _metrics(plane, [FILL, _spot(cone=40.0, exponent=1.0)])
    # cos(40 deg)**20 * 0.4 * 0.9 * cos(40 deg) < 1/255: the light fades out before the cone
    soft = _metrics(plane, [FILL, _spot(cone=40.0, exponent=20.0)])
    assert hard["seam"] > 1.0
    assert soft["seam"] < 0.02


def test_strokes_over_the_edge_hide_the_seam(plane):
    spot = _spot(cone=20.0)
    rho = np.hypot(plane.points[:, 0], plane.points[:, 1])
    edge = math.tan(math.radians(20.0))
    ring = np.flatnonzero(np.abs(rho - edge) < 0.06)
    bright = _metrics(plane, [FILL, spot], bright=ring)
    dark = _metrics(plane, [FILL, spot], dark=ring)
    assert bright["seam"] < 0.03
    assert dark["seam"] < 0.03
    assert bright["seam_incl_strokes"] > 0.5


def test_blown_out_rig_is_new_saturation(plane):
    blown = FILL.replace(intensity=1.5)  # 0.1 + 0.9 * 1.5 * n.l > 1 everywhere (n.l > 0.9)
    m = _metrics(plane, [blown])
    assert m["saturated_start_pct"] == 0.0
    assert m["new_saturation_pct"] > 99.0
    assert m["contrast_kept"] < 0.05
    assert _metrics(plane, [FILL])["new_saturation_pct"] == 0.0


def test_bright_strokes_are_not_new_saturation(plane):
    half = np.flatnonzero(plane.points[:, 0] < 0)
    m = _metrics(plane, [FILL.replace(intensity=1.5)], bright=half)
    # Half the plane is painted bright; its dilated border takes a few more pixels.
    assert 40.0 < m["new_saturation_pct"] < 50.0
    dark = _metrics(plane, [FILL.replace(intensity=1.5)], dark=half)
    assert dark["new_saturation_pct"] > 99.0


@pytest.fixture(scope="module")
def sphere():
    return cv.PreparedMesh(pv.Sphere(theta_resolution=120, phi_resolution=120))


def test_contrast_scales_with_the_diffuse_light(sphere):
    eye = sphere.center + 1.5 * sphere.diagonal * np.array([0.0, -1.0, 0.3])
    dim = cv.Spotlight(
        position=tuple(eye), focal_point=tuple(sphere.center), intensity=0.45, cone_angle=120
    )
    # Twice the light, no clipping (0.1 + 0.9 * 0.9 < 1): twice the shading's local contrast,
    # less the 8-bit quantisation that both pictures share.
    m = _metrics(sphere, [dim.replace(intensity=0.9)], start=[dim], eye=eye)
    assert m["contrast_kept"] == pytest.approx(2.0, rel=0.05)
    assert m["new_saturation_pct"] == 0.0
    same = _metrics(sphere, [dim], start=[dim], eye=eye)
    assert same["contrast_kept"] == 1.0
    assert same["seam"] == 0.0


def test_seam_mask_needs_a_lit_neighbour_inside_the_cone():
    model = np.ones((20, 20), bool)
    base = np.full((20, 20), 0.2)
    base[:, 10:] = 0.6  # a step at column 10
    wide = base.copy()
    wide[:, 8:10] = 0.6  # widening lights two columns outside the step
    seam = look.seam_mask(base, wide, model)
    assert seam[:, 9].all() and np.count_nonzero(seam) == 20
    # A step between two pixels that both gain (both outside the cone) is shading, not a seam.
    shaded = base.copy()
    shaded[:, 9] = 0.3
    assert np.array_equal(look.seam_mask(shaded, wide, model), seam)
    # A shading step that widening does not reach is no seam.
    assert not look.seam_mask(base, base, model).any()
    # A step smaller than 4/255 is invisible.
    faint = np.where(base > 0.3, 0.2 + 3.0 / 255.0, 0.2)
    faint_wide = faint.copy()
    faint_wide[:, 8:10] += 0.1
    assert not look.seam_mask(faint, faint_wide, model).any()
    # Background pixels are never seam pixels nor lit neighbours.
    off = model.copy()
    off[:, 10:] = False
    assert not look.seam_mask(base, wide, off).any()


def test_local_contrast_ignores_background():
    lum = np.zeros((9, 9))
    lum[:, 5:] = 1.0  # background (not model) is bright: it must not count as contrast
    model = np.zeros((9, 9), bool)
    model[:, :5] = True
    c = look.local_contrast(np.where(model, 0.3, lum), model)
    assert np.nanmax(c) == pytest.approx(0.0, abs=1e-6)
    assert np.isnan(c[:, 5:]).all()


def test_widened_leaves_omni_lights_and_caps_at_90():
    lights = [_spot(cone=20.0), _spot(cone=89.0), FILL]
    assert [s.cone_angle for s in look.widened(lights, 3.0)] == [23.0, 90.0, 120.0]


def test_bad_eye_is_a_named_error(plane):
    with pytest.raises(InvalidArgumentError):
        look.LookRenderer(plane, cv.Material(), [0.0, np.nan, 1.0])


def test_reference_reuse_gives_the_same_numbers(plane):
    ring = np.flatnonzero(np.hypot(plane.points[:, 0], plane.points[:, 1]) < 0.2)
    rig = [FILL.replace(intensity=0.8), _spot(cone=30.0)]  # the disc is blown out
    ref = look.look_reference(plane, cv.Material(), [FILL], EYE, ring, [])
    fresh = _metrics(plane, rig, bright=ring)
    reused = _metrics(plane, rig, bright=ring, reference=ref)
    assert reused == fresh
    assert fresh["seam"] > 0.5 and fresh["new_saturation_pct"] > 10.0
    with pytest.raises(InvalidArgumentError):
        _metrics(plane, rig, reference=ref, window_size=(200, 200))


def test_case_look_on_a_harness_case(real_mesh):
    from benchmarks import harness

    case = harness.make_case(harness.Scenario("sacrum_vhf.ply", 1, 1), loader=real_mesh)
    same = look.case_look(case, case.start_lights)
    assert same["seam"] == same["seam_start"] == 0.0
    assert same["new_saturation_pct"] == 0.0
    assert same["contrast_kept"] == 1.0
    painted = case.painted
    direct = look.look_metrics(
        case.prepared,
        cv.Material(),
        case.start_lights,
        case.gt_lights,
        case.eye,
        np.flatnonzero(painted > 0),
        np.flatnonzero(painted < 0),
    )
    assert look.case_look(case, case.gt_lights) == direct
    # The hidden rig's extra spot is a hard 12-25 degree cone: its edge shows on the model.
    assert direct["seam"] > 0.1
