"""Match a picture: round trip from a picture of a hidden rig, tone, bad pictures, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.cli import main
from crayon_vtk.errors import InvalidPictureError
from crayon_vtk.session.match import (
    camera_from_position,
    estimate_tone,
    match_image,
    read_camera_file,
    read_picture,
    render_view,
    sample_picture,
    write_camera_file,
)

WINDOW = (200, 200)


@pytest.fixture(scope="module")
def scene():
    """A torus, pyvista's iso camera, and a picture of a hidden rig of two spotlights."""
    mesh = pv.ParametricTorus(ringradius=1.0, crosssectionradius=0.4, u_res=60, v_res=30)
    d = cv.LightDesigner(mesh, seed=0, backend="numpy")
    p = pv.Plotter(off_screen=True, window_size=WINDOW)
    d.add_to(p)
    p.camera_position = "iso"
    p.reset_camera()
    camera = pv.Camera()
    camera.DeepCopy(p.camera)
    p.close()
    pm = d.prepared
    key = d.default_light()
    offset = np.asarray(key.position) - pm.center
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    hidden = [
        key.replace(position=pm.center + rot @ offset, intensity=0.8),
        cv.Spotlight(
            position=pm.center + np.array([0.0, 0.0, 1.0]) * pm.sphere_radius,
            focal_point=pm.center + np.array([1.0, 0.0, 0.4]),
            intensity=0.6,
            cone_angle=18.0,
        ),
    ]
    picture = render_view(d, camera, WINDOW, lights=hidden)
    return pm, camera, picture, hidden


def test_round_trip_recovers_the_picture_and_undoes_round_by_round(scene):
    pm, camera, picture, hidden = scene
    d = cv.LightDesigner(pm, seed=0, backend="numpy")
    start = d.lights
    res = match_image(d, picture, camera=camera, window_size=WINDOW)
    assert res.history[0] > 0.1
    assert res.history[-1] < 0.3 * res.history[0]
    assert res.reduction == pytest.approx(1 - res.history[-1] / res.history[0])
    assert 1 <= len(d.lights) <= 4
    assert (res.tone.gain, res.tone.gamma) == (1.0, 1.0)
    # the rendered result is closer to the picture than the start, pixel for pixel
    after = render_view(d, camera, WINDOW)
    before = render_view(cv.LightDesigner(pm, seed=0, backend="numpy"), camera, WINDOW)
    model = np.any(picture != picture[0, 0], axis=2) | np.any(after != after[0, 0], axis=2)
    err = [np.abs(img.astype(float) - picture)[model].mean() for img in (before, after)]
    assert err[1] < 0.5 * err[0]
    kept = [r for r in res.rounds if r.kept]
    assert len(kept) == len(res.history) - 1 >= 1
    for _ in kept:
        assert d.undo()
    assert d.lights == start


def test_gamma_of_the_picture_is_estimated_not_painted(scene):
    pm, camera, picture, _ = scene
    plain = cv.LightDesigner(pm, seed=0, backend="numpy")
    match_image(plain, picture, camera=camera, window_size=WINDOW)
    d = cv.LightDesigner(pm, seed=0, backend="numpy")
    res = match_image(d, (picture / 255.0) ** 1.4, camera=camera, window_size=WINDOW)
    assert res.tone.gain == 1.0
    assert res.tone.gamma == pytest.approx(1.4, abs=0.03)
    c_plain, c_gamma = (np.clip(x.intensities(camera=camera), 0, 1) for x in (plain, d))
    c_start = np.clip(cv.LightDesigner(pm).intensities(camera=camera), 0, 1)
    assert np.mean(np.abs(c_gamma - c_plain)) < 0.35 * np.mean(np.abs(c_start - c_plain))


def test_estimate_tone_reads_floor_and_top():
    render = np.r_[np.full(40, 26 / 255), np.linspace(0.2, 0.9, 900), np.ones(60)]
    assert estimate_tone(render, ambient=0.1) == cv.match.ToneCurve()
    scaled = estimate_tone(0.8 * render, ambient=0.1)
    assert (round(scaled.gain, 3), round(scaled.gamma, 3)) == (0.8, 1.0)
    no_top = estimate_tone(render[:-60] ** 1.4, ambient=0.1)
    assert (no_top.gain, round(no_top.gamma, 2)) == (1.0, 1.4)
    no_floor = estimate_tone(np.linspace(0.3, 0.9, 500) ** 2, ambient=0.1)
    assert (no_floor.gain, no_floor.gamma) == (1.0, 1.0)
    t = cv.match.ToneCurve(gain=0.8, gamma=1.4)
    x = np.linspace(0.1, 1.0, 7)
    assert np.allclose(t.inverse(t(x)), x)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda pic: pic[:-10], "window_size"),
        (lambda pic: np.full_like(pic, 77), "background"),
        (lambda pic: np.where(pic > 100, np.nan, pic / 255.0), "NaN"),
        (lambda pic: pic[:, :, :2], "shape"),
        (lambda pic: pic / 100.0, r"\[0, 1\]"),
        (lambda pic: pic.astype(str), "dtype"),
    ],
    ids=["wrong-size", "all-background", "nan", "two-channels", "float-range", "strings"],
)
def test_bad_pictures_raise_named_errors(scene, make, message):
    pm, camera, picture, _ = scene
    d = cv.LightDesigner(pm, seed=0, backend="numpy")
    with pytest.raises(InvalidPictureError, match=message):
        match_image(d, make(picture), camera=camera, window_size=WINDOW)
    assert len(d.lights) == 1 and not d.can_undo


def test_picture_file_and_camera_file_round_trip(scene, tmp_path):
    from PIL import Image

    _, camera, picture, _ = scene
    Image.fromarray(picture).save(tmp_path / "pic.png")
    assert np.array_equal(read_picture(tmp_path / "pic.png"), picture / 255.0)
    with pytest.raises(InvalidPictureError, match="No such file"):
        read_picture(tmp_path / "missing.png")
    p = pv.Plotter(off_screen=True, window_size=WINDOW)
    p.camera.DeepCopy(camera)
    p.renderer.camera_set = True
    write_camera_file(tmp_path / "cam.json", p)
    p.close()
    cam, size = read_camera_file(tmp_path / "cam.json")
    assert size == WINDOW
    assert np.allclose(cam.GetPosition(), camera.GetPosition())
    assert np.allclose(cam.GetFocalPoint(), camera.GetFocalPoint())
    with pytest.raises(cv.InvalidArgumentError):
        camera_from_position([(0, 0, 0), (0, 0, 0), (0, 1, 0)])


def test_clipping_range_of_the_camera_does_not_hide_the_model(scene):
    pm, camera, picture, _ = scene
    seen = sample_picture(pm, picture / 255.0, camera=camera, window_size=WINDOW).ids
    near = pv.Camera()
    near.DeepCopy(camera)
    near.SetClippingRange(1e-3, 2e-3)  # as a camera read from a file may have for a big model
    again = sample_picture(pm, picture / 255.0, camera=near, window_size=WINDOW).ids
    assert len(seen) > 300 and np.array_equal(seen, again)


def test_cli_match_writes_lights_and_comparison(scene, tmp_path):
    from PIL import Image

    pm, camera, picture, _ = scene
    pm.polydata.save(tmp_path / "torus.vtp")
    Image.fromarray(picture).save(tmp_path / "pic.png")
    spec = {
        "camera_position": [
            list(camera.GetPosition()),
            list(camera.GetFocalPoint()),
            list(camera.GetViewUp()),
        ],
        "window_size": list(WINDOW),
    }
    (tmp_path / "cam.json").write_text(json.dumps(spec))
    out = tmp_path / "out"
    code = main(
        [
            "match",
            str(tmp_path / "torus.vtp"),
            str(tmp_path / "pic.png"),
            "--camera",
            str(tmp_path / "cam.json"),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    lights = cv.load_lights(out / "lights.json")
    assert 1 <= len(lights) <= 4
    sheet = np.asarray(Image.open(out / "match.png"))
    assert sheet.shape[1] == 3 * WINDOW[0]
    # a bad picture is a named error on the command line: exit code 3 (bad input)
    Image.fromarray(picture[:-20]).save(tmp_path / "small.png")
    assert (
        main(
            [
                "match",
                str(tmp_path / "torus.vtp"),
                str(tmp_path / "small.png"),
                "--camera",
                str(tmp_path / "cam.json"),
                "--out",
                str(out),
            ]
        )
        == 3
    )


def test_match_keeps_the_users_pending_strokes_and_does_not_solve_them(scene):
    """Strokes the user painted before a match are pending again after it (the match had
    cleared them), and the match's solves ignored them: the same lights as without them."""
    pm, camera, picture, _ = scene
    kw = dict(camera=camera, window_size=WINDOW, rounds=1, spots="soft")
    plain = cv.LightDesigner(pm, seed=0, backend="numpy")
    match_image(plain, picture, **kw)
    d = cv.LightDesigner(pm, seed=0, backend="numpy")
    d.paint([1, 2, 3], pen="dark")
    d.paint([10, 11], pen="bright", strength=2.0)

    def pending():
        return [(s.pen, s.ids.tolist(), s.strength) for s in d.pending_strokes]

    before = pending()
    res = d.match_image(picture, **kw)
    assert res.rounds and res.rounds[0].kept
    assert pending() == before
    assert d.lights == plain.lights
    with pytest.raises(InvalidPictureError):  # a match that fails keeps them too
        d.match_image(picture[:50], **kw)
    assert pending() == before


def test_each_attempt_is_solved_once_and_the_kept_one_is_committed(scene, monkeypatch):
    """Issue 28: the hard-spot attempt that wins is taken as it is, not solved again on the
    designer (that rerun doubled the time of most pictures); every solve belongs to one
    reported attempt, and undo walks back the kept attempt's rounds."""
    pm, camera, picture, _ = scene
    solves = []
    real = cv.LightDesigner._solve_transaction

    def counted(self, progress, options):
        solves.append(options.get("spots", self.spots))
        return real(self, progress, options)

    monkeypatch.setattr(cv.LightDesigner, "_solve_transaction", counted)
    d = cv.LightDesigner(pm, seed=0, backend="numpy")
    start = d.lights
    res = match_image(d, picture, camera=camera, window_size=WINDOW)
    assert [a.spots for a in res.attempts] == ["soft", "hard"]
    assert len(solves) == sum(a.solves for a in res.attempts)
    assert solves == ["soft"] * res.attempts[0].solves + ["hard"] * res.attempts[1].solves
    (kept,) = [a for a in res.attempts if a.kept]
    assert kept.solves == len(res.rounds) and kept.error == res.history[-1]
    for _ in (r for r in res.rounds if r.kept):
        assert d.undo()
    assert d.lights == start and not d.can_undo
