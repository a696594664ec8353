"""The ``crayon-vtk`` command's manners: ``--version``, one exit status per kind of failure,
one line per user error, nothing from VTK on a headless run, ``-v``.

Exit codes and stderr are read from the real command (``python -m crayon_vtk``) in a
subprocess without ``DISPLAY``, as a user's headless shell runs it.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv
from PIL import Image

import crayon_vtk
from crayon_vtk import cli

ROOT = Path(__file__).resolve().parents[1]


def headless_env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)  # what a user's shell has
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return {**env, **extra}


def run(*args: str, cwd=None, code: str | None = None) -> subprocess.CompletedProcess:
    """``python -m crayon_vtk ARGS`` (or ``python -c CODE ARGS``), headless."""
    command = ["-c", code] if code else ["-m", "crayon_vtk"]
    return subprocess.run(
        [sys.executable, *command, *args],
        capture_output=True,
        text=True,
        env=headless_env(),
        cwd=cwd,
        timeout=240,
    )


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict:
    """A small mesh, a picture and a camera file of it, and a text file renamed as meshes."""
    folder = tmp_path_factory.mktemp("cli")
    mesh = folder / "ball.ply"
    pv.Sphere(theta_resolution=16, phi_resolution=16).save(mesh)
    picture = folder / "picture.png"
    Image.fromarray(np.full((48, 64, 3), 128, np.uint8)).save(picture)
    camera = folder / "camera.json"
    camera.write_text(
        json.dumps({"camera_position": [[0, 0, 4], [0, 0, 0], [0, 1, 0]], "window_size": [64, 48]})
    )
    text = {}
    for suffix in (".stl", ".vtp", ".ply"):
        text[suffix] = folder / f"notes{suffix}"
        text[suffix].write_text("these are my notes, not a mesh\n" * 20)
    a_file = folder / "a-file"
    a_file.write_text("")
    return dict(mesh=mesh, picture=picture, camera=camera, text=text, a_file=a_file)


# -- --version, --help, usage ------------------------------------------------------------------
def test_version_prints_the_package_version():
    proc = run("--version")
    assert (proc.returncode, proc.stdout, proc.stderr) == (
        0,
        f"crayon-vtk {crayon_vtk.__version__}\n",
        "",
    )


def test_help_lists_every_exit_status(capsys):
    assert cli.main(["--help"]) == 0
    text = capsys.readouterr().out
    table = text[text.index("exit status:") :].splitlines()[1:]
    codes = [int(line.split()[0]) for line in table if line.split()[0].isdigit()]
    assert codes == [0, 1, 2, 3, 4, 130]


def test_usage_errors_return_2(capsys):
    assert cli.main(["demo", "--bogus"]) == 2
    assert cli.main(["serve", "x.ply", "--port", "70000"]) == 2
    assert "port 70000 is outside 0..65535" in capsys.readouterr().err


# -- one line and a documented code per user error ---------------------------------------------
def test_taken_port_is_one_line_and_exit_4(inputs):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = run("serve", str(inputs["mesh"]), "--port", str(port))
    assert proc.returncode == 4, proc.stderr
    assert proc.stderr == (
        f"crayon-vtk: port {port} on 127.0.0.1 is in use; choose another with --port or 0 for "
        "any free port\n"
    )


def test_unwritable_out_is_one_line_and_exit_4(inputs):
    out = inputs["a_file"] / "out"  # under a file: no one (root included) can make it
    line = f"crayon-vtk: cannot write to --out {out}: Not a directory\n"
    demo = run("demo", "--out", str(out))
    assert (demo.returncode, demo.stderr) == (4, line)
    match = run(
        "match", str(inputs["mesh"]), str(inputs["picture"]),
        "--camera", str(inputs["camera"]), "--out", str(out),
    )  # fmt: skip
    assert (match.returncode, match.stderr) == (4, line)


def test_missing_input_file_is_one_line_and_exit_3(inputs, tmp_path):
    proc = run("demo", "--mesh", str(tmp_path / "gone.ply"), "--out", str(tmp_path / "o"))
    assert (proc.returncode, proc.stderr) == (
        3,
        f"crayon-vtk: {tmp_path / 'gone.ply'}: no such mesh file\n",
    )


@pytest.mark.parametrize("suffix", [".stl", ".vtp"])
def test_text_file_renamed_as_mesh_is_our_line_only(inputs, suffix, tmp_path):
    """VTK's reader errors, pyvista's observer and its warning stay off the terminal."""
    path = inputs["text"][suffix]
    proc = run(
        "match", str(path), str(inputs["picture"]),
        "--camera", str(inputs["camera"]), "--out", str(tmp_path / "o"),
    )  # fmt: skip
    assert proc.returncode == 3
    assert len(proc.stderr.splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith(f"crayon-vtk: {path}: not a mesh")
    assert not (tmp_path / "o").exists()  # refused before anything was written


SIMULATE_MISSING = (
    "import sys; sys.modules[sys.argv[1]] = None; from crayon_vtk.cli import main; "
    "raise SystemExit(main(sys.argv[2:]))"
)


def test_missing_web_extra_is_one_line_and_exit_4(inputs):
    proc = run("trame", "serve", str(inputs["mesh"]), code=SIMULATE_MISSING)
    assert (proc.returncode, proc.stderr) == (
        4,
        "crayon-vtk: serve needs the web extra: pip install 'crayon-vtk[web]' (trame is not "
        "installed)\n",
    )


def test_missing_qt_extra_and_no_display_are_exit_4(inputs):
    qt = run("qtpy", "view", str(inputs["mesh"]), code=SIMULATE_MISSING)
    assert (qt.returncode, qt.stderr) == (
        4,
        "crayon-vtk: view needs the qt extra: pip install 'crayon-vtk[qt]' (qtpy is not "
        "installed)\n",
    )
    pytest.importorskip("pyvistaqt")
    display = run("view", str(inputs["mesh"]))
    assert display.returncode == 4
    assert display.stderr.startswith("crayon-vtk: view needs a display (DISPLAY is not set)")


# -- bugs and Ctrl-C -----------------------------------------------------------------------------
def test_a_bug_keeps_its_traceback_and_asks_for_a_report(monkeypatch, capsys):
    def broken(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setitem(cli.COMMANDS, "demo", broken)
    assert cli.main(["demo"]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "ZeroDivisionError: a bug" in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("crayon-vtk: internal error (ZeroDivisionError); this is a bug")
    assert cli.ISSUES_URL in last


def test_ctrl_c_is_130_and_a_refusal_3_or_4(monkeypatch, capsys):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.COMMANDS, "demo", interrupted)
    assert cli.main(["demo"]) == 130
    assert capsys.readouterr().err == "crayon-vtk: interrupted\n"
    assert cli.exit_code_for(crayon_vtk.InvalidPictureError("x")) == 3
    assert cli.exit_code_for(crayon_vtk.BackendUnavailableError("no GL")) == 4
    assert cli.exit_code_for(crayon_vtk.errors.EnvironmentUnavailableError("x")) == 4


# -- VTK's noise on headless runs, -v ------------------------------------------------------------
WINDOW_CLASS = (
    "import sys, pyvista as pv\n"
    "if sys.argv[1] == 'prefer':\n"
    "    from crayon_vtk.model.vtk_output import prefer_headless_window\n"
    "    prefer_headless_window()\n"
    "p = pv.Plotter(off_screen=True, window_size=(32, 32)); p.screenshot()\n"
    "print(p.ren_win.GetClassName())\n"
)


@pytest.mark.gl
def test_headless_window_is_the_one_vtk_falls_back_to_without_its_x_warning():
    """Naming the window VTK would fall back to renders with the same class (the same
    pixels) and skips VTK's try of X, whose failure is the 'bad X server connection' line."""
    plain, preferred = run("plain", code=WINDOW_CLASS), run("prefer", code=WINDOW_CLASS)
    assert plain.returncode == preferred.returncode == 0, plain.stderr + preferred.stderr
    assert preferred.stdout == plain.stdout
    assert preferred.stderr == ""


@pytest.mark.gl
def test_headless_demo_prints_nothing_from_vtk(tmp_path):
    proc = run("demo", "--out", str(tmp_path / "demo"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert (tmp_path / "demo" / "demo_before_strokes_after.png").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo"]


def test_verbose_shows_vtk_messages_at_debug_only(inputs, tmp_path):
    args = ("demo", "--mesh", str(inputs["text"][".stl"]), "--out", str(tmp_path / "o"))
    quiet, debug = run(*args), run("-vv", *args)
    assert quiet.returncode == debug.returncode == 3
    assert len(quiet.stderr.splitlines()) == 1
    held = [line for line in debug.stderr.splitlines() if line.startswith("crayon-vtk: DEBUG")]
    assert any("crayon_vtk.vtk: STLReader error" in line for line in held), debug.stderr
    assert debug.stderr.splitlines()[-1] == quiet.stderr.strip()


def test_verbose_handler_is_removed_after_the_command(capsys):
    logger = __import__("logging").getLogger("crayon_vtk")
    handlers, level = list(logger.handlers), logger.level
    assert cli.main(["-vv", "demo", "--bogus"]) == 2
    with cli.verbose_logging(2):
        assert logger.level == 10 and len(logger.handlers) == len(handlers) + 1
    assert (logger.handlers, logger.level) == (handlers, level)


def test_has_display_reads_display_and_wayland():
    from crayon_vtk.model.vtk_output import has_display

    assert not has_display({}, "linux")
    assert has_display({"DISPLAY": ":0"}, "linux")
    assert has_display({"WAYLAND_DISPLAY": "wayland-0"}, "linux")
    assert has_display({}, "win32") and has_display({}, "darwin")
