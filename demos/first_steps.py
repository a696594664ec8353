"""First steps: two strokes, one solve
=====================================

Paint one bright stroke over a dim part of the mesh and one dark stroke over a lit part far
from it, through a plotter's camera, exactly as a mouse drag would. One ``solve()`` turns the
strokes into positional spotlights. Writes ``first_steps.png`` (before | strokes | after)
and ``first_steps_lights.json`` into ``crayon-demo/`` (or ``--out DIR``).

Run headless::

    PYVISTA_OFF_SCREEN=true python demos/first_steps.py
    PYVISTA_OFF_SCREEN=true python demos/first_steps.py --mesh ../shared/meshes/pelvis_left_vhf.ply
"""

# %%
# A designer on the mesh, and the camera we paint through
# -------------------------------------------------------
# ``LightDesigner`` prepares the mesh (normals, the sphere of lights) and starts from the
# default lighting: one wide spotlight on the sphere of lights.
import numpy as np
import pyvista as pv
from _common import (
    BACKGROUND,
    camera_for,
    cv,
    load_mesh,
    parse_args,
    pick_far_apart,
    render,
    report,
    save_sheet,
    screen_regions,
    stroke_over,
    visible_intensity,
)

args = parse_args(__doc__)
d = cv.LightDesigner(load_mesh(args.mesh), seed=0)
size = args.size
camera = camera_for(d, size, azimuth=args.azimuth, elevation=args.elevation)
before = render(d, camera, size, label="before: the default light")

# %%
# Two strokes
# -----------
# Cut the picture into stroke-sized squares, take the dimmest one and, among the brightest
# quarter, the one furthest from it, and stroke over their centres in display pixels.
# ``stroke`` casts rays through the camera, so only the visible surface is painted.
seen, c = visible_intensity(d, camera, size)
regions = screen_regions(d, camera, size, seen=seen, intensities=c)
dim = regions[0][0]
lit = pick_far_apart(d, np.array([r[0] for r in regions[-max(1, len(regions) // 4) :]]), [dim])[0]
painted = [
    ("bright", stroke_over(d, dim, camera, size, "bright")),
    ("dark", stroke_over(d, lit, camera, size, "dark")),
]
strokes = render(d, camera, size, painted=painted, label="strokes: bright (orange), dark (blue)")
print(f"{d.prepared.n_points} vertices; painted {[(pen, len(ids)) for pen, ids in painted]}")
print(f"mean intensity before: {report(d, painted, seen=seen, camera=camera)}")

# %%
# Solve, save the rig, compare
# ----------------------------
res = d.solve()
print(
    f"solve: {res.seconds:.2f} s, f {res.history[0]:.3f} -> {res.objective:.3f}, "
    f"{len(d.lights)} lights ({res.added} added)"
)
print(f"mean intensity after: {report(d, painted, seen=seen, camera=camera)}")
after = render(d, camera, size, label=f"after: {len(d.lights)} spotlights")
d.save(args.out / "first_steps_lights.json")
sheet = save_sheet([before, strokes, after], args.out / "first_steps.png")
print(f"wrote {sheet} and {args.out / 'first_steps_lights.json'}")

# %%
# The rig is ordinary VTK lights
# ------------------------------
# Any pyvista plotter shows the same lighting: ``add_to`` adds the mesh with the designer's
# material and replaces the light kit by the designed spotlights (``cv.load_lights`` reads
# the JSON back). Without ``PYVISTA_OFF_SCREEN`` this window is interactive.
p = pv.Plotter(window_size=(size, size))
p.set_background(BACKGROUND)
d.add_to(p)
p.camera = camera
p.show(auto_close=False)
