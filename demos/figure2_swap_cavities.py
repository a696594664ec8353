"""Figure 2: swap the lighting of two regions
===========================================

The paper's Figure 2 swaps the lighting of the pelvis's two lower cavities: the lit one is
made dark and the dark one lit, with the rest of the model kept as it was. Here the dark
region is the dimmest stroke-sized region of the picture and the lit one the nearest of the
brightest third that is clearly apart from it. Each is stroked twice (a retraced stroke asks
for more change), and the input is repeated until the two have swapped. Writes
``figure2_swap_cavities.png`` (before | strokes | after) and ``figure2_lights.json`` into
``crayon-demo/`` (or ``--out DIR``).

Run headless on the paper's pelvis::

    PYVISTA_OFF_SCREEN=true python demos/figure2_swap_cavities.py \\
        --mesh ../shared/meshes/pelvis_left_vhf.ply --azimuth 90

With no ``--mesh`` it runs on the embedded frog skeleton.
"""

# %%
# The two regions
# ---------------
import numpy as np
from _common import (
    camera_for,
    cv,
    load_mesh,
    parse_args,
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

seen, c = visible_intensity(d, camera, size)
regions = screen_regions(d, camera, size, seen=seen, intensities=c)
dark_one = min(regions, key=lambda r: r[1] + 0.3 * r[2])[0]
points = d.mesh.points
lit = np.array([r[0] for r in regions[-max(1, len(regions) // 3) :]])
apart = np.linalg.norm(points[lit] - points[dark_one], axis=1)
# apart enough that the two brushes and the target's falloff do not meet
far_enough = lit[apart > 0.15 * d.prepared.diagonal]
lit_one = int(far_enough[np.argmin(np.linalg.norm(points[far_enough] - points[dark_one], axis=1))])

# %%
# Swap them: the dark one bright, the lit one dark
# ------------------------------------------------
painted = []
for vertex, pen in ((dark_one, "bright"), (lit_one, "dark")):
    for _ in range(2):
        ids = stroke_over(d, vertex, camera, size, pen)
    painted.append((pen, ids))
strokes = render(d, camera, size, painted=painted, label="swap: dark one bright, lit one dark")
print(f"{d.prepared.n_points} vertices; painted {[(pen, len(ids)) for pen, ids in painted]}")
print(f"mean intensity before: {report(d, painted, seen=seen, camera=camera)}")
res = d.solve()
print(
    f"solve: {res.seconds:.2f} s, f {res.history[0]:.3f} -> {res.objective:.3f}, "
    f"{len(d.lights)} lights ({res.added} added)"
)


def swapped() -> bool:
    c = d.intensities(camera=camera)
    return c[painted[0][1]].mean() > c[painted[1][1]].mean()


# %%
# Not swapped yet? Repeat the last input
# --------------------------------------
# ``repeat_last`` applies the same strokes again from where the solve left the lights, as a
# user would press ``a`` in the viewer: each round asks for the same change once more.
for _ in range(2):
    if swapped():
        break
    res = d.repeat_last()
    print(f"repeat last input: {res.seconds:.2f} s, {len(d.lights)} lights")
print(f"mean intensity after: {report(d, painted, seen=seen, camera=camera)}; swapped: {swapped()}")

# %%
# Before and after
# ----------------
after = render(d, camera, size, label=f"after: {len(d.lights)} spotlights")
d.save(args.out / "figure2_lights.json")
sheet = save_sheet([before, strokes, after], args.out / "figure2_swap_cavities.png")
print(f"wrote {sheet}")
