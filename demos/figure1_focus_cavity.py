"""Figure 1: bring a cavity into focus
=====================================

The paper's Figure 1 brings the hip's cavity (the acetabulum of the pelvis) into focus: a
bright stroke inside the dim cavity and dark strokes on the lit surface around it, so the
eye goes to the cavity and the rest recedes. Here the "cavity" is a dim stroke-sized region,
preferring the middle of the picture, and the context is the two lit regions furthest from
it. Writes ``figure1_focus_cavity.png`` (before | strokes | after) and
``figure1_lights.json`` into ``crayon-demo/`` (or ``--out DIR``).

Run headless on the paper's pelvis::

    PYVISTA_OFF_SCREEN=true python demos/figure1_focus_cavity.py \\
        --mesh ../shared/meshes/pelvis_left_vhf.ply --azimuth 90

(``--azimuth 90`` turns the view to the hip's lateral side, where the cavity is.)

With no ``--mesh`` it runs on the embedded frog skeleton.
"""

# %%
# The designer and the view
# -------------------------
import numpy as np
from _common import (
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
# One bright stroke in the cavity, two dark strokes on the context
# ----------------------------------------------------------------
# The cavity: a dim region, preferring the middle of the picture (a cavity faces away from
# most of the sphere of lights, so it is dim under the default light). The context: the two
# lit regions (brightest third) furthest from it and from each other.
seen, c = visible_intensity(d, camera, size)
regions = screen_regions(d, camera, size, seen=seen, intensities=c)
cavity = min(regions, key=lambda r: r[1] + 0.3 * r[2])[0]
lit = np.array([r[0] for r in regions[-max(2, len(regions) // 3) :]])
context = pick_far_apart(d, lit, [cavity], k=2)
painted = [("bright", stroke_over(d, cavity, camera, size, "bright"))]
painted += [("dark", stroke_over(d, v, camera, size, "dark")) for v in context]
strokes = render(d, camera, size, painted=painted, label="cavity bright, context dark")
print(f"{d.prepared.n_points} vertices; painted {[(pen, len(ids)) for pen, ids in painted]}")
print(f"mean intensity before: {report(d, painted, seen=seen, camera=camera)}")

# %%
# Solve
# -----
# The staged solve moves the default light, then adds spotlights at the sphere's hot spots
# for what moving could not do; the vertices nobody painted are asked to stay as they were.
res = d.solve()
print(
    f"solve: {res.seconds:.2f} s, f {res.history[0]:.3f} -> {res.objective:.3f}, "
    f"{len(d.lights)} lights ({res.added} added)"
)
print(f"mean intensity after: {report(d, painted, seen=seen, camera=camera)}")
after = render(d, camera, size, label=f"after: {len(d.lights)} spotlights")
d.save(args.out / "figure1_lights.json")
sheet = save_sheet([before, strokes, after], args.out / "figure1_focus_cavity.png")
print(f"wrote {sheet}")
