"""Command line: ``crayon-vtk demo``, ``crayon-vtk view MESH``, ``crayon-vtk serve MESH`` and
``crayon-vtk match MESH PICTURE --camera CAMERA.json``."""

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
    view.add_argument(
        "mesh",
        nargs="*",
        help="mesh file(s) or a .vtm MultiBlock; several open as one scene "
        "(default: the embedded frog skeleton)",
    )
    _add_serve(sub)
    add_match_parser(sub)
    args = parser.parse_args(argv)
    from .errors import CrayonError

    try:
        if args.command == "serve":
            return _run_serve(args)
        if args.command == "match":
            return run_match(args)
        if args.command == "demo":
            from .demo import run_demo

            run_demo(mesh=args.mesh, out_dir=args.out, method=args.method, show=args.show)
            return 0
        from .ui.viewer import run_viewer

        meshes = args.mesh
        return run_viewer(meshes[0] if len(meshes) == 1 else (meshes or None))
    except CrayonError as exc:
        print(f"crayon-vtk: {exc}", file=sys.stderr)
        return 2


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
    serve.add_argument("--port", type=int, default=0, help="port (default: a free one)")


def _run_serve(args) -> int:
    from .ui.web import main as serve_main

    return serve_main(args.mesh, host=args.host, port=args.port)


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


def run_match(args) -> int:
    """``crayon-vtk match``: match, then write lights.json and match.png into ``args.out``."""
    from pathlib import Path

    from .session.designer import LightDesigner
    from .session.match import read_camera_file, read_picture, render_view, side_by_side

    camera, size = read_camera_file(args.camera)
    picture = read_picture(args.picture)
    size = size or (picture.shape[1], picture.shape[0])
    d = LightDesigner(args.mesh)
    if args.lights:
        d.load(args.lights)  # its kept scene lights too
    start = d.lights
    res = d.match_image(picture, camera=camera, window_size=size, rounds=args.rounds)
    # on the picture's own background, so the three panels compare at a glance
    before = render_view(d, camera, size, lights=start, background=res.tone.background)
    after = render_view(d, camera, size, background=res.tone.background)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
