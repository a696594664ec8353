"""crayon_vtk.report.Report: the environment report for bug reports (as pyvista.Report)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import crayon_vtk as cv
from crayon_vtk.solve import backends


def _renderer_string(window) -> str:
    """The GL renderer VTK names for an initialised render window."""
    for line in window.ReportCapabilities().splitlines():
        if line.startswith("OpenGL renderer string:"):
            return line.split(":", 1)[1].strip()
    raise AssertionError("no renderer string")


def test_report_names_the_version_the_gl_renderer_and_the_packages(gl_context):
    from crayon_vtk.report import Report

    text = str(Report())
    rows = dict(
        (key.strip(), value.strip())
        for key, sep, value in (line.partition(" : ") for line in text.splitlines())
        if sep
    )
    assert rows["crayon_vtk"] == cv.__version__
    assert rows["GL Renderer"] == _renderer_string(gl_context)
    assert rows["crayon GPU backend"] == "available"
    for name in ("pyvista", "vtk", "numpy", "scipy", "trame", "pyvistaqt", "qtpy"):
        assert rows[name] not in ("", "Module not found"), name
    assert "PyQt6" in rows or "PySide6" in rows


def test_report_prints_headless_from_a_script():
    """``print(crayon_vtk.report.Report())`` in a process without a display."""
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    code = "import crayon_vtk.report as r; print(r.Report())"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env
    )
    assert out.returncode == 0, out.stderr
    assert f"crayon_vtk : {cv.__version__}" in out.stdout
    assert "GL Renderer : " in out.stdout or "Render Window : error" in out.stdout


def test_report_lists_the_auto_backend_choice_per_size_class(tmp_path, monkeypatch):
    monkeypatch.setenv("CRAYON_VTK_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(backends, "_AUTO_CACHE", {})
    record = {"choice": "gpu", "n": 2049, "numpy_s": 0.002, "gpu_s": 0.0005}
    small = {"choice": "numpy", "n": 256, "numpy_s": 0.0001, "gpu_s": 0.0004}
    entries = {backends._machine(): {"4096": record, "256": small}, "other|x|1 cpus|v2": {}}
    (tmp_path / "auto_backend.json").write_text(json.dumps(entries))
    from crayon_vtk.report import Report, auto_backend_rows

    assert auto_backend_rows() == [
        ("auto backend cache", str(tmp_path / "auto_backend.json")),
        ("auto backend 256", "numpy (numpy 0.1 ms, gpu 0.4 ms)"),
        ("auto backend 4096", "gpu (numpy 2 ms, gpu 0.5 ms)"),
    ]
    text = str(Report(gpu=False))
    assert "auto backend 4096 : gpu (numpy 2 ms, gpu 0.5 ms)" in text
    assert "GL Details : not asked (gpu=False)" in text


def test_report_says_when_auto_has_not_measured(tmp_path, monkeypatch):
    monkeypatch.setenv("CRAYON_VTK_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(backends, "_AUTO_CACHE", {})
    from crayon_vtk.report import auto_backend_rows

    assert auto_backend_rows()[1:] == [("auto backend", "not measured on this machine yet")]


def test_report_has_an_html_form_for_notebooks():
    from crayon_vtk.report import Report

    html = Report(gpu=False)._repr_html_()
    assert "<table" in html and "crayon_vtk" in html and cv.__version__ in html


@pytest.mark.parametrize("bad", ["[1, 2]", "{not json"])
def test_report_survives_a_broken_cache_file(tmp_path, monkeypatch, bad):
    monkeypatch.setenv("CRAYON_VTK_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(backends, "_AUTO_CACHE", {})
    monkeypatch.setattr(backends, "_CACHE_WARNED", True)  # its one warning: test_backend_cache
    (tmp_path / "auto_backend.json").write_text(bad)
    from crayon_vtk.report import auto_backend_rows

    assert auto_backend_rows()[1:] == [("auto backend", "not measured on this machine yet")]
