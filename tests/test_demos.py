"""Smoke test of the gallery: every script in demos/ runs headless and writes real pictures,
into its output folder: a checkout it runs in stays clean."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import crayon_vtk as cv

from .conftest import mesh_path, unavailable

ROOT = Path(__file__).resolve().parents[1]
DEMOS = ROOT / "demos"
SCRIPTS = sorted(p for p in DEMOS.glob("*.py") if not p.name.startswith("_"))
#: the folder of the working directory the demos write into without --out (demos/_common.py)
DEFAULT_OUT = "crayon-demo"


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


def git(folder: Path, *args: str) -> str:
    """``git -C folder args``'s output; skip (fail under CI=true) without git."""
    if shutil.which("git") is None:
        unavailable("git not found", "git")
    proc = subprocess.run(
        ["git", "-C", str(folder), *args], capture_output=True, text=True, check=True
    )
    return proc.stdout


def checkout_like(folder: Path) -> Path:
    """``folder`` made a git work tree with the project's .gitignore: a stand-in for the
    repository root that a user runs ``python demos/X.py`` from."""
    git(folder, "init", "-q")
    shutil.copy(ROOT / ".gitignore", folder / ".gitignore")
    return folder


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
    """Run from a checkout's root with no arguments: its pictures and rigs go to
    crayon-demo/, which git ignores, and nothing else appears in ``git status``."""
    root = checkout_like(tmp_path)
    status = git(root, "status", "--porcelain")
    proc = run_demo(script, root)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert git(root, "status", "--porcelain") == status, "the demo wrote into the checkout"
    assert_pictures(root / DEFAULT_OUT)
    for rig in (root / DEFAULT_OUT).glob("*lights.json"):
        assert len(cv.load_lights(rig)) >= 1


def test_no_demo_output_is_tracked_at_the_top():
    """The demos' pictures and rigs are outputs: none is committed at the repository's top
    (a stray shadows_on_off.png was, and every run from the root rewrote it)."""
    if not (ROOT / ".git").exists():
        pytest.skip(f"{ROOT} is not a git checkout")
    top = git(ROOT, "ls-files", "--", "*.png", "*.json").split()
    assert [name for name in top if "/" not in name] == []


@pytest.mark.gl
def test_swap_demo_swaps_on_the_pelvis(tmp_path):
    path = mesh_path("pelvis_left_vhf.ply")
    out = tmp_path / "given" / "out"  # --out makes the folder, parents included
    proc = run_demo(
        DEMOS / "figure2_swap_cavities.py",
        tmp_path,
        *("--mesh", str(path), "--azimuth", "90", "--out", str(out)),
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert "swapped: True" in proc.stdout
    assert [p.name for p in assert_pictures(out)] == ["figure2_swap_cavities.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["given"]


def test_gallery_build_writes_beside_the_demo(monkeypatch, tmp_path):
    """While sphinx-gallery builds the docs (pyvista.BUILDING_GALLERY), a demo writes into
    its working directory, demos/, where docs/gallery_scrapers.PNGScraper collects the PNGs;
    otherwise into crayon-demo/."""
    import importlib.util

    import pyvista as pv

    spec = importlib.util.spec_from_file_location("demo_common", DEMOS / "_common.py")
    common = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(common)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(pv, "BUILDING_GALLERY", False, raising=False)
    assert common.parse_args("", ["--size", "64"]).out == Path(DEFAULT_OUT)
    assert (tmp_path / DEFAULT_OUT).is_dir()
    monkeypatch.setattr(pv, "BUILDING_GALLERY", True, raising=False)
    assert common.default_out() == "."
