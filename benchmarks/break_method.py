"""Break one stage of the paper's method at a time and run the tests that must notice.

Each break is applied by monkeypatching inside a child process (the repository is never
changed), then pytest runs there. The run passes when every break makes its tests fail.

    python -m benchmarks.break_method                 # the five breaks of issue 11 (~1 min)
    python -m benchmarks.break_method --floors        # also no-greedy / aim-centre (~6 min)
    python -m benchmarks.break_method uniform-srn     # one break

See docs/mutation.md for what each break is and which tests catch it.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FAST_TESTS = ["tests/test_stages.py", "tests/test_shading.py", "tests/test_mesh.py"]
BARRIER_TESTS = ["tests/test_stability.py::test_intensities_at_and_beyond_the_barrier"]
FLOOR_TESTS = ["tests/test_accuracy_quick.py::test_quality_floors_hold"]


def _replace_everywhere(original, replacement) -> None:
    """Rebind ``original`` to ``replacement`` in every loaded crayon_vtk module."""
    for name, module in list(sys.modules.items()):
        if name.startswith("crayon_vtk") and module is not None:
            for attr, value in list(vars(module).items()):
                if value is original:
                    setattr(module, attr, replacement)


def _uniform_srn():
    from crayon_vtk import sampling

    original = sampling.srn_sample

    def uniform(*args, **kwargs):
        kwargs["uniform_share"] = 1.0  # every candidate equally likely
        return original(*args, **kwargs)

    _replace_everywhere(original, uniform)


def _no_falloff():
    from crayon_vtk import target

    original = target.build_target

    def step_only(*args, **kwargs):
        kwargs["falloff"] = 0.0
        return original(*args, **kwargs)

    _replace_everywhere(original, step_only)


def _central_differences():
    from crayon_vtk import solver

    def central(fun, x, f0, step):
        g = x.copy()
        for i in range(len(x)):
            e = 0 * x
            e[i] = step
            g[i] = (fun(x + e) - fun(x - e)) / (2 * step)
        return g

    _replace_everywhere(solver.paper_gradient, central)


def _no_barrier():
    from crayon_vtk.solve.objective import Objective

    init = Objective.__init__

    def without_barrier(self, backend, params, barrier_weight=0.2):
        init(self, backend, params, 0.0)  # the value and its gradient both go

    Objective.__init__ = without_barrier


def _solve_default(**changes):
    def apply():
        from crayon_vtk.solve.solver import SolveOptions

        names = [f.name for f in dataclasses.fields(SolveOptions)]
        defaults = list(SolveOptions.__init__.__defaults__)
        for key, value in changes.items():
            defaults[names.index(key)] = value
        SolveOptions.__init__.__defaults__ = tuple(defaults)

    return apply


#: name -> (what it does, patch, tests to run)
BREAKS = {
    "uniform-srn": ("SRN replaced by uniform sampling", _uniform_srn, FAST_TESTS),
    "no-falloff": ("target field's falloff removed", _no_falloff, FAST_TESTS),
    "central-differences": (
        "one-sided rules replaced by central differences",
        _central_differences,
        FAST_TESTS,
    ),
    "no-barrier": ("f_barrier removed", _no_barrier, FAST_TESTS + BARRIER_TESTS),
}
FLOOR_BREAKS = {
    "no-greedy": ("greedy stage removed", _solve_default(max_new_lights=0), FLOOR_TESTS),
    "aim-center": ("new lights aimed at the centre", _solve_default(aim="center"), FLOOR_TESTS),
}


def _child(name: str) -> int:
    import pytest

    _, patch, tests = {**BREAKS, **FLOOR_BREAKS}[name]
    patch()
    return pytest.main([*tests, "-q", "-p", "no:xvfb", "-p", "no:cacheprovider", "-rf"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="breaks to run (default: the five of issue 11)")
    ap.add_argument("--floors", action="store_true", help="also break greedy stage and aim")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return _child(args.child)
    table = {**BREAKS, **FLOOR_BREAKS}
    names = args.names or list(BREAKS) + (list(FLOOR_BREAKS) if args.floors else [])
    unnoticed = []
    for name in names:
        what = table[name][0]
        run = subprocess.run(
            [sys.executable, "-m", "benchmarks.break_method", "--child", name],
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        failed = [line for line in run.stdout.splitlines() if line.startswith("FAILED")]
        print(f"{name} ({what}): {len(failed)} failing tests")
        for line in failed:
            print("  " + line[:220])
        if run.returncode != 1:
            unnoticed.append(name)
            print(f"  NOT CAUGHT (pytest exit {run.returncode})\n" + run.stdout[-2000:])
    if unnoticed:
        print("breaks the suite did not notice: " + ", ".join(unnoticed))
    return 1 if unnoticed else 0


if __name__ == "__main__":
    sys.exit(main())
