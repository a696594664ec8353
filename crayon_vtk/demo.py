"""``crayon-vtk demo``: scripted strokes on the embedded frog skeleton, solved headless,
written as a before / strokes / after image (like the paper's Figure 1) and a lights file."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pyvista as pv

ORANGE = (1.0, 0.55, 0.0)
BLUE = (0.15, 0.35, 1.0)


def _view(designer, window_size, lights=None):
    from .model.render import set_scene_lights

    p = pv.Plotter(off_screen=True, window_size=window_size)
    window = p.ren_win
    assert window is not None  # a new plotter has its window until closed
    window.SetMultiSamples(0)
    designer.add_to(p)
    if lights is not None:
        set_scene_lights(p, lights)
    p.camera_position = "iso"
    p.reset_camera()
    p.camera.zoom(1.3)
    return p


def scripted_strokes(designer, plotter, window_size):
    """A bright stroke over a dim visible region and a dark one over a lit region far from
    it (the two pens do not touch), as screen polylines through the same code path as mouse
    drags."""
    from .model.camera import world_to_display
    from .model.pixel_probe import read_vertex_pixels

    pm = designer.prepared
    vp = read_vertex_pixels(plotter, pm.points, pm.normals, plotter.camera.position, pm.faces)
    c = designer.intensities(camera=plotter.camera)
    seen = np.flatnonzero(vp.interior)
    order = seen[np.argsort(c[seen])]
    dim = order[len(order) // 10]
    bright_enough = order[-len(order) // 5 :]
    far = np.linalg.norm(pm.points[bright_enough] - pm.points[dim], axis=1)
    lit = bright_enough[int(np.argmax(far))]
    out = []
    for vertex, pen in ((dim, "bright"), (lit, "dark")):
        x, y = world_to_display(pm.points[[vertex]], plotter.renderer, window_size)[0, :2]
        xy = np.c_[np.linspace(x - 30, x + 30, 16), y + 6 * np.sin(np.linspace(0, 3 * np.pi, 16))]
        ids = designer.stroke(
            xy, camera=plotter.camera, window_size=window_size, pen=pen, radius_px=14
        )
        out.append((pen, ids))
    return out


def run_demo(
    mesh=None, *, out_dir="crayon-demo", window_size=(480, 480), method="fast", show=False
) -> dict:
    """Run the demo; returns the paths written and the solve result.

    Examples
    --------
    .. code-block:: python

        import tempfile
        from crayon_vtk.demo import run_demo

        info = run_demo(out_dir=tempfile.mkdtemp(), window_size=(240, 240))
    """
    from .data import frog_skeleton
    from .session.designer import LightDesigner

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    source = (
        "embedded frog skeleton (pyvista examples.load_frog_tissues, label 13)"
        if mesh is None
        else str(mesh)
    )
    designer = LightDesigner(frog_skeleton() if mesh is None else mesh)
    print(
        f"mesh: {source}: {designer.prepared.n_faces} triangles, {designer.prepared.n_points} "
        "vertices "
        f"({time.perf_counter() - t0:.2f} s to load and prepare)"
    )
    before_plot = _view(designer, window_size)
    strokes = scripted_strokes(designer, before_plot, window_size)
    before = before_plot.screenshot(return_img=True)
    for pen, ids in strokes:
        print(f"stroke: {pen} pen, {len(ids)} vertices")
    # the strokes panel: painted vertices in orange / blue on the current lighting
    colors = np.tile(np.array([[0.85, 0.85, 0.85]]), (designer.prepared.n_points, 1))
    for pen, ids in strokes:
        colors[ids] = ORANGE if pen == "bright" else BLUE
    painted = designer.mesh.copy()
    painted.point_data["paint"] = (colors * 255).astype(np.uint8)
    before_plot.clear_actors()
    before_plot.add_mesh(painted, scalars="paint", rgb=True, smooth_shading=False, lighting=True)
    before_plot.camera_position = before_plot.camera_position
    strokes_img = before_plot.screenshot(return_img=True)
    before_plot.close()

    result = designer.solve(method=method)
    print(
        f"solve ({method}, {result.backend} backend): {result.seconds:.3f} s, f "
        f"{result.history[0]:.4f} -> "
        f"{result.objective:.4f}, {result.added} light(s) added, {result.removed} removed, "
        f"effects: {', '.join(result.effects.names())}"
    )
    for stage in result.stages:
        print(
            f"  stage {stage.name}: f {stage.f_before:.4f} -> {stage.f_after:.4f}, "
            f"{stage.evaluations} evaluations, "
            f"{stage.seconds:.3f} "
            f"s{', kept' if stage.accepted else ''}{' (' + stage.note + ')' if stage.note else ''}"
        )
    for key, value in result.compliance.items():
        print(f"  compliance {key}: {value:.0%} of painted vertices moved as asked")
    for warning in result.warnings:
        print(f"  warning: {warning}")
    after_plot = _view(designer, window_size)
    after = after_plot.screenshot(return_img=True)
    if show:
        after_plot.close()
        p = pv.Plotter()
        designer.add_to(p)
        p.show()
    else:
        after_plot.close()
    from PIL import Image

    figure = out_dir / "demo_before_strokes_after.png"
    Image.fromarray(np.hstack([before, strokes_img, after])).save(figure)
    lights = designer.save(out_dir / "demo_lights.json")
    print(f"wrote {figure} and {lights} ({time.perf_counter() - t0:.2f} s in all)")
    return {"figure": figure, "lights": lights, "result": result}
