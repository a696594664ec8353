"""The staged solve's structure: typed results, the problem built on the solver's side, and
scale-invariant merging."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.errors import SolveWarning
from crayon_vtk.solve.backends.numpy_backend import NumpyBackend
from crayon_vtk.solve.problem import build_problem
from crayon_vtk.solve.solver import Candidate, StagedResult, merge_lights, staged_solve


def _rig(scale: float, offset: float):
    """Four lights: A, B close together but aimed 90 degrees apart; C, D three units apart but
    aimed the same way. In world units a merge picks A+B at scale 1 and C+D at 1e-4."""
    base = [
        ((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), 0.3),
        ((0.5, 0.0, 5.0), (10.0, 0.0, 5.0), 0.25),
        ((5.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.4),
        ((5.0, 0.0, 3.0), (0.0, 0.0, 3.0), 0.1),
    ]
    return [
        cv.Spotlight(
            position=np.add(np.multiply(p, scale), offset),
            focal_point=np.add(np.multiply(f, scale), offset),
            intensity=i,
            cone_angle=30.0,
        )
        for p, f, i in base
    ]


def _signature(rig, scale, offset):
    """Scale-free description of a merged rig: sorted (intensity, unit position) rows."""
    rows = [
        (round(s.intensity, 9), *np.round((np.subtract(s.position, offset)) / scale, 6))
        for s in rig
    ]
    return sorted(rows)


@pytest.mark.parametrize("max_lights", [3, 2])
def test_merge_lights_is_scale_and_offset_invariant(max_lights):
    reference = None
    for scale, offset in [(1.0, 0.0), (1e-4, 0.0), (1e4, 0.0), (1.0, 1e6), (1e-4, 1e6)]:
        rig = merge_lights(_rig(scale, offset), max_lights, radius=10.0 * scale)
        assert len(rig) == max_lights
        sig = _signature(rig, scale, offset)
        if reference is None:
            reference = sig
        np.testing.assert_allclose(np.array(sig), np.array(reference), rtol=1e-5, atol=1e-5)
    # C and D (same direction, 0.3 sphere radii apart) merge first, at every scale.
    assert any(abs(row[0] - 0.5) < 1e-9 for row in reference)


def test_merge_lights_keeps_total_intensity():
    rig = _rig(1.0, 0.0)
    merged = merge_lights(rig, 2, radius=10.0)
    assert sum(s.intensity for s in merged) == pytest.approx(sum(s.intensity for s in rig))


def test_staged_solve_returns_a_dataclass_built_from_candidates():
    d = cv.LightDesigner(pv.Sphere(theta_resolution=24, phi_resolution=24), backend="numpy")
    pm = d.prepared
    view = d.eye - pm.center
    d.paint(np.flatnonzero(pm.normals @ (view / np.linalg.norm(view)) < -0.6), pen="bright")
    opts = cv.SolveOptions()
    problem = build_problem(
        pm,
        d.frame,
        strokes=d.pending_strokes,
        current=d.intensities(),
        material=d.material,
        eye=d.eye,
        effects=dataclasses.replace(d.effects(), cone=True),
        options=opts,
        rng=np.random.default_rng(0),
    )
    backend = NumpyBackend()
    backend.set_problem(problem.backend_problem)
    out = staged_solve(
        d.lights, [d.dofs(0)], frame=d.frame, backend=backend, problem=problem, options=opts
    )
    assert isinstance(out, StagedResult)
    assert dataclasses.is_dataclass(Candidate)
    assert out.history[0] > out.f  # the back of the sphere is dark: the solve must light it
    assert out.history[-1] == pytest.approx(out.f)
    assert all(isinstance(s, cv.Spotlight) for s in out.lights)
    assert len(out.dofs) == len(out.lights)
    assert out.added >= 1
    assert out.compliance["bright"] >= opts.compliance_floor
    names = [s.name for s in out.stages]
    assert names[0] == "move existing lights"
    assert any("add light" in n for n in names)


def test_problem_weights_follow_the_paper():
    d = cv.LightDesigner(pv.Sphere(), backend="numpy")
    d.paint(range(30), pen="dark")
    problem = build_problem(
        d.prepared,
        d.frame,
        strokes=d.pending_strokes,
        current=d.intensities(),
        material=d.material,
        eye=d.eye,
        effects=d.effects(),
        options=cv.SolveOptions(n_other=200),
        rng=np.random.default_rng(3),
    )
    bp = problem.backend_problem
    assert bp.weights[bp.groups == 0].sum() == pytest.approx(0.7)
    assert bp.weights[bp.groups == 1].sum() == pytest.approx(0.1)
    assert problem.n_hits == 30
    assert set(problem.other_ids).isdisjoint(problem.hit_ids)


def _back_stroke_designer():
    d = cv.LightDesigner(pv.Sphere(theta_resolution=24, phi_resolution=24), backend="numpy")
    view = (d.eye - d.prepared.center) / np.linalg.norm(d.eye - d.prepared.center)
    d.paint(np.flatnonzero(d.prepared.normals @ view < -0.6), pen="bright")
    return d


def test_stage_reports_progress_and_history_tell_one_story():
    d = _back_stroke_designer()
    calls = []
    res = d.solve(progress=lambda stage, fraction: calls.append((stage, fraction)))
    opts = cv.SolveOptions()
    # progress: from start to done, fractions in [0, 1] and never going back
    assert calls[0] == ("start", 0.0) and calls[-1] == ("done", 1.0)
    fractions = [f for _, f in calls]
    assert all(0.0 <= f <= 1.0 for f in fractions)
    assert all(b >= a for a, b in zip(fractions, fractions[1:]))
    names = {s for s, _ in calls}
    assert {"move existing lights", "scoring the sphere of lights (new lights)"} <= names
    assert "adding light 1" in names
    # stage reports: stage 1 first; each kept light lowered f by min_gain from the f before it
    assert res.stages[0].name == "move existing lights"
    assert res.stages[0].f_before == pytest.approx(res.history[0])
    kept = [s for s in res.stages if "add light" in s.name and s.accepted]
    assert len(kept) == res.added >= 1
    for s in kept:
        assert s.f_after < s.f_before - opts.min_gain
        assert s.evaluations > 0 and s.seconds >= 0.0
    for a, b in zip(kept, kept[1:]):
        assert b.f_before == pytest.approx(a.f_after)
    for s in res.stages:
        if "add light" in s.name and not s.accepted:
            assert s.note.startswith("deleted: f did not decrease by min_gain")
    # the history is the start, then the f of each kept stage
    assert res.history[-1] == pytest.approx(res.objective)
    assert [pytest.approx(f) for f in res.history[-len(kept) :]] == [s.f_after for s in kept]
    assert res.success and res.warnings == []


def test_unmet_threshold_is_reported_with_its_numbers():
    d = _back_stroke_designer()
    with pytest.warns(SolveWarning):  # the solve reports a miss
        res = d.solve(threshold=0.0, max_new_lights=1)
    assert not res.success
    assert any(
        w == f"threshold not reached: f = {res.objective:.4f} (T_f = 0.0)" for w in res.warnings
    )
    assert sum(1 for s in res.stages if "add light" in s.name) <= 1 + 2


def test_compliance_report_names_every_stroke_and_pen():
    d = _back_stroke_designer()
    d.paint([0, 1, 2], pen="dark")
    with pytest.warns(SolveWarning):  # the solve reports a miss
        res = d.solve()
    assert set(res.compliance) == {"stroke 0 (bright)", "stroke 1 (dark)", "bright", "dark"}
    assert all(0.0 <= v <= 1.0 for v in res.compliance.values())
    assert res.compliance["bright"] >= cv.SolveOptions().compliance_floor


def test_a_missed_stopping_test_names_the_part_that_failed():
    """The warning says which test failed, never a false inequality ("0.069 > 0.08")."""
    from crayon_vtk.solve.solver import SolveOptions, _unmet

    opts = SolveOptions()
    text = _unmet({"bright": 0.5, "dark": 0.9}, 0.069, opts)
    assert text == "strokes are not met (bright 0.50 complying, below 0.8)"
    assert "retain" not in text
    text = _unmet({"bright": 0.95}, 0.12, opts)
    assert text == "the rest of the model changed (retain error 0.120 > 0.08)"
    both = _unmet({"dark": 0.1}, 0.5, opts)
    assert both.startswith("strokes are not met (dark 0.10") and "retain error 0.500" in both
