"""VTK's shadow-map factor, modelled: bake cost, agreement with VTK's pixels, cost in a solve.

Run: ``python -m benchmarks.bench_shadows [--repeats N] [--quick]``. Writes
``benchmarks/results/shadows.md`` and prints it. One process, everything measured in one run:

1. cost of one bake (render the light's depth map at the resolution, read it back, the
   exponential map) and of sampling it at every vertex, per mesh size and resolution;
2. the model (``ShadowMaps`` + ``shade(shadow=)``) against VTK's own ``enable_shadows()``
   pixels at the visible vertices: the test scenes and seeded random grazing spotlights;
3. a numpy-backend solve with a :class:`~crayon_vtk.model.shadow_map.ShadowTerm` attached to its
   problem (``Problem.shadows``), with the column cache's tolerance on and off, against the
   same solve without shadows: bakes per solve and seconds.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import pyvista as pv

import crayon_vtk as cv
import crayon_vtk.session.design_solving as designer_module
from benchmarks.scenarios import load_mesh, scripted_inputs
from crayon_vtk.model.shading import LightArrays
from crayon_vtk.model.shadow_map import ShadowMaps, ShadowTerm
from tests.test_shadows import SCENES, _scene_mesh, compare

RESULTS = Path(__file__).parent / "results" / "shadows.md"
BAKE_MESHES = [
    "sacrum_vhf.ply",
    "pelvis_left_vhf.ply",
    "stanford_bunny.ply",
    "skull_ct_headsq_iso1150.ply",
    "mount_st_helens_dem.ply",
]
RESOLUTIONS = [256, 512, 1024, 2048]
AGREEMENT_MESHES = [
    "pelvis_left_vhf.ply",
    "sacrum_vhf.ply",
    "stanford_bunny.ply",
    "skull_ct_headsq_iso1150.ply",
]


def _spot(mesh: pv.PolyData) -> cv.Spotlight:
    c, r = np.asarray(mesh.center), mesh.length
    return cv.Spotlight(position=c + r * np.array([0.8, 0.3, 0.5]), focal_point=c, cone_angle=40)


def bake_costs(repeats: int, meshes, resolutions) -> list[dict]:
    """``render_ms``: the light camera's depth and coverage rendered and read back;
    ``factor_ms``: a whole factor column at every vertex (render, read, sparse look-up),
    what ``ShadowMaps.factors`` costs per shadowing light."""
    rows = []
    for name in meshes:
        mesh = cv.LightDesigner(load_mesh(name)).mesh
        spot = _spot(mesh)
        for res in resolutions:
            maps = ShadowMaps(mesh, resolution=res)
            cam = maps.light_cameras([spot])[0]
            maps.bake(cam)  # first bake builds the window and uploads the mesh
            renders, factors = [], []
            for _ in range(repeats):
                t = time.perf_counter()
                maps._render(cam)
                renders.append(time.perf_counter() - t)
                t = time.perf_counter()
                maps.bake_and_sample(cam, mesh.points)
                factors.append(time.perf_counter() - t)
            maps.close()
            rows.append(
                {
                    "mesh": name,
                    "triangles": mesh.n_cells,
                    "vertices": mesh.n_points,
                    "resolution": res,
                    "render_ms": 1e3 * statistics.median(renders),
                    "factor_ms": 1e3 * statistics.median(factors),
                }
            )
            print(rows[-1], flush=True)
    return rows


def resolution_fidelity(resolutions) -> list[dict]:
    """How far a coarser map's factor is from VTK's 1024 one, at every vertex of the test
    scenes (a solve could bake coarser maps and check at full resolution)."""
    rows = []
    for name, (parts, light_dirs, _) in SCENES.items():
        d = cv.LightDesigner(_scene_mesh(load_mesh, parts))
        c, r = d.prepared.center, d.prepared.diagonal
        lights = [
            cv.Spotlight(
                position=c + 0.9 * r * np.asarray(u) / np.linalg.norm(u),
                focal_point=c,
                cone_angle=50.0,
            )
            for u in light_dirs
        ]
        full = ShadowMaps(d.mesh).factors(lights, d.mesh.points)
        for res in resolutions:
            diff = np.abs(ShadowMaps(d.mesh, resolution=res).factors(lights, d.mesh.points) - full)
            rows.append(
                {
                    "scene": name,
                    "resolution": res,
                    "p99": float(np.percentile(diff, 99)),
                    "max": float(diff.max()),
                }
            )
            print(rows[-1], flush=True)
    return rows


def _random_scene(rng: np.random.Generator):
    view = rng.normal(size=3)
    view /= np.linalg.norm(view)
    while True:
        light = rng.normal(size=3)
        light /= np.linalg.norm(light)
        if 30.0 < np.degrees(np.arccos(light @ view)) < 80.0:  # grazing on what the eye sees
            return [tuple(light)], tuple(view)


def agreement(meshes, seeds: int) -> list[dict]:
    rows = []
    for name, (parts, light_dirs, view) in SCENES.items():
        rows.append(
            {"scene": f"test: {name}", **compare(_scene_mesh(load_mesh, parts), light_dirs, view)}
        )
        print(rows[-1], flush=True)
    for name in meshes:
        mesh = load_mesh(name)
        rng = np.random.default_rng(0)
        for seed in range(seeds):
            light_dirs, view = _random_scene(rng)
            rows.append({"scene": f"{name} seed {seed}", **compare(mesh, light_dirs, view)})
            print(rows[-1], flush=True)
    return rows


#: (label, ShadowMaps options that leave one of VTK's behaviours out)
ABLATIONS = [
    ("the model", {}),
    ("without pyvista's hidden light actors in the box", {"light_actors": False}),
    ("empty texels 0 instead of the clear colour (white)", {"background": 0.0}),
    ("half resolution (512)", {"resolution": 512}),
    ("exponential constant 8 instead of 11", {"exponential_constant": 8.0}),
]


def ablations() -> list[dict]:
    """Error of the model with one of VTK's behaviours left out, on the test scenes."""
    rows = []
    for label, options in ABLATIONS:
        for name, (parts, light_dirs, view) in SCENES.items():
            stats = compare(_scene_mesh(load_mesh, parts), light_dirs, view, **options)
            rows.append({"variant": label, "scene": name, **stats})
            print(label, name, stats, flush=True)
    parts, light_dirs, view = SCENES["sacrum shadows pelvis"]
    far_away = pv.Sphere(radius=0.05, center=(0.0, 0.0, 8.0))
    stats = compare(_scene_mesh(load_mesh, parts), light_dirs, view, hidden=far_away)
    rows.append(
        {
            "variant": "an invisible actor 8 m away: with prop_bounds",
            "scene": "sacrum shadows pelvis",
            **stats,
        }
    )
    rows.append(
        {
            **rows[-1],
            "variant": "... without it (the mesh's box)",
            "p90": stats["naive_p90"],
            "median": float("nan"),
            "agreement": float("nan"),
        }
    )
    return rows


def _with_shadows(maps: ShadowMaps, tolerance: float, terms: list):
    """``build_problem`` that attaches a ShadowTerm on the problem's sample vertices."""
    original = designer_module.build_problem

    def build(prepared, frame, **kwargs):
        problem = original(prepared, frame, **kwargs)
        ids = np.concatenate([problem.hit_ids, problem.other_ids])
        term = ShadowTerm(
            maps,
            prepared.points[ids],
            frame,
            position_tolerance=tolerance,
            angle_tolerance_deg=100.0 * tolerance,
        )
        problem.backend_problem.shadows = term
        terms.append(term)
        return problem

    return build


#: (label, tolerance in frame units (None: no shadows), resolution of the solve's maps)
SOLVE_VARIANTS = [
    ("no shadows", None, 1024),
    ("cache off", 0.0, 1024),
    ("cache 1e-3", 1e-3, 1024),
    ("cache 1e-2", 1e-2, 1024),
    ("cache 1e-3, 512 px", 1e-3, 512),
]


def solve_costs(mesh_name: str, kinds, repeats: int) -> list[dict]:
    """Solves with a shadow term; ``stale``: max |factor used - exact 1024 factor| at the
    final rig (what the cache and a coarser map cost in accuracy)."""
    rows = []
    original = designer_module.build_problem
    for kind in kinds:
        for label, tolerance, resolution in SOLVE_VARIANTS:
            seconds, terms, results, stale = [], [], [], []
            for _ in range(repeats):
                d = cv.LightDesigner(load_mesh(mesh_name), backend="numpy")
                scripted_inputs(d, kind, seed=0)
                maps = ShadowMaps(d.mesh, resolution=resolution)
                exact = ShadowMaps(d.mesh)
                if tolerance is not None:
                    designer_module.build_problem = _with_shadows(maps, tolerance, terms)
                try:
                    t = time.perf_counter()
                    res = d.solve()
                    seconds.append(time.perf_counter() - t)
                finally:
                    designer_module.build_problem = original
                if tolerance is not None:
                    term = terms[-1]
                    used = term.factors(LightArrays.from_spotlights(res.lights, d.frame))
                    stale.append(float(np.abs(used - exact.factors(res.lights, term.points)).max()))
                maps.close()
                exact.close()
                results.append(res)
            rows.append(
                {
                    "mesh": mesh_name,
                    "strokes": kind,
                    "variant": label,
                    "seconds": statistics.median(seconds),
                    "evaluations": statistics.median(r.evaluations for r in results),
                    "bakes": statistics.median([t.bakes for t in terms] or [0]),
                    "lights": statistics.median(len(r.lights) for r in results),
                    "objective": statistics.median(r.objective for r in results),
                    "stale": max(stale) if stale else 0.0,
                }
            )
            print(rows[-1], flush=True)
    return rows


def _table(rows, columns, formats) -> list[str]:
    out = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        out.append("| " + " | ".join(f.format(row[c]) for c, f in zip(columns, formats)) + " |")
    return out


def report(bakes, fidelity, agree, ablation, solves, args) -> str:
    lines = [
        "# Shadows: VTK's shadow-map factor, modelled (benchmarks/bench_shadows.py)",
        "",
        f"Machine: {platform.processor() or platform.machine()}, Mesa llvmpipe (EGL), "
        f"{args.repeats} repeats, medians. Regenerate: `python -m benchmarks.bench_shadows`.",
        "",
        "What VTK 9.7 computes (read from `vtkShadowMapBakerPass.cxx` / `vtkShadowMapPass.cxx`, "
        "modelled in `crayon_vtk/model/shadow_map.py`, checked below against its pixels):",
        "",
        "- a map per switched-on light except the headlight and positional lights with a cone "
        ">= 90 degrees (directional lights, pyvista's 4 camera lights included, get one);",
        "- the map is an R32F colour texture holding `exp(11 * ldepth)` of the nearest surface, "
        "`ldepth = (w - near) / (far - near)`, cleared to the renderer's background (red "
        "channel), sampled with GL_LINEAR and no mipmaps: there is no separate blur pass;",
        "- the light camera's clipping range is fitted to the box of every prop of the "
        "renderer, visible or not, including the hidden `vtkLightActor` (a cone one world unit "
        "high) that pyvista's `add_light` adds per spotlight: for a mesh in metres that box is "
        "many times the mesh, the normalised depths are compressed and the shadows soft;",
        "- factor `1 - a + a * min(1, map * exp(-11 * ldepth))` on that light's diffuse and "
        "specular terms (`a`: the light's shadow attenuation); outside the light's frustum VTK "
        "leaves `1 + 7a` (only where a spotlight casts no light).",
        "",
        "## 1. One bake and one sampling, per mesh and resolution",
        "",
        "`render_ms`: the light camera's view rendered offscreen, depth and coverage read "
        "back; `factor_ms`: one light's factor at every vertex (that render, then the "
        "exponential values and bilinear ESM look-up at the texels the vertices read).",
        "",
    ]
    lines += _table(
        bakes,
        ["mesh", "triangles", "vertices", "resolution", "render_ms", "factor_ms"],
        ["{}", "{:,}", "{:,}", "{}", "{:.0f}", "{:.1f}"],
    )
    lines += [
        "",
        "Factor at a coarser resolution against VTK's 1024 (every vertex of the test scenes):",
        "",
    ]
    lines += _table(
        fidelity, ["scene", "resolution", "p99", "max"], ["{}", "{}", "{:.3f}", "{:.3f}"]
    )
    lines += [
        "",
        "## 2. Model vs VTK's `enable_shadows()` pixels (visible vertices, silhouettes excluded)",
        "",
        "`strong`: vertices the shadow-blind model puts above grey 0.5, away from shadow edges "
        "(no factor step > 0.2 within two rings). `vtk_shadowed`: share of them that VTK "
        "darkens by more than 15% of their lights' light. `agreement`: the model's "
        "shadowed/lit call equals VTK's; `blind`: the same for a shadow-blind model. Errors in "
        "grey levels (/255) at all compared vertices, read at 600 x 600 px: on the finest "
        "mesh (skull, hard shadows at its millimetre scale) part of the error is the probe's "
        "(skull seed 0 at 1200 x 1200: median 0.50, p90 5.13, measured 2026-12-15).",
        "",
    ]
    lines += _table(
        agree,
        [
            "scene",
            "visible",
            "strong",
            "vtk_shadowed",
            "agreement",
            "blind_agreement",
            "median",
            "p90",
            "blind_p90",
        ],
        ["{}", "{}", "{}", "{:.3f}", "{:.3f}", "{:.3f}", "{:.2f}", "{:.2f}", "{:.2f}"],
    )
    lines += [
        "",
        "What the agreement rests on: the model with one of VTK's behaviours left out (test "
        "scenes; errors /255 at the compared vertices).",
        "",
    ]
    lines += _table(
        ablation,
        ["variant", "scene", "agreement", "median", "p90"],
        ["{}", "{}", "{:.3f}", "{:.2f}", "{:.2f}"],
    )
    lines += [
        "",
        "## 3. A solve with the shadow term (numpy backend, `Problem.shadows`)",
        "",
        "`cache t`: a light that moved less than t of the frame scale in position and "
        "clipping range (100 t degrees in direction and cone) reuses its factor column; "
        "`cache off`: only an identical light does; `512 px`: the solve's maps at half "
        "VTK's resolution. `stale`: largest |factor the solve used - VTK's factor| at the "
        "sample vertices for the final rig. The solver holds the factor constant in its "
        "derivatives; `objective` is the solve's own (with its factors).",
        "",
    ]
    lines += _table(
        solves,
        [
            "mesh",
            "strokes",
            "variant",
            "seconds",
            "evaluations",
            "bakes",
            "lights",
            "objective",
            "stale",
        ],
        ["{}", "{}", "{}", "{:.2f}", "{:.0f}", "{:.0f}", "{:.0f}", "{:.4f}", "{:.3f}"],
    )
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="fewer meshes and resolutions")
    args = parser.parse_args(argv)
    pv.OFF_SCREEN = True
    meshes = BAKE_MESHES[1:2] if args.quick else BAKE_MESHES
    resolutions = [1024] if args.quick else RESOLUTIONS
    bakes = bake_costs(args.repeats, meshes, resolutions)
    fidelity = resolution_fidelity([256, 512] if not args.quick else [512])
    agree = agreement(AGREEMENT_MESHES[:1] if args.quick else AGREEMENT_MESHES, args.seeds)
    ablation = ablations() if not args.quick else []
    solves = solve_costs(
        "pelvis_left_vhf.ply", ["dark"] if args.quick else ["dark", "mixed"], 1 if args.quick else 3
    )
    text = report(bakes, fidelity, agree, ablation, solves, args)
    if not args.quick:
        RESULTS.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
