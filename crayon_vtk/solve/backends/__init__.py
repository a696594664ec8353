"""Objective backends: the numpy reference and the VTK OpenGL shader pass (paper 5.1).

:func:`make_backend` picks one by name; ``"auto"`` measures both on this machine, once per
problem-size class, and takes the faster (:func:`auto_choice`).
"""

from __future__ import annotations

import json
import logging
import math
import os
import platform
import statistics
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...errors import BackendUnavailableError, CrayonError, InvalidArgumentError, warn
from ...files.safe_io import atomic_write, read_regular
from .base import ObjectiveBackend, Problem
from .numpy_backend import NumpyBackend

if TYPE_CHECKING:
    from ...model.shading import LightArrays

log = logging.getLogger(__name__)

BACKEND_NAMES = ("numpy", "gpu", "auto")
#: Lights of the rig "auto" times: one gradient pass, like most stages of a solve.
AUTO_LIGHTS = 3
#: Bumped when what "auto" times changes, so older measurements are not reused.
AUTO_CACHE_VERSION = 2
#: Timed value-and-gradient evaluations per backend (interleaved; medians compared): at
#: least AUTO_REPEATS, more for small problems until AUTO_BUDGET_S seconds are spent.
AUTO_REPEATS = 5
AUTO_BUDGET_S = 0.5
#: "auto" takes the GPU only where numpy's value+gradient is this many times slower: a solve
#: also pays the GL context, shader compilation and uploads, and near the crossover a
#: shared machine's noise would flip the choice (benchmarks/results/backends.md: at a
#: 3.7k-vertex sample GPU solves took 1.3x numpy's time at an equal evaluation cost).
AUTO_MARGIN = 1.5
_AUTO_MAX_REPEATS = 41
#: A cache file larger than this is not ours (an entry is about 100 bytes a size class).
MAX_CACHE_BYTES = 1 << 20

__all__ = [
    "BACKEND_NAMES",
    "NumpyBackend",
    "ObjectiveBackend",
    "Problem",
    "auto_choice",
    "available_backends",
    "make_backend",
    "size_class",
]

#: size class -> measurement dict (see :func:`auto_choice`), for this process.
_AUTO_CACHE: dict[int, dict] = {}
#: Whether this process has warned about an unusable cache file (it warns once).
_CACHE_WARNED = False


def _gpu(render_window=None) -> ObjectiveBackend:
    from .gpu import GpuBackend  # imports VTK's rendering modules only when asked for

    return GpuBackend(render_window=render_window)


def size_class(n: int) -> int:
    """The power of two ``>= n`` (at least 256): problems "auto" measures as one size.

    Examples
    --------
    >>> [size_class(n) for n in (1, 256, 257, 40000)]
    [256, 256, 512, 65536]
    """
    size = 256
    while size < n:
        size *= 2
    return size


def cache_file() -> Path:
    """Where "auto" keeps its measurements between processes.

    ``$CRAYON_VTK_CACHE_DIR/auto_backend.json``, else ``$XDG_CACHE_HOME`` or ``~/.cache``
    under ``crayon_vtk/``. Delete it to measure again (e.g. after a driver change).
    """
    base = os.environ.get("CRAYON_VTK_CACHE_DIR")
    if base is None:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        base = str(Path(xdg) / "crayon_vtk")
    return Path(base) / "auto_backend.json"


def _machine() -> str:
    """This machine's key in the cache file (with the measurement's version)."""
    return f"{platform.node()}|{platform.machine()}|{os.cpu_count()} cpus|v{AUTO_CACHE_VERSION}"


def timed_size(size: int) -> int:
    """The problem size "auto" times for size class ``size``: the class's smallest.

    The GPU pass costs about the same at every size of a class while numpy's cost grows
    with the vertices, so the smallest size is where the GPU is least ahead; a GPU choice
    made there holds for the whole class. (Timed at the class's top, a 2,394-vertex pelvis
    solve took the GPU, 0.59 s against numpy's 0.41 s.)

    Examples
    --------
    >>> [timed_size(s) for s in (256, 512, 4096)]
    [256, 257, 2049]
    """
    return size if size <= 256 else size // 2 + 1


def _is_seconds(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_record(record) -> bool:
    """Whether ``record`` is a measurement as :func:`measure` returns it."""
    return (
        isinstance(record, dict)
        and record.get("choice") in ("numpy", "gpu")
        and isinstance(record.get("n"), int)
        and all(_is_seconds(record.get(k)) and record[k] >= 0 for k in ("numpy_s", "gpu_s"))
    )


def _check_cache(entries) -> None:
    """Raise ``ValueError`` unless ``entries`` is ``{machine: {size class: record}}``."""
    if not isinstance(entries, dict):
        raise ValueError(f"top level is a {type(entries).__name__}, not an object")
    for machine, classes in entries.items():
        if not isinstance(classes, dict):
            raise ValueError(f"{machine!r} holds a {type(classes).__name__}, not an object")
        for size, record in classes.items():
            if not size.isdigit() or not _is_record(record):
                raise ValueError(f"{machine!r} size class {size!r} is not a measurement")


def _warn_cache_once(path: Path, why: str) -> None:
    global _CACHE_WARNED
    if not _CACHE_WARNED:
        _CACHE_WARNED = True
        warn(
            f"backend auto: ignoring the cache {path} ({why}); it is rewritten on the next "
            "measurement",
            RuntimeWarning,
        )


def _read_cache() -> dict:
    """The measurements of :func:`cache_file`; ``{}`` (with one warning a process) for a
    missing, unreadable, malformed or wrong-typed file, which the next measurement rewrites."""
    path = cache_file()
    if not os.path.exists(path):  # the first measurement on this machine
        return {}
    try:
        entries = json.loads(read_regular(path, MAX_CACHE_BYTES, CrayonError))
        _check_cache(entries)
    except (CrayonError, ValueError, RecursionError) as exc:
        _warn_cache_once(path, str(exc))
        return {}
    return entries


def _write_cache(entries: dict) -> None:
    path = cache_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, json.dumps(entries, indent=1, sort_keys=True).encode("utf-8"))
    except OSError as exc:  # a read-only home only costs a new measurement next process
        log.info("backend auto: could not store the measurement in %s (%s)", path, exc)


def _timing_problem(n: int) -> tuple[Problem, LightArrays]:
    """``n`` vertices on a sphere with cones and no specular (the default material: numpy's
    specular term would make it 1.5x dearer, and a scene without one would then take the GPU
    where numpy is faster), and a rig of AUTO_LIGHTS spots."""
    from ...model.material import Material
    from ...model.shading import Effects, LightArrays

    rng = np.random.default_rng(0)
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0**0.5) * k
    normals = np.c_[np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z]
    groups = (rng.uniform(size=n) >= 0.2).astype(int)
    problem = Problem(
        0.5 * normals,
        normals,
        rng.uniform(size=n),
        np.full(n, 1.0 / n),
        groups,
        Material(ambient=0.1, diffuse=0.9),
        np.array([1.2, 1.0, 0.9]),
        Effects(specular=False, cone=True, attenuation=False),
    )
    m = AUTO_LIGHTS
    pos = rng.normal(size=(m, 3))
    pos /= np.linalg.norm(pos, axis=1, keepdims=True)
    lights = LightArrays(
        pos,
        -pos,
        np.full(m, 0.5),
        np.radians(np.full(m, 30.0)),
        np.ones(m),
        np.tile([1.0, 0.0, 0.0], (m, 1)),
        np.ones(m, bool),
    )
    return problem, lights


def measure(n: int, gpu: ObjectiveBackend, repeats: int = AUTO_REPEATS) -> dict:
    """Median seconds of one value-and-gradient evaluation at ``n`` vertices on each backend
    (``auto_choice`` passes :func:`timed_size` of the class).

    The two backends are timed alternately, so a load change on a shared machine affects
    both; ``repeats`` at least, more while under :data:`AUTO_BUDGET_S` seconds. ``gpu``
    keeps the timing problem set afterwards (the solver sets its own).

    Returns
    -------
    dict with ``n``, ``numpy_s``, ``gpu_s`` (float seconds) and ``choice``: ``"gpu"`` where
    ``numpy_s > AUTO_MARGIN * gpu_s``, else ``"numpy"``.
    """
    problem, lights = _timing_problem(n)
    ref = NumpyBackend()
    ref.set_problem(problem)
    gpu.set_problem(problem)
    gpu.data_terms_and_grad(lights, 0.05, 1e-3)  # compile the passes outside the timing
    times: dict[str, list[float]] = {"numpy": [], "gpu": []}
    start = time.perf_counter()
    while len(times["gpu"]) < repeats or (
        time.perf_counter() - start < AUTO_BUDGET_S and len(times["gpu"]) < _AUTO_MAX_REPEATS
    ):
        for name, backend in (("numpy", ref), ("gpu", gpu)):
            t = time.perf_counter()
            backend.data_terms_and_grad(lights, 0.05, 1e-3)
            times[name].append(time.perf_counter() - t)
    numpy_s, gpu_s = (statistics.median(times[k]) for k in ("numpy", "gpu"))
    gpu.evaluations = 0
    return {
        "n": n,
        "numpy_s": numpy_s,
        "gpu_s": gpu_s,
        "choice": "gpu" if numpy_s > AUTO_MARGIN * gpu_s else "numpy",
    }


def auto_choice(n_vertices: int, render_window=None) -> tuple[str, dict, ObjectiveBackend | None]:
    """What ``make_backend("auto", n_vertices)`` picks, and why.

    Both backends are timed (:func:`measure`) once per :func:`size_class` on this machine;
    the result is kept for the process and in :func:`cache_file` for later processes.

    Returns
    -------
    choice : {"numpy", "gpu"}
    record : dict
        The measurement (``numpy_s``, ``gpu_s``, ``choice``, ``source``: ``"measured"``,
        ``"cache"`` or ``"unavailable"`` with ``reason``).
    gpu : GpuBackend or None
        The GPU backend made on the way (the caller closes or keeps it).
    """
    size = size_class(n_vertices)
    record = _AUTO_CACHE.get(size)
    if record is None:
        record = _read_cache().get(_machine(), {}).get(str(size))
        if record is not None:
            record = dict(record, source="cache")
    gpu = None
    if record is None or record["choice"] == "gpu":
        try:
            gpu = _gpu(render_window)
        except BackendUnavailableError as exc:
            record = {"source": "unavailable", "reason": str(exc), "choice": "numpy"}
            _AUTO_CACHE[size] = record  # no context now: none later in this process either
            return "numpy", record, None
    if record is None:
        assert gpu is not None  # made above, or the function returned
        record = dict(measure(timed_size(size), gpu), source="measured")
        entries = _read_cache()
        entries.setdefault(_machine(), {})[str(size)] = {
            k: v for k, v in record.items() if k != "source"
        }
        _write_cache(entries)
    _AUTO_CACHE[size] = dict(record, source="cache")
    return record["choice"], record, gpu


def make_backend(name: str, n_vertices: int, render_window=None) -> ObjectiveBackend:
    """An objective backend for a problem of ``n_vertices`` sample vertices.

    Parameters
    ----------
    name : {"numpy", "gpu", "auto"}
        ``"numpy"``: :class:`NumpyBackend`. ``"gpu"``:
        :class:`~crayon_vtk.solve.backends.gpu.GpuBackend`
        or :class:`BackendUnavailableError`. ``"auto"``: the GPU where its value and
        gradient were timed here, at this problem size, :data:`AUTO_MARGIN` times faster
        than numpy's (:func:`auto_choice`); else, or without a GL context, numpy. The reason is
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
    >>> from crayon_vtk.solve.backends import make_backend
    >>> make_backend("numpy", 100).name
    'numpy'
    """
    if name not in BACKEND_NAMES:
        raise InvalidArgumentError(f"backend must be one of {BACKEND_NAMES}, got {name!r}")
    if name == "numpy":
        return NumpyBackend()
    if name == "gpu":
        return _gpu(render_window)
    choice, record, gpu = auto_choice(n_vertices, render_window)
    if record["source"] == "unavailable":
        log.info("backend auto -> numpy: GPU backend unavailable (%s)", record["reason"])
        return NumpyBackend()
    log.info(
        "backend auto -> %s: %d sample vertices (size class %d), value+gradient %s: "
        "numpy %.3g ms, gpu %.3g ms",
        choice,
        n_vertices,
        size_class(n_vertices),
        record["source"],
        1e3 * record["numpy_s"],
        1e3 * record["gpu_s"],
    )
    if choice == "gpu":
        assert gpu is not None  # auto_choice makes one before it can choose it
        return gpu
    if gpu is not None:
        gpu.close()
    return NumpyBackend()


def available_backends() -> list[str]:
    """Names of the backends that can run here (``"gpu"`` only if a GL context can be created)."""
    names = ["numpy"]
    try:
        _gpu().close()
        names.append("gpu")
    except BackendUnavailableError as exc:
        log.info("GPU backend unavailable: %s", exc)
    return names
