"""Seconds per objective evaluation, GPU shader pass vs numpy, and full solves per backend.

Run: ``python -m benchmarks.bench_backends [--repeats N] [--sizes ...] [--no-solve]
[--seeds N] [--first-seeds S ...] [--perturbations K] [--terrain-repeats N]``. Writes
``benchmarks/results/backends.md`` and prints it. Everything is measured in one run on the
same machine, the two backends alternately: synthetic vertices on a sphere (Fibonacci
lattice), 6 spotlights with specular and cones (VTK's default lights have no attenuation),
20% hit vertices; then full solves, ``n_other=40000`` on the 304k terrain, and the accuracy
harness's scenarios (seeds 0-2, on which the defaults were chosen, and held-out 3-5) on
both backends with two controls: numpy on float32-rounded light inputs, and K numpy solves
on inputs perturbed by 1e-7 (:class:`PerturbedNumpy`), the solver's own spread against
which the GPU's difference is judged.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from crayon_vtk.model.material import Material
from crayon_vtk.model.shading import Effects, LightArrays
from crayon_vtk.solve.backends import AUTO_MARGIN, NumpyBackend, size_class
from crayon_vtk.solve.backends.base import Problem

SIZES = [10_000, 50_000, 200_000, 1_000_000]
CROSSOVER_SIZES = [256, 512, 1024, 2048, 4096, 8192]
N_LIGHTS = 6
MATERIAL = Material(ambient=0.1, diffuse=0.7, specular=0.3, specular_power=15.0)
EFFECTS = Effects(specular=True, cone=True, attenuation=False)
RESULTS = Path(__file__).parent / "results" / "backends.md"


# -- synthetic problem ----------------------------------------------------------------------
def sphere_problem(n: int, seed: int = 0) -> Problem:
    """``n`` vertices on a sphere of radius 0.5 (frame units) with outward normals."""
    rng = np.random.default_rng(seed)
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0**0.5) * k
    rxy = np.sqrt(1.0 - z * z)
    normals = np.c_[rxy * np.cos(phi), rxy * np.sin(phi), z]
    groups = (rng.uniform(size=n) >= 0.2).astype(int)
    n_hit = max(int(np.sum(groups == 0)), 1)
    weights = np.where(groups == 0, 0.7 / n_hit, 0.1 / max(n - n_hit, 1))
    return Problem(
        0.5 * normals,
        normals,
        rng.uniform(size=n),
        weights,
        groups,
        MATERIAL,
        np.array([1.2, 1.0, 0.9]),
        EFFECTS,
    )


def sphere_rig(m: int = N_LIGHTS, seed: int = 1) -> LightArrays:
    """``m`` spotlights at distance ~1 aimed near the centre, cones 20-45 degrees."""
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(m, 3))
    pos /= np.linalg.norm(pos, axis=1, keepdims=True)
    aim = 0.1 * rng.normal(size=(m, 3)) - pos
    aim /= np.linalg.norm(aim, axis=1, keepdims=True)
    cone = np.radians(rng.uniform(20.0, 45.0, m))
    return LightArrays(
        pos,
        aim,
        rng.uniform(0.3, 0.7, m),
        cone,
        rng.uniform(0.0, 2.0, m),
        np.tile([1.0, 0.0, 0.0], (m, 1)),
        np.ones(m, bool),
    )


def median_seconds(fn, repeats: int, budget_s: float = 3.0) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls (fewer, but >= 3, past ``budget_s``)."""
    times = []
    start = time.perf_counter()
    while len(times) < repeats and (len(times) < 3 or time.perf_counter() - start < budget_s):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def time_evaluations(gpu, n: int, repeats: int, with_grad: bool = True) -> dict:
    """Median seconds of one evaluation at ``n`` vertices on each backend."""
    problem, lights = sphere_problem(n), sphere_rig()
    ref = NumpyBackend()
    ref.set_problem(problem)
    gpu.set_problem(problem)
    gpu.data_terms(lights)  # compile/warm up outside the timing
    row = {
        "n": n,
        "gpu": median_seconds(lambda: gpu.data_terms(lights), 3 * repeats),
        "numpy": median_seconds(lambda: ref.data_terms(lights), repeats),
    }
    if with_grad:
        gpu.data_terms_and_grad(lights, 0.05, 1e-3)
        row["numpy_grad"] = median_seconds(
            lambda: ref.data_terms_and_grad(lights, 0.05, 1e-3), repeats
        )
        row["gpu_grad"] = median_seconds(
            lambda: gpu.data_terms_and_grad(lights, 0.05, 1e-3), 3 * repeats
        )
    want, got = ref.data_terms(lights), gpu.data_terms(lights)
    row["rel_diff"] = float(np.max(np.abs(got / want - 1.0)))
    return row


def crossover(rows: list[dict], slow: str = "numpy", fast: str = "gpu") -> int | None:
    """Smallest measured n from which ``fast`` beats ``slow`` at every larger measured n."""
    best = None
    for row in sorted(rows, key=lambda r: -r["n"]):
        if row.get(fast) is None or row.get(slow) is None or row[fast] >= row[slow]:
            break
        best = row["n"]
    return best


# -- full solves -----------------------------------------------------------------------------
def sphere_mesh(n_vertices: int):
    """A ``pv.Sphere`` with about ``n_vertices`` points."""
    import pyvista as pv

    r = int(np.sqrt(n_vertices / 2.0)) + 2
    return pv.Sphere(theta_resolution=2 * r, phi_resolution=r)


def paint_dim_patch(designer, radius_frac: float = 0.06) -> None:
    """Paint bright a patch around the dimmest-third vertex facing the eye (a typical stroke)."""
    pm = designer.prepared
    c = designer.intensities()
    view = designer.eye - pm.center
    view /= np.linalg.norm(view)
    front = pm.normals @ view > 0.3
    seed_vertex = np.flatnonzero(front & (c < np.percentile(c[front], 30)))[0]
    ids = np.flatnonzero(
        np.linalg.norm(pm.points - pm.points[seed_vertex], axis=1) < radius_frac * pm.diagonal
    )
    designer.paint(ids, "bright")


def full_solve_seconds(
    prepared, backend: str, repeats: int = 3, seed: int = 0, **solve_options
) -> dict | None:
    """Median seconds of ``LightDesigner(prepared, backend=...).solve(**solve_options)``.

    One untimed warm-up solve first (it fills the mesh's cached edges and kd-tree); then the
    designer and its stroke are rebuilt for each repeat and only ``solve()`` is timed, which
    includes creating the backend (for the GPU: a GL context and its shaders).
    Returns ``None`` while ``LightDesigner.solve`` is not implemented.

    Returns
    -------
    dict with ``seconds``, ``f`` (final objective), ``evaluations``, ``sample`` (problem size)
    and ``backend`` (the backend the solve used), of the median run.
    """
    import crayon_vtk as cv

    runs = []
    for k in range(repeats + 1):
        d = cv.LightDesigner(prepared, seed=seed, backend=backend)
        paint_dim_patch(d)
        t = time.perf_counter()
        try:
            res = d.solve(**solve_options)
        except NotImplementedError:
            return None
        seconds = time.perf_counter() - t
        problem = getattr(getattr(d, "_backend_obj", None), "problem", None)
        getattr(d, "close", lambda: None)()  # release the GPU backend's GL objects
        if k > 0:
            runs.append(
                dict(
                    seconds=seconds,
                    f=res.objective,
                    evaluations=res.evaluations,
                    sample=None if problem is None else problem.n,
                    backend=res.backend,
                )
            )
    return sorted(runs, key=lambda r: r["seconds"])[len(runs) // 2]


def same_quality(gpu: dict, ref: dict, rel: float = 0.1) -> bool:
    """Whether a GPU solve reached the numpy solve's objective (within ``rel``, or 1e-4)."""
    return gpu["f"] <= ref["f"] * (1.0 + rel) + 1e-4


def solve_crossover(pairs: list[tuple[dict, dict]]) -> int | None:
    """Smallest measured sample size from which GPU solves are faster at equal quality."""
    rows = [
        {
            "n": ref["sample"],
            "numpy": ref["seconds"],
            "gpu": gpu["seconds"] if same_quality(gpu, ref) else None,
        }
        for ref, gpu in pairs
        if ref and gpu
    ]
    return crossover(rows)


# -- accuracy harness and terrain -----------------------------------------------------------
#: Meshes of the accuracy harness's scaling table (benchmarks/accuracy_time.py), 5k-304k tris.
HARNESS_MESHES = [
    "sacrum_5k",
    "sacrum_vhf.ply",
    "pelvis_left_vhf.ply",
    "stanford_bunny.ply",
    "stanford_armadillo.ply",
    "mount_st_helens_dem.ply",
]
TERRAIN = "mount_st_helens_dem.ply"
TERRAIN_N_OTHER = 40000
#: Relative size of the perturbation controls (float32 rounding is 6e-8).
PERTURBATION = 1e-7
#: GPU solves may end this much above numpy's f, with mean |dc| below DC_TOLERANCE (issue 15).
F_TOLERANCE = 0.02
DC_TOLERANCE = 0.02


class Float32InputNumpy(NumpyBackend):
    """numpy in float64 on light parameters rounded to float32, as the GPU pass receives them.

    A control: how far a solve moves when only float32 rounding of its inputs changes,
    with every other step identical to the numpy solve.
    """

    def _shade(self, lights, softness, weights=None):
        import dataclasses

        def r32(a):
            return np.asarray(a, dtype=np.float32).astype(float)

        rounded = dataclasses.replace(
            lights, position=r32(lights.position), direction=r32(lights.direction)
        )
        return super()._shade(rounded, softness, weights)


class PerturbedNumpy(NumpyBackend):
    """numpy in float64 on light inputs multiplied by fixed factors ``1 + u``, ``|u| <= rel``.

    A control of how robust the solver is: perturbation ``k`` draws its own factors (per
    light slot, seeded), so each is a deterministic function of the rig, as float32
    rounding is. A solve this moves by more than the GPU's tolerance is chaotic at 1e-7.
    """

    def __init__(self, k: int, rel: float = PERTURBATION):
        super().__init__()
        rng = np.random.default_rng(1000 + k)
        self.factors = [1.0 + rel * rng.uniform(-1.0, 1.0, shape) for shape in ((64, 3),) * 2]
        self.factors.append(1.0 + rel * rng.uniform(-1.0, 1.0, 64))

    def _shade(self, lights, softness, weights=None):
        import dataclasses

        m = lights.m
        fp, fd, fi = (f[:m] for f in self.factors)
        moved = dataclasses.replace(
            lights,
            position=lights.position * fp,
            direction=lights.direction * fd,
            intensity=lights.intensity * fi,
        )
        return super()._shade(moved, softness, weights)


def solve_case(case, backend: str, **options) -> dict:
    """Solve one harness case; f, seconds, evaluations and the clamped lighting after.

    ``backend``: ``"numpy"``, ``"gpu"``, ``"numpy-f32in"`` (:class:`Float32InputNumpy`) or
    ``"perturbed-K"`` (:class:`PerturbedNumpy` number K).
    """
    if backend == "numpy-f32in" or backend.startswith("perturbed-"):
        d = case.designer("numpy")
        control = (
            Float32InputNumpy()
            if backend == "numpy-f32in"
            else PerturbedNumpy(int(backend.split("-")[1]))
        )
        d._backend_obj, d._backend_size = control, 10**12  # the control backend
    else:
        d = case.designer(backend)
    try:
        res = d.solve(**options)
        c = np.clip(d.intensities(), 0.0, 1.0)
    finally:
        d.close()
    return {"f": res.objective, "seconds": res.seconds, "evals": res.evaluations, "c": c}


def harness_rows(seeds: int, first_seed: int = 0, perturbations: int = 0, **options) -> list:
    """Every harness case (HARNESS_MESHES x seeds from ``first_seed``) on numpy, the GPU,
    the float32-input control and ``perturbations`` :class:`PerturbedNumpy` controls."""
    from . import harness

    controls = ["numpy-f32in"] + [f"perturbed-{k}" for k in range(1, perturbations + 1)]
    rows = []
    for mesh in HARNESS_MESHES:
        for case in harness.cases(mesh, range(first_seed, first_seed + seeds)):
            r = {b: solve_case(case, b, **options) for b in ["numpy", "gpu"] + controls}
            ref = r["numpy"]
            row = {"case": case.scenario.label, "numpy": ref}
            for b in ["gpu"] + controls:
                row[b] = dict(
                    r[b],
                    rel=r[b]["f"] / ref["f"] - 1.0,
                    dc=float(np.mean(np.abs(r[b]["c"] - ref["c"]))),
                )
            row["perturbed"] = [row.pop(b) for b in controls[1:]]
            rows.append(row)
            print(
                f"{row['case']}: numpy f={ref['f']:.5f} {ref['seconds']:.2f}s; gpu "
                f"{row['gpu']['rel']:+.1%} dc {row['gpu']['dc']:.3f} "
                f"{row['gpu']['seconds']:.2f}s; f32-input numpy {row['numpy-f32in']['rel']:+.1%}"
                + "".join(
                    f"; perturbed {p['rel']:+.1%} dc {p['dc']:.3f}" for p in row["perturbed"]
                ),
                flush=True,
            )
    return rows


def fails(r: dict) -> bool:
    """Whether a solve misses issue 15's bar against numpy's: f above by more than
    F_TOLERANCE, or mean |dc| at DC_TOLERANCE or more."""
    return r["rel"] > F_TOLERANCE or r["dc"] >= DC_TOLERANCE


def terrain_runs(repeats: int) -> list[dict]:
    """``solve(n_other=40000)`` on the 304k terrain, numpy and GPU alternately."""
    import crayon_vtk as cv

    from .harness import read_mesh

    prepared = cv.PreparedMesh(read_mesh(TERRAIN))
    runs = []
    for _ in range(repeats):
        pair = {
            b: full_solve_seconds(prepared, b, repeats=1, n_other=TERRAIN_N_OTHER)
            for b in ("numpy", "gpu")
        }
        runs.append(pair)
        print(f"terrain: numpy {_solve_cell(pair['numpy'])}; gpu {_solve_cell(pair['gpu'])}")
    return runs


# -- report -------------------------------------------------------------------------------------
SWEEP_MESH = 200_000
SWEEP_N_OTHER = [2000, 8000, 32000, 100000]


def _ms(s):
    return "n/a" if s is None else f"{1e3 * s:.2f}"


def _solve_cell(r):
    if r is None:
        return "n/a (solve not implemented)"
    return f"{r['seconds']:.2f} s, f={r['f']:.4f}, {r['evaluations']} evals"


def _eval_table(rows, solves) -> list[str]:
    lines = [
        "| vertices | GPU value ms | numpy value ms | GPU value+grad ms | numpy value+grad ms |"
        " numpy / GPU (value+grad) | GPU vs numpy rel. diff | full solve numpy | "
        "full solve GPU |",
        "|---:|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for row in rows:
        sn, sg = solves.get(row["n"], (None, None))
        sample = next((r["sample"] for r in (sn, sg) if r and r.get("sample")), None)
        vert = f"{row['n']:,}" + (f" (solve sample {sample:,})" if sample else "")
        lines.append(
            f"| {vert} | {_ms(row['gpu'])} | {_ms(row['numpy'])} | {_ms(row.get('gpu_grad'))} | "
            f"{_ms(row.get('numpy_grad'))} | {row['numpy_grad'] / row['gpu_grad']:.1f}x | "
            f"{row['rel_diff']:.1e} | {_solve_cell(sn)} | {_solve_cell(sg)} |"
        )
    return lines


def _sweep_table(sweep) -> list[str]:
    lines = [
        "| solve sample (hits + V_other) | numpy solve | GPU solve | GPU time / numpy | "
        "GPU f / numpy f |",
        "|---:|---|---|---:|---:|",
    ]
    for ref, gpu in sweep:
        if ref and gpu:
            lines.append(
                f"| {ref['sample']:,} | {_solve_cell(ref)} | {_solve_cell(gpu)} | "
                f"{gpu['seconds'] / ref['seconds']:.2f} | {gpu['f'] / ref['f']:.3f} |"
            )
    return lines


def _harness_table(rows) -> list[str]:
    k = len(rows[0]["perturbed"]) if rows else 0
    lines = [
        "| scenario | numpy f | numpy s | GPU f | GPU s | GPU f vs numpy | GPU mean abs dc | "
        "f32-input numpy f vs numpy | its mean abs dc"
        + (f" | {k} perturbed numpy: f vs numpy | their mean abs dc | failing" if k else "")
        + " |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|" + ("---|---|---:|" if k else ""),
    ]
    for r in rows:
        g, c = r["gpu"], r["numpy-f32in"]
        line = (
            f"| {r['case']} | {r['numpy']['f']:.5f} | {r['numpy']['seconds']:.2f} | "
            f"{g['f']:.5f} | {g['seconds']:.2f} | {g['rel']:+.1%} | {g['dc']:.3f} | "
            f"{c['rel']:+.1%} | {c['dc']:.3f} |"
        )
        if k:
            p = r["perturbed"]
            rel = " ".join(f"{x['rel']:+.1%}" for x in p)
            dc = " ".join(f"{x['dc']:.3f}" for x in p)
            line += f" {rel} | {dc} | {sum(map(fails, p))}/{k} |"
        lines.append(line)
    return lines


def _summary(rows, key) -> str:
    runs = (
        [p for r in rows for p in r["perturbed"]] if key == "perturbed" else [r[key] for r in rows]
    )
    rel = [r["rel"] for r in runs]
    dc = [r["dc"] for r in runs]
    within = sum(x <= F_TOLERANCE for x in rel)
    same = sum(x < DC_TOLERANCE for x in dc)
    return (
        f"f vs numpy median {statistics.median(rel):+.1%}, worst {max(rel):+.1%}, best "
        f"{min(rel):+.1%}; within +2%: {within}/{len(rel)}; mean abs dc median "
        f"{statistics.median(dc):.3f}, worst {max(dc):.3f}, below 0.02: {same}/{len(dc)}"
    )


def report(rows, small_rows, solves, sweep, device, harness=(), terrain=(), auto=()) -> str:
    """The markdown of backends.md; ``harness`` is a list of (title, harness_rows)."""
    x_eval = crossover(small_rows + rows)
    grad_rows = [dict(r, gpu=r["gpu_grad"], numpy=r["numpy_grad"]) for r in small_rows + rows]
    x_grad = crossover(grad_rows)
    x_solve = solve_crossover(list(solves.values()) + sweep)
    lines = (
        [
            "# Objective backends: GPU shader pass vs numpy",
            "",
            f"Machine: {platform.machine()}, {os.cpu_count()} cores shared with other jobs "
            f"(load average at the end {os.getloadavg()[0]:.1f}); GL: {device} (Mesa "
            "llvmpipe: no hardware GPU was available). Both backends use analytic gradients. "
            f"{N_LIGHTS} spotlights (specular + cones), synthetic sphere vertices (20% hit), "
            "medians over repeats, backends alternated, all in one run "
            "(`python -m benchmarks.bench_backends`).",
            "",
            "## Seconds per objective evaluation",
            "",
        ]
        + _eval_table(rows, solves)
        + [
            "",
            "Value+grad at softness 0.05, abs_eps 1e-3 (the solver's first stage). Full "
            "solve: `LightDesigner(sphere, backend=...).solve()` after one bright stroke (a "
            "6%-of-diagonal patch); the problem the backend sees is the hit vertices plus the "
            "V_other sample, not the whole mesh.",
            "",
            "## Crossover sweep, per evaluation",
            "",
            "| vertices | GPU value ms | numpy value ms | GPU value+grad ms | "
            "numpy value+grad ms |",
            "|---:|---:|---:|---:|---:|",
        ]
        + [
            f"| {r['n']:,} | {_ms(r['gpu'])} | {_ms(r['numpy'])} | {_ms(r.get('gpu_grad'))} | "
            f"{_ms(r.get('numpy_grad'))} |"
            for r in small_rows
        ]
    )
    if sweep:
        lines += [
            "",
            f"## Full-solve sweep ({SWEEP_MESH:,}-vertex sphere, `solve(n_other=...)` varied)",
            "",
        ]
        lines += _sweep_table(sweep)
    if terrain:
        t_n = [r["numpy"]["seconds"] for r in terrain]
        t_g = [r["gpu"]["seconds"] for r in terrain]
        ratios = [g / n for g, n in zip(t_g, t_n)]
        f_rel = [r["gpu"]["f"] / r["numpy"]["f"] - 1.0 for r in terrain]
        lines += [
            "",
            f"## Terrain: `solve(n_other={TERRAIN_N_OTHER})` on {TERRAIN} (304k triangles)",
            "",
            "| run | numpy solve | GPU solve | GPU time / numpy | GPU f vs numpy |",
            "|---:|---|---|---:|---:|",
        ]
        lines += [
            f"| {k + 1} | {_solve_cell(r['numpy'])} | {_solve_cell(r['gpu'])} | "
            f"{ratio:.2f} | {rel:+.1%} |"
            for k, (r, ratio, rel) in enumerate(zip(terrain, ratios, f_rel))
        ]
        lines += [
            "",
            f"Median: numpy {statistics.median(t_n):.2f} s, GPU {statistics.median(t_g):.2f} s, "
            f"time ratio {statistics.median(ratios):.2f} (each run's pair measured back to "
            "back).",
        ]
    for title, h_rows in harness:
        lines += [
            "",
            f"## Accuracy harness scenarios, {title} ({len(h_rows)} cases: "
            f"{', '.join(HARNESS_MESHES)}; seeds as `benchmarks.harness.cases`)",
            "",
            "`dc` = |clip(c_gpu) - clip(c_numpy)| averaged over the mesh after the solve. The "
            "control solves with numpy in float64 on the light parameters rounded to float32 "
            "(what the shader receives), everything else identical: it shows how far float32 "
            "rounding alone moves this solver's result.",
            "",
        ]
        lines += _harness_table(h_rows)
        lines += [
            "",
            f"- GPU: {_summary(h_rows, 'gpu')}",
            f"- float32-input numpy control: {_summary(h_rows, 'numpy-f32in')}",
        ]
        if h_rows and h_rows[0]["perturbed"]:
            lines += [
                f"- {PERTURBATION:g}-perturbed numpy controls: {_summary(h_rows, 'perturbed')}",
                f"- failing (f more than {F_TOLERANCE:.0%} above numpy's or mean abs dc >= "
                f"{DC_TOLERANCE}): GPU {sum(fails(r['gpu']) for r in h_rows)}/{len(h_rows)}, "
                f"float32-input {sum(fails(r['numpy-f32in']) for r in h_rows)}/{len(h_rows)}, "
                f"perturbed {sum(fails(p) for r in h_rows for p in r['perturbed'])}/"
                f"{sum(len(r['perturbed']) for r in h_rows)}",
            ]
    lines += [
        "",
        "## Crossovers and `auto`",
        "",
        f"- per evaluation (value only): the GPU pass is faster from {x_eval:,} vertices on"
        if x_eval
        else "- per evaluation (value only): the GPU pass was never faster at every larger size",
        f"- per evaluation (value+grad, what the solver calls): GPU faster from {x_grad:,} "
        "vertices on"
        if x_grad
        else "- per evaluation (value+grad): GPU not faster at every larger measured size",
        f"- full solve at equal quality (within 10%): GPU faster from a {x_solve:,}-vertex "
        "sample on"
        if x_solve
        else "- full solve at equal quality: GPU not faster at every larger measured sample",
    ]
    if auto:
        lines += [
            '- `make_backend("auto", n)` times value+grad of both once per size class, at '
            "the class's smallest problem (`crayon_vtk.solve.backends.measure` at `timed_size`, "
            f"3 lights, no specular) and takes the GPU where numpy is {AUTO_MARGIN}x slower "
            "or more; here:",
            "",
            "| size class | timed at | numpy value+grad ms | GPU value+grad ms | auto picks |",
            "|---:|---:|---:|---:|---|",
        ]
        lines += [
            f"| {size_class(a['n']):,} | {a['n']:,} | {_ms(a['numpy_s'])} | {_ms(a['gpu_s'])} "
            f"| {a['choice']} |"
            for a in auto
        ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sizes", type=int, nargs="*", default=SIZES)
    ap.add_argument("--no-solve", action="store_true", help="skip every solve")
    ap.add_argument("--seeds", type=int, default=3, help="harness seeds per mesh (0: skip)")
    ap.add_argument("--terrain-repeats", type=int, default=3, help="0: skip the terrain")
    ap.add_argument(
        "--first-seeds",
        type=int,
        nargs="*",
        default=[0, 3],
        help="one harness table per first seed (0: the scenarios tuned on; 3: held out)",
    )
    ap.add_argument(
        "--perturbations",
        type=int,
        default=3,
        help=f"PerturbedNumpy controls per harness case ({PERTURBATION:g} relative)",
    )
    ap.add_argument(
        "--harness-tol",
        type=float,
        nargs="*",
        default=[],
        help="also solve the harness scenarios with these SolveOptions.tol values",
    )
    args = ap.parse_args(argv)

    import crayon_vtk as cv
    from crayon_vtk.solve.backends import measure, timed_size
    from crayon_vtk.solve.backends.gpu import GpuBackend, gl_version

    gpu = GpuBackend()
    device = f"{gpu.window.GetClassName()}, OpenGL %d.%d" % gl_version(gpu.window)
    small_rows = [time_evaluations(gpu, n, args.repeats) for n in CROSSOVER_SIZES]
    rows = []
    for n in args.sizes:
        rows.append(time_evaluations(gpu, n, args.repeats))
        print(
            f"{n}: gpu {_ms(rows[-1]['gpu_grad'])} ms, numpy {_ms(rows[-1]['numpy_grad'])} ms "
            "(value+grad)",
            flush=True,
        )
    auto = [measure(timed_size(size_class(n)), gpu) for n in CROSSOVER_SIZES + list(args.sizes)]
    gpu.close()
    solves, sweep, harness, terrain = {}, [], [], []
    if not args.no_solve:
        for n in args.sizes:
            prepared = cv.PreparedMesh(sphere_mesh(n))
            solves[n] = (full_solve_seconds(prepared, "numpy"), full_solve_seconds(prepared, "gpu"))
            print(
                f"{n}: solve numpy {_solve_cell(solves[n][0])}; gpu {_solve_cell(solves[n][1])}",
                flush=True,
            )
            if n == SWEEP_MESH:
                for n_other in SWEEP_N_OTHER:
                    pair = tuple(
                        full_solve_seconds(prepared, b, repeats=1, n_other=n_other)
                        for b in ("numpy", "gpu")
                    )
                    sweep.append(pair)
                    print(
                        f"  n_other {n_other}: numpy {_solve_cell(pair[0])}; gpu "
                        f"{_solve_cell(pair[1])}",
                        flush=True,
                    )
        if args.terrain_repeats:
            terrain = terrain_runs(args.terrain_repeats)
        if args.seeds:
            for first in args.first_seeds:
                title = f"default SolveOptions, seeds {first}-{first + args.seeds - 1}"
                rows_ = harness_rows(args.seeds, first, args.perturbations)
                harness.append((title, rows_))
            for tol in args.harness_tol:
                print(f"harness with tol={tol:g}", flush=True)
                harness.append((f"tol={tol:g}", harness_rows(args.seeds, tol=tol)))
    text = report(rows, small_rows, solves, sweep, device, harness, terrain, auto)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
