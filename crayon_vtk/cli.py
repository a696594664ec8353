"""Command line: ``crayon-vtk demo``, ``crayon-vtk view MESH``, ``crayon-vtk serve MESH`` and
``crayon-vtk match MESH PICTURE --camera CAMERA.json``.

A user error is one line on stderr, ``crayon-vtk: ...``, and an exit status by its kind:

====  =========================================================================================
code  meaning
====  =========================================================================================
0     done
1     internal error: a bug in crayon-vtk; the traceback is printed, please report it
2     usage error: an unknown command or option, a missing or malformed argument (argparse)
3     bad input: a mesh, picture, lights file, camera file or option value that is refused
4     environment: no display, no OpenGL, the port in use, ``--out`` not writable, an extra
      (``web``, ``qt``) not installed
130   interrupted (Ctrl-C)
====  =========================================================================================

Without a display, VTK is told to make its headless (EGL, else OSMesa) window directly
(:func:`~crayon_vtk.model.vtk_output.prefer_headless_window`), and input is read with VTK's
messages held back (:func:`~crayon_vtk.model.vtk_output.quiet_vtk`). ``-v`` logs the
``crayon_vtk`` logger's INFO records on stderr, ``-vv`` its DEBUG records (VTK's held messages
among them).
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import logging
import os
import socket
import sys
import tempfile
import traceback
from collections.abc import Iterator
from pathlib import Path

from .errors import (
    BackendUnavailableError,
    CrayonError,
    EnvironmentUnavailableError,
    InvalidArgumentError,
)

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_ENVIRONMENT = 4
EXIT_INTERRUPTED = 130

#: The exit status table of ``crayon-vtk --help``.
EXIT_CODES = f"""exit status:
  {EXIT_OK:<4} done
  {EXIT_INTERNAL:<4} internal error (a bug: the traceback is printed; please report it)
  {EXIT_USAGE:<4} usage error (unknown command or option, malformed argument)
  {EXIT_INPUT:<4} bad input (mesh, picture, lights file, camera file, option value)
  {EXIT_ENVIRONMENT:<4} environment (no display, no OpenGL, port in use, --out not writable,
       extra not installed)
  {EXIT_INTERRUPTED:<4} interrupted (Ctrl-C)"""

ISSUES_URL = "https://github.com/crayon-vtk/crayon-vtk/issues"
#: crayon_vtk.__version__: the package is loaded before any module of it (no part imported).
__version__ = sys.modules[__package__].__version__
#: The package logger that ``-v`` / ``-vv`` configure.
LOGGER = "crayon_vtk"


# -- the parser --------------------------------------------------------------------------------
def port_number(text: str) -> int:
    """argparse type for ``--port``: an integer in 0..65535 (0: any free port).

    Parameters
    ----------
    text : str

    Returns
    -------
    int
    """
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port {port} is outside 0..65535")
    return port


def _add_verbose(parser: argparse.ArgumentParser, default) -> None:
    parser.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=default,
        help="log crayon-vtk's progress on stderr (-vv: debug details, VTK's messages too)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``crayon-vtk`` parser: its subcommands, ``--version``, ``-v`` and the exit codes.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="crayon-vtk",
        description="Sketch-guided inverse lighting for PyVista/VTK.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"crayon-vtk {__version__}")
    _add_verbose(parser, 0)
    sub = parser.add_subparsers(dest="command", required=True)
    _add_demo(sub)
    _add_view(sub)
    _add_serve(sub)
    add_match_parser(sub)
    for command in sub.choices.values():
        _add_verbose(command, argparse.SUPPRESS)  # -v after the command too
    return parser


def _add_demo(sub) -> None:
    demo = sub.add_parser(
        "demo",
        help="scripted strokes on the embedded mesh, solved headless; writes images and lights",
    )
    demo.add_argument("--mesh", help="a mesh file instead of the embedded frog skeleton")
    demo.add_argument("--out", default="crayon-demo", help="output folder (default: crayon-demo)")
    demo.add_argument("--method", choices=("fast", "paper"), default="fast")
    demo.add_argument(
        "--show", action="store_true", help="open a window with the result afterwards"
    )


def _add_view(sub) -> None:
    view = sub.add_parser("view", help="open the Qt viewer (needs the 'qt' extra and a display)")
    view.add_argument(
        "mesh",
        nargs="*",
        help="mesh file(s) or a .vtm MultiBlock; several open as one scene "
        "(default: the embedded frog skeleton)",
    )


def _add_serve(sub) -> None:
    serve = sub.add_parser(
        "serve", help="paint in the browser: a page on this machine (needs the 'web' extra)"
    )
    serve.add_argument("mesh", help="mesh file")
    serve.add_argument(
        "--host",
        default="127.0.0.1",
        help="interface (default: 127.0.0.1); any other is reachable from the network, "
        "guarded only by the secret in the printed URL (a warning says so)",
    )
    serve.add_argument("--port", type=port_number, default=0, help="port (default: 0, a free one)")


def add_match_parser(sub) -> None:
    match = sub.add_parser(
        "match",
        help="derive lights from a picture of the mesh; writes the lights file and "
        "a before / after / picture image",
        description="Match the lighting of PICTURE (taken of MESH through the camera in "
        "CAMERA.json) and write OUT/lights.json and OUT/match.png. The camera file holds "
        '{"camera_position": [[x, y, z], [fx, fy, fz], [ux, uy, uz]], "window_size": [w, h]} '
        "(pyvista's plotter.camera_position and window_size), optionally view_angle (degrees, "
        "default 30) and parallel_scale (parallel projection); window_size defaults to the "
        "picture's size.",
    )
    match.add_argument("mesh", help="the mesh file the picture shows")
    match.add_argument("picture", help="the reference picture (PNG, JPEG, TIFF, BMP)")
    match.add_argument("--camera", required=True, help="camera JSON file (see above)")
    match.add_argument("--out", default="crayon-match", help="output folder (crayon-match)")
    match.add_argument("--rounds", type=int, default=None, help="most rounds (default 6)")
    match.add_argument(
        "--lights", help="starting lights file (default: the default lighting)", default=None
    )


# -- running a command -------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    """Run ``crayon-vtk`` with ``argv`` (default: ``sys.argv[1:]``); return its exit status.

    Parameters
    ----------
    argv : list of str, optional

    Returns
    -------
    int
        See the table in this module's docstring (``crayon-vtk --help`` prints it too).
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a usage error (2), already printed
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    with verbose_logging(args.verbose):
        try:
            return COMMANDS[args.command](args)
        except KeyboardInterrupt:
            print("crayon-vtk: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        except Exception as exc:
            return report_failure(exc)


def exit_code_for(exc: BaseException) -> int:
    """The exit status for a command that raised ``exc``.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    int
        130 for Ctrl-C, 4 for a missing or refused environment (display, OpenGL, port,
        output folder, extra), 3 for other refused input, 1 for anything else (a bug).
    """
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    if isinstance(exc, (EnvironmentUnavailableError, BackendUnavailableError)):
        return EXIT_ENVIRONMENT
    if isinstance(exc, CrayonError):
        return EXIT_INPUT
    return EXIT_INTERNAL


def one_line(text: object) -> str:
    """``text`` with its line breaks and runs of spaces folded: one line for the terminal.

    Parameters
    ----------
    text : object

    Returns
    -------
    str
    """
    return " ".join(str(text).split())


def report_failure(exc: Exception) -> int:
    """Print ``exc`` for the user and return its exit status: one line for a refusal, the
    traceback and where to report it for a bug.

    Parameters
    ----------
    exc : Exception

    Returns
    -------
    int
    """
    code = exit_code_for(exc)
    if code != EXIT_INTERNAL:
        print(f"crayon-vtk: {one_line(exc)}", file=sys.stderr)
        return code
    traceback.print_exception(exc)
    print(
        f"crayon-vtk: internal error ({type(exc).__name__}); this is a bug in crayon-vtk "
        f"{__version__}: please report it at {ISSUES_URL} with the traceback above"
        f"{_report_hint()}",
        file=sys.stderr,
    )
    return code


def _report_hint() -> str:
    """How to get the environment report for a bug report, where this version has one."""
    import importlib.util

    if importlib.util.find_spec("crayon_vtk.report") is None:
        return ""
    return ' and the output of: python -c "import crayon_vtk.report as r; print(r.Report())"'


@contextlib.contextmanager
def verbose_logging(verbosity: int) -> Iterator[logging.Logger]:
    """The ``crayon_vtk`` logger at INFO (``verbosity`` 1) or DEBUG (2+) with a handler on
    stderr for the duration of a command; unchanged for 0.

    Parameters
    ----------
    verbosity : int
        The number of ``-v`` given.

    Yields
    ------
    logging.Logger
    """
    logger = logging.getLogger(LOGGER)
    if verbosity <= 0:
        yield logger
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("crayon-vtk: %(levelname)s %(name)s: %(message)s"))
    level = logger.level
    logger.setLevel(logging.INFO if verbosity == 1 else logging.DEBUG)
    logger.addHandler(handler)
    try:
        yield logger
    finally:  # main() may run again in this process (tests, scripts)
        logger.removeHandler(handler)
        logger.setLevel(level)


# -- what the environment must give --------------------------------------------------------------
def headless_vtk() -> None:
    """Without a display, have VTK make its headless window directly (no X try, no warning)."""
    from .model.vtk_output import prefer_headless_window

    prefer_headless_window()


def check_meshes(paths) -> None:
    """Read the mesh files once with VTK's messages held back, so a bad one is one line.

    A cheap first read (no preparation): the command reads them again, quietly known good.

    Parameters
    ----------
    paths : sequence of str or pathlib.Path
        Empty: nothing to check (the embedded mesh).

    Raises
    ------
    InvalidMeshError
        The first file that is not a readable mesh with points.
    """
    from .model.scene import read_parts
    from .model.vtk_output import quiet_vtk

    if paths:
        with quiet_vtk():
            read_parts(list(paths))


def writable_folder(path, option: str = "--out") -> Path:
    """Make the output folder ``path`` and check that a file can be written in it.

    Checked before the work, so a long solve does not end in a failed write.

    Parameters
    ----------
    path : str or pathlib.Path
    option : str
        The option that named it, for the message.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    EnvironmentUnavailableError
        The folder cannot be made or written to.
    """
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".crayon-vtk-write-check-")
        os.close(handle)
        os.unlink(probe)
    except OSError as exc:
        raise _unwritable(folder, option, exc) from None
    return folder


def _unwritable(folder: Path, option: str, exc: OSError) -> EnvironmentUnavailableError:
    why = exc.strerror or type(exc).__name__
    where = f" ({exc.filename})" if exc.filename and Path(exc.filename) != folder else ""
    return EnvironmentUnavailableError(f"cannot write to {option} {folder}: {why}{where}")


def _is_under(filename, folder: Path) -> bool:
    if not filename:
        return False
    try:
        return Path(filename).resolve().is_relative_to(folder.resolve())
    except (OSError, TypeError, ValueError):
        return False


@contextlib.contextmanager
def writing_to(folder: Path, option: str = "--out") -> Iterator[Path]:
    """A failed write under ``folder`` (disk full, removed meanwhile) as one line, exit 4.

    Other OSErrors pass through: they are not the output folder's.

    Parameters
    ----------
    folder : pathlib.Path
    option : str

    Yields
    ------
    pathlib.Path
    """
    try:
        yield folder
    except OSError as exc:
        if not _is_under(exc.filename, folder):
            raise
        raise _unwritable(folder, option, exc) from None


def check_port(host: str, port: int) -> None:
    """Refuse a port that the server could not listen on, before the mesh is loaded.

    Parameters
    ----------
    host : str
    port : int
        0 (any free port) is always accepted.

    Raises
    ------
    InvalidArgumentError
        ``host`` is not a host name or address.
    EnvironmentUnavailableError
        ``port`` is in use or needs privileges, or ``host`` is not this machine's.
    """
    if port == 0:
        return
    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
    except (socket.gaierror, UnicodeError) as exc:
        raise InvalidArgumentError(f"--host {host}: not a known host ({exc})") from None
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server does
        try:
            probe.bind(address)
        except OSError as exc:
            raise port_error(host, port, exc) from None


def port_error(host: str, port: int, exc: OSError) -> EnvironmentUnavailableError:
    """The one line for a server that cannot listen on ``host:port``.

    Parameters
    ----------
    host : str
    port : int
    exc : OSError
        What ``bind`` raised.

    Returns
    -------
    EnvironmentUnavailableError
    """
    if exc.errno == errno.EADDRINUSE:
        why = "is in use; choose another with --port or 0 for any free port"
    elif exc.errno == errno.EACCES:
        why = "needs privileges; choose one above 1023 with --port or 0 for any free port"
    elif exc.errno == errno.EADDRNOTAVAIL:
        return EnvironmentUnavailableError(f"--host {host} is not an address of this machine")
    else:
        why = f"cannot be listened on ({exc.strerror or exc})"
    return EnvironmentUnavailableError(f"port {port} on {host} {why}")


def require_extra(extra: str, modules: tuple[str, ...], command: str) -> None:
    """Refuse ``command`` when a module of the optional ``extra`` cannot be imported.

    Parameters
    ----------
    extra : str
        The extra's name in ``pip install 'crayon-vtk[extra]'``.
    modules : tuple of str
        What the command imports from it.
    command : str

    Raises
    ------
    EnvironmentUnavailableError
    """
    import importlib

    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError as exc:
            if isinstance(exc, ModuleNotFoundError) and exc.name:
                why = f"{exc.name.partition('.')[0]} is not installed"
            else:  # installed but unusable (qtpy without a Qt binding, a broken build)
                why = one_line(exc)
            raise EnvironmentUnavailableError(
                f"{command} needs the {extra} extra: pip install 'crayon-vtk[{extra}]' ({why})"
            ) from None


def require_display(command: str) -> None:
    """Refuse a command that opens a window when there is no display to open it on.

    Parameters
    ----------
    command : str

    Raises
    ------
    EnvironmentUnavailableError
    """
    from .model.vtk_output import has_display

    platform = os.environ.get("QT_QPA_PLATFORM", "").split(":")[0]
    if platform not in ("", "xcb", "wayland"):  # offscreen, vnc, ...: Qt needs no display
        return
    if not has_display():
        raise EnvironmentUnavailableError(
            f"{command} needs a display (DISPLAY is not set); run it on a desktop or under xvfb-run"
        )


# -- the commands ------------------------------------------------------------------------------
def run_demo_command(args) -> int:
    """``crayon-vtk demo``: the scripted demo into ``args.out``."""
    if args.show:
        require_display("demo --show")
    headless_vtk()
    if args.mesh is not None:
        check_meshes([args.mesh])
    out = writable_folder(args.out)
    from .demo import run_demo

    with writing_to(out):
        run_demo(mesh=args.mesh, out_dir=out, method=args.method, show=args.show)
    return EXIT_OK


def run_view(args) -> int:
    """``crayon-vtk view``: the Qt viewer on ``args.mesh`` until its window closes."""
    require_extra("qt", ("qtpy.QtWidgets", "pyvistaqt"), "view")
    require_display("view")
    check_meshes(args.mesh)
    from .ui.viewer import run_viewer

    meshes = args.mesh
    status = run_viewer(meshes[0] if len(meshes) == 1 else (meshes or None))
    # run_viewer's own refusals (already printed): 2 a mesh it cannot prepare, 1 no Qt/display
    return {2: EXIT_INPUT, 1: EXIT_ENVIRONMENT}.get(status, status)


def run_serve(args) -> int:
    """``crayon-vtk serve``: the page for ``args.mesh`` until Ctrl-C."""
    require_extra("web", ("trame.app", "trame_rca", "trame_vuetify"), "serve")
    check_port(args.host, args.port)
    headless_vtk()
    check_meshes([args.mesh])
    from .ui.web import main as serve_main

    try:
        return serve_main(args.mesh, host=args.host, port=args.port)
    except OSError as exc:  # taken between the check and the server's bind
        if exc.errno in (errno.EADDRINUSE, errno.EACCES, errno.EADDRNOTAVAIL):
            raise port_error(args.host, args.port, exc) from None
        raise


def run_match(args) -> int:
    """``crayon-vtk match``: match, then write lights.json and match.png into ``args.out``."""
    headless_vtk()
    from .model.vtk_output import quiet_vtk
    from .session.designer import LightDesigner
    from .session.match import read_camera_file, read_picture, render_view, side_by_side

    with quiet_vtk():  # the input: VTK's reader messages held, ours is the one line
        camera, size = read_camera_file(args.camera)
        picture = read_picture(args.picture)
        size = size or (picture.shape[1], picture.shape[0])
        d = LightDesigner(args.mesh)
        if args.lights:
            d.load(args.lights)  # its kept scene lights too
    out = writable_folder(args.out)  # before the solve, not after it
    start = d.lights
    res = d.match_image(picture, camera=camera, window_size=size, rounds=args.rounds)
    # on the picture's own background, so the three panels compare at a glance
    before = render_view(d, camera, size, lights=start, background=res.tone.background)
    after = render_view(d, camera, size, background=res.tone.background)
    with writing_to(out):
        d.save(out / "lights.json")
        side_by_side(
            [before, after, (picture * 255).round().astype("uint8")],
            ["start", f"matched: {len(d.lights)} lights", "picture"],
            out / "match.png",
        )
    print(
        f"error to the picture {res.history[0]:.4f} -> {res.history[-1]:.4f} in "
        f"{len(res.history) - 1} rounds, {len(d.lights)} lights, tone gain {res.tone.gain:.3f} "
        f"gamma {res.tone.gamma:.3f}, {res.seconds:.1f} s; wrote {out / 'lights.json'} and "
        f"{out / 'match.png'}"
    )
    return EXIT_OK


#: Subcommand -> what runs it.
COMMANDS = {"demo": run_demo_command, "view": run_view, "serve": run_serve, "match": run_match}


if __name__ == "__main__":
    raise SystemExit(main())
