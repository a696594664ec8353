"""Every solve option's bad values are refused by name, on every path that takes options
(SolveOptions, LightDesigner.solve, match_image, plotter.crayon), with the designer unchanged."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.errors import InvalidOptionError
from crayon_vtk.solve.solver import SPHERE_CELLS_MAX, SolveOptions

NAN, INF = float("nan"), float("inf")

#: Per field, bad values: wrong type, bool for an int, negative, zero where invalid, NaN,
#: inf, too big (the allowed ranges are in crayon_vtk.solve.solver).
BAD_VALUES = {
    "method": ["magic", 1, None],
    "threshold": ["0.2", True, -0.1, NAN, INF, 1e7],
    "compliance_floor": ["high", True, -0.1, NAN, INF, 2],
    "compliance_margin": [None, False, -0.5, NAN, INF, 1.5],
    "retain_tolerance": ["x", True, -0.08, 0, 0.0, NAN, INF, 1e7],
    "max_new_lights": [2.0, "5", True, -1, 21, NAN],
    "n_bins": [400.0, "400", True, -4, 0, 5, 20_001, 10**6],
    "n_other": [2.5, "2000", True, -1, 0, 200_001],
    "max_hits": [2000.0, None, True, -1, 0, 200_001],
    "visibility": ["sometimes", True, None],
    "spots": ["theatrical", 1],
    "subtractive": ["no", 1, 0, None, 1.0],
    "aim": ["up", None],
    "max_iter": [1.5, "120", True, -1, 0, 10_000_001],
    "tol": ["tight", True, -1e-9, NAN, INF, 2.0],
    "cg_gtol": [None, True, -1e-5, NAN, INF, 1e7],
    "softness_schedule": [0.03, (), "0.03", (0.03, NAN), (-0.1,), (INF,), (2.0,), (0.1,) * 9],
    "abs_eps": ["x", True, -1e-3, 0, NAN, INF, 2.0],
    "fd_step": ["small", True, -1e-3, 0, 0.0, NAN, INF, 2.0],
    "falloff": [None, True, -0.05, NAN, INF, 1.5],
    "max_lights": [1.5, "1", True, False, -1, 0, 101],
    "prune_intensity": ["x", True, -0.01, NAN, INF, 101.0],
    "exposure_gain": ["x", True, -1.0, NAN, INF, 1e7],
    "stage1_dofs": ["position", ("position", "colour"), ("position", "position"), (1,), None],
    "min_gain": ["x", True, -1.0, NAN, INF, 1e7],
    "max_deletions_in_a_row": [2.0, True, -1, 0, 101],
}

CASES = [(name, value) for name, values in BAD_VALUES.items() for value in values]


def test_every_field_has_bad_values():
    assert set(BAD_VALUES) == {f.name for f in dataclasses.fields(SolveOptions)}


@pytest.mark.parametrize("name,value", CASES, ids=[f"{n}={v!r}" for n, v in CASES])
def test_bad_option_values_are_refused_by_name(name, value):
    with pytest.raises(InvalidOptionError, match=name) as info:
        SolveOptions(**{name: value})
    assert "must be" in str(info.value) and "got" in str(info.value)
    assert isinstance(info.value, cv.errors.InvalidArgumentError)


@pytest.mark.parametrize(
    "name,value",
    [
        ("max_lights", 1),
        ("max_lights", np.int64(3)),
        ("max_lights", None),
        ("n_bins", 6),
        ("max_new_lights", 0),
        ("threshold", 0.0),
        ("falloff", 0.0),
        ("subtractive", np.bool_(False)),
        ("softness_schedule", [0.05, 0.01, 0.0]),
        ("stage1_dofs", ["position", "intensity"]),
        ("stage1_dofs", ()),
        ("tol", 0),
    ],
)
def test_good_edge_values_pass_and_are_normalised(name, value):
    opts = SolveOptions(**{name: value})
    got = getattr(opts, name)
    if isinstance(value, list):
        assert got == tuple(value)
    elif value is not None:
        assert got == value and type(got) in (int, float, bool, str, tuple)


def test_the_sphere_scoring_size_is_capped():
    """n_bins times the scored vertices (max_hits + n_other) bounds the sphere scoring's
    memory: n_bins=10**6 had taken 23 GB; the largest allowed sizes together are refused."""
    with pytest.raises(InvalidOptionError, match="n_bins=20000 .*cells"):
        SolveOptions(n_bins=20_000)  # 4,000 scored vertices x 20,000 bins = 8e7 cells
    ok = SolveOptions(n_bins=5_000, max_hits=2_000, n_other=2_000)
    assert (ok.max_hits + ok.n_other) * ok.n_bins <= SPHERE_CELLS_MAX * 1.01


def test_unknown_option_names_are_refused_by_name():
    with pytest.raises(InvalidOptionError, match=r"unknown solve option\(s\) \['wobble'\]"):
        SolveOptions.from_options({"wobble": 3, "threshold": 0.1})


# -- the paths that take options ---------------------------------------------------------------
SPHERE = pv.Sphere(theta_resolution=16, phi_resolution=16)
PATH_CASES = [
    dict(max_lights=-1),
    dict(max_lights=True),
    dict(fd_step=0),
    dict(n_other=0),
    dict(subtractive="no"),
    dict(compliance_floor=2),
    dict(n_bins=10**6),
    dict(softness_schedule=(0.03, NAN)),
    dict(wobble=1),
]


def _state(d):
    return (
        d.lights,
        [(s.pen, s.ids.tolist(), s.strength) for s in d.pending_strokes],
        d.can_undo,
        d.eye.tolist(),
        d.last_result,
    )


@pytest.mark.parametrize("options", PATH_CASES, ids=lambda o: ",".join(o))
def test_designer_solve_refuses_bad_options_and_changes_nothing(options):
    d = cv.LightDesigner(SPHERE, backend="numpy")
    d.paint([1, 2, 3], pen="dark")
    before = _state(d)
    with pytest.raises(InvalidOptionError, match=next(iter(options))):
        d.solve(**options)
    assert _state(d) == before


def _camera():
    cam = pv.Camera()
    cam.position, cam.focal_point = (0.0, 0.0, 3.0), (0.0, 0.0, 0.0)
    return cam


@pytest.mark.parametrize("options", PATH_CASES, ids=lambda o: ",".join(o))
def test_match_image_refuses_bad_options_before_changing_anything(options):
    d = cv.LightDesigner(SPHERE, backend="numpy")
    d.paint([4, 5], pen="bright")
    before = _state(d)
    picture = np.full((32, 32, 3), 128, np.uint8)
    with pytest.raises(InvalidOptionError, match=next(iter(options))):
        d.match_image(picture, camera=_camera(), window_size=(32, 32), **options)
    assert _state(d) == before


def test_the_plotter_component_refuses_bad_options_before_it_is_busy(plotter):
    d = plotter.crayon.enable(SPHERE, backend="numpy")
    d.paint([1, 2, 3], pen="dark")
    before = _state(d)
    events = []
    plotter.crayon.add_listener(events.append)
    for what in ("solve", "repeat"):
        with pytest.raises(InvalidOptionError, match="max_lights"):
            plotter.crayon.begin_solve(what, max_lights=0)
        assert not plotter.crayon.solving
    with pytest.raises(InvalidOptionError, match="fd_step"):
        plotter.crayon.solve(fd_step=0.0)
    assert not plotter.crayon.solving and _state(d) == before
    assert "busy" not in events
