"""What shadows cost a solve, and what they buy on VTK's shadowed pixels.

A bright stroke painted inside a cast shadow (where the shadow-blind model says "lit" and
the shadow-aware one "dark"), solved shadow-aware at several rebake tolerances
(``LightDesigner.shadow_tolerances``) and shadow-blind, each judged on VTK's own pixels with
``enable_shadows()`` on: the share of the stroke's vertices whose luminance rose by 0.05.
A warm-up solve runs first (imports, GL context) and every scene's solves run back to back.

Run: ``python -m benchmarks.bench_shadow_solve``; writes benchmarks/results/shadow_solve.md.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.model.pixel_probe import read_vertex_pixels
from crayon_vtk.model.spotlight import luminance

from .scenarios import load_mesh

W = 480
TOLERANCES = [(0.02, 2.0), (0.05, 5.0), (0.1, 10.0)]
OUT = Path(__file__).parent / "results" / "shadow_solve.md"


def scenes():
    """name -> function(plotter) adding the actors; every scene gets one grazing spot."""
    from crayon_vtk.data import frog_skeleton, plate_under

    skeleton = frog_skeleton(target_faces=20_000)
    pelvis = load_mesh("pelvis_left_vhf.ply")
    sacrum = load_mesh("sacrum_vhf.ply")

    def on_plate(model):
        plate = plate_under(model)

        def add(p):
            p.add_mesh(model, color="ivory", ambient=0.1, diffuse=0.8, smooth_shading=True)
            p.add_mesh(plate, color="white", ambient=0.15, diffuse=0.8, smooth_shading=True)

        return add

    def beside(p):
        p.add_mesh(pelvis, color="white", ambient=0.1, diffuse=0.8, smooth_shading=True)
        actor = p.add_mesh(sacrum, color="wheat", ambient=0.1, diffuse=0.8, smooth_shading=True)
        actor.position = (0.13, 0.0, 0.0)

    return {
        "frog skeleton on a plate": (on_plate(skeleton), (1.0, 0.3, 0.75), 1),
        "pelvis on a plate": (on_plate(pelvis), (1.0, 0.3, 0.75), 1),
        "sacrum beside the pelvis": (beside, (0.967, -0.045, -0.252), 0),
    }


def build(add, key_dir):
    p = pv.Plotter(off_screen=True, window_size=(W, W))
    p.ren_win.SetMultiSamples(0)
    p.disable_anti_aliasing()
    add(p)
    box = np.array(p.bounds).reshape(3, 2)
    centre, size = box.mean(axis=1), float(np.linalg.norm(box[:, 1] - box[:, 0]))
    key = np.asarray(key_dir) / np.linalg.norm(key_dir)
    p.remove_all_lights()
    p.add_light(
        cv.Spotlight.soft(
            position=centre + 0.9 * size * key, focal_point=centre, cone_angle=50.0, intensity=1.0
        ).to_vtk()
    )
    p.camera_position = "iso"
    p.camera.azimuth = 200
    p.reset_camera()
    p.enable_shadows()
    p.render()
    return p


def shadowed_stroke(add, key_dir, part):
    p = build(add, key_dir)
    d = cv.LightDesigner(p)
    pm = d.prepared
    seen = read_vertex_pixels(
        p, pm.points, pm.normals, np.asarray(p.camera.position), pm.faces, depth_tolerance=1e-3
    ).visible
    aware = d.intensities()
    d.shadows = False
    blind = d.intensities()
    candidates = np.flatnonzero(seen & (pm.part == part) & (blind > 0.35) & (aware < 0.6 * blind))
    middle = np.median(pm.points[candidates], axis=0)
    order = np.argsort(np.linalg.norm(pm.points[candidates] - middle, axis=1))
    stroke = candidates[order][:200]
    before = luminance(read_vertex_pixels(p, pm.points, depth_tolerance=1e-3).rgb)
    p.close()
    return stroke, before, pm


def solve_once(add, key_dir, stroke, before, pm, tolerance):
    p = build(add, key_dir)
    d = cv.LightDesigner(p, shadows=None if tolerance else False)
    if tolerance:
        d.shadow_tolerances = dict(
            position_tolerance=tolerance[0], angle_tolerance_deg=tolerance[1]
        )
    d.paint(stroke, pen="bright")
    t = time.perf_counter()
    res = d.solve()
    seconds = time.perf_counter() - t
    d.add_to(p)
    p.render()
    after = luminance(read_vertex_pixels(p, pm.points, depth_tolerance=1e-3).rgb)
    term = d._backend_obj.problem.shadows
    p.close()
    return dict(
        seconds=seconds,
        bakes=term.bakes if term is not None else 0,
        evaluations=res.evaluations,
        f=res.objective,
        model=res.compliance["bright"],
        met=float(np.mean(after[stroke] - before[stroke] >= 0.05)),
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args(argv)
    rows = []
    warmed = False
    for name, (add, key_dir, part) in scenes().items():
        stroke, before, pm = shadowed_stroke(add, key_dir, part)
        if not warmed:
            solve_once(add, key_dir, stroke, before, pm, None)
            warmed = True
        for tolerance in [None] + TOLERANCES:
            runs = [
                solve_once(add, key_dir, stroke, before, pm, tolerance) for _ in range(args.repeats)
            ]
            row = dict(runs[0], seconds=statistics.median(r["seconds"] for r in runs))
            rows.append((name, tolerance, row))
            label = "blind" if tolerance is None else f"{tolerance[0]} / {tolerance[1]} deg"
            print(name, label, row, flush=True)
    lines = [
        "# What shadows cost a solve (numpy backend, 2-core machine, llvmpipe)",
        "",
        __doc__.split("\n\n")[1].replace("\n", " "),
        "",
        "| scene | solve | median s | time / blind | shadow maps baked | evaluations | f "
        "| model compliance | met on VTK's shadowed pixels |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    blind = {}
    for name, tolerance, row in rows:
        if tolerance is None:
            blind[name] = row["seconds"]
        label = (
            "shadow-blind"
            if tolerance is None
            else (f"aware, rebake at {tolerance[0]} diag / {tolerance[1]} deg")
        )
        lines.append(
            f"| {name} | {label} | {row['seconds']:.2f} | {row['seconds'] / blind[name]:.1f}x "
            f"| {row['bakes']} | {row['evaluations']} | {row['f']:.4f} | {row['model']:.2f} "
            f"| {row['met']:.2f} |"
        )
    OUT.write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
