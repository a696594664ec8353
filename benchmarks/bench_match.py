"""Match a picture: error to the picture, lights and seconds on pictures of hidden rigs.

Each case hides a rig of two spotlights (the default light moved 15-40 degrees with intensity
0.6-1.0, plus one 12-25 degree spot aimed at a visible vertex; :func:`harness.ground_truth_rig`),
renders it with VTK (offscreen plotter, the prepared mesh through ``mesh_actor`` and
``set_scene_lights``), and matches a designer at the default lighting to that picture.

Measures, per case:

``reduction``
    ``1 - E_after / E_before``, E the mean |rendered - picture| luminance over the model's
    pixels (pixels where the model covers the picture or the render).
``lights``, ``seconds``
    Lights of the matched rig; wall time of ``match_image`` (picture read included).
``tone change``
    The picture is also given as ``picture ** 1.4`` and ``0.8 * picture``; the recovered
    rig's modelled luminance on the visible vertices is compared with the rig recovered from
    the plain picture: ``mean |c_tone - c_plain| / mean |c_start - c_plain|`` (0: the same
    lighting; 1: as far from it as the start).

Run: ``python -m benchmarks.bench_match``; writes benchmarks/results/match.md.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.model.render import mesh_actor, set_scene_lights
from crayon_vtk.session.match import LUMA, match_image

from .harness import front_facing, ground_truth_rig, prepared_mesh

MESHES = ["heptoroid.ply", "pelvis_left_vhf.ply", "stanford_bunny.ply", "femur_left_vhf.ply"]
SEEDS = [0, 1]
WINDOW = (400, 400)
RESULTS = Path(__file__).resolve().parent / "results" / "match.md"


def render(prepared, lights, camera_position, window_size=WINDOW):
    """(picture (h, w, 3) uint8, model-pixel mask (h, w) bool) of ``lights`` on the mesh."""
    p = pv.Plotter(off_screen=True, window_size=window_size)
    p.ren_win.SetMultiSamples(0)
    p.add_actor(mesh_actor(prepared.polydata, cv.Material()), reset_camera=True)
    set_scene_lights(p, lights)
    if camera_position is None:
        p.camera_position = "iso"
        p.reset_camera()
    else:
        p.camera_position = camera_position
    p.render()
    img = np.asarray(p.screenshot(return_img=True))[:, :, :3].copy()
    z = np.asarray(p.get_image_depth(fill_value=np.nan))
    cam = pv.Camera()
    cam.DeepCopy(p.camera)
    cpos = p.camera_position
    p.close()
    return img, np.isfinite(z), cam, cpos


def luminance(img) -> np.ndarray:
    return np.asarray(img, dtype=float)[:, :, :3] @ LUMA / 255.0


def picture_error(a, b, mask) -> float:
    return float(np.mean(np.abs(luminance(a) - luminance(b))[mask]))


def hidden_rig(prepared, seed: int):
    d = cv.LightDesigner(prepared, seed=seed, backend="numpy")
    rng = np.random.default_rng([seed, 1, 6])
    front = front_facing(prepared, d.eye)
    return ground_truth_rig(prepared, d.default_light(), d.eye, front, rng, 1)


def run_case(name: str, seed: int, tones=True) -> dict:
    pm = prepared_mesh(name)
    gt = hidden_rig(pm, seed)
    picture, mask_gt, cam, cpos = render(pm, gt, None)
    d0 = cv.LightDesigner(pm, seed=seed, backend="numpy")
    start_img, mask_start, _, _ = render(pm, d0.lights, cpos)
    d = cv.LightDesigner(pm, seed=seed, backend="numpy")
    t, cpu = time.perf_counter(), time.process_time()
    res = match_image(d, picture, camera=cam, window_size=WINDOW)
    seconds, cpu = time.perf_counter() - t, time.process_time() - cpu
    after_img, mask_after, _, _ = render(pm, d.lights, cpos)
    before = picture_error(start_img, picture, mask_gt | mask_start)
    after = picture_error(after_img, picture, mask_gt | mask_after)
    row = dict(
        case=f"{name.split('.')[0]}#s{seed}",
        before=before,
        after=after,
        reduction=1 - after / before,
        lights=len(d.lights),
        rounds=len(res.history) - 1,
        seconds=seconds,
        cpu=cpu,
        tone=(res.tone.gain, res.tone.gamma),
    )
    if tones:
        from crayon_vtk.session.match import sample_picture

        ids = sample_picture(pm, picture / 255.0, camera=cam, window_size=WINDOW).ids
        c_plain = np.clip(d.intensities(camera=cam)[ids], 0, 1)
        c_start = np.clip(d0.intensities(camera=cam)[ids], 0, 1)
        base = float(np.mean(np.abs(c_start - c_plain)))
        for label, pic in (
            ("gamma 1.4", (picture / 255.0) ** 1.4),
            ("scale 0.8", 0.8 * picture / 255.0),
        ):
            dt = cv.LightDesigner(pm, seed=seed, backend="numpy")
            rt = match_image(dt, pic, camera=cam, window_size=WINDOW)
            c_t = np.clip(dt.intensities(camera=cam)[ids], 0, 1)
            row[label] = float(np.mean(np.abs(c_t - c_plain))) / base
            row[label + " tone"] = (rt.tone.gain, rt.tone.gamma)
            row[label + " lights"] = len(dt.lights)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--meshes", nargs="*", default=MESHES)
    ap.add_argument("--seeds", nargs="*", type=int, default=SEEDS)
    ap.add_argument("--no-tones", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    rows = []
    load_start = os.getloadavg()
    for name in args.meshes:
        for seed in args.seeds:
            row = run_case(name, seed, tones=not args.no_tones)
            rows.append(row)
            print(row, flush=True)
    load = os.getloadavg()
    red = [r["reduction"] for r in rows]
    summary = dict(
        median_reduction=statistics.median(red),
        worst_reduction=min(red),
        median_lights=statistics.median(r["lights"] for r in rows),
        median_seconds=statistics.median(r["seconds"] for r in rows),
        median_cpu=statistics.median(r["cpu"] for r in rows),
    )
    print(summary, "load average", load)
    if args.no_write:
        return 0
    tone_cols = not args.no_tones
    lines = [
        "# Match a picture (benchmarks/bench_match.py)",
        "",
        f"{len(rows)} pictures {WINDOW[0]}x{WINDOW[1]} of hidden 2-spotlight rigs, matched from "
        "the default lighting. Error: mean |render - picture| luminance over the model's pixels.",
        "",
        "| case | error before | error after | reduction | lights | rounds | wall s | CPU s | "
        "tone (gain, gamma)" + (" | gamma 1.4 change | scale 0.8 change |" if tone_cols else " |"),
        "|---|---:|---:|---:|---:|---:|---:|---:|---|" + ("---:|---:|" if tone_cols else ""),
    ]
    for r in rows:
        line = (
            f"| {r['case']} | {r['before']:.4f} | {r['after']:.4f} | {r['reduction']:.3f} | "
            f"{r['lights']} | {r['rounds']} | {r['seconds']:.2f} | {r['cpu']:.2f} | "
            f"{r['tone'][0]:.3f}, {r['tone'][1]:.3f} |"
        )
        if tone_cols:
            for label in ("gamma 1.4", "scale 0.8"):
                gain, gamma = r[label + " tone"]
                line += f" {r[label]:.3f} (gain {gain:.2f}, gamma {gamma:.2f}) |"
        lines.append(line)
    lines += [
        "",
        f"- reduction: median {summary['median_reduction']:.3f}, worst "
        f"{summary['worst_reduction']:.3f}",
        f"- lights: median {summary['median_lights']}; seconds per picture: median "
        f"{summary['median_seconds']:.2f} wall, {summary['median_cpu']:.2f} CPU (one process; "
        "the machine is shared, see the load average)",
    ]
    if tone_cols:
        for label in ("gamma 1.4", "scale 0.8"):
            vals = [r[label] for r in rows]
            lines.append(
                f"- {label} change of the picture: recovered lighting differs from the plain "
                f"picture's by median {statistics.median(vals):.3f}, worst {max(vals):.3f} "
                "(mean |c_tone - c_plain| / mean |c_start - c_plain| on the compared vertices)"
            )
    lines.append(
        f"- load average (1, 5, 15 min) at the start: {' '.join(f'{v:.2f}' for v in load_start)}, "
        f"at the end: {' '.join(f'{v:.2f}' for v in load)} (2 cores shared with other agents)"
    )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
