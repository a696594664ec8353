"""Warnings point at the user's line; a solve that misses says so with a SolveWarning; one
package logger, silent unless the application configures logging."""

from __future__ import annotations

import ast
import inspect
import logging
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.errors import CrayonWarning, SceneWarning, SolveWarning
from crayon_vtk.model.scene import read_scene

PACKAGE = Path(cv.__file__).parent


def _flat_plotter():
    p = pv.Plotter(off_screen=True, window_size=(64, 64))
    p.add_mesh(pv.Sphere(theta_resolution=12, phi_resolution=12))  # pyvista's default: flat
    return p


def _back_stroke_designer():
    """A sphere painted bright on its far side: a solve with ``threshold=0`` cannot meet it."""
    d = cv.LightDesigner(pv.Sphere(theta_resolution=24, phi_resolution=24), backend="numpy")
    view = (d.eye - d.prepared.center) / np.linalg.norm(d.eye - d.prepared.center)
    d.paint(np.flatnonzero(d.prepared.normals @ view < -0.6), pen="bright")
    return d


# -- where a warning points -------------------------------------------------------------------
def test_scene_warning_names_the_line_that_made_the_designer():
    p = _flat_plotter()
    with pytest.warns(SceneWarning, match="smooth_shading=True") as record:
        line = inspect.currentframe().f_lineno + 1
        cv.LightDesigner(p)
    p.close()
    assert [(w.filename, w.lineno) for w in record] == [(__file__, line)]


def test_scene_warning_names_the_caller_of_read_scene_too():
    """However deep the warning is raised (designer -> scene, or read_scene called directly),
    it skips every frame of the package and none of the user's."""
    p = _flat_plotter()
    with pytest.warns(SceneWarning) as record:
        line = inspect.currentframe().f_lineno + 1
        read_scene(p)
    p.close()
    assert [(w.filename, w.lineno) for w in record] == [(__file__, line)]


def test_warnings_are_crayon_warnings_a_user_can_filter():
    assert issubclass(SceneWarning, CrayonWarning) and issubclass(SolveWarning, CrayonWarning)
    assert issubclass(CrayonWarning, UserWarning)
    p = _flat_plotter()
    with warnings.catch_warnings():
        warnings.simplefilter("error", CrayonWarning)
        with pytest.raises(SceneWarning, match="smooth_shading"):
            cv.LightDesigner(p)
    p.close()


# -- SolveWarning ------------------------------------------------------------------------------
def test_a_missed_threshold_warns_once_per_entry_at_the_users_line():
    d = _back_stroke_designer()
    with pytest.warns(SolveWarning) as record:
        line = inspect.currentframe().f_lineno + 1
        res = d.solve(threshold=0.0, max_new_lights=1)
    assert not res.success
    ours = [w for w in record if issubclass(w.category, SolveWarning)]
    assert [str(w.message) for w in ours] == res.warnings  # the strings stay in the result
    assert f"threshold not reached: f = {res.objective:.4f} (T_f = 0.0)" in res.warnings
    assert {(w.filename, w.lineno) for w in ours} == {(__file__, line)}


def test_an_error_filter_turns_a_missed_solve_into_an_exception():
    d = _back_stroke_designer()
    with warnings.catch_warnings():
        warnings.simplefilter("error", SolveWarning)
        with pytest.raises(SolveWarning, match="threshold not reached"):
            d.solve(threshold=0.0, max_new_lights=1)
    # raised once the result was in: the designer holds it
    assert d.last_result is not None and not d.last_result.success


def test_a_solve_that_succeeds_warns_nothing():
    d = _back_stroke_designer()
    with warnings.catch_warnings():
        warnings.simplefilter("error", CrayonWarning)
        res = d.solve()
    assert res.success and res.warnings == []


def test_a_rejected_solve_warns_why():
    """A rig that cannot improve (nothing may move, nothing may be added) is rejected."""
    d = cv.LightDesigner(pv.Sphere(theta_resolution=16, phi_resolution=16), backend="numpy")
    d.paint(range(20), pen="bright")
    d.solve()
    d.paint(range(20), pen="bright")
    for i in range(len(d.lights)):
        d.set_dofs(i, position=False, direction=False, intensity=False, cone=False)
    with pytest.warns(SolveWarning) as record:
        res = d.solve(max_new_lights=0)
    assert not res.accepted
    assert "rejected: f did not decrease; lights unchanged" in res.warnings
    assert [str(w.message) for w in record if w.category is SolveWarning] == res.warnings


# -- the package logger ------------------------------------------------------------------------
def _module_loggers():
    """(module, name) of every module-level ``X = logging.getLogger(name)`` in the package:
    the logger each module logs on (``__name__`` as is, a literal by its value)."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.parse(path.read_text()).body:
            call = node.value if isinstance(node, ast.Assign) else None
            if (
                isinstance(call, ast.Call)
                and isinstance(call.func, ast.Attribute)
                and call.func.attr == "getLogger"
                and call.args
            ):
                arg = call.args[0]
                name = arg.value if isinstance(arg, ast.Constant) else ast.unparse(arg)
                found.append((str(path.relative_to(PACKAGE)), name))
    return found


def test_every_module_logs_on_a_child_of_the_package_logger():
    found = _module_loggers()
    assert len(found) >= 4  # backends, the solve, the designer's reads, the viewer
    # the package logger is made once, beside the errors; every module logs on a child of it
    assert [m for m, name in found if name == "crayon_vtk"] == ["errors.py"]
    others = [name for _, name in found if name != "crayon_vtk"]
    assert all(name == "__name__" or name.startswith("crayon_vtk.") for name in others), found


def test_the_package_logger_prints_nothing_by_default():
    """A library adds a NullHandler: an error logged by the viewer is not printed to stderr
    by Python's last-resort handler unless the application configures logging."""
    code = (
        "import logging, crayon_vtk\n"
        "logging.getLogger('crayon_vtk.ui.window.errors').error('solve failed: boom')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "boom" not in out.stderr
    handlers = logging.getLogger("crayon_vtk").handlers
    assert any(isinstance(h, logging.NullHandler) for h in handlers)


def test_a_solve_logs_its_outcome_and_stages(caplog):
    d = _back_stroke_designer()
    with caplog.at_level(logging.DEBUG, logger="crayon_vtk"):
        res = d.solve()
    records = [r for r in caplog.records if r.name == "crayon_vtk.session.design_solving"]
    info = [r.getMessage() for r in records if r.levelno == logging.INFO]
    assert len(info) == 1
    assert info[0].startswith("solve (fast, numpy backend): f ")
    assert f"-> {res.objective:.4f} in {res.seconds:.3f} s" in info[0]
    stages = [r.getMessage() for r in records if r.levelno == logging.DEBUG]
    assert [m.split(": f ")[0] for m in stages] == [f"solve stage {s.name}" for s in res.stages]


def test_reading_a_lights_file_is_logged(tmp_path, caplog):
    d = _back_stroke_designer()
    d.solve()
    with caplog.at_level(logging.INFO, logger="crayon_vtk"):
        path = d.save(tmp_path / "rig.json")
        d.load(path)
    messages = [r.getMessage() for r in caplog.records if r.name.startswith("crayon_vtk.")]
    n = len(d.lights)
    assert messages == [
        f"wrote {n} light(s) to {path}",
        f"read {n} light(s) and 0 fixed light(s) from {path}",
    ]
