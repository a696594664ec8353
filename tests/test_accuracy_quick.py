"""Accuracy against hidden ground-truth rigs (benchmarks/accuracy_time.py --quick, in-process).

Quality only, never wall-clock: the fast method must be as good as the paper method (within
a small tolerance), both must beat the closed-form baseline on stroke compliance, the quick
mode's quality floors must hold, and equal seeds must give equal numbers.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import pyvista as pv

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # `benchmarks` lives at the repository root
    sys.path.insert(0, str(ROOT))

from benchmarks import accuracy_time, harness  # noqa: E402

from .conftest import mesh_path  # noqa: E402

#: How much lower the fast method's mean quality may be than the paper method's.
QUALITY_TOLERANCE = 0.03


@pytest.fixture(scope="module")
def quick_results():
    """Quick mode's metrics, solved once for the module.

    {"fast" | "paper" | "baseline": [Metrics]}
    """

    def loader(name):  # skips (fails under CI=true) when the shared meshes are missing
        return pv.read(mesh_path(name))

    return accuracy_time.quick_run(loader=loader, log=lambda *_: None)


def test_quick_mode_covers_every_case(quick_results):
    n = len(accuracy_time.QUICK_MESHES) * accuracy_time.QUICK_SEEDS
    assert {k: len(v) for k, v in quick_results.items()} == {"fast": n, "paper": n, "baseline": n}
    assert all(m.n_painted > 0 for m in quick_results["fast"])


def test_fast_is_as_good_as_paper(quick_results):
    fast = accuracy_time.summarize(quick_results["fast"])
    paper = accuracy_time.summarize(quick_results["paper"])
    assert fast["quality"] >= paper["quality"] - QUALITY_TOLERANCE, (fast, paper)


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_solver_beats_baseline_on_compliance(quick_results, method):
    solver = accuracy_time.summarize(quick_results[method])
    baseline = accuracy_time.summarize(quick_results["baseline"])
    assert solver["compliance"] > baseline["compliance"], (solver, baseline)
    assert solver["quality"] > baseline["quality"], (solver, baseline)


def test_quality_floors_hold(quick_results):
    assert accuracy_time.check_floors(quick_results) == []


def test_floors_fail_the_closed_form_baseline(quick_results):
    """Compliance and GT-error floors sit past the baseline's values: a solver no better than
    it fails both, for each method (the change-outside ceiling may fail it too)."""
    as_baseline = {m: quick_results["baseline"] for m in accuracy_time.FLOORS}
    broken = accuracy_time.check_floors(as_baseline)
    for method in accuracy_time.FLOORS:
        assert any(b.startswith(f"{method}: mean compliance") for b in broken), broken
        assert any(b.startswith(f"{method}: mean relative GT error") for b in broken), broken


def test_solver_gets_closer_to_ground_truth(quick_results):
    """Every metric is finite, and the fast method moves towards the hidden rig on average."""
    for metrics in quick_results.values():
        for m in metrics:
            assert 0.0 <= m.compliance <= 1.0 and 0.0 <= m.change_outside <= 1.0
            assert m.rel_gt_error >= 0.0 and m.n_lights >= 1
    assert accuracy_time.summarize(quick_results["fast"])["rel_gt_error"] < 1.0


def test_same_seed_same_numbers(real_mesh):
    mesh_path("sacrum_vhf.ply")
    scenario = harness.Scenario("sacrum_vhf.ply", seed=1, n_extra=1)
    a, b = (harness.make_case(scenario, real_mesh) for _ in range(2))
    assert [(p.pen, p.ids.tolist()) for p in a.patches] == [
        (p.pen, p.ids.tolist()) for p in b.patches
    ]
    assert (
        harness.run_solver(a, method="fast").numbers()
        == harness.run_solver(b, method="fast").numbers()
    )
    assert harness.run_baseline(a).numbers() == harness.run_baseline(b).numbers()
    other = harness.make_case(harness.Scenario("sacrum_vhf.ply", seed=2, n_extra=1), real_mesh)
    assert [p.ids.tolist() for p in other.patches] != [p.ids.tolist() for p in a.patches]
