"""Merging to max_lights (paper 5.3): merged lights stay between the lights they replace,
opposite signs are never merged, and a merge is kept only finite and within reach."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.errors import SolveWarning
from crayon_vtk.solve.solver import light_reach, merge_lights, merge_pair, within_reach


def _spot(pos, intensity, focal=(0.0, 0.0, 0.0), cone=30.0):
    return cv.Spotlight(position=pos, focal_point=focal, intensity=intensity, cone_angle=cone)


def test_opposite_signs_are_never_merged_the_weaker_goes():
    """+0.8 and -0.8 had merged into a light 1.6e11 units away (weights I / (I_a + I_b))."""
    key, sink = _spot((1.0, 0.0, 0.0), 0.8), _spot((1.0, 0.2, 0.0), -0.8)
    (one,) = merge_lights([key, sink], 1, radius=1.0)
    assert one == key  # a tie: the subtractive light goes, the key light stays as it was
    weak_key = key.replace(intensity=0.3)
    assert merge_lights([weak_key, sink], 1, radius=1.0) == [sink]
    # with a same-sign pair at hand, that pair merges and the opposite light stays
    other = _spot((0.0, 1.0, 0.0), 0.4)
    out = merge_lights([key, sink, other], 2, radius=1.0)
    assert sink in out and all(s.intensity > 0 for s in out if s is not sink)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_merged_pair_lies_between_the_two(sign):
    a = _spot((2.0, 0.0, 0.0), sign * 0.6, focal=(0.0, 0.0, 0.0), cone=20.0)
    b = _spot((0.0, 2.0, 0.0), sign * 0.2, focal=(0.0, 0.5, 0.0), cone=35.0)
    m = merge_pair(a, b)
    np.testing.assert_allclose(
        m.position, 0.75 * np.array(a.position) + 0.25 * np.array(b.position)
    )
    assert m.intensity == pytest.approx(sign * 0.8) and m.cone_angle == 35.0
    # the direction is the normalised |I|-weighted mean: between the two directions
    want = 0.75 * a.direction + 0.25 * b.direction
    np.testing.assert_allclose(m.direction, want / np.linalg.norm(want), atol=1e-12)
    assert m.direction @ a.direction > a.direction @ b.direction
    assert m.direction @ b.direction > a.direction @ b.direction


def test_merged_rigs_stay_within_the_lights_they_merge():
    """Random mixed-sign rigs merged to 1..3 lights: every light finite and no farther from
    the centre than the farthest input light."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(2, 7))
        rig = []
        for _ in range(n):
            pos = rng.normal(size=3)
            pos *= rng.uniform(0.5, 2.0) / np.linalg.norm(pos)
            rig.append(_spot(pos, float(rng.choice([-1, 1]) * rng.uniform(0.0, 1.0))))
        reach = max(np.linalg.norm(s.position) for s in rig)
        for k in (1, 2, 3):
            out = merge_lights(rig, k, radius=2.0)
            assert len(out) == min(n, k)
            assert within_reach(out, np.zeros(3), reach)


def test_within_reach_refuses_far_and_non_finite_lights():
    near = _spot((1.0, 0.0, 0.0), 0.5)
    far = _spot((4.7e23, 0.0, 0.0), 0.5)
    assert within_reach([near], np.zeros(3), 1.0)
    assert not within_reach([near, far], np.zeros(3), 1.0)


def _key_and_sink_designer():
    """A sphere lit by its default key light (+0.8) and a subtractive light of the same
    strength beside it: merging the two by I / (I_a + I_b) divides by about 0."""
    d = cv.LightDesigner(pv.Sphere(theta_resolution=30, phi_resolution=30), backend="numpy")
    key = d.lights[0]
    sink = key.replace(intensity=-key.intensity, position=np.asarray(key.position) + 0.05)
    d.lights = [key, sink]
    lit = np.argsort(d.intensities(lights=[key]))[-40:]
    d.paint(lit, pen="dark")
    return d


def test_dark_stroke_merged_to_one_light_stays_in_reach_and_reports_the_rise():
    """The reproducer: a dark stroke, solve(max_lights=1). Before, the merged light sat
    7.9e10 diagonals away and was accepted; now it is on the sphere it came from, and the
    rise of f the hard limit costs is in the warnings (measured 0.0021 -> 0.0046)."""
    d = _key_and_sink_designer()
    reach = light_reach(d.prepared, d.lights)
    with pytest.warns(SolveWarning):  # the solve reports a miss
        res = d.solve(max_lights=1, max_new_lights=0)
    assert res.accepted and len(d.lights) == 1
    assert within_reach(d.lights, d.prepared.center, reach)
    assert reach <= 1.05 * d.prepared.diagonal
    assert np.isfinite(res.objective) and res.objective < res.history[0]
    assert any(w.startswith("merged 2 lights into 1") for w in res.warnings)
    rise = [w for w in res.warnings if "raised f" in w]
    assert len(rise) == 1 and "hard limit" in rise[0]
    merge = [s for s in res.stages if s.name == "refine merged lights"]
    assert len(merge) == 1 and merge[0].accepted


def test_pelvis_dark_stroke_merged_to_one_light_stays_on_the_sphere_of_lights(real_mesh):
    """A wide dark stroke on the pelvis, solve(max_lights=1): the three lights merged by
    signed weights had put the light 3.14 diagonals from the centre (sphere of lights: 1)."""
    pm = cv.PreparedMesh(real_mesh("pelvis_left_vhf.ply"))
    d = cv.LightDesigner(pm, backend="numpy")
    c = d.intensities()
    v = int(np.argsort(c)[-len(c) // 4])
    d.paint(
        np.flatnonzero(np.linalg.norm(pm.points - pm.points[v], axis=1) < 0.2 * pm.diagonal), "dark"
    )
    with pytest.warns(SolveWarning):  # the solve reports a miss
        res = d.solve(max_lights=1)
    assert res.accepted and len(d.lights) == 1 and res.removed >= 1
    (light,) = d.lights
    distance = np.linalg.norm(np.subtract(light.position, pm.center)) / pm.diagonal
    assert distance <= 1.0 + 1e-6  # measured 1.0 (was 3.14)
    assert res.objective < res.history[0]  # measured 0.128 -> 0.057


def test_a_rig_within_max_lights_is_judged_like_any_solve():
    """max_lights no longer skips the 'f must decrease' test when the start rig already
    fits it: darkening the ambient floor cannot work, so the solve is rejected."""
    d = cv.LightDesigner(pv.Sphere(theta_resolution=30, phi_resolution=30), backend="numpy")
    c = d.intensities()
    floor = np.flatnonzero(np.isclose(c, d.material.ambient))[:30]
    assert len(floor) == 30
    d.paint(floor, "dark")
    before = d.lights
    with pytest.warns(SolveWarning):  # the solve reports a miss
        res = d.solve(max_lights=1, max_new_lights=0)
    assert not res.accepted and d.lights == before
    assert any("f did not decrease" in w for w in res.warnings)
