"""Your own scene: several coloured actors under pyvista's light kit
===================================================================

A scene as a pyvista user builds it: one mesh coloured by a scalar through viridis with a
specular highlight, one in a solid colour, one moved and rotated by a user matrix, all lit
by pyvista's default light kit. ``cv.LightDesigner(plotter)`` designs for that scene as it
is: the actors, their colours and scalar mapping stay, and only the lights change. A bright
stroke goes on one actor and a dark stroke on another. Writes ``scene_colours.png``
(before | strokes | after) and ``scene_lights.json`` into ``crayon-demo/`` (or ``--out DIR``).

Run headless on the paper's hip (pelvis, femur, sacrum)::

    PYVISTA_OFF_SCREEN=true python demos/scene_colours.py \\
        --meshes ../shared/meshes/pelvis_left_vhf.ply ../shared/meshes/femur_left_vhf.ply \\
        ../shared/meshes/sacrum_vhf.ply

With no ``--meshes`` it runs on the embedded frog skeleton, a pedestal and a marker ball.
"""

# %%
# The scene, built the usual pyvista way, designed and solved
# -----------------------------------------------------------
# One cell: the gallery's scraper closes the plotters a cell leaves open, and this plotter
# is the user's scene from start to end.
import argparse
import os

import numpy as np
import pyvista as pv
from _common import add_out_argument, output_folder, save_sheet
from scipy.spatial.transform import Rotation

import crayon_vtk as cv
from crayon_vtk.model.pixel_probe import read_vertex_pixels

ap = argparse.ArgumentParser(description=(__doc__ or "").strip().split("\n")[0])
ap.add_argument("--meshes", nargs=3, help="three mesh files (default: embedded meshes)")
ap.add_argument("--size", type=int, default=int(os.environ.get("CRAYON_DEMO_SIZE", "480")))
add_out_argument(ap)
args = ap.parse_args()
out = output_folder(args.out)

if args.meshes:
    first, second, third = (pv.read(path) for path in args.meshes)
else:
    from crayon_vtk.data import frog_skeleton, plate_under

    first = frog_skeleton(target_faces=20_000)
    lo, hi = np.asarray(first.bounds).reshape(3, 2).T
    extent = hi - lo
    # a ground plate under the skeleton and a ball beside it
    second = plate_under(first, size=1.6, resolution=120)
    third = pv.Sphere(
        radius=0.12 * extent.max(),
        center=(0.0, 0.0, lo[2] + 0.1 * extent.max()),
        theta_resolution=60,
        phi_resolution=60,
    )
first["height"] = first.points[:, 2]
lo, hi = np.asarray(first.bounds).reshape(3, 2).T
span = float(np.linalg.norm(hi - lo))

size = args.size
p = pv.Plotter(off_screen=True, window_size=(size, size))
p.ren_win.SetMultiSamples(0)
p.disable_anti_aliasing()
p.set_background((0.21, 0.23, 0.26))
actors = [
    p.add_mesh(
        first,
        scalars="height",
        cmap="viridis",
        specular=0.4,
        specular_power=15,
        smooth_shading=True,
        show_scalar_bar=False,
    ),
    p.add_mesh(second, color="ivory", specular=0.5, specular_power=30, smooth_shading=True),
    p.add_mesh(third, color="lightsteelblue", smooth_shading=True),
]
# the third actor is moved and rotated by a user matrix, as scripts often place parts
matrix = np.eye(4)
matrix[:3, :3] = Rotation.from_euler("z", 25, degrees=True).as_matrix()
if args.meshes:
    matrix[:3, 3] = (0.12, 0.0, -0.02)  # the sacrum beside the hip, in metres
else:
    matrix[:3, 3] = (hi[0] + 0.05 * span, lo[1] + 0.5 * (hi[1] - lo[1]), 0.0)
actors[2].user_matrix = matrix
if args.meshes:
    p.camera_position = "xz"
    p.camera.azimuth = 30
    p.camera.elevation = 15
else:
    p.camera_position = "iso"
p.reset_camera()
p.camera.zoom(1.2)
p.render()
before = np.asarray(p.screenshot(return_img=True))[:, :, :3].copy()

# The designer reads the scene
# One part per actor, in world coordinates, with its colours; the light kit is the rig.
d = cv.LightDesigner(p)
print(
    f"{len(d.part_names)} parts, {d.mesh.n_points} vertices; "
    f"{len(d.fixed_lights)} fixed lights ({', '.join(f.kind for f in d.fixed_lights)})"
)

# A bright stroke on the first actor, a dark one on the second
pm = d.prepared
seen = read_vertex_pixels(
    p, pm.points, pm.normals, np.asarray(p.camera.position), pm.faces, depth_tolerance=1e-3
).visible


lum = d.intensities()


def patch(part: int, *, bright: bool, radius: float) -> np.ndarray:
    """Visible vertices of one part around its brightest (or dimmest) visible region."""
    ids = np.flatnonzero(seen & (pm.part == part))
    # the region's level: the mean over a neighbourhood, not one crease
    tree = pm.kdtree
    level = np.array(
        [
            lum[tree.query_ball_point(pm.points[i] - pm.center, radius * pm.diagonal)].mean()
            for i in ids[::4]
        ]
    )
    centre = pm.points[ids[::4][np.argmax(level) if bright else np.argmin(level)]]
    near = np.linalg.norm(pm.points - centre, axis=1) < radius * pm.diagonal
    return np.flatnonzero(near & seen & (pm.part == part))


# the dimmest region of the first actor brighter, the brightest of the second darker
bright, dark = patch(0, bright=False, radius=0.12), patch(1, bright=True, radius=0.12)
d.paint(bright, pen="bright")
d.paint(dark, pen="dark")
marks = p.add_points(
    pm.points[np.r_[bright, dark]],
    scalars=np.r_[np.zeros(len(bright)), np.ones(len(dark))],
    cmap=["darkorange", "royalblue"],
    point_size=6,
    render_points_as_spheres=True,
    show_scalar_bar=False,
    name="crayon-marks",
)
p.render()
strokes = np.asarray(p.screenshot(return_img=True))[:, :, :3].copy()
p.remove_actor(marks)

# Solve, and look at VTK's own pixels
res = d.solve()
d.add_to(p)  # only the lights change
p.render()
after = np.asarray(p.screenshot(return_img=True))[:, :, :3].copy()
print(
    f"solve: {res.seconds:.2f} s, f {res.history[0]:.3f} -> {res.objective:.3f}, "
    f"{len(d.lights)} designed lights; compliance {res.compliance}"
)
assert all(a in p.renderer.actors.values() for a in actors)
d.save(out / "scene_lights.json")
sheet = save_sheet([before, strokes, after], out / "scene_colours.png")
print(f"wrote {sheet}")
p.close()
