"""Progressive design over three views
===================================

The paper's Figures 3 and 4 design a rig from several views: rotate the model, paint what
this view needs, solve, and go on; each solve keeps what the earlier strokes achieved (the
designer asks the vertices painted before to stay where those solves put them). Here the
camera turns 75 degrees to one side and then to the other; in each view the dimmest region
not near earlier strokes gets a bright stroke and the lit region furthest from it a dark
one. Writes
``progressive_view1.png`` .. ``progressive_view3.png`` (before | strokes | after, per view),
``progressive_final.png`` (the three views under the final rig) and
``progressive_lights.json`` into ``crayon-demo/`` (or ``--out DIR``).

Run headless::

    PYVISTA_OFF_SCREEN=true python demos/progressive_views.py
    PYVISTA_OFF_SCREEN=true python demos/progressive_views.py \\
        --mesh ../shared/meshes/pelvis_left_vhf.ply
"""

# %%
# The designer
# ------------
import numpy as np
from _common import (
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

args = parse_args(__doc__)
d = cv.LightDesigner(load_mesh(args.mesh), seed=0)
size = args.size
points = d.mesh.points
done = []  # (view, pen, ids) of every stroke so far


def far_from_done(vertex) -> bool:
    """Whether ``vertex`` is clear of every earlier stroke (brush and target falloff)."""
    return all(
        np.min(np.linalg.norm(points[ids] - points[vertex], axis=1)) > 0.12 * d.prepared.diagonal
        for _, _, ids in done
    )


# %%
# Three views: turn, paint, solve
# -------------------------------
# A bright stroke the solve left short of its change is applied again (``repeat_last``), as a
# user would retrace it. A result that washes out more than 1% of the view in white is
# undone (``undo``) and the next dimmest region is tried instead, as a user would.


def white_share(camera, seen) -> float:
    """Share of the vertices seen through ``camera`` at (nearly) pure white."""
    return float(np.mean(d.intensities(camera=camera)[seen] > 0.98))


cameras = []
for view, turn in enumerate((0.0, 75.0, -75.0)):
    camera = camera_for(d, size, azimuth=args.azimuth + turn, elevation=args.elevation)
    cameras.append(camera)
    before = render(d, camera, size, label=f"view {view + 1}: before")
    seen, c = visible_intensity(d, camera, size)
    regions = screen_regions(d, camera, size, seen=seen, intensities=c)
    free = [r for r in regions if far_from_done(r[0])] or regions
    lit = np.array([r[0] for r in free[-max(1, len(free) // 3) :]])
    start, rig = d.intensities(), d.lights
    for attempt, (dim, _, _) in enumerate(free[:3]):
        lit_one = pick_far_apart(d, lit, [dim])[0]
        painted = [
            ("bright", stroke_over(d, dim, camera, size, "bright")),
            ("dark", stroke_over(d, lit_one, camera, size, "dark")),
        ]
        res = d.solve()
        solves = 1
        if d.intensities()[painted[0][1]].mean() < start[painted[0][1]].mean() + 0.08:
            res = d.repeat_last()
            solves += 1
        white = white_share(camera, seen)
        if white <= 0.01 or attempt == 2:
            break
        print(f"view {view + 1}: {white:.1%} of the view washed out white: undo, next region")
        for _ in range(solves):
            d.undo()
    strokes = render(
        d, camera, size, lights=rig, painted=painted, label=f"view {view + 1}: strokes"
    )
    now = d.intensities()
    done += [(view, pen, ids) for pen, ids in painted]
    kept = ", ".join(
        f"view {v + 1} {pen} {start[ids].mean():.2f}->{now[ids].mean():.2f}" for v, pen, ids in done
    )
    print(
        f"view {view + 1}: solve {res.seconds:.2f} s, {len(d.lights)} lights, white "
        f"{white_share(camera, seen):.1%}; mean intensity of every stroke so far: {kept}"
    )
    after = render(d, camera, size, label=f"view {view + 1}: after, {len(d.lights)} lights")
    save_sheet([before, strokes, after], args.out / f"progressive_view{view + 1}.png")

# %%
# The final rig from the three views
# ----------------------------------
final = [
    render(d, camera, size, label=f"view {i + 1}, final rig") for i, camera in enumerate(cameras)
]
save_sheet(final, args.out / "progressive_final.png")
d.save(args.out / "progressive_lights.json")
print(f"wrote progressive_view1..3.png, progressive_final.png; {len(d.lights)} lights")
