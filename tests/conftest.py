"""Shared fixtures: offscreen rendering, the real test meshes, small synthetic meshes."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv

from tests.xvfb import xvfb_display  # noqa: F401  (session X display for the Qt viewer tests)

pv.OFF_SCREEN = True
ROOT = Path(__file__).resolve().parents[1]
MESH_DIR = Path(os.environ.get("CRAYON_TEST_MESHES", ROOT.parent / "shared" / "meshes"))
ARTIFACTS = Path(os.environ.get("CRAYON_ARTIFACTS", ROOT / "artifacts"))


def mesh_path(name: str) -> Path:
    """Path of a real mesh in ``$CRAYON_TEST_MESHES``; skip (fail under CI=true) if absent."""
    path = MESH_DIR / name
    if not path.is_file():
        reason = f"test mesh {name} not found in {MESH_DIR} (set CRAYON_TEST_MESHES)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(reason + "; CI=true requires the shared meshes")
        pytest.skip(reason)
    return path


@pytest.fixture
def real_mesh():
    """Factory: ``real_mesh("pelvis_left_vhf.ply")`` -> pv.PolyData read from the shared folder."""
    cache = {}

    def load(name: str) -> pv.PolyData:
        if name not in cache:
            cache[name] = pv.read(mesh_path(name))
        return cache[name].copy()

    return load


@pytest.fixture
def plotter():
    """An offscreen plotter without multisampling, closed after the test."""
    p = pv.Plotter(off_screen=True, window_size=(400, 400))
    p.ren_win.SetMultiSamples(0)
    p.disable_anti_aliasing()
    yield p
    p.close()


@pytest.fixture
def artifacts_dir() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
