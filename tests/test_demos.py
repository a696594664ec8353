"""Smoke test of the gallery: every script in demos/ runs headless and writes real pictures."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import crayon_vtk as cv

from .conftest import mesh_path

DEMOS = Path(__file__).resolve().parents[1] / "demos"
SCRIPTS = sorted(p for p in DEMOS.glob("*.py") if not p.name.startswith("_"))


def run_demo(script: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYVISTA_OFF_SCREEN="true", CRAYON_DEMO_SIZE="240")
    env.pop("DISPLAY", None)  # offscreen through EGL, not pytest-xvfb's X server
    return subprocess.run(
        [sys.executable, str(script), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def assert_pictures(folder: Path) -> list[Path]:
    pictures = sorted(folder.glob("*.png"))
    assert pictures, f"no PNG written in {folder}"
    for path in pictures:
        grey = np.asarray(Image.open(path).convert("L"), dtype=float)
        assert grey.shape[0] >= 200 and grey.shape[1] >= 200, path.name
        assert grey.std() > 5.0, f"{path.name} is blank (grey std {grey.std():.2f})"
    return pictures


def test_every_demo_is_collected():
    names = {p.name for p in SCRIPTS}
    assert {
        "first_steps.py",
        "figure1_focus_cavity.py",
        "figure2_swap_cavities.py",
        "progressive_views.py",
        "match_picture.py",
        "scene_colours.py",
        "shadows_on_off.py",
    } <= names
    for script in SCRIPTS:
        text = script.read_text()
        assert text.startswith('"""'), f"{script.name}: no module docstring (the gallery title)"
        assert "# %%" in text, f"{script.name}: no sphinx-gallery cells"


@pytest.mark.gl
@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_demo_runs_headless(script, tmp_path):
    proc = run_demo(script, tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert_pictures(tmp_path)
    for rig in tmp_path.glob("*lights.json"):
        assert len(cv.load_lights(rig)) >= 1


@pytest.mark.gl
def test_swap_demo_swaps_on_the_pelvis(tmp_path):
    path = mesh_path("pelvis_left_vhf.ply")
    proc = run_demo(
        DEMOS / "figure2_swap_cavities.py", tmp_path, "--mesh", str(path), "--azimuth", "90"
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert "swapped: True" in proc.stdout
    assert [p.name for p in assert_pictures(tmp_path)] == ["figure2_swap_cavities.png"]
