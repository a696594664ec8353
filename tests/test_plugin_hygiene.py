"""``plotter.crayon`` as a pyvista plugin: constant props in a session, the user's lights given
back, pv.Light objects, freed on close, cheap to load."""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys
import weakref

import numpy as np
import pytest
import pyvista as pv
from pyvista.plotting.lights import LightType

import crayon_vtk as cv

from .conftest import ROOT

pytestmark = pytest.mark.gl


def _sphere():
    return pv.Sphere(radius=1.0, theta_resolution=40, phi_resolution=40)


def _plotter(**kwargs):
    p = pv.Plotter(off_screen=True, window_size=(300, 300), **kwargs)
    p.ren_win.SetMultiSamples(0)
    return p


def _counts(p) -> tuple[int, int]:
    """(props, lights) of the renderer, as VTK holds them."""
    return p.renderer.GetViewProps().GetNumberOfItems(), p.renderer.GetLights().GetNumberOfItems()


def _light_state(light) -> tuple:
    return (
        int(light.light_type),
        tuple(light.position),
        tuple(light.focal_point),
        light.intensity,
        light.positional,
        light.cone_angle,
    )


#: A short solve: the test is about the scene, not the solver.
QUICK = {"max_iter": 8, "n_bins": 100, "n_other": 300}


def _rig(d) -> tuple:
    """What the scene's props may depend on: lights (a glyph each), spots (a light actor each:
    pyvista adds one for a positional light with a cone under 90 degrees) and the pens of
    pending strokes (a mark cloud each; a rejected solve keeps its strokes)."""
    pens = frozenset(s.pen for s in d.pending_strokes)
    return len(d.lights), sum(s.cone_angle < 90 for s in d.lights), pens


def _stroke(c, k: int) -> None:
    """Stroke number ``k``: a short horizontal drag over the sphere, alternating pens."""
    y = 120 + 9 * (k % 7)
    c.replay_stroke([(120, y), (150, y + 4), (180, y)], pen="bright" if k % 2 == 0 else "dark")


def test_a_long_session_holds_a_constant_number_of_props_and_lights():
    p = _plotter()
    try:
        c = p.crayon
        d = c.enable(_sphere(), backend="numpy")
        c.set_pen("bright", radius_px=15)
        _stroke(c, 0)
        c.solve(**QUICK)
        first = _counts(p)
        first_lights = d.lights
        assert first[1] == len(d.lights)
        by_rig = {_rig(d): first}
        for k in range(1, 51):
            _stroke(c, k)
            c.solve(**QUICK)
            if k % 5 == 0:  # undo, redo and undo again through the history
                c.undo()
                assert _counts(p) == by_rig.setdefault(_rig(d), _counts(p))
                c.redo()
                if k % 10 == 0:
                    c.undo()
            props, lights = _counts(p)
            assert lights == len(d.lights)
            assert (props, lights) == by_rig.setdefault(_rig(d), (props, lights)), k
        assert d.can_undo and len(by_rig) >= 1
        c.set_lights(first_lights)  # the rig of the first solve again, after 50 more
        assert _counts(p) == first
        print(f"props, lights after the first solve and after 50 more: {first}, {_counts(p)}")
    finally:
        p.close()


def test_plotter_and_designer_are_freed_on_close():
    def live_plotters():
        return sum(isinstance(o, pv.Plotter) for o in gc.get_objects())

    gc.collect()
    before = live_plotters()
    p = _plotter()
    d = p.crayon.enable(_sphere(), backend="numpy")
    p.crayon.set_pen("dark")
    _stroke(p.crayon, 1)
    p.crayon.solve()
    refs = [weakref.ref(p), weakref.ref(d), weakref.ref(p.crayon)]
    p.close()
    del p, d
    gc.collect()
    assert [r() for r in refs] == [None, None, None]
    assert live_plotters() == before


def test_disable_gives_back_the_plotters_own_lights():
    p = _plotter()
    try:
        user_spot = pv.Light(
            position=(3, 2, 1), focal_point=(0, 0, 0), positional=True, cone_angle=25
        )
        p.add_light(user_spot)  # a spotlight of the user's: pyvista adds an actor for it
        p.add_mesh(pv.Cube(center=(3, 0, 0)))
        originals = list(p.renderer.lights)
        state = [_light_state(light) for light in originals]
        assert len(originals) == 6  # pyvista's light kit (5) and the user's spotlight
        props0, lights0 = _counts(p)
        c = p.crayon
        d = c.enable(_sphere(), backend="numpy")
        assert [cv.Spotlight.from_vtk(light) for light in p.renderer.lights] == d.lights
        d.paint(np.arange(60), pen="bright")
        c.solve()
        c.disable()
        assert p.renderer.lights == originals  # pv.Light equality: every attribute
        assert all(a is b for a, b in zip(p.renderer.lights, originals))
        assert [_light_state(light) for light in p.renderer.lights] == state
        # the mesh stays; the user's spotlight has its actor back; nothing of the crayon's
        assert _counts(p) == (props0 + 1, lights0)
        assert user_spot.actor in p.renderer.actors.values()
    finally:
        p.close()


def test_disable_keep_lights_keeps_the_designed_rig():
    p = _plotter()
    try:
        kit = list(p.renderer.lights)
        d = p.crayon.enable(_sphere(), backend="numpy")
        p.crayon.disable(keep_lights=True)
        assert [cv.Spotlight.from_vtk(light) for light in p.renderer.lights] == d.lights
        assert not any(light in kit for light in p.renderer.lights)
    finally:
        p.close()


def test_lights_in_the_scene_are_pv_lights():
    p = _plotter()
    try:
        d = p.crayon.enable(_sphere(), backend="numpy")
        d2 = d.lights + [d.default_light().replace(cone_angle=15.0)]
        p.crayon.set_lights(d2)
        lights = p.renderer.lights
        assert len(lights) == 2 and all(isinstance(light, pv.Light) for light in lights)
        assert all(light.light_type == LightType.SCENE_LIGHT for light in lights)
        assert [cv.Spotlight.from_vtk(light) for light in lights] == d2
        assert all(isinstance(s.to_vtk(), pv.Light) for s in d2)
    finally:
        p.close()


FIRST_ACCESS = r"""
import json, sys
import pyvista as pv
from pyvista.plotting.lights import LightType
p = pv.Plotter(off_screen=True)
before = set(sys.modules)
c = p.crayon
new = set(sys.modules) - before
p.close()
print(json.dumps(sorted(new)))
"""


def _first_access_modules() -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", FIRST_ACCESS],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


@pytest.fixture(scope="module")
def first_access_modules():
    return _first_access_modules()


def test_first_access_loads_no_qt_gpu_backend_or_whole_vtk(first_access_modules):
    new = first_access_modules
    assert "crayon_vtk.ui.plotter_component" in new
    assert "vtk" not in new  # only the vtkmodules.* classes used
    unwanted = (
        "crayon_vtk.solve.backends.gpu",
        "crayon_vtk.ui.viewer",
        "PyQt6",
        "qtpy",
        "pyvistaqt",
    )
    assert not [m for m in new if m.startswith(unwanted)]


def test_first_access_loads_no_scipy(first_access_modules):
    new = first_access_modules
    assert not [m for m in new if m == "scipy" or m.startswith("scipy.")]
    assert "crayon_vtk.session.designer" not in new
