"""A virtual X display for the Qt viewer tests.

``QT_QPA_PLATFORM=offscreen`` cannot create an OpenGL context, so the viewer tests run on a
real X server: Xvfb when no ``DISPLAY`` is set. Without Xvfb the tests are skipped, except
under ``CI=true`` where that is a failure.

Registered from ``tests/conftest.py`` (``pytest_plugins``); request the ``xvfb_display``
fixture (before ``qtbot``/``qapp``, so the QApplication is created on that display).
"""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import sys

import pytest

SCREEN = "1280x1024x24"
START_TIMEOUT_S = 20.0


def _unavailable(reason: str):
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(
            f"{reason}; CI=true requires the Qt viewer tests to run (install Debian package xvfb)"
        )
    pytest.skip(reason)


def _die_with_parent(command: list[str]) -> list[str]:
    """``command`` run so that the kernel stops it when this process exits (Linux PDEATHSIG)."""
    setpriv = shutil.which("setpriv")  # util-linux
    return [setpriv, "--pdeathsig", "TERM", *command] if setpriv else command


def _start_xvfb(exe: str) -> tuple[subprocess.Popen, str]:
    """Start Xvfb on a free display chosen by the server itself (``-displayfd``)."""
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(
        _die_with_parent(
            [
                exe,
                "-displayfd",
                str(write_fd),
                "-screen",
                "0",
                SCREEN,
                "-nolisten",
                "tcp",
                "-noreset",
            ]
        ),
        pass_fds=(write_fd,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    os.close(write_fd)
    number = b""
    while not number.endswith(b"\n"):
        ready, _, _ = select.select([read_fd], [], [], START_TIMEOUT_S)
        chunk = os.read(read_fd, 16) if ready else b""
        if not chunk:  # timed out, or Xvfb exited before it was ready
            os.close(read_fd)
            proc.kill()
            err = proc.communicate()[1].decode(errors="replace").strip().splitlines()
            raise RuntimeError("Xvfb did not start: " + (err[-1] if err else "no output"))
        number += chunk
    os.close(read_fd)
    return proc, f":{int(number.strip())}"


def _qt_connected() -> bool:
    qtwidgets = sys.modules.get("PyQt6.QtWidgets") or sys.modules.get("PyQt5.QtWidgets")
    return qtwidgets is not None and qtwidgets.QApplication.instance() is not None


@pytest.fixture(scope="session")
def xvfb_display():
    """The X display the Qt tests use: ``$DISPLAY``, or an Xvfb started for the session.

    Sets ``DISPLAY`` and ``QT_QPA_PLATFORM=xcb`` for the session and restores them at its end.
    The server is stopped then too, unless a QApplication is still connected to it (pytest-qt
    keeps its ``qapp`` until the process exits): Qt reports "The X11 connection broke" when
    its server dies under it, so then the server is stopped by the kernel when the test
    process exits (``PR_SET_PDEATHSIG``), after Qt has closed its connection.
    """
    saved = {k: os.environ.get(k) for k in ("DISPLAY", "QT_QPA_PLATFORM")}
    proc = None
    if not os.environ.get("DISPLAY"):
        exe = shutil.which("Xvfb")
        if exe is None:
            _unavailable(
                "Xvfb not found and DISPLAY is not set: the Qt viewer tests need an X display"
            )
        try:
            proc, display = _start_xvfb(exe)
        except (OSError, RuntimeError) as exc:
            _unavailable(str(exc))
        os.environ["DISPLAY"] = display
    os.environ["QT_QPA_PLATFORM"] = "xcb"
    try:
        yield os.environ["DISPLAY"]
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        if proc is not None and not _qt_connected():
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
