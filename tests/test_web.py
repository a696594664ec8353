"""The crayon page without a browser: trame-rca's events through VTK's remote adapter."""

import os

import numpy as np
import pytest

if os.environ.get("CI", "").lower() != "true":  # under CI a missing web extra fails collection
    pytest.importorskip("trame_rca", reason="needs the web extra")

import pyvista as pv  # noqa: E402

from crayon_vtk.ui.web import WebRenderingError, build_app, crayon_key, press_event, show  # noqa: E402

W, H = 320, 240


@pytest.fixture
def app():
    p = pv.Plotter(off_screen=True)
    p.ren_win.SetMultiSamples(0)
    a = build_app(p, pv.Sphere(theta_resolution=60, phi_resolution=60), view_size=(W, H))
    yield a
    p.close()


def send(app, kind, x=None, y=None, **fields):
    xy = {} if x is None else {"x": x, "y": y, "w": W, "h": H}
    app.adapter.on_interaction("crayon", press_event(kind, **xy, **fields))


def drag(app, points):
    (x0, y0), *rest = points
    send(app, "LeftButtonPress", x0, y0, buttonLeft=1, action="down")
    for x, y in rest:
        send(app, "MouseMove", x, y, buttonLeft=1, action="down")
    send(app, "LeftButtonRelease", *points[-1], action="up")


def press(app, key):
    for kind in ("KeyDown", "KeyPress", "KeyUp"):  # what trame-rca sends for one press
        send(app, kind, key=key)


def cam(p):
    return np.array(p.camera_position.to_list(), dtype=float)  # (3, 3) position, focus, up


LINE = [(120, 120), (140, 121), (160, 122), (180, 121), (200, 120)]


def test_a_pen_paints_and_the_camera_stays(app):
    p = app.plotter
    before = cam(p)
    p.crayon.set_pen("bright")
    drag(app, LINE)
    assert len(p.crayon.designer.pending_strokes) == 1
    np.testing.assert_allclose(cam(p), before)
    assert "1 pending" in app.state.status


def test_no_pen_rotates_and_records_nothing(app):
    p = app.plotter
    before = cam(p)
    drag(app, LINE)
    assert len(p.crayon.designer.pending_strokes) == 0
    moved = np.linalg.norm(cam(p)[0] - before[0])
    assert moved > 0.01 * np.linalg.norm(before[0] - before[1])


def test_each_key_runs_once_per_press(app):
    crayon = app.plotter.crayon
    calls = []
    crayon.bind_key("Return", lambda: calls.append("solve"))
    press(app, "Enter")
    assert calls == ["solve"]
    press(app, "]")
    assert crayon.radius_px == 12  # 10 grown once by max(1, round(10 * 0.25))
    press(app, "[")
    assert crayon.radius_px == 10  # 12 shrunk once by max(1, round(12 * 0.2))
    press(app, "l")
    assert crayon.pen == "bright" and app.state.pen == "bright"


def test_other_keys_are_dropped(app):
    press(app, "q")  # pyvista would close the plotter
    press(app, "e")
    assert app.plotter.render_window is not None
    assert crayon_key({"key": "x"}) is None


def test_enter_solves_and_u_undoes_the_lights_list(app):
    crayon = app.plotter.crayon
    crayon.set_pen("bright", radius_px=15)
    drag(app, LINE)
    n_before = len(crayon.designer.lights)
    press(app, "Enter")
    assert app.state.status.startswith("solved")
    assert len(app.state.lights) == len(crayon.designer.lights)
    press(app, "u")
    assert app.state.status.startswith("undo")
    assert len(app.state.lights) == n_before


def test_buttons_and_brush_slider(app):
    crayon, ctrl, state = app.plotter.crayon, app.server.controller, app.state
    ctrl.crayon_dark()
    assert crayon.pen == "dark"
    ctrl.crayon_rotate()
    assert crayon.pen is None and state.pen == "rotate"
    ctrl.crayon_solve()  # no strokes: reported, not raised
    assert "stroke" in state.status
    app.on_radius(25)  # what the brush slider's state change calls
    assert crayon.radius_px == 25 and state.radius == 25


def test_hover_draws_the_brush_cursor_under_the_pointer(app):
    p = app.plotter
    p.crayon.set_pen("bright", radius_px=20)
    send(app, "MouseMove", 100, 80, action="up")
    img = p.screenshot(return_img=True)  # (H, W, 3) uint8, row 0 at the top
    orange = (img[..., 0] > 200) & (np.abs(img[..., 1].astype(int) - 140) < 40) & (img[..., 2] < 60)
    rows, cols = np.nonzero(orange)
    r = np.hypot(cols + 0.5 - 100.5, (H - 1 - rows) + 0.5 - 80.5)
    assert len(r) > 40
    assert np.median(r) == pytest.approx(20, abs=2)


def test_client_rendering_refused_with_a_reason():
    with pytest.raises(WebRenderingError, match="server rendering"):
        show(pv.Plotter(off_screen=True), mode="client")
