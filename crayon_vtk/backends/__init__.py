"""Objective backends: the numpy reference and the VTK OpenGL shader pass (paper 5.1).

:func:`make_backend` picks one by name; ``"auto"`` takes the GPU pass where a GL context
can be created and the problem is large enough for it to pay off.
"""

from __future__ import annotations

import logging

from ..errors import BackendUnavailableError, InvalidArgumentError
from .base import ObjectiveBackend, Problem
from .numpy_backend import NumpyBackend

log = logging.getLogger("crayon_vtk")

#: Sample size from which "auto" prefers the GPU pass, set from
#: ``python -m benchmarks.bench_backends`` (benchmarks/results/backends.md) on Mesa
#: llvmpipe, 2 cores. One GPU evaluation beats numpy's from about 1k vertices, but a solve
#: needs ~5x more of them (finite differences, where numpy has analytic gradients), and
#: numpy's solves were faster at every measured sample size (up to ~100k). So "auto" keeps
#: numpy except for huge problems, where numpy's (n, m, 3) float64 temporaries cost GBs.
#: Re-measure on hardware GPUs; assign this module attribute to change the choice.
GPU_CROSSOVER_VERTICES = 1_000_000

BACKEND_NAMES = ("numpy", "gpu", "auto")

__all__ = [
    "BACKEND_NAMES",
    "GPU_CROSSOVER_VERTICES",
    "NumpyBackend",
    "ObjectiveBackend",
    "Problem",
    "available_backends",
    "make_backend",
]


def _gpu(render_window=None) -> ObjectiveBackend:
    from .gpu import GpuBackend  # imports VTK's rendering modules only when asked for

    return GpuBackend(render_window=render_window)


def make_backend(name: str, n_vertices: int, render_window=None) -> ObjectiveBackend:
    """An objective backend for a problem of ``n_vertices`` sample vertices.

    Parameters
    ----------
    name : {"numpy", "gpu", "auto"}
        ``"numpy"``: :class:`NumpyBackend`. ``"gpu"``: :class:`~crayon_vtk.backends.gpu.GpuBackend`
        or :class:`BackendUnavailableError`. ``"auto"``: the GPU backend where a context can
        be created and ``n_vertices >= GPU_CROSSOVER_VERTICES``, else numpy; the reason is
        logged on the ``crayon_vtk`` logger.
    n_vertices : int
        Size of the problem the backend will hold.
    render_window : vtkOpenGLRenderWindow or pyvista.Plotter, optional
        Context for the GPU backend (default: its own offscreen window).

    Returns
    -------
    ObjectiveBackend

    Examples
    --------
    >>> from crayon_vtk.backends import make_backend
    >>> make_backend("auto", 100).name
    'numpy'
    """
    if name not in BACKEND_NAMES:
        raise InvalidArgumentError(f"backend must be one of {BACKEND_NAMES}, got {name!r}")
    if name == "numpy":
        return NumpyBackend()
    if name == "gpu":
        return _gpu(render_window)
    if n_vertices < GPU_CROSSOVER_VERTICES:  # read at call time: assignable
        log.info(
            "backend auto -> numpy: %d sample vertices < GPU crossover %d",
            n_vertices,
            GPU_CROSSOVER_VERTICES,
        )
        return NumpyBackend()
    try:
        backend = _gpu(render_window)
    except BackendUnavailableError as exc:
        log.info("backend auto -> numpy: GPU backend unavailable (%s)", exc)
        return NumpyBackend()
    log.info(
        "backend auto -> gpu: %d sample vertices >= GPU crossover %d",
        n_vertices,
        GPU_CROSSOVER_VERTICES,
    )
    return backend


def available_backends() -> list[str]:
    """Names of the backends that can run here (``"gpu"`` only if a GL context can be created)."""
    names = ["numpy"]
    try:
        _gpu().close()
        names.append("gpu")
    except BackendUnavailableError as exc:
        log.info("GPU backend unavailable: %s", exc)
    return names
