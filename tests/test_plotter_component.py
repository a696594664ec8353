"""``plotter.crayon``: entry point, strokes from (synthetic) mouse drags, solve, glyphs, keys.

Everything runs on an offscreen ``pv.Plotter``; mouse logic goes through the plotter's own
interactor with synthetic ``InvokeEvent`` calls, exactly the observers a window would use.
Brightness is measured in the rendered pixels (``read_vertex_pixels``), not in the model.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.model.camera import world_to_display
from crayon_vtk.model.pixel_probe import read_vertex_pixels
from crayon_vtk.ui.plotter_component import MARK_OFFSET, CrayonComponent

from .conftest import mesh_path

pytestmark = pytest.mark.gl

W, H = 500, 400
#: At 500x400 px a pixel centre lies up to ~0.7 px from the vertex; on sloped parts of a
#: 30k-triangle mesh that is more than the probe's default 2e-4 of depth.
DEPTH_TOL = 1e-3
#: Smallest mean change of grey level (0..1) in the painted region we accept: 5/255.
MIN_DELTA = 5 / 255


@pytest.fixture(scope="module")
def pelvis():
    return pv.read(mesh_path("pelvis_left_vhf.ply"))


@pytest.fixture
def scene(pelvis):
    """An offscreen plotter with a crayon session on the pelvis, lit at half intensity
    (so both pens have room on the 8-bit screen)."""
    p = pv.Plotter(off_screen=True, window_size=(W, H))
    p.ren_win.SetMultiSamples(0)
    d = cv.LightDesigner(pelvis, backend="numpy")
    d.lights = [d.default_light().replace(intensity=0.55)]
    p.crayon.enable(d)
    p.render()
    yield p, d
    p.close()


def _probe(p, d):
    pm = d.prepared
    return read_vertex_pixels(
        p, pm.points, pm.normals, p.camera.position, pm.faces, depth_tolerance=DEPTH_TOL
    )


def _stroke_path(p, d, probe, length=70, n=8):
    """A horizontal polyline (display px, VTK y-up) over the middle of the visible model."""
    disp = world_to_display(d.prepared.points, p.renderer, p.window_size)[:, :2]
    ok = probe.interior & (probe.value > 0.15) & (probe.value < 0.85)
    centre = np.median(disp[ok], axis=0)
    start = disp[ok][np.argmin(np.linalg.norm(disp[ok] - centre, axis=1))]
    return start + np.c_[np.linspace(-length / 2, length / 2, n), np.zeros(n)]


def _drag(iren, pixels, modifiers=(0, 0)):
    """Synthetic left drag through integer display pixels (as a window would deliver it)."""
    for k, (x, y) in enumerate(pixels):
        iren.SetEventInformation(int(x), int(y), modifiers[0], modifiers[1])
        iren.InvokeEvent("LeftButtonPressEvent" if k == 0 else "MouseMoveEvent")
    iren.InvokeEvent("LeftButtonReleaseEvent")


def _key(iren, keysym):
    iren.SetKeySym(keysym)
    iren.InvokeEvent("KeyPressEvent")


def _painted_change(before, after, ids):
    keep = before.interior[ids] & after.interior[ids]
    delta = after.value[ids][keep] - before.value[ids][keep]
    return delta, int(keep.sum())


def test_entry_point_attaches_without_import():
    code = (
        "import sys, pyvista as pv\n"
        "assert 'crayon_vtk' not in sys.modules\n"
        "p = pv.Plotter(off_screen=True)\n"
        "c = p.crayon\n"
        "print(type(c).__module__, type(c).__name__, p.crayon is c)\n"
        "p.close()\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["crayon_vtk.ui.plotter_component", "CrayonComponent", "True"]


def test_enable_adds_mesh_glyphs_and_scene_lights(scene):
    p, d = scene
    c = p.crayon
    assert isinstance(c, CrayonComponent) and c.designer is d
    assert c.actor in p.renderer.actors.values()
    glyphs = c.light_glyphs
    assert len(glyphs) == len(d.lights) == 1
    # the light kit is gone: exactly the designed lights light the scene
    assert [cv.Spotlight.from_vtk(light) for light in p.renderer.lights] == d.lights
    # the arrow's base is at the light, and it points along the light's direction
    s = d.lights[0]
    pts = np.asarray(glyphs[0].GetMapper().GetInput().GetPoints().GetData())
    along = (pts - s.position) @ s.direction
    assert along.min() == pytest.approx(0.0, abs=1e-6 * d.prepared.diagonal)
    axis = pts.mean(axis=0) - s.position
    assert axis @ s.direction / np.linalg.norm(axis) > 0.999
    # glyphs do not change what reset_camera frames
    b = np.array(p.renderer.ComputeVisiblePropBounds())
    assert np.allclose(b, np.asarray(d.mesh.bounds), atol=1e-6 * d.prepared.diagonal)


@pytest.mark.parametrize("pen, sign", [("bright", 1.0), ("dark", -1.0)])
def test_replayed_stroke_and_solve_change_rendered_pixels(scene, pen, sign):
    p, d = scene
    c = p.crayon
    before = _probe(p, d)
    lights0 = d.lights
    c.set_pen(pen, radius_px=12)
    ids = c.replay_stroke(_stroke_path(p, d, before))
    assert len(ids) > 100 and len(d.pending_strokes) == 1
    assert set(c.mark_actors) == {pen}  # the pending stroke is drawn in its pen's colour
    res = c.solve()
    assert res.accepted, res.warnings
    assert d.lights != lights0
    assert d.pending_strokes == [] and c.mark_actors == {}
    assert len(c.light_glyphs) == len(d.lights)
    assert [cv.Spotlight.from_vtk(light) for light in p.renderer.lights] == d.lights
    after = _probe(p, d)
    delta, n = _painted_change(before, after, ids)
    print(f"{pen}: mean change {delta.mean() * 255:+.1f}/255 over {n} painted vertices")
    assert n > 50
    assert sign * delta.mean() > MIN_DELTA
    assert np.mean(sign * delta > -1 / 255) > 0.8  # most of the region moved the asked way


def test_mouse_drag_with_pen_is_a_stroke_and_camera_stays(scene):
    p, d = scene
    c = p.crayon
    iren = p.iren.interactor
    pixels = np.floor(_stroke_path(p, d, _probe(p, d))).astype(int)
    cam0 = p.camera_position
    c.set_pen("dark", radius_px=9)
    _drag(iren, pixels)
    assert p.camera_position == cam0  # the trackball did not see the drag
    assert len(d.pending_strokes) == 1 and d.pending_strokes[0].pen == "dark"
    mouse_ids = d.pending_strokes[0].ids
    # the mouse path and replay_stroke are one code path: same pixels (centres) -> same ids
    replay_ids = c.replay_stroke(pixels + 0.5, pen="dark", radius_px=9)
    assert np.array_equal(mouse_ids, replay_ids)
    assert c.pen == "dark"  # replay with an explicit pen did not change the active pen


def test_marks_float_on_the_surface_while_drawing(scene):
    p, d = scene
    c = p.crayon
    path = _stroke_path(p, d, _probe(p, d))
    c.set_pen("bright")
    c.begin_stroke(path[0])
    for xy in path[1:]:
        c.extend_stroke(xy)
    assert c.drawing and c._marks.trail_length == len(path)
    trail = np.asarray(c._marks._trail_actor.GetMapper().GetInput().GetPoints().GetData())
    dist, _ = d.prepared.kdtree.query(trail - d.prepared.center)
    assert dist.max() < 3 * MARK_OFFSET * d.prepared.diagonal + 0.01 * d.prepared.diagonal
    ids = c.finish_stroke()
    assert not c.drawing and c._marks.trail_length == 0
    cloud = np.asarray(c.mark_actors["bright"].GetMapper().GetInput().GetPoints().GetData())
    assert len(cloud) == len(ids)


def test_no_pen_drag_rotates_and_makes_no_stroke(scene):
    p, d = scene
    c = p.crayon
    iren = p.iren.interactor
    c.set_pen(None)
    pos0 = np.array(p.camera.position)
    _drag(iren, [(200, 200), (215, 205), (240, 210), (270, 215)])
    assert np.linalg.norm(np.array(p.camera.position) - pos0) > 0.01 * d.prepared.diagonal
    assert d.pending_strokes == [] and c.mark_actors == {}
    # with a pen, a shift-drag (pan) still goes to the camera, not to the designer
    c.set_pen("bright")
    focal0 = np.array(p.camera.focal_point)
    _drag(iren, [(200, 200), (230, 200), (260, 200)], modifiers=(0, 1))
    assert np.linalg.norm(np.array(p.camera.focal_point) - focal0) > 1e-3 * d.prepared.diagonal
    assert d.pending_strokes == []


def test_stroke_off_the_model_is_reported_not_recorded(scene):
    p, d = scene
    c = p.crayon
    c.set_pen("bright")
    _drag(p.iren.interactor, [(2, 2), (6, 3), (10, 4)])
    assert d.pending_strokes == []
    assert "miss" in c.message
    with pytest.raises(cv.InvalidStrokeError):
        c.replay_stroke([(2.5, 2.5), (10.5, 4.5)])
    with pytest.raises(cv.CrayonError):
        c.set_pen("green")
    with pytest.raises(cv.CrayonError):
        c.replay_stroke([(1, 2, 3)])


def test_keys_drive_pen_brush_solve_undo_redo(scene):
    p, d = scene
    c = p.crayon
    iren = p.iren.interactor
    events = []
    c.add_listener(events.append)
    _key(iren, "l")
    assert c.pen == "bright"
    _key(iren, "d")
    assert c.pen == "dark"
    r0 = c.radius_px
    _key(iren, "bracketright")
    assert c.radius_px > r0
    _key(iren, "bracketleft")
    _key(iren, "bracketleft")
    assert c.radius_px < r0
    help0 = c.help_visible
    _key(iren, "h")
    assert c.help_visible is not help0
    _key(iren, "Return")  # nothing painted: reported, no crash, lights unchanged
    assert "nothing to solve" in c.message and len(d.lights) == 1
    lights0 = d.lights
    _key(iren, "l")
    c.replay_stroke(_stroke_path(p, d, _probe(p, d)))
    _key(iren, "Return")
    solved = d.lights
    assert solved != lights0 and d.can_undo
    _key(iren, "u")
    assert d.lights == lights0
    assert [cv.Spotlight.from_vtk(light) for light in p.renderer.lights] == lights0
    assert len(c.light_glyphs) == len(lights0)
    _key(iren, "y")
    assert d.lights == solved and len(c.light_glyphs) == len(solved)
    _key(iren, "a")  # repeat the last input from the current lights
    assert d.lights != solved
    _key(iren, "n")
    assert c.pen is None
    assert {"pen", "strokes", "lights", "message"} <= set(events)
    # pyvista's own bindings are still there
    assert {"q", "v", "plus", "minus", "b"} <= set(p.iren._key_press_event_callbacks)


def test_help_text_lists_every_key(scene):
    p, _ = scene
    text = p.crayon.help_text
    for label in ("[l]", "[d]", "[n]", "[Enter]", "[u]", "[y]", "[a]", "[[]", "[]]", "[h]"):
        assert label in text


def test_close_releases_the_session(pelvis):
    p = pv.Plotter(off_screen=True, window_size=(200, 160))
    c = p.crayon
    c.enable(pelvis, backend="numpy")
    assert len(c.light_glyphs) == 1
    p.close()
    assert c.designer is None and c.light_glyphs == []


def test_clear_strokes_says_so(scene):
    p, d = scene
    c = p.crayon
    c.set_pen("bright")
    d.paint(np.arange(20), pen="bright")
    d.paint(np.arange(20, 40), pen="dark")
    events = []
    c.add_listener(events.append)
    c.clear_strokes()
    assert d.pending_strokes == [] and not c.mark_actors
    assert c.message == "2 pending stroke(s) cleared" and "message" in events
    c.remove_listener(events.append)


def test_a_solve_runs_on_a_copy_queues_strokes_and_commits_only_an_unchanged_session(scene):
    p, d = scene
    c = p.crayon
    c.set_pen("bright")
    path = _stroke_path(p, d, _probe(p, d))
    c.replay_stroke(path)
    lights, strokes = d.lights, d.pending_strokes
    job = c.begin_solve()
    result = job()  # the worker's part: the session is untouched until end_solve
    assert d.lights == lights and d.pending_strokes == strokes and d.last_result is None
    queued_ids = c.replay_stroke(path[::-1], pen="dark")  # painted during the solve: queued
    assert len(queued_ids) > 50 and d.pending_strokes == strokes
    assert [q.pen for q in c.queued_strokes] == ["dark"] and "queued" in c.message
    with pytest.raises(cv.CrayonError, match="while a solve is running"):
        c.refresh_scene()
    assert c.end_solve(result) is result and result.accepted
    assert d.lights == result.lights and d.last_result is result
    assert d.undo() and d.lights == lights and d.redo()  # one history step, committed
    assert [s.pen for s in d.pending_strokes] == ["dark"]
    assert np.array_equal(d.pending_strokes[0].ids, queued_ids) and c.queued_strokes == []
    # a session changed behind the component while its solve ran: the result is refused
    solved = d.lights
    job = c.begin_solve()
    result = job()
    d.lights = lights  # a script's change, under the solve
    with pytest.raises(cv.SolveError, match="solve discarded: .*the lights.* changed while it ran"):
        c.end_solve(result)
    assert d.lights == lights != solved and not c.solving
    assert [cv.Spotlight.from_vtk(light) for light in p.renderer.lights] == lights
