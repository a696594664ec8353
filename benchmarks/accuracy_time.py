"""What accuracy costs in time: a one-knob-at-a-time sweep of the solver against hidden rigs.

Run ``python -m benchmarks.accuracy_time`` (full sweep, 10-25 minutes on 2 cores) or
``python -m benchmarks.accuracy_time --quick`` (CI: a few scenarios on two small meshes,
fast vs paper vs baseline, checks the quality floors and exits non-zero if one is broken).

The full run writes ``benchmarks/results/accuracy_time.md``, ``quality_vs_time.png`` and
``time_vs_mesh_size.png``. Scenarios and metrics are those of :mod:`benchmarks.harness`.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import harness

RESULTS = Path(__file__).resolve().parent / "results"

#: Mesh of the knob sweep (29.8k triangles, genus 1, a medical model like the paper's).
SWEEP_MESH = "pelvis_left_vhf.ply"
#: Meshes of the method x mesh-size scaling, 5k to 304k triangles.
SCALING_MESHES = [
    "sacrum_5k",
    "sacrum_vhf.ply",
    "pelvis_left_vhf.ply",
    "stanford_bunny.ply",
    "stanford_armadillo.ply",
    "mount_st_helens_dem.ply",
]
SWEEP_SEEDS = 10
SCALING_SEEDS = 6

#: One knob at a time from the defaults (fast method, numpy backend, SolveOptions defaults).
KNOBS = {
    "n_other": [250, 500, 1000, 4000, 8000],
    "n_bins": [50, 100, 200, 800, 1600],
    "visibility": ["off", "rays"],
    "tol": [1e-4, 3e-5, 3e-7],
    "max_iter": [10, 20, 30, 120],
}

#: Quick mode (CI): meshes and seeds; every case is solved by fast, paper and the baseline.
QUICK_MESHES = ["sacrum_5k", "sacrum_vhf.ply"]
QUICK_SEEDS = 3

#: Quality floors of quick mode, on the mean over its six cases (never on time): the
#: closed-form baseline's numbers on the same cases plus a margin. With the soft default rig
#: (ca4ad9d on): baseline compliance 0.859, rel. GT error 0.967, change outside 0.153; the
#: solver (fast / paper) 0.991 / 0.994, 0.839 / 0.902, 0.059 / 0.067. Without the greedy
#: stage, or with new lights aimed at the centre, a floor breaks
#: (``python -m benchmarks.break_method --floors``; docs/mutation.md).
FLOORS = {
    "fast": {"compliance": 0.97, "rel_gt_error": 0.88, "change_outside": 0.10},
    "paper": {"compliance": 0.96, "rel_gt_error": 0.94, "change_outside": 0.10},
}


@dataclass(frozen=True)
class Variant:
    """One solver setting: a label, the knob it varies, and what to pass to the designer."""

    label: str
    knob: str
    value: object
    backend: str = "numpy"
    options: dict = field(default_factory=dict)
    baseline: bool = False

    def run(self, case) -> harness.Metrics:
        if self.baseline:
            return harness.run_baseline(case)
        return harness.run_solver(case, backend=self.backend, label=self.label, **self.options)


DEFAULT = Variant("default (fast)", "default", "-", options={"method": "fast"})
PAPER = Variant("method=paper", "method", "paper", options={"method": "paper"})
BASELINE = Variant("baseline (closed form)", "method", "baseline", baseline=True)


def gpu_available() -> bool:
    """Whether ``make_backend("gpu", n)`` works here (a GL context can be created)."""
    try:
        from crayon_vtk.solve.backends import make_backend

        backend = make_backend("gpu", 1000)
    except Exception:  # noqa: BLE001 - any failure means: not available
        return False
    backend.close()
    return True


def sweep_variants(gpu: bool) -> list:
    """The knob sweep: defaults, each knob varied alone, the paper method, the baseline."""
    out = [DEFAULT, PAPER, BASELINE]
    for knob, values in KNOBS.items():
        for v in values:
            out.append(Variant(f"{knob}={v}", knob, v, options={"method": "fast", knob: v}))
    if gpu:
        out.append(
            Variant("backend=gpu", "backend", "gpu", backend="gpu", options={"method": "fast"})
        )
    return out


# -- aggregation ------------------------------------------------------------------------------
@dataclass
class Row:
    """Aggregate of one variant over a set of cases."""

    mesh: str
    triangles: int
    variant: Variant
    metrics: list

    def mean(self, name: str) -> float:
        vals = [getattr(m, name) for m in self.metrics]
        return float(np.nanmean(vals)) if vals else math.nan

    @property
    def quality(self) -> float:
        return float(np.mean([m.quality for m in self.metrics]))

    @property
    def median_seconds(self) -> float:
        return float(statistics.median(m.seconds for m in self.metrics))

    @property
    def max_seconds(self) -> float:
        return float(max(m.seconds for m in self.metrics))

    @property
    def seconds_per_evaluation(self) -> float:
        """Median over scenarios of solve seconds per objective evaluation (0 evaluations: nan)."""
        vals = [m.seconds / m.evaluations for m in self.metrics if m.evaluations > 0]
        return float(statistics.median(vals)) if vals else math.nan

    @property
    def min_compliance(self) -> float:
        return float(min(m.compliance for m in self.metrics))

    @property
    def success_rate(self) -> float:
        return float(np.mean([m.success for m in self.metrics]))


def run_rows(cases, variants, mesh: str, log=print) -> list:
    """Solve every case with every variant; one :class:`Row` per variant."""
    rows = []
    tri = cases[0].prepared.n_faces
    for v in variants:
        metrics = [v.run(c) for c in cases]
        rows.append(Row(mesh, tri, v, metrics))
        r = rows[-1]
        log(
            f"  {mesh:24s} {v.label:26s} compliance {r.mean('compliance'):.3f}  relGT "
            f"{r.mean('rel_gt_error'):.3f}  "
            f"quality {r.quality:.3f}  lights {r.mean('n_lights'):.1f}  median "
            f"{r.median_seconds:.3f} s"
        )
    return rows


def pareto(points) -> list:
    """Indices of the non-dominated ``(seconds, quality)`` points, by increasing time."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], -points[i][1]))
    front, best = [], -math.inf
    for i in idx:
        if points[i][1] > best:
            front.append(i)
            best = points[i][1]
    return front


def fit_exponent(sizes, seconds) -> float:
    """Slope of ``log(seconds)`` against ``log(size)`` (least squares)."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


# -- report -----------------------------------------------------------------------------------
def git_state() -> str:
    """Short commit of the checkout and the package files with uncommitted edits, if any
    (``$CRAYON_BENCH_COMMIT`` overrides it for runs from an exported snapshot)."""
    root = Path(__file__).resolve().parents[1]

    def git(*args):
        return subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, check=False
        ).stdout.strip()

    if os.environ.get("CRAYON_BENCH_COMMIT"):  # a run from an exported snapshot of that commit
        return os.environ["CRAYON_BENCH_COMMIT"]
    commit = git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = [
        line[3:] for line in git("status", "--porcelain", "--", "crayon_vtk", "glsl").splitlines()
    ]
    return commit + (f" + uncommitted changes in {', '.join(dirty)}" if dirty else "")


def _fmt(x, digits=3) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


TABLE_HEAD = (
    "| mesh | triangles | setting | compliance (mean) | min | bright | dark | change outside | "
    "rel. GT error | quality | Δ quality vs default (± s.e.) | lights | success | evaluations "
    "(median) | "
    "median s | max s | time / paper |\n"
    "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
)


def paired_delta(r: Row, ref: Row) -> tuple:
    """Mean and standard error of the per-scenario quality difference ``r - ref``."""
    d = np.array([a.quality - b.quality for a, b in zip(r.metrics, ref.metrics)])
    se = float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else math.nan
    return float(d.mean()), se


def table_line(r: Row, paper_seconds: float, ref: Row) -> str:
    ratio = r.median_seconds / paper_seconds if paper_seconds > 0 else math.nan
    delta, se = paired_delta(r, ref)
    label = r.variant.label + (
        " (= default: identical numbers)" if r is not ref and equivalent(r, ref) else ""
    )
    evals = statistics.median(m.evaluations for m in r.metrics)
    return (
        f"| {r.mesh} | {r.triangles} | {label} | {_fmt(r.mean('compliance'))} | "
        f"{_fmt(r.min_compliance, 2)} | "
        f"{_fmt(r.mean('compliance_bright'))} | {_fmt(r.mean('compliance_dark'))} | "
        f"{_fmt(r.mean('change_outside'))} | "
        f"{_fmt(r.mean('rel_gt_error'))} | {_fmt(r.quality)} | {delta:+.3f} ± {_fmt(se)} | "
        f"{_fmt(r.mean('n_lights'), 1)} | "
        f"{r.success_rate:.0%} | {evals:.0f} | {r.median_seconds:.3g} | {r.max_seconds:.3g} | "
        f"{ratio:.2g}x |"
    )


def _paper_seconds(rows) -> float:
    return next(
        r.median_seconds for r in rows if r.variant.knob == "method" and r.variant.value == "paper"
    )


def quick_subset(scaling) -> dict:
    """The quick mode's cases inside the full run: {method: list of Metrics} (seeds below
    :data:`QUICK_SEEDS` on :data:`QUICK_MESHES`, the same cases quick mode solves)."""
    out = {"fast": [], "paper": [], "baseline": []}
    for r in scaling:
        if r.mesh in QUICK_MESHES:
            out[_method_of(r)] += r.metrics[:QUICK_SEEDS]
    return out


def write_markdown(path: Path, sweep, scaling, exponents, front, header: dict) -> None:
    lines = ["# Accuracy vs time (ground-truth harness)", ""]
    lines += [f"- {k}: {v}" for k, v in header.items()]
    lines += [
        "",
        (
            "Metrics are means over the scenarios except seconds (median and max of the solve). "
            "Δ quality vs default = mean over the same scenarios of (this row's quality - the "
            "default "
            "fast row's quality on that mesh), ± its standard error: differences inside ~2 s.e. "
            "are noise. "
            "quality = (compliance + 1 - rel. GT error) / 2. time / paper = median seconds over "
            "the paper "
            "method's median seconds on the same mesh in this run. success = the solver's own "
            "verdict "
            "(threshold, compliance floor and retain tolerance reached)."
        ),
        "",
    ]
    lines += [
        f"## Knob sweep on {SWEEP_MESH} (one knob at a time from the defaults)",
        "",
        TABLE_HEAD,
    ]
    ps, ref = _paper_seconds(sweep), sweep[0]
    lines += [table_line(r, ps, ref) for r in sweep]
    lines += [
        "",
        "Pareto front (quality vs median seconds, knob sweep): "
        + ", ".join(
            f"{sweep[i].variant.label} ({sweep[i].median_seconds:.3f} s, {sweep[i].quality:.3f})"
            for i in front
        ),
        "",
    ]
    lines += ["## Method x mesh size", "", TABLE_HEAD]
    by_mesh: dict = {}
    for r in scaling:
        by_mesh.setdefault(r.mesh, []).append(r)
    for rows in by_mesh.values():
        ps = _paper_seconds(rows)
        lines += [table_line(r, ps, rows[0]) for r in rows]
    lines += [
        "",
        "Fitted exponent of time vs triangles (t ~ n^k, least squares in log-log over the six "
        "meshes): "
        + ", ".join(f"{m}: k = {k:.2f}" for m, k in exponents.items())
        + " (per solve: median seconds; per evaluation: median of seconds / objective "
        "evaluations).",
        "",
    ]
    subset = quick_subset(scaling)
    if all(subset.values()):
        lines += [
            f"## Quick-mode cases ({', '.join(QUICK_MESHES)}, seeds 0-{QUICK_SEEDS - 1}): where "
            "its floors come from",
            "",
        ]
        lines += [f"- {m}: " + summary_line(summarize(ms)) for m, ms in subset.items()]
        lines += ["- floors in force: " + floors_line(), ""]
    path.write_text("\n".join(lines) + "\n")


CSV_FIELDS = ["section", "mesh", "triangles", "setting"]


def write_cases_csv(path: Path, sweep, scaling, header: dict) -> None:
    """Per-scenario metrics of every row (one line per solve), after ``# key: value`` lines
    holding ``header``; :func:`read_cases_csv` rebuilds the rows (``--replot``)."""
    import csv

    metric_fields = list(harness.Metrics.__dataclass_fields__)
    with path.open("w", newline="") as fh:
        for k, v in header.items():
            fh.write(f"# {k}: {v}\n")
        w = csv.writer(fh)
        w.writerow(CSV_FIELDS + metric_fields + ["quality"])
        for section, rows in (("sweep", sweep), ("scaling", scaling)):
            for r in rows:
                for m in r.metrics:
                    vals = [getattr(m, k) for k in metric_fields] + [m.quality]
                    w.writerow(
                        [section, r.mesh, r.triangles, r.variant.label]
                        + [repr(v) if isinstance(v, float) else v for v in vals]
                    )


def read_cases_csv(path: Path):
    """``(header, sweep, scaling)`` from a file :func:`write_cases_csv` wrote."""
    import csv

    header, body = {}, []
    for line in path.read_text().splitlines():
        if line.startswith("# "):
            k, _, v = line[2:].partition(": ")
            if not k.startswith("tables and plots rewritten"):
                header[k] = v
        else:
            body.append(line)
    variants = {v.label: v for v in sweep_variants(True) + [DEFAULT, PAPER, BASELINE]}
    types = {k: f.type for k, f in harness.Metrics.__dataclass_fields__.items()}
    cast = {"float": float, "int": int, "str": str, "bool": lambda x: x == "True"}
    rows: dict = {}
    for rec in csv.DictReader(body):
        m = harness.Metrics(**{k: cast[types[k]](rec[k]) for k in types})
        key = (rec["section"], rec["mesh"], rec["setting"])
        if key not in rows:
            rows[key] = Row(rec["mesh"], int(rec["triangles"]), variants[rec["setting"]], [])
        rows[key].metrics.append(m)
    sweep = [r for (sec, _, _), r in rows.items() if sec == "sweep"]
    scaling = [r for (sec, _, _), r in rows.items() if sec == "scaling"]
    return header, sweep, scaling


def plot_quality_vs_time(path: Path, sweep, front) -> None:
    """Quality against median seconds: one polyline per knob through the defaults (star),
    error bars of the paired difference to the default, the other settings as diamonds and
    the Pareto front (dashed). Rows identical to the default are not drawn again."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 6), dpi=90)
    default = sweep[0]
    colors = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"])
    for knob in KNOBS:
        rows = [r for r in sweep if r.variant.knob == knob and not equivalent(r, default)]
        if knob != "visibility":
            rows.append(default)
        rows.sort(key=lambda r: _knob_value(r, knob))
        color = next(colors)
        ax.plot(
            [r.median_seconds for r in rows],
            [r.quality for r in rows],
            "-",
            color=color,
            lw=1,
            label=knob,
        )
        for r in rows:
            if r is default:
                continue
            se = paired_delta(r, default)[1]
            ax.errorbar(
                r.median_seconds, r.quality, yerr=se, fmt="o", color=color, ms=4, capsize=2, lw=0.8
            )
            ax.annotate(
                str(r.variant.value),
                (r.median_seconds, r.quality),
                fontsize=6.5,
                color=color,
                xytext=(3, -9),
                textcoords="offset points",
            )
    for r in sweep:
        if r.variant.knob in ("method", "backend") and not r.variant.baseline:
            ax.errorbar(
                r.median_seconds,
                r.quality,
                yerr=paired_delta(r, default)[1],
                fmt="D",
                color="k",
                ms=5,
                capsize=2,
            )
            ax.annotate(
                r.variant.label,
                (r.median_seconds, r.quality),
                fontsize=7,
                xytext=(4, 4),
                textcoords="offset points",
            )
    ax.scatter(
        default.median_seconds,
        default.quality,
        marker="*",
        s=160,
        c="k",
        zorder=5,
        label="defaults",
    )
    fx, fy = zip(
        *(
            (sweep[i].median_seconds, sweep[i].quality)
            for i in front
            if not sweep[i].variant.baseline
        )
    )
    ax.step(
        fx,
        fy,
        where="post",
        color="gray",
        lw=1.5,
        ls="--",
        label="Pareto front (solver settings)",
        zorder=2,
    )
    base = next((r for r in sweep if r.variant.baseline), None)
    if base is not None:
        ax.text(
            0.01,
            0.02,
            f"closed-form baseline: quality {base.quality:.3f} at {base.median_seconds * 1e3:.2g} "
            "ms "
            "(below the plotted range)",
            transform=ax.transAxes,
            fontsize=7.5,
        )
    ax.set_xscale("log")
    ax.set_xlabel("median seconds per solve (log)")
    ax.set_ylabel("quality = (compliance + 1 - rel. GT error) / 2")
    ax.set_title(
        f"Accuracy vs time, {SWEEP_MESH}, {len(default.metrics)} hidden rigs, one knob at a time"
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_time_vs_mesh(path: Path, scaling, exponents) -> None:
    """Log-log time against triangles for fast and paper: per solve (left, annotated with the
    solver's success rate, which drives the number of stages) and per evaluation (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), dpi=90)
    for ax, per_eval in zip(axes, (False, True)):
        for method, style in (("fast", "o-"), ("paper", "s-")):
            rows = sorted(
                (r for r in scaling if _method_of(r) == method), key=lambda r: r.triangles
            )
            n = np.array([r.triangles for r in rows], float)
            t = np.array(
                [r.seconds_per_evaluation * 1e3 if per_eval else r.median_seconds for r in rows]
            )
            k = exponents[f"{method} per evaluation" if per_eval else method]
            (line,) = ax.plot(n, t, style, label=f"{method}: t ~ n^{k:.2f}")
            c = np.exp(np.mean(np.log(t) - k * np.log(n)))
            ax.plot(n, c * n**k, ":", color=line.get_color(), lw=1)
            if not per_eval:
                for r, x, y in zip(rows, n, t):
                    ax.annotate(
                        f"{r.success_rate:.0%}",
                        (x, y),
                        fontsize=6.5,
                        color=line.get_color(),
                        xytext=(3, 3),
                        textcoords="offset points",
                    )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("triangles")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("median seconds per solve")
    axes[0].set_title("per solve (labels: solver success rate)", fontsize=9)
    axes[1].set_ylabel("median ms per objective evaluation")
    axes[1].set_title("per evaluation (solve seconds / evaluations)", fontsize=9)
    fig.suptitle("Solve time vs mesh size (numpy backend, 2 cores)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _knob_value(r: Row, knob: str):
    """The value of ``knob`` a row ran with (SolveOptions' default where it did not set it)."""
    from crayon_vtk.solve.solver import SolveOptions

    return r.variant.options.get(knob, getattr(SolveOptions(), knob))


def _method_of(r: Row) -> str:
    return "baseline" if r.variant.baseline else r.variant.options.get("method", "fast")


# -- runs -------------------------------------------------------------------------------------
def full_run(
    out_dir: Path = RESULTS,
    sweep_seeds: int = SWEEP_SEEDS,
    scaling_seeds: int = SCALING_SEEDS,
    meshes=None,
    log=print,
) -> dict:
    """The whole sweep; writes the markdown table and both plots into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    gpu = gpu_available()
    log(f"GPU backend available: {gpu}")
    cases = harness.cases(SWEEP_MESH, range(sweep_seeds))
    sweep = run_rows(cases, sweep_variants(gpu), SWEEP_MESH, log)
    scaling = []
    for mesh in meshes or SCALING_MESHES:
        mc = harness.cases(mesh, range(scaling_seeds))
        scaling += run_rows(mc, [DEFAULT, PAPER, BASELINE], mesh, log)
    header = {
        "commit": git_state(),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}",
        "GPU backend": "run (VTK OpenGL pass; here Mesa llvmpipe, i.e. CPU)"
        if gpu
        else "not available: rows left out",
        "scenarios": f"{sweep_seeds} seeds on the sweep mesh, "
        f"{scaling_seeds} per mesh in the scaling; "
        "seed s hides the default light moved plus s mod 3 extra spotlights",
        "load average (1 min) at start / end": f"{load0:.2f} / {os.getloadavg()[0]:.2f} "
        "(other jobs share the 2 cores: times are noisy)",
        "wall time of this run": f"{time.perf_counter() - t0:.0f} s",
    }
    out = report(out_dir, sweep, scaling, header)
    log(f"wrote {out_dir / 'accuracy_time.md'} ({header['wall time of this run']})")
    return out


def report(out_dir: Path, sweep, scaling, header: dict) -> dict:
    """Write the markdown table, the per-case CSV and both plots from the rows of a run."""
    exponents = scaling_exponents(scaling)
    front = pareto_rows(sweep)
    write_markdown(out_dir / "accuracy_time.md", sweep, scaling, exponents, front, header)
    write_cases_csv(out_dir / "accuracy_time_cases.csv", sweep, scaling, header)
    plot_quality_vs_time(out_dir / "quality_vs_time.png", sweep, front)
    plot_time_vs_mesh(out_dir / "time_vs_mesh_size.png", scaling, exponents)
    return {"sweep": sweep, "scaling": scaling, "exponents": exponents, "front": front}


def scaling_exponents(scaling) -> dict:
    """Fitted exponents of time vs triangles: per solve and per objective evaluation, per method."""
    out = {}
    for method in ("fast", "paper"):
        rows = [r for r in scaling if _method_of(r) == method]
        n = [r.triangles for r in rows]
        out[method] = fit_exponent(n, [r.median_seconds for r in rows])
        out[f"{method} per evaluation"] = fit_exponent(n, [r.seconds_per_evaluation for r in rows])
    return out


def pareto_rows(sweep) -> list:
    """Indices into ``sweep`` of the Pareto front, leaving out rows equivalent to the default."""
    default = sweep[0]
    keep = [i for i, r in enumerate(sweep) if i == 0 or not equivalent(r, default)]
    front = pareto([(sweep[i].median_seconds, sweep[i].quality) for i in keep])
    return [keep[i] for i in front]


def equivalent(r: Row, ref: Row) -> bool:
    """Whether ``r`` gave exactly ``ref``'s numbers on every scenario (the knob did nothing)."""

    def strip(m):
        d = m.numbers()
        d.pop("solver")
        return d

    return len(r.metrics) == len(ref.metrics) and all(
        strip(a) == strip(b) for a, b in zip(r.metrics, ref.metrics)
    )


def quick_run(loader=None, log=print) -> dict:
    """Quick mode's scenarios: {"fast" | "paper" | "baseline": list of Metrics}.

    Parameters
    ----------
    loader : callable (file name) -> pv.PolyData, optional (tests pass ``real_mesh``)
    """
    out = {"fast": [], "paper": [], "baseline": []}
    for mesh in QUICK_MESHES:
        for case in harness.cases(mesh, range(QUICK_SEEDS), loader):
            out["fast"].append(harness.run_solver(case, method="fast"))
            out["paper"].append(harness.run_solver(case, method="paper"))
            out["baseline"].append(harness.run_baseline(case))
    for name, ms in out.items():
        log(f"  {name:8s} " + summary_line(summarize(ms)))
    return out


def summarize(metrics) -> dict:
    """Means of the quality metrics (and median seconds) over a list of Metrics."""
    return {
        "compliance": float(np.mean([m.compliance for m in metrics])),
        "rel_gt_error": float(np.mean([m.rel_gt_error for m in metrics])),
        "change_outside": float(np.mean([m.change_outside for m in metrics])),
        "quality": float(np.mean([m.quality for m in metrics])),
        "n_lights": float(np.mean([m.n_lights for m in metrics])),
        "median_seconds": float(statistics.median(m.seconds for m in metrics)),
    }


def summary_line(s: dict) -> str:
    return (
        f"compliance {s['compliance']:.3f}  rel GT error {s['rel_gt_error']:.3f}  change outside "
        f"{s['change_outside']:.3f}  quality {s['quality']:.3f}  lights {s['n_lights']:.1f}  "
        f"median {s['median_seconds']:.3f} s"
    )


def check_floors(results: dict) -> list:
    """Messages for every floor in :data:`FLOORS` that ``results`` break (empty: all hold)."""
    broken = []
    for method, floor in FLOORS.items():
        s = summarize(results[method])
        if s["compliance"] < floor["compliance"]:
            broken.append(
                f"{method}: mean compliance {s['compliance']:.3f} < floor {floor['compliance']:.3f}"
            )
        for key, name in (
            ("rel_gt_error", "relative GT error"),
            ("change_outside", "change outside"),
        ):
            if s[key] > floor[key]:
                broken.append(f"{method}: mean {name} {s[key]:.3f} > ceiling {floor[key]:.3f}")
    return broken


def floors_line() -> str:
    """The floors in force, in one line."""
    return ", ".join(
        f"{m} compliance >= {f['compliance']}, rel. GT error <= {f['rel_gt_error']}, "
        f"change outside <= {f['change_outside']}"
        for m, f in FLOORS.items()
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--quick", action="store_true", help="CI mode: few scenarios, assert the quality floors"
    )
    ap.add_argument("--sweep-seeds", type=int, default=SWEEP_SEEDS)
    ap.add_argument("--scaling-seeds", type=int, default=SCALING_SEEDS)
    ap.add_argument("--meshes", nargs="*", default=None, help="scaling meshes (default: all six)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument(
        "--replot",
        type=Path,
        default=None,
        metavar="CSV",
        help="rewrite the table and plots from a per-case CSV of an earlier full run (no solving)",
    )
    args = ap.parse_args(argv)
    if args.replot is not None:
        header, sweep, scaling = read_cases_csv(args.replot)
        header["tables and plots rewritten from the per-case CSV (--replot) at"] = git_state()
        args.out.mkdir(parents=True, exist_ok=True)
        report(args.out, sweep, scaling, header)
        print(f"rewrote {args.out / 'accuracy_time.md'} from {args.replot}")
        return 0
    if args.quick:
        t0 = time.perf_counter()
        results = quick_run()
        broken = check_floors(results)
        print(
            f"quick mode: {sum(len(v) for v in results.values())} solves in "
            f"{time.perf_counter() - t0:.1f} s"
        )
        if broken:
            print("QUALITY FLOOR BROKEN:\n  " + "\n  ".join(broken), file=sys.stderr)
            return 1
        print("all quality floors hold: " + floors_line())
        return 0
    full_run(args.out, args.sweep_seeds, args.scaling_seeds, args.meshes)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
