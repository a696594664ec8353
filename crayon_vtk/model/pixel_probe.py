"""Read back what VTK drew at each vertex: grey level, visibility and edge masks.

Used to check the lighting model against real renders (tests, benchmarks, the viewer's
own tests): project vertices with the renderer's camera, read colour and depth buffers,
and keep only vertices whose pixel surely shows that vertex's surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import world_to_display


@dataclass
class VertexPixels:
    """Per-vertex read-back of one render.

    Attributes
    ----------
    value : (n,) float
        Grey level in [0, 1] at the vertex's projection, interpolated bilinearly between the
        centres of the 2x2 pixels around it (NaN where off-screen). Nearest-pixel reads are
        off by the intensity change over up to 0.7 px, which on fine, curved meshes is many
        grey levels; the bilinear read removes that first-order error.
    rgb : (n, 3) float
        The same read per colour channel (the grey level is their mean).
    visible : (n,) bool
        The pixel's depth matches the vertex (nothing in front of it).
    interior : (n,) bool
        Visible, front-facing, and the 3x3 pixel neighbourhood holds no background or depth
        jump (so silhouettes and occlusion edges are excluded).
    pixel : (n, 2) int
        Pixel column and row (VTK y-up).
    """

    value: np.ndarray
    rgb: np.ndarray
    visible: np.ndarray
    interior: np.ndarray
    pixel: np.ndarray


def read_vertex_pixels(
    plotter, points, normals=None, eye=None, faces=None, *, depth_tolerance: float = 2e-4
) -> VertexPixels:
    """Render ``plotter`` and read its pixels at the projections of ``points`` (n, 3).

    ``normals`` and ``eye`` (optional) drop back-facing vertices, which VTK shades with the
    flipped normal when seen through a hole; with ``faces`` (k, 3) too, a vertex with any
    back-facing incident triangle (a fold: a silhouette inside the image) is not interior.
    """
    plotter.render()
    w, h = plotter.window_size
    image = np.asarray(plotter.screenshot(return_img=True), dtype=float)[
        ::-1
    ]  # row 0 = bottom (VTK y-up)
    colour = image[..., :3] / 255.0
    zbuf = _depth_buffer(plotter, w, h)
    disp = world_to_display(points, plotter.renderer, (w, h))
    px = np.floor(disp[:, :2]).astype(int)
    on = (px[:, 0] >= 1) & (px[:, 0] < w - 1) & (px[:, 1] >= 1) & (px[:, 1] < h - 1)
    rgb = np.full((len(points), 3), np.nan)
    visible = np.zeros(len(points), bool)
    interior = np.zeros(len(points), bool)
    ix, iy = px[on, 0], px[on, 1]
    # Bilinear read between pixel centres (i + 0.5); the 3x3 interior test below covers the 2x2.
    fx, fy = disp[on, 0] - 0.5, disp[on, 1] - 0.5
    x0, y0 = np.floor(fx).astype(int), np.floor(fy).astype(int)
    tx, ty = fx - x0, fy - y0
    tx, ty = tx[:, None], ty[:, None]
    rgb[on] = (
        colour[y0, x0] * (1 - tx) * (1 - ty)
        + colour[y0, x0 + 1] * tx * (1 - ty)
        + colour[y0 + 1, x0] * (1 - tx) * ty
        + colour[y0 + 1, x0 + 1] * tx * ty
    )
    value = rgb.mean(axis=1)
    z = zbuf[iy, ix]
    visible[on] = np.abs(z - disp[on, 2]) < depth_tolerance
    background = zbuf >= 1.0
    ok = visible[on].copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            zn = zbuf[iy + dy, ix + dx]
            ok &= ~background[iy + dy, ix + dx]
            ok &= np.abs(zn - z) < depth_tolerance
    interior[on] = ok
    if normals is not None and eye is not None:
        facing = np.einsum("ij,ij->i", normals, np.asarray(eye)[None, :] - points) > 0
        visible &= facing
        interior &= facing
        if faces is not None:
            a, b, c = (points[faces[:, i]] for i in range(3))
            front = np.einsum("ij,ij->i", np.cross(b - a, c - a), np.asarray(eye)[None, :] - a) > 0
            folded = np.zeros(len(points), bool)
            folded[faces[~front].reshape(-1)] = True
            interior &= ~folded
    return VertexPixels(value, rgb, visible, interior, px)


def _depth_buffer(plotter, w, h) -> np.ndarray:
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkFloatArray

    arr = vtkFloatArray()
    plotter.ren_win.GetZbufferData(0, 0, w - 1, h - 1, arr)
    return vtk_to_numpy(arr).reshape(h, w)
