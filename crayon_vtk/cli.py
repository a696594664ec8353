"""Command line: ``crayon-vtk demo``, ``crayon-vtk view MESH`` and ``crayon-vtk serve MESH``."""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="crayon-vtk", description="Sketch-guided inverse lighting for PyVista/VTK."
    )
    sub = parser.add_subparsers(dest="command", required=True)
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
    view = sub.add_parser("view", help="open the Qt viewer (needs the 'qt' extra and a display)")
    view.add_argument("mesh", nargs="?", help="mesh file (default: the embedded frog skeleton)")
    _add_serve(sub)
    args = parser.parse_args(argv)
    from .errors import CrayonError

    try:
        if args.command == "serve":
            return _run_serve(args)
        if args.command == "demo":
            from .demo import run_demo

            run_demo(mesh=args.mesh, out_dir=args.out, method=args.method, show=args.show)
            return 0
        from .viewer import run_viewer

        return run_viewer(args.mesh)
    except CrayonError as exc:
        print(f"crayon-vtk: {exc}", file=sys.stderr)
        return 2


def _add_serve(sub) -> None:
    serve = sub.add_parser(
        "serve", help="paint in the browser: a page on this machine (needs the 'web' extra)"
    )
    serve.add_argument("mesh", help="mesh file")
    serve.add_argument("--host", default="127.0.0.1", help="interface (default: 127.0.0.1)")
    serve.add_argument("--port", type=int, default=0, help="port (default: a free one)")


def _run_serve(args) -> int:
    from .web import main as serve_main

    return serve_main(args.mesh, host=args.host, port=args.port)


if __name__ == "__main__":
    raise SystemExit(main())
