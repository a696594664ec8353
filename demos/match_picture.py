"""Figure 5: match a picture
==========================

Recover the lighting of a pre-rendered image (the paper's Figure 5, on the heptoroid). A
picture of the mesh is rendered under a hidden rig of two spotlights (optionally with a
gamma applied, as if it came from another program), then a designer at the default
lighting matches it. Writes ``match_picture.png`` (picture | start | result),
``match_lights.json`` and ``match_camera.json`` into ``crayon-demo/`` (or ``--out DIR``).

Run headless::

    PYVISTA_OFF_SCREEN=true python demos/match_picture.py
    PYVISTA_OFF_SCREEN=true python demos/match_picture.py --mesh ../shared/meshes/heptoroid.ply
"""

# %%
# The hidden rig
# --------------
# The picture's lighting: the default light swung and dimmed, plus a narrow spot. The
# designer never sees these lights, only the picture they make.

from __future__ import annotations

import argparse
import os

import numpy as np
import pyvista as pv
from _common import add_out_argument, output_folder

import crayon_vtk as cv
from crayon_vtk.session.match import match_image, render_view, side_by_side, write_camera_file

BACKGROUND = (0.25, 0.27, 0.3)


def hidden_rig(designer, camera) -> list:
    """The default light swung 35 degrees about the view-up axis, dimmed, plus a 16-degree
    spot from above the camera aimed at the visible vertex furthest to the picture's right."""
    pm = designer.prepared
    key = designer.default_light()
    up = np.asarray(camera.GetViewUp(), dtype=float)
    a = np.radians(35.0)
    k = up / np.linalg.norm(up)
    v = np.asarray(key.position) - pm.center
    swung = v * np.cos(a) + np.cross(k, v) * np.sin(a) + k * (k @ v) * (1 - np.cos(a))
    eye = np.asarray(camera.GetPosition(), dtype=float)
    view = (pm.center - eye) / np.linalg.norm(pm.center - eye)
    right = np.cross(view, k)
    facing = np.einsum("ij,ij->i", pm.normals, eye - pm.points) > 0
    ids = np.flatnonzero(facing)
    target = pm.points[ids[np.argmax((pm.points[ids] - pm.center) @ right)]]
    target = pm.center + 0.6 * (target - pm.center)
    spot_pos = pm.center + pm.sphere_radius * (0.5 * k - 0.8 * view) / np.linalg.norm(
        0.5 * k - 0.8 * view
    )
    return [
        key.replace(position=pm.center + swung, intensity=0.75),
        cv.Spotlight(position=spot_pos, focal_point=target, intensity=0.6, cone_angle=16.0),
    ]


# %%
# Render the picture, match it, compare
# -------------------------------------
# ``match_image`` estimates the picture's tone (gain, gamma), then solves for lights whose
# render matches it, adding lights at the hot spots of what is still missing.


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--mesh", help="a mesh file (default: the embedded frog skeleton)")
    ap.add_argument("--gamma", type=float, default=1.0, help="gamma applied to the picture")
    ap.add_argument(
        "--size",
        type=int,
        default=int(os.environ.get("CRAYON_DEMO_SIZE", "400")),
        help="picture width and height in pixels",
    )
    add_out_argument(ap)
    args = ap.parse_args(argv)
    from crayon_vtk.data import frog_skeleton

    mesh = pv.read(args.mesh) if args.mesh else frog_skeleton()
    d = cv.LightDesigner(mesh, seed=0)
    window = (args.size, args.size)
    p = pv.Plotter(off_screen=True, window_size=window)
    d.add_to(p)
    p.camera_position = "iso"
    p.reset_camera()
    p.camera.zoom(1.4)
    camera = pv.Camera()
    camera.DeepCopy(p.camera)
    out = output_folder(args.out)
    write_camera_file(out / "match_camera.json", p)
    p.close()

    rig = hidden_rig(d, camera)
    # another program's picture: its own background (estimated from the border, never painted)
    picture = render_view(d, camera, window, lights=rig, background=BACKGROUND)
    if args.gamma != 1.0:
        picture = np.round(255 * (picture / 255.0) ** args.gamma).astype(np.uint8)
    start = render_view(d, camera, window, background=BACKGROUND)
    res = match_image(d, picture, camera=camera, window_size=window)
    result = render_view(d, camera, window, background=BACKGROUND)
    d.save(out / "match_lights.json")
    sheet = side_by_side(
        [picture, start, result],
        [
            "picture (hidden rig: 2 spotlights)",
            f"start, the default light (error {res.history[0]:.3f})",
            f"result, {len(d.lights)} lights after {len(res.history) - 1} rounds "
            f"(error {res.history[-1]:.3f})",
        ],
        out / "match_picture.png",
    )
    print(
        f"{d.prepared.n_points} vertices; error to the picture {res.history[0]:.4f} -> "
        f"{res.history[-1]:.4f} ({100 * res.reduction:.0f}% less) in {len(res.history) - 1} "
        f"rounds, {len(d.lights)} lights, tone gain {res.tone.gain:.3f} gamma "
        f"{res.tone.gamma:.3f}, {res.seconds:.1f} s; {res.stopped}; wrote {sheet}"
    )
    return 0


if __name__ == "__main__":
    main()
