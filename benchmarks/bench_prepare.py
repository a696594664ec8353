"""Time ``PreparedMesh`` from 10k to 5M triangles, step by step, with its progress reports.

Run: ``python -m benchmarks.bench_prepare [--sizes 10000 100000 ...] [--src LABEL=DIR ...]
[--repeat N] [--out benchmarks/results]``. Each (checkout, size) runs in a fresh interpreter
started with ``PYTHONPATH=DIR`` (default: this checkout), so its ``crayon_vtk`` is the one
timed and memory is returned between sizes. Writes ``prepare.md`` (a table per size: seconds
per step, exclusive of the steps it calls) and ``prepare.png`` (total seconds vs triangles,
log-log, one line per checkout); ``--json`` keeps the raw numbers.

Meshes: the Stanford armadillo (86k triangles, closed, genus 0) decimated to
``size / 4**m`` triangles and Loop-subdivided ``m`` times, so every size is a smooth, closed
real surface; cached as .vtp under ``$TMPDIR/crayon-bench-meshes``. 5M triangles need about
4 GB at the peak (VTK's subdivision), well inside 24 GB.

Steps are timed by wrapping the module functions of ``crayon_vtk.model.mesh`` that the
checkout has (names in :data:`STEPS`); ``polydata`` and ``locator`` are the lazy views a
designer builds next. When ``PreparedMesh`` takes ``progress``, the time of the first report
and the longest gap between two reports are kept.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIZES = (10_000, 100_000, 1_000_000, 2_000_000, 5_000_000)
MESHES = Path(os.environ.get("CRAYON_TEST_MESHES", ROOT.parent / "shared" / "meshes"))
CACHE = Path(tempfile.gettempdir()) / "crayon-bench-meshes"

#: (label, name in crayon_vtk.model.mesh or "PreparedMesh.method"); missing names are skipped.
STEPS = (
    ("read", "_read"),
    ("triangulate", "_triangles"),
    ("bounds", "_checked_diagonal"),
    ("clean: merge points", "_merge_points"),
    ("clean: unique faces", "_unique_faces"),
    ("clean", "_clean"),
    ("orient: winding", "_winding_flips"),
    ("orient: components", "_components"),
    ("orient", "_orient"),
    ("edges", "_edges"),
    ("edge table", "_EdgeTable"),
    ("face normals", "PreparedMesh._face_normals"),
    ("point normals", "PreparedMesh._point_normals"),
    ("k_v", "PreparedMesh._geometric_score"),
)

CHILD = r"""
import inspect, json, sys, time
import pyvista as pv
from crayon_vtk.model import mesh as M

steps, path = json.loads(sys.argv[1]), sys.argv[2]
data = pv.read(path)
inclusive, exclusive, stack = {}, {}, []

def wrap(owner, name, label):
    original = getattr(owner, name)
    def timed(*args, **kwargs):
        stack.append(0.0)
        t = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            spent = time.perf_counter() - t
            inner = stack.pop()
            exclusive[label] = exclusive.get(label, 0.0) + spent - inner
            if stack:
                stack[-1] += spent
            else:
                inclusive[label] = inclusive.get(label, 0.0) + spent
    setattr(owner, name, timed)

for label, name in steps:
    owner, _, attr = name.rpartition(".")
    owner = getattr(M, owner) if owner else M
    if hasattr(owner, attr):
        wrap(owner, attr, label)

reports = []
t0 = time.perf_counter()
kwargs = {}
if "progress" in inspect.signature(M.PreparedMesh).parameters:
    kwargs["progress"] = lambda stage, fraction: reports.append(
        (time.perf_counter() - t0, stage, float(fraction)))
pm = M.PreparedMesh(data, **kwargs)
total = time.perf_counter() - t0
t = time.perf_counter(); pm.polydata; polydata = time.perf_counter() - t
t = time.perf_counter(); pm.locator; locator = time.perf_counter() - t
times = [r[0] for r in reports]
print(json.dumps(dict(
    triangles=int(data.n_cells), faces=int(pm.n_faces), points=int(pm.n_points), total=total,
    steps=exclusive, polydata=polydata, locator=locator,
    first_report=times[0] if times else None,
    longest_gap=max(b - a for a, b in zip([0.0] + times, times + [total])) if times else None,
    stages=sorted({r[1] for r in reports}, key=[r[1] for r in reports].index),
)))
"""


def make_mesh(size: int) -> Path:
    """The armadillo with about ``size`` triangles, cached as .vtp; returns its path."""
    import pyvista as pv

    path = CACHE / f"armadillo_{size}.vtp"
    if path.exists():
        return path
    CACHE.mkdir(parents=True, exist_ok=True)
    base = pv.read(MESHES / "stanford_armadillo.ply").triangulate().clean()
    rounds = 0
    while size / 4**rounds > base.n_cells:
        rounds += 1
    coarse = (
        base.decimate(1.0 - size / 4**rounds / base.n_cells)
        if rounds or size < base.n_cells
        else base
    )
    mesh = coarse.subdivide(rounds, "loop") if rounds else coarse
    mesh.save(path)
    return path


def run_one(src: Path, size: int) -> dict:
    """One timed preparation of the ``size`` mesh by the checkout in ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src), PYTHONWARNINGS="ignore")
    out = subprocess.run(
        [sys.executable, "-c", CHILD, json.dumps(STEPS), str(make_mesh(size))],
        cwd=tempfile.gettempdir(),
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    if out.returncode != 0:
        raise RuntimeError(f"{src} at {size}: {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def median_run(runs: list[dict]) -> dict:
    """The run with the median total (its steps stay consistent with each other)."""
    return sorted(runs, key=lambda r: r["total"])[len(runs) // 2]


def table(results: dict[str, dict[int, dict]], size: int) -> list[str]:
    """Markdown lines: seconds per step at ``size`` for each checkout."""
    labels = list(results)
    rows = [label for label, _ in STEPS]
    lines = [
        f"### {size:,} triangles",
        "",
        "| step | " + " | ".join(f"{lab} s" for lab in labels) + " |",
        "|---|" + "---:|" * len(labels),
    ]

    def cell(label, key):
        r = results[label].get(size)
        return "" if r is None or key not in r["steps"] else f"{r['steps'][key]:.3f}"

    for row in rows:
        cells = [cell(lab, row) for lab in labels]
        if any(cells):
            lines.append(f"| {row} | " + " | ".join(cells) + " |")
    for key, name in (
        ("total", "**PreparedMesh total**"),
        ("polydata", "polydata (lazy)"),
        ("locator", "locator (lazy)"),
        ("first_report", "first progress report"),
        ("longest_gap", "longest gap between reports"),
    ):
        cells = []
        for lab in labels:
            value = results[lab].get(size, {}).get(key)
            cells.append("none" if value is None else f"{value:.3f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    first = results[labels[0]].get(size, {})
    lines += [
        "",
        f"{first.get('faces', 0):,} faces and {first.get('points', 0):,} points after cleaning.",
        "",
    ]
    return lines


def summary(results: dict[str, dict[int, dict]], sizes) -> list[str]:
    labels = list(results)
    lines = [
        "| triangles | "
        + " | ".join(f"{lab} s" for lab in labels)
        + (" | speed-up |" if len(labels) > 1 else " |"),
        "|---:|" + "---:|" * (len(labels) + (len(labels) > 1)),
    ]
    for size in sizes:
        totals = [results[lab].get(size, {}).get("total") for lab in labels]
        cells = ["" if t is None else f"{t:.2f}" for t in totals]
        if len(labels) > 1 and None not in totals[:1] + totals[-1:]:
            cells.append(f"{totals[0] / totals[-1]:.1f}x")
        lines.append(f"| {size:,} | " + " | ".join(cells) + " |")
    return lines


def plot(results: dict[str, dict[int, dict]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    for label, runs in results.items():
        sizes = sorted(runs)
        ax.loglog(sizes, [runs[s]["total"] for s in sizes], "o-", label=f"{label}: PreparedMesh")
        if all(runs[s].get("first_report") is not None for s in sizes):
            ax.loglog(
                sizes,
                [runs[s]["first_report"] for s in sizes],
                "x--",
                label=f"{label}: first progress report",
            )
    ax.axhline(3.0, color="grey", lw=0.8, ls=":")
    ax.text(1.1e4, 3.3, "3 s", color="grey")
    ax.set_xlabel("triangles")
    ax.set_ylabel("seconds (2 cores)")
    ax.set_title("PreparedMesh: time vs mesh size (subdivided armadillo)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--src", action="append", default=[], metavar="LABEL=DIR")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="folder for prepare.md/png")
    parser.add_argument("--json", type=Path, default=None, help="write the raw numbers here")
    parser.add_argument(
        "--load",
        type=Path,
        action="append",
        default=[],
        help="raw numbers of an earlier run to show first (its labels)",
    )
    parser.add_argument("--note", default="", help="a line for the markdown header")
    args = parser.parse_args(argv)
    sources = [s.split("=", 1) for s in args.src] or [["this checkout", str(ROOT)]]
    results: dict[str, dict[int, dict]] = {}
    for path in args.load:
        for label, runs in json.loads(path.read_text()).items():
            results[label] = {int(k): v for k, v in runs.items()}
    for label, src in sources:
        results[label] = {}
        for size in args.sizes:
            runs = [run_one(Path(src), size) for _ in range(args.repeat)]
            results[label][size] = best = median_run(runs)
            print(
                f"{label:>14} {size:>9,} tris  {best['total']:7.2f} s  "
                f"first report {best['first_report']}",
                flush=True,
            )
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    sizes = sorted({s for runs in results.values() for s in runs})
    lines = ["# PreparedMesh: time vs mesh size (issue 28, item 3)", ""]
    if args.note:
        lines += [args.note, ""]
    lines += summary(results, sizes) + [""]
    for size in sizes:
        lines += table(results, size)
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "prepare.md").write_text(text + "\n")
        plot(results, args.out / "prepare.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
