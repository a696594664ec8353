"""The strokes judged on the path-traced picture (issue 30, the paper's Figure 1(d)).

On three meshes, a Figure-1 design (a bright stroke on a dim region, dark strokes on the two
lit regions furthest from it) is solved in physical mode (``solve(subtractive=False)``), and
the scene is path-traced by Mitsuba 3 (:mod:`crayon_vtk.exchange.mitsuba`: shadows and
inter-reflection, ``max_depth`` 8) with the starting rig and with the designed one. For each
stroke, its vertices seen through the camera (front-facing, unoccluded in VTK's depth buffer)
are projected to pixels (:func:`crayon_vtk.model.camera.world_to_display`); the luminance of a
3x3 block there is compared: the share that moved the way the pen asked (brighter for
``bright``, darker for ``dark``) must be at least 0.9 per stroke. Each mesh is run with
several seeds (the designer's and the sampler's); the median and worst share are reported,
with the time of a path-traced render.

Run: ``python -m benchmarks.bench_path_traced``; writes benchmarks/results/path_traced.md
and path_traced.png (stroke picture | VTK | path-traced start | path-traced design, seed 0).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import crayon_vtk as cv
from crayon_vtk.exchange.mitsuba import path_traced, to_vtk_pixels
from crayon_vtk.model.camera import world_to_display
from crayon_vtk.model.spotlight import luminance

from .scenarios import load_mesh

sys.path.insert(0, str(Path(__file__).parents[1] / "demos"))
from _common import (  # noqa: E402  (the demos' stroke helpers, shared with Figure 1)
    BACKGROUND,
    _renderer,
    camera_for,
    pick_far_apart,
    render,
    save_sheet,
    screen_regions,
    stroke_over,
    visible_intensity,
)

OUT = Path(__file__).parent / "results" / "path_traced.md"
PICTURE = OUT.with_suffix(".png")
#: mesh name -> (loader, azimuth of the view)
MESHES = {
    "frog skeleton": (lambda: cv.data.frog_skeleton(), 0.0),
    "pelvis": (lambda: load_mesh("pelvis_left_vhf.ply"), 90.0),
    "bunny": (lambda: load_mesh("stanford_bunny.ply"), 0.0),
}


def figure1_strokes(d, camera, size):
    """The Figure-1 strokes: [(pen, painted ids)] and the seen vertex ids."""
    seen, c = visible_intensity(d, camera, size)
    regions = screen_regions(d, camera, size, seen=seen, intensities=c)
    cavity = min(regions, key=lambda r: r[1] + 0.3 * r[2])[0]
    lit = np.array([r[0] for r in regions[-max(2, len(regions) // 3) :]])
    painted = [("bright", stroke_over(d, cavity, camera, size, "bright"))]
    context = pick_far_apart(d, lit, [cavity], k=2)
    painted += [("dark", stroke_over(d, v, camera, size, "dark")) for v in context]
    return painted, seen


def block_luminance(image, pixels) -> np.ndarray:
    """(n,) mean luminance of the 3x3 block at each (n, 2) (col, row) of (h, w, 4) ``image``."""
    h, w = image.shape[:2]
    lum = luminance(image[..., :3])
    out = np.zeros(len(pixels))
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            out += lum[np.clip(pixels[:, 1] + dy, 0, h - 1), np.clip(pixels[:, 0] + dx, 0, w - 1)]
    return out / 9.0


def stroke_pixels(d, ids, camera, size) -> np.ndarray:
    """(n, 2) (col, row) pixels, row 0 at the top, of vertices ``ids``."""
    xy = world_to_display(d.mesh.points[ids], _renderer(camera), (size, size))[:, :2]
    col = np.clip(xy[:, 0].astype(int), 0, size - 1)
    row = np.clip(size - 1 - xy[:, 1].astype(int), 0, size - 1)
    return np.c_[col, row]


def run_one(name, seed, size, spp):
    """One design on one mesh: per-stroke shares, render seconds, pictures."""
    loader, azimuth = MESHES[name]
    d = cv.LightDesigner(loader(), seed=seed)
    camera = camera_for(d, size, azimuth=azimuth)
    painted, seen = figure1_strokes(d, camera, size)
    start = d.lights
    d.solve(subtractive=False)
    designed = d.lights
    images, seconds = [], []
    for lights in (start, designed):
        d.lights = lights
        t = time.perf_counter()
        images.append(path_traced(d, camera=camera, window_size=(size, size), spp=spp, seed=seed))
        seconds.append(time.perf_counter() - t)
    d.lights = designed
    shares = []
    for pen, ids in painted:
        ids = np.intersect1d(ids, seen)
        px = stroke_pixels(d, ids, camera, size)
        change = block_luminance(images[1], px) - block_luminance(images[0], px)
        shares.append(
            (pen, len(ids), float(np.mean(change > 0 if pen == "bright" else change < 0)))
        )
    sheet = [render(d, camera, size, lights=start, painted=painted), render(d, camera, size)]
    sheet += [to_vtk_pixels(img, background=BACKGROUND) for img in images]
    return shares, seconds, len(designed), sheet


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--spp", type=int, default=256)
    args = ap.parse_args(argv)
    rows, times, sheets, ok = [], [], [], True
    for name in MESHES:
        for seed in args.seeds:
            print(f"{name}: seed {seed}", flush=True)
            shares, seconds, n_lights, sheet = run_one(name, seed, args.size, args.spp)
            times += seconds
            if seed == args.seeds[0]:
                sheets.append(sheet)
            for k, (pen, n, share) in enumerate(shares):
                rows.append((name, seed, k + 1, pen, n, share, n_lights))
                ok &= share >= 0.9
                print(f"  stroke {k + 1} ({pen}, {n} seen vertices): {share:.3f}", flush=True)
    write_results(rows, times, args, ok, sheets)
    return 0 if ok else 1


def write_results(rows, times, args, ok, sheets) -> None:
    from PIL import Image

    lines = [
        "# Strokes judged on the path-traced picture",
        "",
        "`python -m benchmarks.bench_path_traced` (Mitsuba 3.9.1, `scalar_rgb`, 2 shared CPU "
        f"cores). Path tracer: `path`, max_depth 8, {args.size}x{args.size} pixels, {args.spp} "
        f"spp, seeds {args.seeds} (designer and sampler). Share = a stroke's seen vertices whose "
        "3x3-pixel luminance moved the asked way, path-traced designed rig vs path-traced start.",
        "",
        "| mesh | stroke | pen | seen vertices (seed 0) | median share | worst share |",
        "|---|---|---|---|---|---|",
    ]
    for name in MESHES:
        for k in sorted({r[2] for r in rows if r[0] == name}):
            got = [r for r in rows if r[0] == name and r[2] == k]
            shares = [r[5] for r in got]
            lines.append(
                f"| {name} | {k} | {got[0][3]} | {got[0][4]} | {statistics.median(shares):.3f} "
                f"| {min(shares):.3f} |"
            )
    lines += [
        "",
        f"Every stroke at least 0.9 on every mesh and seed: **{'yes' if ok else 'no'}**.",
        f"Path-traced render: median {statistics.median(times):.2f} s, worst {max(times):.2f} s "
        f"({len(times)} renders).",
    ]
    OUT.write_text("\n".join(lines) + "\n")
    scratch = [save_sheet(s, OUT.with_name(f".row{i}.png")) for i, s in enumerate(sheets)]
    rows_img = [np.asarray(Image.open(p)) for p in scratch]
    for p in scratch:
        p.unlink()
    Image.fromarray(np.vstack(rows_img)).save(PICTURE)
    print(f"wrote {OUT} and {PICTURE}")


if __name__ == "__main__":
    raise SystemExit(main())
