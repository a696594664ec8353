"""The Qt viewer under Xvfb: real widgets, synthetic QTest mouse input, rendered pixels."""

from __future__ import annotations

import gc
import os
import shutil
import threading

import numpy as np
import pytest

from .conftest import unavailable

try:
    import pytestqt  # noqa: F401
    import pyvistaqt  # noqa: F401
except ImportError as exc:  # the 'qt' and 'test' extras
    unavailable(f"Qt viewer tests need {exc.name}", "pyvistaqt and pytest-qt")

from qtpy import QtCore
from qtpy.QtTest import QTest

import crayon_vtk as cv
from crayon_vtk.model.camera import world_to_display
from crayon_vtk.model.pixel_probe import read_vertex_pixels

from .conftest import ROOT, mesh_path

pytestmark = [pytest.mark.qt, pytest.mark.gl, pytest.mark.usefixtures("xvfb_display")]

DEPTH_TOL = 1e-3  # see test_plotter_component.py
MIN_DELTA = 5 / 255
LEFT = QtCore.Qt.MouseButton.LeftButton
NOMOD = QtCore.Qt.KeyboardModifier.NoModifier


@pytest.fixture
def viewer(xvfb_display, qtbot):
    from crayon_vtk.ui.viewer import CrayonViewer

    win = CrayonViewer(
        mesh_path("pelvis_left_vhf.ply"), designer_options={"backend": "numpy"}, modal_dialogs=False
    )
    win.resize(900, 500)
    win.show()
    qtbot.waitExposed(win)
    # half-intensity start so both pens have room on the 8-bit screen (undoable like any change)
    win.crayon.set_lights([win.designer.default_light().replace(intensity=0.55)])
    win.plotter.render()
    QtCore.QCoreApplication.processEvents()
    yield win
    _close(win)


def _close(win):
    """Close the viewer and let Qt delete it now (not qtbot, not the garbage collector)."""
    win.close()
    QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)


def _probe(win):
    p, pm = win.plotter, win.designer.prepared
    return read_vertex_pixels(
        p, pm.points, pm.normals, p.camera.position, pm.faces, depth_tolerance=DEPTH_TOL
    )


def _qt_stroke(win, probe, length=70, n=8):
    """Widget (Qt, y-down) points of a horizontal drag over the middle of the visible model."""
    p = win.plotter
    disp = world_to_display(win.designer.prepared.points, p.renderer, p.window_size)[:, :2]
    ok = probe.interior & (probe.value > 0.15) & (probe.value < 0.85)
    centre = np.median(disp[ok], axis=0)
    x0, y0 = disp[ok][np.argmin(np.linalg.norm(disp[ok] - centre, axis=1))]
    h = p.height()
    return [
        QtCore.QPoint(int(x), int(h - 1 - y0))
        for x in np.linspace(x0 - length / 2, x0 + length / 2, n)
    ]


def _drag(widget, points):
    QTest.mousePress(widget, LEFT, NOMOD, points[0])
    for pt in points[1:]:
        QTest.mouseMove(widget, pt)
    QTest.mouseRelease(widget, LEFT, NOMOD, points[-1])


def _trigger_and_wait(win, name):
    """Trigger a solving action and run the event loop until its solve has ended."""
    win.actions[name].trigger()
    assert win.busy or win.last_result is not None
    assert win.wait_for_solve(timeout_s=120)
    assert not win.busy and win.actions["solve"].isEnabled() is bool(win.designer.pending_strokes)


def _paint_and_solve(win, pen):
    before = _probe(win)
    lights0 = win.designer.lights
    win.actions[pen].trigger()
    assert win.crayon.pen == pen
    _drag(win.plotter, _qt_stroke(win, before))
    strokes = win.designer.pending_strokes
    assert len(strokes) == 1 and strokes[0].pen == pen
    assert win.actions["solve"].isEnabled()
    _trigger_and_wait(win, "solve")
    assert win.designer.pending_strokes == []
    after = _probe(win)
    ids = strokes[0].ids
    keep = before.interior[ids] & after.interior[ids]
    delta = after.value[ids][keep] - before.value[ids][keep]
    return lights0, delta


def test_bright_pen_drag_and_solve_brighten_the_render(viewer, artifacts_dir):
    lights0, delta = _paint_and_solve(viewer, "bright")
    print(f"viewer bright: mean change {delta.mean() * 255:+.1f}/255 over {len(delta)} vertices")
    assert viewer.designer.lights != lights0
    assert len(delta) > 50 and delta.mean() > MIN_DELTA
    # the status bar went through the solver's stages, the dock shows the new rig
    stages = [s for s, _ in viewer.progress.stages_seen]
    assert stages[0] == "solving" and stages[-1] == "done"
    assert len(viewer.lights_panel.dof_boxes) == len(viewer.designer.lights)
    assert len(viewer.crayon.light_glyphs) == len(viewer.designer.lights)
    shot = viewer.save_screenshot(artifacts_dir / "viewer_after_solve.png")
    assert shot.stat().st_size > 10_000
    docs = ROOT / "docs" / "viewer.png"  # the README's picture: made once, then committed
    if not docs.exists():
        docs.parent.mkdir(exist_ok=True)
        shutil.copyfile(shot, docs)


def test_dark_pen_drag_and_solve_darken_the_render(viewer):
    lights0, delta = _paint_and_solve(viewer, "dark")
    print(f"viewer dark: mean change {delta.mean() * 255:+.1f}/255 over {len(delta)} vertices")
    assert viewer.designer.lights != lights0
    assert len(delta) > 50 and delta.mean() < -MIN_DELTA


def test_undo_restores_previous_lights_and_redo_reapplies(viewer):
    lights0, _ = _paint_and_solve(viewer, "bright")
    solved = viewer.designer.lights
    assert viewer.actions["undo"].isEnabled()
    viewer.actions["undo"].trigger()
    assert viewer.designer.lights == lights0
    assert [cv.Spotlight.from_vtk(light) for light in viewer.plotter.renderer.lights] == lights0
    assert len(viewer.lights_panel.dof_boxes) == len(lights0)
    viewer.actions["redo"].trigger()
    assert viewer.designer.lights == solved
    _trigger_and_wait(viewer, "repeat")  # the same strokes again, from the solved lights
    assert viewer.designer.lights != solved and viewer.designer.can_undo
    viewer.actions["undo"].trigger()
    assert viewer.designer.lights == solved


#: A solve that runs for minutes unless cancelled (paper method, no convergence test).
ENDLESS = {"method": "paper", "max_iter": 1_000_000, "cg_gtol": 0.0, "n_other": 20_000}


def test_solve_runs_on_a_worker_thread_and_the_window_stays_live(viewer, monkeypatch, qtbot):
    viewer.actions["bright"].trigger()
    _drag(viewer.plotter, _qt_stroke(viewer, _probe(viewer)))
    threads, pumped, ticks = [], [], []
    solve = cv.LightDesigner.solve  # the class's: the solve runs on a copy of the session

    def spy(self, **options):
        threads.append(threading.get_ident())
        return solve(self, **options)

    monkeypatch.setattr(cv.LightDesigner, "solve", spy)
    process_events = QtCore.QCoreApplication.processEvents
    monkeypatch.setattr(
        QtCore.QCoreApplication,
        "processEvents",
        staticmethod(lambda *a: pumped.append(threading.get_ident()) or process_events(*a)),
    )
    timer = QtCore.QTimer()
    timer.timeout.connect(lambda: ticks.append(viewer.busy))
    timer.start(5)
    assert viewer.solve(**ENDLESS)
    # busy: one state, in the component; editing is refused, Cancel is offered
    assert viewer.busy and viewer.crayon.solving
    assert not viewer.actions["solve"].isEnabled() and not viewer.actions["undo"].isEnabled()
    assert viewer.actions["cancel"].isEnabled() and not viewer.lights_panel.isEnabled()
    assert viewer.solve() is False  # no second solve
    qtbot.waitUntil(lambda: len(viewer.progress.stages_seen) >= 3, timeout=60_000)
    with pytest.raises(cv.CrayonError):
        viewer.crayon.undo()
    viewer.actions["cancel"].trigger()
    assert viewer.wait_for_solve(timeout_s=60)
    timer.stop()
    assert threads and threads[0] != threading.get_ident()  # the solve ran off the GUI thread
    assert sum(ticks) >= 3  # the GUI's own timer ran while the solve was going
    assert set(pumped) <= {threading.get_ident()}


def test_cancel_stops_a_long_solve_and_keeps_lights_and_history(viewer, qtbot):
    d = viewer.designer
    viewer.actions["dark"].trigger()
    _drag(viewer.plotter, _qt_stroke(viewer, _probe(viewer)))
    strokes, lights = d.pending_strokes, d.lights
    undo, redo = d.can_undo, d.can_redo
    scene = [cv.Spotlight.from_vtk(light) for light in viewer.plotter.renderer.lights]
    assert viewer.solve(**ENDLESS)
    qtbot.waitUntil(lambda: len(viewer.progress.stages_seen) >= 3, timeout=60_000)
    stage = viewer.progress.stages_seen[-1][0]
    viewer.actions["cancel"].trigger()
    assert not viewer.actions["cancel"].isEnabled()  # cancelling, once
    assert viewer.wait_for_solve(timeout_s=60)
    print(f"cancelled in stage {stage!r}; {len(viewer.progress.stages_seen)} progress reports")
    assert viewer.last_result is None and "cancelled" in viewer.statusBar().currentMessage()
    assert viewer.last_error == ""  # a cancel is not an error
    assert d.lights == lights and d.pending_strokes == strokes
    assert (d.can_undo, d.can_redo) == (undo, redo)
    assert [cv.Spotlight.from_vtk(light) for light in viewer.plotter.renderer.lights] == scene
    assert len(viewer.crayon.light_glyphs) == len(lights)
    assert d.undo() and not d.can_undo  # the history is one step deep, as before
    d.redo()
    # the viewer works on: the same strokes solve normally afterwards
    assert viewer.actions["solve"].isEnabled()
    _trigger_and_wait(viewer, "solve")
    assert viewer.last_result is not None and d.lights != lights and d.pending_strokes == []


def test_closing_during_a_solve_cancels_it_then_closes(xvfb_display, qtbot):
    from crayon_vtk.ui.viewer import CrayonViewer

    win = CrayonViewer(
        mesh_path("pelvis_left_vhf.ply"), designer_options={"backend": "numpy"}, modal_dialogs=False
    )
    win.show()
    qtbot.waitExposed(win)
    d = win.designer
    d.paint(np.arange(0, 4000, 7), pen="bright")
    lights = d.lights
    assert win.solve(**ENDLESS)
    qtbot.waitUntil(lambda: len(win.progress.stages_seen) >= 2, timeout=60_000)
    crayon = win.crayon  # a Python object: outlives the window Qt deletes on close
    win.close()  # refused for now: the solve is cancelled first
    assert crayon.solving and win.isVisible()
    qtbot.waitUntil(lambda: crayon.designer is None, timeout=60_000)  # closed: plotter.close()
    assert d.lights == lights and not crayon.solving
    QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)


def test_gpu_backend_solves_stay_on_the_gui_thread(xvfb_display, qtbot, monkeypatch):
    from crayon_vtk.ui.viewer import CrayonViewer

    win = CrayonViewer(
        mesh_path("pelvis_left_vhf.ply"), designer_options={"backend": "gpu"}, modal_dialogs=False
    )
    try:
        assert not win.solves_off_thread()  # the GL context belongs to the thread that made it
        d = win.designer
        d.paint(np.arange(0, 4000, 7), pen="bright")
        threads, solve = [], cv.LightDesigner.solve  # the class's: it runs on a copy
        monkeypatch.setattr(
            cv.LightDesigner,
            "solve",
            lambda self, **o: threads.append(threading.get_ident()) or solve(self, **o),
        )
        assert win.solve(max_iter=10, n_other=500)  # short: the thread is the point here
        assert not win.busy  # done before solve() returned: no event loop ran in between
        if win.last_result is None and "OpenGL" in win.last_error:
            unavailable = f"no GPU backend here: {win.last_error}"
            if os.environ.get("CI", "").lower() == "true":
                pytest.fail(unavailable)
            pytest.skip(unavailable)
        assert threads == [threading.get_ident()]
        assert win.last_result.backend == "gpu" and win.progress.stages_seen[-1][0] == "done"
    finally:
        _close(win)


def test_rotate_without_pen_moves_camera_and_makes_no_stroke(viewer):
    viewer.actions["rotate"].trigger()
    assert viewer.crayon.pen is None
    pos0 = np.array(viewer.plotter.camera.position)
    pts = [QtCore.QPoint(200 + 12 * k, 200 + 3 * k) for k in range(8)]
    _drag(viewer.plotter, pts)
    moved = np.linalg.norm(np.array(viewer.plotter.camera.position) - pos0)
    assert moved > 0.01 * viewer.designer.prepared.diagonal
    assert viewer.designer.pending_strokes == []
    assert not viewer.actions["solve"].isEnabled()


def test_pen_keys_in_the_view_update_the_toolbar(viewer, qtbot):
    viewer.plotter.setFocus()
    QTest.keyClick(viewer.plotter, QtCore.Qt.Key.Key_D)
    assert viewer.crayon.pen == "dark" and viewer.actions["dark"].isChecked()
    QTest.keyClick(viewer.plotter, QtCore.Qt.Key.Key_BracketRight)
    assert viewer.brush.value() == round(viewer.crayon.radius_px) > 10
    QTest.keyClick(viewer.plotter, QtCore.Qt.Key.Key_N)
    assert viewer.crayon.pen is None and viewer.actions["rotate"].isChecked()
    viewer.brush.setValue(17)
    assert viewer.crayon.radius_px == 17


def test_dof_check_boxes_reach_the_designer(viewer):
    boxes = viewer.lights_panel.dof_boxes[0]
    assert set(boxes) == {"position", "direction", "intensity", "cone"}
    boxes["position"].setChecked(False)
    assert viewer.designer.dofs(0) == {
        "position": False,
        "direction": True,
        "intensity": True,
        "cone": True,
    }
    boxes["position"].setChecked(True)
    assert viewer.designer.dofs(0)["position"] is True


def test_opening_a_non_mesh_shows_error_and_keeps_session(viewer, tmp_path):
    designer, lights = viewer.designer, viewer.designer.lights
    bad = tmp_path / "notes.txt"
    bad.write_text("this is not a mesh\n")
    assert viewer.open_mesh(bad) is False
    assert viewer.error_box is not None and viewer.error_box.isVisible()
    assert "notes.txt" in viewer.error_box.text() and viewer.last_error == viewer.error_box.text()
    assert viewer.designer is designer and viewer.designer.lights == lights
    assert viewer.crayon.actor in viewer.plotter.renderer.actors.values()
    viewer.error_box.close()


def test_lights_round_trip_through_json(viewer, tmp_path):
    path = tmp_path / "rig.json"
    assert viewer.save_lights(path)
    saved = viewer.designer.lights
    viewer.crayon.set_lights([viewer.designer.default_light()])
    assert viewer.designer.lights != saved
    assert viewer.load_lights(path)
    assert viewer.designer.lights == saved
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert viewer.load_lights(bad) is False and "bad.json" in viewer.last_error
    viewer.error_box.close()


def test_default_mesh_is_the_embedded_frog(xvfb_display, qtbot):
    from crayon_vtk.ui.viewer import CrayonViewer

    win = CrayonViewer(designer_options={"backend": "numpy"}, modal_dialogs=False)
    try:
        assert "frog" in win.mesh_name and win.designer.mesh.n_points > 5_000
        assert len(win.crayon.light_glyphs) == len(win.designer.lights) == 1
    finally:
        _close(win)


def test_run_viewer_runs_the_event_loop_and_rejects_non_meshes(
    xvfb_display, qtbot, tmp_path, capsys
):
    from qtpy import QtWidgets

    from crayon_vtk.ui.viewer import CrayonViewer, run_viewer

    bad = tmp_path / "notes.txt"
    bad.write_text("not a mesh")
    assert run_viewer(bad) == 2
    assert "notes.txt" in capsys.readouterr().err

    def close_viewers():
        for w in QtWidgets.QApplication.topLevelWidgets():
            if isinstance(w, CrayonViewer) and w.isVisible():
                assert w.mesh_name == "pelvis_left_vhf.ply"
                w.close()

    QtCore.QTimer.singleShot(0, close_viewers)
    assert run_viewer(mesh_path("pelvis_left_vhf.ply")) == 0


def test_run_viewer_without_display_says_so(monkeypatch, capsys):
    from crayon_vtk.ui.viewer import run_viewer

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("QT_QPA_PLATFORM", "xcb")
    assert run_viewer() == 1
    assert "no display" in capsys.readouterr().err


@pytest.fixture(autouse=True)
def _collect_garbage_after_each_test():
    """Run the garbage collector now, so a Qt/VTK object it would destroy badly fails here
    and not at a random later point (possibly in another module's test)."""
    yield
    gc.collect()


def test_viewer_opens_several_meshes_as_one_scene(xvfb_display, qtbot, tmp_path):
    import pyvista as pv

    from crayon_vtk.ui.viewer import CrayonViewer

    blocks = pv.MultiBlock(
        {
            "pelvis": pv.read(mesh_path("pelvis_left_vhf.ply")),
            "femur": pv.read(mesh_path("femur_left_vhf.ply")),
        }
    )
    vtm = tmp_path / "hip.vtm"
    blocks.save(vtm)
    win = CrayonViewer(vtm, designer_options={"backend": "numpy"}, modal_dialogs=False)
    win.show()
    qtbot.waitExposed(win)
    try:
        d = win.designer
        assert len(win.part_actors) == 2 and d.scene is not None
        assert len(win.parts_panel.rows) == 2
        assert sorted(set(d.mesh["crayon_part"].tolist())) == [0, 1]
        n_both = d.mesh.n_points
        # the panel lists the scene's kept lights (the plotter's light kit) below the rig
        kinds = sorted(f.kind for f in d.fixed_lights)
        assert kinds == ["camera"] * 4 + ["headlight"]
        texts = [label.text() for label in win.lights_panel.fixed_labels]
        assert sorted(t.split()[0] for t in texts) == kinds
        assert len(win.lights_panel.dof_boxes) == len(d.lights)
        # colour: the actor and the design's model change, the lights stay
        lights = d.lights + d.fixed_lights
        win.set_part_color(0, (1.0, 0.0, 0.0))
        assert win.part_actors[0].prop.color.float_rgb == pytest.approx((1.0, 0.0, 0.0))
        red = d.appearance.diffuse[d.prepared.part == 0]
        assert np.allclose(red[:, 1:], 0.0) and red[:, 0].min() > 0
        assert d.lights + d.fixed_lights == lights
        # visibility: the design covers the visible part only
        assert win.set_part_visible(1, False)
        assert d.mesh.n_points < n_both and set(d.mesh["crayon_part"].tolist()) == {0}
        assert not win.set_part_visible(0, False)  # the last visible part stays
        assert win.part_actors[0].GetVisibility() and "no visible surface" in win.last_error
        assert win.set_part_visible(1, True) and win.designer.mesh.n_points == n_both
        # a solve on the scene
        ids = np.flatnonzero(d.prepared.part == 1)[:60]
        d.paint(ids, pen="bright")
        assert win.solve() and win.wait_for_solve()
        assert win.last_result is not None and win.last_result.accepted
        # the rig reloads with the kept lights where the solve fixed them
        rig, kept = d.lights, d.fixed_lights
        assert {f.kind for f in kept} == {"scene"}
        assert win.save_lights(tmp_path / "rig.json")
    finally:
        _close(win)
    fresh = CrayonViewer(vtm, designer_options={"backend": "numpy"}, modal_dialogs=False)
    try:  # a new session of the scene starts from the light kit, following the camera
        assert {f.kind for f in fresh.designer.fixed_lights} == {"camera", "headlight"}
        assert fresh.load_lights(tmp_path / "rig.json")
        assert fresh.designer.lights == rig and fresh.designer.fixed_lights == kept
        assert len(fresh.lights_panel.fixed_labels) == 5
        rendered = [light.GetPosition() for light in fresh.plotter.renderer.lights]
        assert len(rendered) == len(kept) + len(rig)
        assert np.allclose(rendered[:5], [f.position for f in kept])
    finally:
        _close(fresh)


def test_viewer_shadows_toggle_and_a_shadow_solve(viewer):
    from crayon_vtk.model.scene import has_shadow_pass

    action = viewer.actions["shadows"]
    assert not action.isChecked() and not viewer.designer.shadows
    action.trigger()
    assert action.isChecked() and viewer.designer.shadows
    assert has_shadow_pass(viewer.plotter.renderer)
    d = viewer.designer
    d.paint(np.arange(0, d.mesh.n_points, 97)[:80], pen="bright")
    assert viewer.solve() and viewer.wait_for_solve()
    res = viewer.last_result
    assert res is not None and res.accepted and res.effects.shadows
    action.trigger()
    assert not viewer.designer.shadows and not has_shadow_pass(viewer.plotter.renderer)
