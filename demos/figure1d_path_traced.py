"""Figure 1(d): the designed rig path-traced with Mitsuba 3
==========================================================

The paper designs lighting "quickly" in a rasteriser and uses the result "in an expensive
rendering algorithm (like ray tracing)"; its Figure 1(d) renders the designed rig with a ray
tracer. Here the rig is designed with strokes in physical mode (``solve(subtractive=False)``:
only lights a path tracer can carry), then rendered twice: by VTK and by Mitsuba's path
tracer (shadows and inter-reflection included, :func:`crayon_vtk.exchange.mitsuba.mitsuba_scene`).
Writes ``figure1d_path_traced.png`` (strokes | VTK | path-traced start | path-traced design)
into ``crayon-demo/`` (or ``--out DIR``). Needs ``pip install mitsuba``.

Run headless on the paper's pelvis::

    PYVISTA_OFF_SCREEN=true python demos/figure1d_path_traced.py \\
        --mesh ../shared/meshes/pelvis_left_vhf.ply --azimuth 90
"""

# %%
# Strokes: the cavity bright, the context dark
# --------------------------------------------
import time

import numpy as np
from _common import (
    BACKGROUND,
    camera_for,
    cv,
    load_mesh,
    parse_args,
    pick_far_apart,
    render,
    save_sheet,
    screen_regions,
    stroke_over,
    visible_intensity,
)

from crayon_vtk.exchange.mitsuba import path_traced, to_vtk_pixels

args = parse_args(__doc__)
d = cv.LightDesigner(load_mesh(args.mesh), seed=0)
size = args.size
camera = camera_for(d, size, azimuth=args.azimuth, elevation=args.elevation)
seen, c = visible_intensity(d, camera, size)
regions = screen_regions(d, camera, size, seen=seen, intensities=c)
cavity = min(regions, key=lambda r: r[1] + 0.3 * r[2])[0]
lit = np.array([r[0] for r in regions[-max(2, len(regions) // 3) :]])
painted = [("bright", stroke_over(d, cavity, camera, size, "bright"))]
painted += [
    ("dark", stroke_over(d, v, camera, size, "dark")) for v in pick_far_apart(d, lit, [cavity], k=2)
]
strokes = render(d, camera, size, painted=painted, label="strokes")
start = d.lights

# %%
# Solve in physical mode, then path-trace the start and the design
# ----------------------------------------------------------------
res = d.solve(subtractive=False)
print(f"solve: {res.seconds:.2f} s, {len(d.lights)} lights, none subtractive")
vtk_after = render(d, camera, size, label="VTK")
spp = 256  # five emitters share each light sample: 64 spp is speckled


def traced(lights, label):
    d.lights = lights
    t = time.perf_counter()
    img = path_traced(d, camera=camera, window_size=(size, size), spp=spp)
    print(f"{label}: path-traced {size}x{size}, {spp} spp in {time.perf_counter() - t:.1f} s")
    return to_vtk_pixels(img, background=BACKGROUND)


designed = d.lights
before = traced(start, "start rig")
after = traced(designed, "designed rig")
d.lights = designed
sheet = save_sheet([strokes, vtk_after, before, after], args.out / "figure1d_path_traced.png")
print(f"wrote {sheet}")
