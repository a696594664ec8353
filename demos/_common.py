"""Shared helpers of the demos (not an example itself: sphinx-gallery skips ``_*.py``).

Everything here goes through crayon-vtk's public API (``LightDesigner``, ``add_to``,
``stroke``, ``render.set_scene_lights``, ``camera.world_to_display``) and plain pyvista.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pyvista as pv
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkFloatArray

import crayon_vtk as cv
from crayon_vtk.model.camera import world_to_display
from crayon_vtk.model.render import set_scene_lights

#: picture width and height in pixels; CRAYON_DEMO_SIZE makes the CI smoke test cheaper
DEFAULT_SIZE = int(os.environ.get("CRAYON_DEMO_SIZE", "480"))
BACKGROUND = (0.21, 0.23, 0.26)
ORANGE = np.array([255, 140, 0], dtype=np.uint8)
BLUE = np.array([40, 90, 255], dtype=np.uint8)


#: where a demo writes unless ``--out`` says otherwise: a folder of the working directory,
#: as for ``crayon-vtk demo``; .gitignore lists it, so a demo run from the checkout leaves
#: ``git status`` clean (the demos wrote into the working directory itself before)
DEFAULT_OUT = "crayon-demo"


def default_out() -> str:
    """The default ``--out``: :data:`DEFAULT_OUT`, or ``"."`` while sphinx-gallery builds the
    docs (it runs each demo in demos/, where ``docs/gallery_scrapers.PNGScraper`` collects
    the pictures and .gitignore ignores the rest)."""
    return "." if getattr(pv, "BUILDING_GALLERY", False) else DEFAULT_OUT


def add_out_argument(ap: argparse.ArgumentParser) -> None:
    """Add ``--out DIR`` (default :func:`default_out`) to a demo's argument parser ``ap``."""
    ap.add_argument(
        "--out",
        type=Path,
        default=Path(default_out()),
        help=f"output folder, made if missing (default: ./{DEFAULT_OUT})",
    )


def output_folder(path: Path) -> Path:
    """``path``, made with its parents if missing (the folder a demo writes into)."""
    path.mkdir(parents=True, exist_ok=True)
    return path


def parse_args(doc: str, argv=None) -> argparse.Namespace:
    """``--mesh`` (default: the embedded frog skeleton), ``--size``, ``--azimuth``,
    ``--elevation`` (the view: pyvista's isometric one turned) and ``--out`` (made)."""
    # sphinx-gallery runs the scripts with an empty __doc__
    ap = argparse.ArgumentParser(description=(doc or "").strip().split("\n")[0])
    ap.add_argument("--mesh", help="a mesh file (default: the embedded frog skeleton)")
    ap.add_argument("--size", type=int, default=DEFAULT_SIZE, help="picture size in pixels")
    ap.add_argument("--azimuth", type=float, default=0.0, help="turn the view (degrees)")
    ap.add_argument("--elevation", type=float, default=0.0, help="tilt the view (degrees)")
    add_out_argument(ap)
    args = ap.parse_args(argv)
    output_folder(args.out)
    return args


def load_mesh(path=None) -> pv.PolyData:
    """The mesh at ``path``, or crayon-vtk's embedded frog skeleton (no download)."""
    from crayon_vtk.data import frog_skeleton

    return pv.read(path) if path else frog_skeleton()


def camera_for(designer, size: int, *, azimuth: float = 0.0, elevation: float = 0.0):
    """A ``pv.Camera`` on pyvista's isometric view, turned by ``azimuth``/``elevation`` degrees."""
    p = pv.Plotter(off_screen=True, window_size=(size, size))
    designer.add_to(p)
    p.camera_position = "iso"
    p.camera.azimuth = azimuth
    p.camera.elevation = elevation
    p.reset_camera()
    p.camera.zoom(1.3)
    camera = pv.Camera()
    camera.DeepCopy(p.camera)
    p.close()
    return camera


def _plotter(designer, camera, size, lights=None) -> pv.Plotter:
    p = pv.Plotter(off_screen=True, window_size=(size, size))
    p.set_background(BACKGROUND)
    designer.add_to(p)
    if lights is not None:
        set_scene_lights(p, lights)
    p.camera.DeepCopy(camera)
    p.renderer.camera_set = True
    p.renderer.ResetCameraClippingRange()
    return p


def render(designer, camera, size, *, lights=None, painted=(), label=None) -> np.ndarray:
    """(size, size, 3) uint8 picture of ``designer``'s mesh under ``lights`` (default its own).

    ``painted`` is a sequence of ``(pen, vertex_ids)``: those vertices are tinted orange
    (bright pen) or blue (dark pen), the way the viewer shows strokes.
    """
    p = _plotter(designer, camera, size, lights)
    if painted:
        # a second actor with the painted vertices' triangles, slightly in front
        mesh = designer.mesh
        colors = np.zeros((mesh.n_points, 4), dtype=np.uint8)
        for pen, ids in painted:
            colors[ids, :3] = ORANGE if pen == "bright" else BLUE
            colors[ids, 3] = 255
        tint = mesh.copy()
        tint.point_data["tint"] = colors
        keep = tint.extract_points(np.flatnonzero(colors[:, 3]), adjacent_cells=False)
        actor = p.add_mesh(keep, scalars="tint", rgba=True, lighting=False, show_scalar_bar=False)
        actor.mapper.SetResolveCoincidentTopologyToPolygonOffset()
        actor.mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(-2.0, -2.0)
    if label:
        p.add_text(label, font_size=9, color="white", position="upper_left")
    img = np.asarray(p.screenshot(return_img=True))[:, :, :3].copy()
    p.close()
    return img


def visible_intensity(designer, camera, size):
    """Vertex ids seen through ``camera`` (front-facing, not occluded, away from the picture's
    border) and the model intensity of every vertex, ``(ids, intensities)``."""
    p = _plotter(designer, camera, size)
    p.ren_win.SetMultiSamples(0)  # a multisampled framebuffer has no depth to read back
    p.screenshot(return_img=True)  # renders and resolves the framebuffer the depth is read from
    z = vtkFloatArray()
    p.ren_win.GetZbufferData(0, 0, size - 1, size - 1, z)
    depth = vtk_to_numpy(z).reshape(size, size)
    disp = world_to_display(designer.mesh.points, p.renderer, (size, size))
    p.close()
    pm = designer.prepared
    eye = np.asarray(camera.position)
    facing = np.einsum("ij,ij->i", pm.normals, eye - pm.points) > 0.2 * np.linalg.norm(
        eye - pm.points, axis=1
    )
    margin = 0.12 * size
    inside = np.all((disp[:, :2] > margin) & (disp[:, :2] < size - margin), axis=1)
    px = np.clip(disp[:, :2].astype(int), 0, size - 1)
    unoccluded = disp[:, 2] <= depth[px[:, 1], px[:, 0]] + 2e-4
    ids = np.flatnonzero(facing & inside & unoccluded)
    return ids, designer.intensities(camera=camera)


def screen_regions(designer, camera, size, *, seen=None, intensities=None):
    """The picture cut into stroke-sized squares (an eighth of its side): for each square
    holding enough visible vertices, ``(vertex, mean, offset)``: ``vertex`` is the visible
    vertex nearest the square's centre, ``mean`` the model intensity averaged over the square
    and ``offset`` the square's distance from the picture's centre, in picture sides.
    Sorted from dimmest to brightest: a stroke over ``vertex`` covers a region that is dim (or
    lit) as a whole, not one dark crease beside a lit face."""
    if seen is None:
        seen, intensities = visible_intensity(designer, camera, size)
    xy = world_to_display(designer.mesh.points[seen], _renderer(camera), (size, size))[:, :2]
    cell = size / 8
    key = np.floor(xy / cell).astype(int)
    squares, counts = np.unique(key, axis=0, return_counts=True)
    # squares the surface covers only in part would aim a stroke at the background
    enough = max(25, 0.5 * np.median(counts))
    out = []
    for k in squares[counts >= enough]:
        inside = np.all(key == k, axis=1)
        centre = (k + 0.5) * cell
        members = seen[inside]
        vertex = members[np.argmin(np.linalg.norm(xy[inside] - centre, axis=1))]
        offset = np.linalg.norm(centre - size / 2) / size
        out.append((int(vertex), float(intensities[members].mean()), float(offset)))
    return sorted(out, key=lambda r: r[1])


def pick_far_apart(designer, candidates, chosen, k=1):
    """``k`` vertices of ``candidates`` each furthest from the ``chosen`` ones (greedy)."""
    pts = designer.mesh.points
    picked = list(chosen)
    out = []
    for _ in range(k):
        d = np.min(np.linalg.norm(pts[candidates][:, None] - pts[picked][None], axis=2), axis=1)
        out.append(int(candidates[np.argmax(d)]))
        picked.append(out[-1])
    return out


def stroke_over(designer, vertex, camera, size, pen, *, radius_px=None) -> np.ndarray:
    """Paint a short wavy screen-space stroke over ``vertex`` with ``pen``; the painted ids."""
    radius_px = radius_px or max(6, size // 32)
    x, y = world_to_display(designer.mesh.points[[vertex]], _renderer(camera), (size, size))[0, :2]
    t = np.linspace(-1.0, 1.0, 16)
    half = size / 16
    xy = np.c_[x + half * t, y + 0.2 * half * np.sin(3 * np.pi * t)]
    return designer.stroke(
        xy, camera=camera, window_size=(size, size), pen=pen, radius_px=radius_px
    )


def _renderer(camera):
    from vtkmodules.vtkRenderingCore import vtkRenderer

    r = vtkRenderer()
    r.SetActiveCamera(camera)
    return r


def save_sheet(images, path) -> Path:
    """Write ``images`` left to right as one PNG (a 4-pixel white gap between them)."""
    from PIL import Image

    gap = np.full((images[0].shape[0], 4, 3), 255, dtype=np.uint8)
    row = [images[0]]
    for img in images[1:]:
        row += [gap, img]
    Image.fromarray(np.hstack(row)).save(path)
    return Path(path)


def report(designer, painted, *, seen, camera, lights=None) -> str:
    """Mean model intensity over each painted region and the share of the ``seen`` vertices
    over-exposed (intensity above 1: pure white), e.g. ``bright 0.21, dark 0.83, white 1%``."""
    c = designer.intensities(lights=lights, camera=camera)
    regions = ", ".join(f"{pen} {c[ids].mean():.2f}" for pen, ids in painted)
    return f"{regions}, white {np.mean(c[seen] > 1.0):.1%}"


__all__ = [
    "cv",
    "DEFAULT_OUT",
    "add_out_argument",
    "output_folder",
    "parse_args",
    "load_mesh",
    "camera_for",
    "render",
    "visible_intensity",
    "pick_far_apart",
    "stroke_over",
    "save_sheet",
    "report",
]
