"""Shadows on and off: the design sees what VTK's shadow maps do
==============================================================

A grazing spotlight over a skeleton lying on a plate: with ``plotter.enable_shadows()`` the
skeleton casts a shadow on the plate. A bright stroke painted inside that shadow asks for
light there. The designer follows the scene (``shadows=None``: on, because the plotter
renders shadows): its model includes VTK's shadow factor of every light, recomputed as the
solve moves them, and new lights are placed where ray casts say they reach the stroke. The
same stroke solved shadow-blind (``shadows=False``) is judged on the same shadowed pixels.
Writes ``shadows_on_off.png`` (shadows off | shadows on | stroke | shadow-aware result |
shadow-blind result) into ``crayon-demo/`` (or ``--out DIR``).

Run headless::

    PYVISTA_OFF_SCREEN=true python demos/shadows_on_off.py

``--mesh PATH`` lays another mesh on the plate; under the skull
(``../shared/meshes/skull_ct_headsq_iso1150.ply``) the shadow-blind solve meets 0.11 of the
stroke and the shadow-aware one 1.00.
"""

# %%
# A skeleton on a plate under one grazing spotlight, and a stroke in its shadow
# -----------------------------------------------------------------------------
# One cell: the gallery's scraper closes the plotters a cell leaves open.
import argparse
import os

import numpy as np
import pyvista as pv
from _common import add_out_argument, output_folder, save_sheet

import crayon_vtk as cv
from crayon_vtk.data import plate_under
from crayon_vtk.model.pixel_probe import read_vertex_pixels
from crayon_vtk.model.raycast import first_hits
from crayon_vtk.model.spotlight import luminance

ap = argparse.ArgumentParser(description=(__doc__ or "").strip().split("\n")[0])
ap.add_argument("--mesh", help="a mesh file (default: the embedded frog skeleton)")
ap.add_argument("--size", type=int, default=int(os.environ.get("CRAYON_DEMO_SIZE", "480")))
add_out_argument(ap)
args = ap.parse_args()
out = output_folder(args.out)

if args.mesh:
    model = pv.read(args.mesh)
else:
    from crayon_vtk.data import frog_skeleton

    model = frog_skeleton(target_faces=20_000)
lo, hi = np.asarray(model.bounds).reshape(3, 2).T
extent = hi - lo
plate = plate_under(model)
centre = (lo + hi) / 2
size = args.size


def scene(*, shadows: bool) -> pv.Plotter:
    p = pv.Plotter(off_screen=True, window_size=(size, size))
    p.ren_win.SetMultiSamples(0)
    p.disable_anti_aliasing()
    p.set_background((0.21, 0.23, 0.26))
    p.add_mesh(model, color="ivory", ambient=0.1, diffuse=0.8, smooth_shading=True)
    p.add_mesh(plate, color="white", ambient=0.15, diffuse=0.8, smooth_shading=True)
    p.remove_all_lights()
    grazing = np.array([1.0, 0.3, 0.75])
    grazing /= np.linalg.norm(grazing)
    key = cv.Spotlight.soft(
        position=centre + 1.2 * np.linalg.norm(extent) * grazing,
        focal_point=centre,
        cone_angle=50.0,
        intensity=1.0,
    )
    p.add_light(key.to_vtk())
    p.camera_position = "iso"
    p.camera.azimuth = 200
    p.reset_camera()
    p.camera.zoom(1.3)
    if shadows:
        p.enable_shadows()
    p.render()
    return p


def picture(p) -> np.ndarray:
    p.render()
    return np.asarray(p.screenshot(return_img=True))[:, :, :3].copy()


off = scene(shadows=False)
shadows_off = picture(off)
off.close()

p = scene(shadows=True)
shadows_on = picture(p)
d = cv.LightDesigner(p)  # follows the scene: shadows on
pm = d.prepared
print(f"{d.mesh.n_points} vertices in {len(d.part_names)} parts; shadows: {d.shadows}")

# A bright stroke inside the cast shadow.
# On the plate right under the skeleton's body: every ray from there straight up hits a bone,
# so light reaches it only through the gaps between them.
seen = read_vertex_pixels(
    p, pm.points, pm.normals, np.asarray(p.camera.position), pm.faces, depth_tolerance=1e-3
).visible
plate_seen = np.flatnonzero(seen & (pm.part == 1))
up = np.array([0.0, 0.0, pm.diagonal])
cells, _ = first_hits(pm.locator, pm.points[plate_seen] + 1e-4 * up, pm.points[plate_seen] + up)
under = plate_seen[cells >= 0]
middle = np.median(pm.points[under], axis=0)
stroke = under[np.argsort(np.linalg.norm(pm.points[under] - middle, axis=1))][:150]
before = luminance(read_vertex_pixels(p, pm.points, depth_tolerance=1e-3).rgb[stroke])
# the stroke's triangles in orange, drawn just in front of the plate
patch = d.mesh.extract_points(stroke, adjacent_cells=False).extract_surface(
    algorithm="dataset_surface"
)
marks = p.add_mesh(patch, color="darkorange", ambient=1.0, diffuse=0.0)
marks.mapper.SetResolveCoincidentTopologyToPolygonOffset()
marks.mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(-2.0, -2.0)
painted = picture(p)
p.remove_actor(marks)
p.close()


# %%
# The same stroke, shadow-aware and shadow-blind, judged on VTK's shadowed pixels
# --------------------------------------------------------------------------------
def design(shadows):
    q = scene(shadows=True)
    dd = cv.LightDesigner(q, shadows=shadows)
    dd.paint(stroke, pen="bright")
    res = dd.solve()
    dd.add_to(q)
    img = picture(q)
    after = luminance(read_vertex_pixels(q, pm.points, depth_tolerance=1e-3).rgb[stroke])
    q.close()
    met = float(np.mean(after - before >= 0.05))
    kind = "aware" if shadows is None else "blind"
    term = dd._backend_obj.problem.shadows
    bakes = f", {term.bakes} shadow maps baked, {term.reuses} reused" if term else ""
    print(
        f"shadow-{kind}: {res.seconds:.2f} s{bakes}, {len(res.lights)} lights; stroke met "
        f"on VTK's shadowed pixels: {met:.2f} (the model said {res.compliance['bright']:.2f})"
    )
    return img


aware_img = design(None)
blind_img = design(False)
sheet = save_sheet(
    [shadows_off, shadows_on, painted, aware_img, blind_img], out / "shadows_on_off.png"
)
print(f"wrote {sheet}")
