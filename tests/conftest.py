"""Shared fixtures: offscreen rendering, the real test meshes, small synthetic meshes."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv

pv.OFF_SCREEN = True
ROOT = Path(__file__).resolve().parents[1]
MESH_DIR = Path(os.environ.get("CRAYON_TEST_MESHES", ROOT.parent / "shared" / "meshes"))
ARTIFACTS = Path(os.environ.get("CRAYON_ARTIFACTS", ROOT / "artifacts"))


def unavailable(reason: str, need: str) -> None:
    """Skip a test whose environment lacks something; under ``CI=true`` fail instead.

    CI must run every test: there a missing GL context, Qt binding, Xvfb or mesh folder is a
    broken runner, not a reason to pass.
    """
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{reason}; CI=true requires {need}")
    pytest.skip(reason, allow_module_level=True)


def skip_without_gl(exc: Exception) -> None:
    """:func:`unavailable` for a GL context that could not be made (``exc`` says why)."""
    unavailable(f"no GL context: {exc}", "an OpenGL context (EGL or OSMesa)")


def mesh_path(name: str) -> Path:
    """Path of a real mesh in ``$CRAYON_TEST_MESHES``; skip (fail under CI=true) if absent."""
    path = MESH_DIR / name
    if not path.is_file():
        reason = f"test mesh {name} not found in {MESH_DIR} (set CRAYON_TEST_MESHES)"
        unavailable(reason, "the shared meshes")
    return path


@pytest.fixture(scope="session")
def gl_context():
    """Skip (fail under CI=true) when no offscreen OpenGL context can be created."""
    from crayon_vtk.errors import BackendUnavailableError
    from crayon_vtk.solve.backends.gpu import _offscreen_window, _require_context

    window = _offscreen_window()
    try:
        _require_context(window)
    except BackendUnavailableError as exc:
        skip_without_gl(exc)
    yield window
    window.Finalize()


#: The size class from which the tests' "auto" takes the GPU: what auto measures on this
#: machine when idle (numpy below the 16,384 class, benchmarks/results/backends.md).
PINNED_AUTO_GPU_FROM = 16384


def pinned_auto_entries() -> dict:
    """Cache entries (size class -> record) that fix auto's choice for every size class."""
    entries = {}
    for k in range(8, 31):
        size = 2**k
        gpu = size >= PINNED_AUTO_GPU_FROM
        entries[str(size)] = {
            "n": size,
            "numpy_s": 2e-3 if gpu else 1e-3,
            "gpu_s": 1e-3 if gpu else 2e-3,
            "choice": "gpu" if gpu else "numpy",
        }
    return entries


@pytest.fixture(scope="session", autouse=True)
def pinned_auto_choice(tmp_path_factory):
    """Pin "auto"'s backend: its cache points at a file of fixed choices, so no test takes
    a path that depends on timing a loaded machine (a GPU-vs-numpy flip changed a scene
    test's converged rig). The tests of auto itself point it at their own empty cache."""
    from crayon_vtk import backends

    folder = tmp_path_factory.mktemp("pinned_auto")
    (folder / "auto_backend.json").write_text(
        json.dumps({backends._machine(): pinned_auto_entries()})
    )
    saved = os.environ.get("CRAYON_VTK_CACHE_DIR")
    os.environ["CRAYON_VTK_CACHE_DIR"] = str(folder)  # subprocesses inherit it
    backends._AUTO_CACHE.clear()
    yield folder
    backends._AUTO_CACHE.clear()
    if saved is None:
        os.environ.pop("CRAYON_VTK_CACHE_DIR", None)
    else:
        os.environ["CRAYON_VTK_CACHE_DIR"] = saved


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


@pytest.hookimpl(trylast=True)  # after pytest-xvfb's own pytest_configure started the server
def pytest_configure(config):
    """Keep pytest-xvfb's display for the Qt tests only: with ``DISPLAY`` set, VTK's offscreen
    windows would go through X instead of EGL for every other test too."""
    plugin = config.pluginmanager.get_plugin("xvfb")
    server = getattr(plugin, "xvfb_instance", None)
    if server is not None and server.display is not None:
        os.environ.pop("DISPLAY", None)


def pytest_unconfigure(config):
    """Give pytest-xvfb its ``DISPLAY`` back before it stops the server (it restores it)."""
    server = getattr(config.pluginmanager.get_plugin("xvfb"), "xvfb_instance", None)
    if server is not None and server.display is not None:
        os.environ["DISPLAY"] = f":{server.display}"


@pytest.fixture(scope="session")
def xvfb_display(request):
    """The X display of the Qt viewer tests: pytest-xvfb's Xvfb, else an existing ``DISPLAY``.

    ``QT_QPA_PLATFORM=offscreen`` cannot create an OpenGL context, so these tests need an X
    server. Without one they are skipped, except under ``CI=true`` where no Xvfb is a failure.
    Request it before ``qtbot``/``qapp`` so the QApplication opens on that display.
    """
    server = (
        request.getfixturevalue("xvfb") if request.config.pluginmanager.has_plugin("xvfb") else None
    )
    saved = {k: os.environ.get(k) for k in ("DISPLAY", "QT_QPA_PLATFORM")}
    if server is not None:
        os.environ["DISPLAY"] = f":{server.display}"
    elif os.environ.get("CI", "").lower() == "true":
        pytest.fail("no Xvfb (pytest-xvfb off or Xvfb missing); CI=true requires the Qt tests")
    elif not os.environ.get("DISPLAY"):
        pytest.skip("no X display: install Xvfb (Debian package xvfb) and pytest-xvfb")
    os.environ["QT_QPA_PLATFORM"] = "xcb"
    yield os.environ["DISPLAY"]
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


@pytest.fixture
def artifacts_dir() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def assert_backends_agree(gpu, problem, rig, *, grad_rel: float, terms_rel: float = 1e-4):
    """The GPU pass and numpy on one problem and rig: data terms, intensities (1e-4) and
    every gradient field (relative to its largest entry) agree; the gradient at softness
    0.05 and abs_eps 1e-3, the solver's first stage."""
    from crayon_vtk.solve.backends.numpy_backend import NumpyBackend

    ref = NumpyBackend()
    ref.set_problem(problem)
    gpu.set_problem(problem)
    # a group's sum relative to the total: float32 rounds the terms, and a group the rig
    # leaves nearly untouched (V_other at 6e-5 of a 0.03 total) keeps only their error
    want_terms = ref.data_terms(rig)
    np.testing.assert_allclose(
        gpu.data_terms(rig), want_terms, rtol=terms_rel, atol=terms_rel * want_terms.sum()
    )
    assert np.abs(gpu.intensities(rig, 0.05) - ref.intensities(rig, 0.05)).max() < 1e-4
    want, want_grad = ref.data_terms_and_grad(rig, 0.05, 1e-3)
    got, got_grad = gpu.data_terms_and_grad(rig, 0.05, 1e-3)
    np.testing.assert_allclose(got, want, rtol=terms_rel, atol=terms_rel * want.sum())
    for field in ("position", "direction", "intensity", "cone"):
        a, b = getattr(want_grad, field), getattr(got_grad, field)
        assert np.abs(a - b).max() <= grad_rel * max(np.abs(a).max(), 1e-12), field
    return want
