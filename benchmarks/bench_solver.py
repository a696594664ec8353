"""Median seconds per stroke-to-lights solve, fast vs paper method, on real meshes.

Run: ``python -m benchmarks.bench_solver [--repeats N]``; writes benchmarks/results/solver.md.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import crayon_vtk as cv

from .scenarios import load_mesh, scripted_inputs

MESHES = ["pelvis_left_vhf.ply", "mount_st_helens_dem.ply"]
KINDS = ["bright", "dark", "mixed"]


def time_solves(mesh_name: str, method: str, repeats: int, backend: str = "numpy"):
    mesh = load_mesh(mesh_name)
    prepared = cv.PreparedMesh(mesh)
    rows = []
    for kind in KINDS:
        for seed in range(repeats):
            d = cv.LightDesigner(prepared, seed=seed, backend=backend)
            scripted_inputs(d, kind, seed)
            t = time.perf_counter()
            res = d.solve(method=method)
            rows.append(
                dict(
                    kind=kind,
                    seconds=time.perf_counter() - t,
                    f=res.objective,
                    added=res.added,
                    success=res.success,
                    evaluations=res.evaluations,
                    compliance=min(v for k, v in res.compliance.items() if k in ("bright", "dark")),
                )
            )
    return prepared, rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--meshes", nargs="*", default=MESHES)
    args = ap.parse_args(argv)
    lines = [
        "| mesh | triangles | method | median s/solve | max s | median f | success | min "
        "compliance (median) | lights added (mean) | evals (median) |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    ratios = []
    for name in args.meshes:
        medians = {}
        for method in ("fast", "paper"):
            pm, rows = time_solves(name, method, args.repeats)
            secs = [r["seconds"] for r in rows]
            medians[method] = statistics.median(secs)
            lines.append(
                f"| {name} | {pm.n_faces} | {method} | {medians[method]:.3f} | {max(secs):.3f} | "
                f"{statistics.median(r['f'] for r in rows):.4f} | "
                f"{sum(r['success'] for r in rows)}/{len(rows)} | "
                f"{statistics.median(r['compliance'] for r in rows):.2f} | "
                f"{statistics.mean(r['added'] for r in rows):.1f} | "
                f"{statistics.median(r['evaluations'] for r in rows):.0f} |"
            )
            print(lines[-1], flush=True)
        ratios.append(
            f"- {name}: paper / fast median time = {medians['paper'] / medians['fast']:.1f}x"
        )
    text = (
        "\n".join(
            [
                "# Solver timing (numpy backend, 2-core machine)",
                "",
                f"Scenarios: {', '.join(KINDS)} x {args.repeats} seeds per mesh.",
                "",
            ]
            + lines
            + [""]
            + ratios
        )
        + "\n"
    )
    out = Path(__file__).parent / "results" / "solver.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    print("\n".join(ratios))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
