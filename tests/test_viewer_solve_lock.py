"""The Qt viewer while a solve runs: nothing changes the designer under it, nothing aborts.

Each test holds a real solve on its worker thread at its first progress report (the viewer's
documented ``worker_hook``), acts on the window as a user would, checks the designer and the
status bar, then lets the solve finish and checks that later solves still work.
"""

from __future__ import annotations

import logging
import threading

import numpy as np
import pytest

from .conftest import unavailable

try:
    import pytestqt  # noqa: F401
    import pyvistaqt  # noqa: F401
except ImportError as exc:  # the 'qt' and 'test' extras
    unavailable(f"Qt viewer tests need {exc.name}", "pyvistaqt and pytest-qt")

import crayon_vtk as cv
from crayon_vtk.model.scene import has_shadow_pass

from .conftest import mesh_path
from .test_viewer import _close, _drag, _probe, _qt_stroke

pytestmark = [pytest.mark.qt, pytest.mark.gl, pytest.mark.usefixtures("xvfb_display")]

BUSY = "not while a solve is running"


@pytest.fixture(scope="module")
def hip_vtm(tmp_path_factory):
    """A two-part scene (pelvis, femur) as a .vtm file."""
    import pyvista as pv

    blocks = pv.MultiBlock(
        {
            "pelvis": pv.read(mesh_path("pelvis_left_vhf.ply")),
            "femur": pv.read(mesh_path("femur_left_vhf.ply")),
        }
    )
    path = tmp_path_factory.mktemp("scene") / "hip.vtm"
    blocks.save(path)
    return path


@pytest.fixture
def hip(xvfb_display, qtbot, hip_vtm):
    from crayon_vtk.ui.viewer import CrayonViewer

    win = CrayonViewer(hip_vtm, designer_options={"backend": "numpy"}, modal_dialogs=False)
    win.resize(900, 500)
    win.show()
    qtbot.waitExposed(win)
    yield win
    _close(win)


class Hold:
    """Holds the viewer's next solve at its first progress report, on the worker thread."""

    def __init__(self, win):
        self.reached, self.gate = threading.Event(), threading.Event()
        win.worker_hook = self

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.reached.is_set():
            self.reached.set()
            self.gate.wait(timeout=60)

    def release(self) -> None:
        self.gate.set()


@pytest.fixture
def hold(hip):
    held = Hold(hip)
    yield held
    held.release()  # before the viewer closes: closing waits for the solve


def _start_held(win, hold, part=1):
    """Paint 60 vertices of ``part`` and start a solve; return when the worker holds it."""
    d = win.designer
    d.paint(np.flatnonzero(d.prepared.part == part)[:60], pen="bright")
    assert win.solve()
    assert hold.reached.wait(timeout=60) and win.busy


def _finish(win, hold):
    hold.release()
    assert win.wait_for_solve(timeout_s=120)
    assert win.last_result is not None and win.last_result.accepted, win.last_error


def _solve_again(win, part=0):
    """A later solve on the designer's mesh as it is now; it must be accepted."""
    d = win.designer
    win.worker_hook = None
    d.paint(np.flatnonzero(d.prepared.part == part)[::50][:60], pen="bright")
    lights = d.lights
    assert win.solve() and win.wait_for_solve(timeout_s=120)
    assert win.last_result is not None and win.last_result.accepted, win.last_error
    assert d.lights != lights and d.pending_strokes == []


def _status(win) -> str:
    return win.statusBar().currentMessage()


def test_shadows_cannot_change_while_a_solve_runs(hip, hold):
    """Audit item 1: toggling Shadows mid-solve raised in its slot (PyQt6: exit 134)."""
    win, d = hip, hip.designer
    action = win.actions["shadows"]
    _start_held(win, hold)
    assert not action.isEnabled()
    action.trigger()  # the menu item: disabled, nothing happens
    action.setChecked(True)  # a check-state change reaches the slot even when disabled
    assert not action.isChecked() and not d.shadows
    assert not has_shadow_pass(win.plotter.renderer)
    assert f"Shadows: {BUSY}" in _status(win)
    assert not win.set_shadows(True) and not d.shadows
    _finish(win, hold)
    assert action.isEnabled()
    _solve_again(win)
    action.trigger()
    assert action.isChecked() and d.shadows and has_shadow_pass(win.plotter.renderer)


def test_parts_cannot_change_while_a_solve_runs(hip, hold):
    """Audit item 2: hiding a part mid-solve swapped the mesh under the worker, which then
    committed the old mesh's vertex ids (every later solve: IndexError)."""
    win, d = hip, hip.designer
    n_both = d.mesh.n_points
    colour = win.part_actors[0].prop.color.float_rgb
    _start_held(win, hold)
    assert not win.parts_panel.isEnabled()
    check, _button = win.parts_panel.rows[1]
    check.setChecked(False)  # what a click on the box does (disabled: only a script can)
    assert win.part_actors[1].GetVisibility() and d.mesh.n_points == n_both
    assert win.parts_panel.rows[1][0].isChecked()
    assert f"Parts: {BUSY}" in _status(win)
    assert not win.set_part_color(0, (1.0, 0.0, 0.0))
    assert win.part_actors[0].prop.color.float_rgb == colour
    _finish(win, hold)
    assert win.parts_panel.isEnabled() and d.pending_strokes == []
    # after it, the part hides, and the designer solves on the smaller mesh
    assert win.set_part_visible(1, False) and d.mesh.n_points < n_both
    _solve_again(win)


def test_a_stroke_painted_during_a_solve_waits_for_the_next(hip, hold):
    """Audit item 3: a stroke painted mid-solve was dropped without a word; now it is
    queued, shown, said, and pending when the solve ends."""
    win, d = hip, hip.designer
    _start_held(win, hold)
    solving = d.pending_strokes
    assert win.actions["dark"].isEnabled()
    win.actions["dark"].trigger()
    _drag(win.plotter, _qt_stroke(win, _probe(win)))
    queued = win.crayon.queued_strokes
    assert len(queued) == 1 and queued[0].pen == "dark" and len(queued[0].stroke.ids) > 50
    assert len(d.pending_strokes) == 1 and d.pending_strokes[0] is solving[0]  # untouched
    assert "dark stroke queued" in _status(win) and "next solve" in _status(win)
    assert set(win.crayon.mark_actors) == {"bright", "dark"}  # solving and queued marks
    assert not win.actions["solve"].isEnabled()
    _finish(win, hold)
    pending = d.pending_strokes
    assert len(pending) == 1 and pending[0].pen == "dark"
    assert np.array_equal(pending[0].ids, queued[0].stroke.ids)
    assert "1 stroke(s) painted during the solve pending for the next" in _status(win)
    assert win.crayon.queued_strokes == [] and win.actions["solve"].isEnabled()
    lights = d.lights
    assert win.solve() and win.wait_for_solve(timeout_s=120)
    assert win.last_result is not None and d.pending_strokes == [] and d.lights != lights


def test_a_result_computed_on_a_mesh_that_is_gone_is_not_committed(hip, hold):
    """The safety net at the commit: a script changes the designer's mesh behind the viewer's
    locks while the solve runs; the result is refused, the lights stay as they were."""
    win, d = hip, hip.designer
    lights, history = d.lights, (d.can_undo, d.can_redo)
    n_both = d.mesh.n_points
    _start_held(win, hold)
    win.part_actors[1].SetVisibility(False)
    assert not d.refresh_scene()  # the designer's own call: the viewer cannot lock it
    assert d.mesh.n_points < n_both
    hold.release()
    assert win.wait_for_solve(timeout_s=120)
    assert win.last_result is None
    assert "the mesh changed while it ran" in win.last_error
    assert "the mesh changed while it ran" in _status(win)
    win.error_box.close()
    assert d.lights == lights and (d.can_undo, d.can_redo) == history
    shown = [light for light in win.plotter.renderer.lights if light.GetPositional()]
    assert [cv.Spotlight.from_vtk(light) for light in shown] == lights
    assert len(win.crayon.light_glyphs) == len(lights)
    _solve_again(win)
    assert win.repeat_last() and win.wait_for_solve(timeout_s=120)  # the history is sound
    assert win.last_result is not None and win.last_result.accepted, win.last_error


def test_no_exception_leaves_a_slot_and_a_failed_solve_keeps_the_lights(hip, caplog):
    """The safety net in the slots: a component listener that raises made the pen action's
    slot raise (PyQt6 aborts); now it is shown and logged, and the session goes on. A solve
    that fails on the worker leaves the lights, history and strokes exactly as they were."""
    win, d = hip, hip.designer

    def broken(event):
        if event == "pen":
            raise RuntimeError("listener bug")

    win.crayon.add_listener(broken)
    with caplog.at_level(logging.ERROR, logger="crayon_vtk"):
        win.actions["dark"].trigger()
    win.crayon.remove_listener(broken)
    assert "RuntimeError: listener bug" in win.last_error and win.error_box.isVisible()
    assert any(r.exc_info and "listener bug" in str(r.exc_info[1]) for r in caplog.records)
    win.error_box.close()
    assert win.crayon.pen == "dark" and win.actions["dark"].isChecked()

    def fail(stage, fraction):
        raise RuntimeError("worker bug")

    d.paint(np.flatnonzero(d.prepared.part == 1)[:60], pen="bright")
    lights, strokes, history = d.lights, d.pending_strokes, (d.can_undo, d.can_redo)
    win.worker_hook = fail
    assert win.solve() and win.wait_for_solve(timeout_s=120)
    assert win.last_result is None and "RuntimeError: worker bug" in win.last_error
    win.error_box.close()
    assert all(a is b for a, b in zip(d.lights, lights, strict=True))
    assert all(a is b for a, b in zip(d.pending_strokes, strokes, strict=True))
    assert (d.can_undo, d.can_redo) == history
    win.worker_hook = None
    assert win.solve() and win.wait_for_solve(timeout_s=120)
    assert win.last_result is not None and win.last_result.accepted, win.last_error
