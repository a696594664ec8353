"""The look of solved rigs on held-out meshes: seams, new saturation, contrast kept.

Run ``python -m benchmarks.bench_look`` (8 held-out meshes x 4 seeds, about 4-6 minutes on a
loaded 2-core machine) or ``python -m benchmarks.bench_look --quick`` (CI: 3 meshes x 2
seeds). Each scenario of :mod:`benchmarks.harness` is solved by a
:class:`crayon_vtk.LightDesigner` with the default options (or ``--set key=value`` solve
options) and scored with :func:`benchmarks.harness.score` (compliance, rel. GT error) and
:func:`benchmarks.look.case_look` (the look on VTK's pixels).

The full run writes ``benchmarks/results/look.md`` (medians and worst per metric, overall and
per mesh), ``look_cases.csv`` (one line per solve), ``look_gallery.png`` (start, strokes and
solved rig on three meshes) and ``look_seam_mask.png`` (one case's seam pixels over its
picture). ``--quick`` writes ``look_quick.md`` and ``look_quick.csv`` only (about 25 s).
``--check`` exits 1 when one of issue 12's targets (:data:`TARGETS`) does not hold.
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import time
from pathlib import Path

import numpy as np

from . import harness, look
from .accuracy_time import git_state

RESULTS = Path(__file__).resolve().parent / "results"

#: Held-out meshes of issue 12 (none is the sweep's tuning mesh alone).
MESHES = [
    "pelvis_left_vhf.ply",
    "skull_ct_headsq_iso1150.ply",
    "stanford_armadillo.ply",
    "sacrum_vhf.ply",
    "heptoroid.ply",
    "femur_left_vhf.ply",
    "stanford_bunny.ply",
    "mount_st_helens_dem.ply",
]
SEEDS = 4
QUICK_MESHES = ["sacrum_vhf.ply", "femur_left_vhf.ply", "heptoroid.ply"]
QUICK_SEEDS = 2
#: Meshes (and seed) of the gallery.
GALLERY = [("pelvis_left_vhf.ply", 1), ("heptoroid.ply", 2), ("mount_st_helens_dem.ply", 2)]

#: Columns of the per-solve CSV, in order.
COLUMNS = [
    "scenario",
    "mesh",
    "seed",
    "n_extra",
    "compliance",
    "rel_gt_error",
    "quality",
    *look.FIELDS,
    "seam_gt",
    "n_lights",
    "min_exponent",
    "solve_s",
    "look_s",
]
#: Metrics of the summary table: (column, heading, digits, worst is the max?).
SUMMARY = [
    ("seam", "seam (model diameters)", 2, True),
    ("new_saturation_pct", "new saturated area (% of model)", 2, True),
    ("contrast_kept", "shape contrast kept (after / before)", 3, False),
    ("compliance", "compliance", 3, False),
    ("rel_gt_error", "rel. GT error", 3, True),
    ("seam_incl_strokes", "seam, strokes included", 2, True),
    ("seam_start", "seam of the start rig", 2, True),
    ("saturated_start_pct", "saturated at start (% of model)", 2, True),
    ("seam_gt", "seam of the hidden rig", 2, True),
]


def solve_and_score(case, options: dict, images: bool = False) -> tuple:
    """Solve ``case`` with ``options``; ``(row dict, look dict)`` of the rig."""
    d = case.designer()
    try:
        res = d.solve(**options)
    finally:
        d.close()
    m = harness.score(case, res.lights, res.seconds, options.get("method", "fast"))
    t = time.perf_counter()
    lk = look.case_look(case, res.lights, images=images)
    gt = look.case_look(case, case.gt_lights)
    look_s = time.perf_counter() - t
    sc = case.scenario
    row = {
        "scenario": sc.label,
        "mesh": sc.mesh,
        "seed": sc.seed,
        "n_extra": sc.n_extra,
        "compliance": m.compliance,
        "rel_gt_error": m.rel_gt_error,
        "quality": m.quality,
        **{k: float(lk[k]) for k in look.FIELDS},
        "seam_gt": float(gt["seam"]),
        "n_lights": len(res.lights),
        "min_exponent": min(s.exponent for s in res.lights),
        "solve_s": float(res.seconds),
        "look_s": look_s,
    }
    return row, lk


def _worst(values, high: bool) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return (max(vals) if high else min(vals)) if vals else math.nan


def _median(values) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return float(statistics.median(vals)) if vals else math.nan


def summary_table(rows) -> list:
    """Markdown lines: median and worst of each metric, over all solves and per mesh."""
    groups = [("all", rows)] + [
        (mesh.removesuffix(".ply"), [r for r in rows if r["mesh"] == mesh])
        for mesh in dict.fromkeys(r["mesh"] for r in rows)
    ]
    head = "| metric | " + " | ".join(f"{g} ({len(rs)})" for g, rs in groups) + " |"
    lines = [head, "|---|" + "---:|" * len(groups)]
    for key, title, digits, high in SUMMARY:
        cells = []
        for _, rs in groups:
            vals = [r[key] for r in rs]
            cells.append(f"{_median(vals):.{digits}f} / {_worst(vals, high):.{digits}f}")
        lines.append(f"| {title} | " + " | ".join(cells) + " |")
    return lines


#: Issue 12's "must show": (column, statistic, bound, at most?).
TARGETS = [
    ("seam", "median", 0.15, True),
    ("seam", "worst", 0.5, True),
    ("new_saturation_pct", "median", 1.0, True),
    ("new_saturation_pct", "worst", 5.0, True),
    ("compliance", "median", 0.95, False),
]


def target_lines(rows) -> list:
    """Markdown bullets: each of issue 12's targets, the measured value and whether it holds."""
    out = []
    for key, stat, bound, at_most in TARGETS:
        vals = [r[key] for r in rows]
        value = _median(vals) if stat == "median" else _worst(vals, at_most)
        ok = value <= bound if at_most else value >= bound
        sign = "<=" if at_most else ">="
        out.append(
            f"- {key} {stat} {sign} {bound:g}: {value:.3g} ({'holds' if ok else 'does not hold'})"
        )
    return out


def write_csv(path: Path, rows) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def write_report(path: Path, rows, options: dict, seconds: float, quick: bool) -> None:
    lines = [
        "# The look of solved rigs on VTK's pixels",
        "",
        f"Commit {git_state()}; solve options {options or 'defaults'}; "
        f"{'quick mode, ' if quick else ''}{len(rows)} solves in {seconds:.0f} s "
        "(numpy backend, loaded 2-core machine, llvmpipe, 400x400 renders).",
        "",
        "Definitions: `benchmarks/look.py` (module docstring). Each cell is "
        "**median / worst** over the solves (worst = largest, or smallest for compliance and "
        "contrast kept). Seam length is in model diameters (diameter of the disc with the "
        "model's pixel area), saturation in % of the model's pixels, both outside the strokes.",
        "",
        *summary_table(rows),
        "",
        "Issue 12's targets, over all solves:",
        "",
        *target_lines(rows),
        "",
        "Per solve: `" + ("look_quick.csv" if quick else "look_cases.csv") + "`.",
        "",
    ]
    path.write_text("\n".join(lines))


def _overlay(lk: dict) -> tuple:
    """RGB images (h, w, 3) in [0, 1]: the start, strokes on the start, the solved rig with
    its seam pixels in red."""
    im = lk["images"]
    start = np.repeat(im["start"][..., None], 3, axis=2)
    after = np.repeat(im["after"][..., None], 3, axis=2)
    strokes = start.copy()
    strokes[im["bright"]] = 0.5 * strokes[im["bright"]] + 0.5 * np.array([1.0, 0.55, 0.1])
    strokes[im["dark"]] = 0.5 * strokes[im["dark"]] + 0.5 * np.array([0.15, 0.35, 1.0])
    seams = after.copy()
    seams[im["seam"]] = [1.0, 0.0, 0.0]
    return start, strokes, after, seams


def _crop(images, model: np.ndarray, margin: int = 6) -> list:
    ys, xs = np.nonzero(model)
    y0, y1 = max(ys.min() - margin, 0), ys.max() + margin + 1
    x0, x1 = max(xs.min() - margin, 0), xs.max() + margin + 1
    return [a[y0:y1, x0:x1] for a in images]


def write_gallery(path: Path, shots) -> None:
    """Start | strokes | solved rig | seams, one row per ``(label, row, look)`` in ``shots``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(shots), 4, figsize=(12, 3.2 * len(shots)), squeeze=False)
    titles = ["start (default light)", "strokes", "solved rig", "seam pixels (red)"]
    for ax_row, (label, row, lk) in zip(axes, shots):
        pics = _crop(_overlay(lk), lk["images"]["model"])
        for j, (ax, pic) in enumerate(zip(ax_row, pics)):
            ax.imshow(np.clip(pic, 0, 1), interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if j == 0:
                ax.set_ylabel(label, fontsize=9)
            ax.set_title(titles[j], fontsize=9)
        ax_row[2].set_xlabel(
            f"new saturated {row['new_saturation_pct']:.1f} % of the model, "
            f"contrast kept {row['contrast_kept']:.2f}, compliance {row['compliance']:.2f}",
            fontsize=7,
        )
        ax_row[3].set_xlabel(f"seam {row['seam']:.2f} model diameters", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_seam_mask(path: Path, lk: dict) -> None:
    """The solved rig, its seam pixels in red, and the seam mask alone, at 2x pixel size."""
    import matplotlib.image as mpimg

    _, _, after, seams = _overlay(lk)
    mask = np.where(lk["images"]["model"], 0.15, 0.0)[..., None].repeat(3, axis=2)
    mask[lk["images"]["seam"]] = 1.0
    pics = _crop([after, seams, mask], lk["images"]["model"])
    gap = np.ones((pics[0].shape[0], 4, 3))
    strip = np.concatenate([pics[0], gap, pics[1], gap, pics[2]], axis=1)
    mpimg.imsave(path, np.clip(np.kron(strip, np.ones((2, 2, 1))), 0, 1))


def parse_options(pairs) -> dict:
    """``["method=paper", "tol=1e-4"]`` -> ``{"method": "paper", "tol": 0.0001}``."""
    out = {}
    for pair in pairs or []:
        key, _, value = pair.partition("=")
        for cast in (int, float):
            try:
                out[key] = cast(value)
                break
            except ValueError:
                continue
        else:
            out[key] = {"true": True, "false": False}.get(value.lower(), value)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="CI mode: 3 meshes x 2 seeds")
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--meshes", nargs="*", default=None)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="solve options")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument(
        "--check", action="store_true", help="exit 1 if one of issue 12's targets does not hold"
    )
    args = ap.parse_args(argv)
    options = parse_options(args.set)
    meshes = args.meshes or (QUICK_MESHES if args.quick else MESHES)
    seeds = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    gallery = {} if args.quick else dict(GALLERY)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows, shots = [], []
    for mesh in meshes:
        for case in harness.cases(mesh, range(seeds)):
            keep = gallery.get(mesh) == case.scenario.seed
            row, lk = solve_and_score(case, options, images=keep)
            rows.append(row)
            if keep:
                shots.append((case.scenario.label, row, lk))
            print(
                f"  {row['scenario']:36s} seam {row['seam']:.2f} (start {row['seam_start']:.2f}, "
                f"truth {row['seam_gt']:.2f})  new sat {row['new_saturation_pct']:5.2f} %  "
                f"contrast {row['contrast_kept']:.3f}  compliance {row['compliance']:.3f}  "
                f"relGT {row['rel_gt_error']:.3f}  solve {row['solve_s']:.2f} s  "
                f"look {row['look_s']:.2f} s",
                flush=True,
            )
    seconds = time.perf_counter() - t0
    stem = "look_quick" if args.quick else "look"
    write_csv(args.out / ("look_quick.csv" if args.quick else "look_cases.csv"), rows)
    write_report(args.out / f"{stem}.md", rows, options, seconds, args.quick)
    if shots:
        write_gallery(args.out / "look_gallery.png", shots)
        worst = max(shots, key=lambda s: s[1]["seam"])
        write_seam_mask(args.out / "look_seam_mask.png", worst[2])
    print("\n".join(summary_table(rows) + target_lines(rows)))
    print(f"{len(rows)} solves in {seconds:.1f} s; wrote {args.out / (stem + '.md')}")
    failed = [line for line in target_lines(rows) if line.endswith("(does not hold)")]
    return 1 if args.check and failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
