"""GPU objective backend: the data terms as a VTK OpenGL fragment pass (paper section 5.1).

Each sample vertex is one texel of a square power-of-two float texture. One fragment pass
(``crayon_vtk/glsl/shade_fs.glsl``) evaluates :func:`crayon_vtk.model.shading.shade` per texel and
writes ``w |seen(c, t) - t|`` (as :func:`~crayon_vtk.solve.backends.numpy_backend.seen`: c clamped
at 1 against a saturated target t = 1) into R for hit vertices and G for the V_other sample;
a 2x2 sum pass (``crayon_vtk/glsl/reduce_fs.glsl``) then halves the texture ``log2(side)``
times, and only the final 1x1 texel is read back. Padding texels write 0. The gradient
(``crayon_vtk/glsl/grad_fs.glsl``) is reduced the same way over seven float targets.

Everything goes through VTK's own OpenGL layer (``vtkTextureObject``,
``vtkOpenGLFramebufferObject``, the window's shader cache), so the backend runs in its own
offscreen ``vtkRenderWindow`` (EGL or OSMesa) or inside a plotter's window. Each evaluation
pushes VTK's GL state and framebuffer bindings and pops them afterwards, so what that window
shows is unchanged. The GL context belongs to the thread that created it: evaluate from that
thread.

:class:`GpuBackend` owns the window and its context; the work is in its parts: host-side inputs
(:mod:`.gpu_uploads`), GL textures and targets (:mod:`.gpu_resources`), the shader programs
(:mod:`.gpu_programs`) and the passes on one problem (:mod:`.gpu_passes`).
"""

from __future__ import annotations

import threading

import numpy as np
from vtkmodules.vtkCommonCore import reference
from vtkmodules.vtkRenderingCore import vtkRenderWindow
from vtkmodules.vtkRenderingOpenGL2 import vtkTextureObject

from ...errors import BackendUnavailableError, InvalidArgumentError
from ...model.shading import LightArrays, LightGradient
from .base import ObjectiveBackend, Problem
from .gpu_passes import GRAD_BLOCK, GRAD_READBACK_SIDE, GpuPasses
from .gpu_programs import GRAD_LIGHTS, GRAD_TARGETS, MAX_LIGHTS, SHADOW_TEXTURES
from .gpu_resources import DATA_TEXTURES, texture_side, used_rows
from .gpu_uploads import MAX_LIGHT_COORDINATE, check_lights

__all__ = [
    "DATA_TEXTURES",
    "GRAD_BLOCK",
    "GRAD_LIGHTS",
    "GRAD_READBACK_SIDE",
    "GRAD_TARGETS",
    "MAX_LIGHTS",
    "MAX_LIGHT_COORDINATE",
    "MIN_GL_VERSION",
    "SHADOW_TEXTURES",
    "GpuBackend",
    "check_lights",
    "gl_version",
    "texture_side",
    "used_rows",
]

#: Oldest OpenGL with GLSL 1.50, texelFetch, float render targets and 8 draw buffers.
MIN_GL_VERSION = (3, 2)


def gl_version(window) -> tuple[int, int]:
    """(major, minor) OpenGL version of an initialised ``vtkOpenGLRenderWindow``; (0, 0) if none."""
    major, minor = reference(0), reference(0)
    window.GetOpenGLVersion(major, minor)
    return int(major), int(minor)


def _require_context(window) -> None:
    """Raise :class:`BackendUnavailableError` unless ``window`` holds a usable GL context."""
    if not window.IsA("vtkOpenGLRenderWindow"):
        raise BackendUnavailableError(f"{window.GetClassName()} is not an OpenGL render window")
    if not window.GetInitialized():
        window.Initialize()
    version = gl_version(window)
    if not window.GetInitialized() or version == (0, 0):
        raise BackendUnavailableError(
            f"no OpenGL context could be created ({window.GetClassName()})"
        )
    if version < MIN_GL_VERSION:
        need = ".".join(map(str, MIN_GL_VERSION))
        raise BackendUnavailableError(
            f"OpenGL {version[0]}.{version[1]} context ({window.GetClassName()}); the GPU backend "
            f"needs >= {need}"
        )


def _offscreen_window():
    window = vtkRenderWindow()  # the factory picks EGL, else OSMesa, else X
    window.SetOffScreenRendering(1)
    window.SetSize(1, 1)  # the passes draw into their own framebuffers
    return window


class GpuBackend(ObjectiveBackend):
    """Data terms on the GPU through VTK's OpenGL layer (paper section 5.1).

    Parameters
    ----------
    render_window : vtkOpenGLRenderWindow or pyvista.Plotter, optional
        Evaluate inside this window's GL context (e.g. ``plotter.ren_win``) without changing
        what it shows. Default: an own 1x1 offscreen window. Whoever holds the backend
        closes it before the window is finalised (the plotter component does, through
        ``LightDesigner.close()`` in its ``__plotter_close__``); a window finalised first
        frees the backend's GL objects with its context and the backend then refuses to
        evaluate.

    Raises
    ------
    BackendUnavailableError
        No OpenGL >= 3.2 context can be created, or float framebuffers do not work.

    Notes
    -----
    Float32 throughout: intensities agree with :class:`NumpyBackend` to about 1e-6, except at
    vertices whose cone test (``softness = 0``) or lit/unlit test with specular lies within
    float32 rounding of the cut, where either side may be taken. Rigs of more than
    :data:`MAX_LIGHTS` lights take several shading passes.

    With ``Problem.shadows`` (VTK's shadow maps), each evaluation asks it for the (n, m)
    factors first (a bake renders in the maps' own window, so before this context is made
    current) and the passes multiply them into each light's term, as
    :func:`crayon_vtk.model.shading.shade` does.

    :meth:`data_terms_and_grad` (analytic gradients, as numpy's) takes one shading pass for
    c, then one gradient pass per :data:`GRAD_LIGHTS` lights writing the value and the 8
    derivatives per light into :data:`GRAD_TARGETS` float render targets, each reduced by
    the same 2x2 sum pyramid and read back as one texel.

    Examples
    --------
    >>> from crayon_vtk.solve.backends.gpu import GpuBackend
    >>> GpuBackend.name, GpuBackend.has_gradient
    ('gpu', True)
    """

    name = "gpu"
    has_gradient = True
    #: float32: a 2e-6 move of a light changes f by 9e-9 and the pass follows numpy's change
    #: to 1.6e-9 (tests/test_gpu_backend.py), but its gradient never reaches numpy's
    #: projected-gradient stop, so a stage stops once 3 iterations gain less than 3e-8
    #: (solver.StallStop). What that costs: test_gpu_solve's pelvis takes 206 evaluations
    #: against numpy's 149 (its last line search fails on rounding); the harness's median
    #: GPU/numpy evaluation ratio is 0.99.
    f_resolution = 1e-8

    def __init__(self, render_window=None):
        super().__init__()
        plotter = render_window if hasattr(render_window, "ren_win") else None
        if plotter is not None:
            render_window = plotter.ren_win
            if render_window is None:
                raise BackendUnavailableError("the plotter is closed")
        self.owns_window = render_window is None
        self.window = _offscreen_window() if self.owns_window else render_window
        self.thread = threading.get_ident()
        self._passes = GpuPasses(self.window)  # the passes and the problem's GL objects
        self._closed = False
        try:
            _require_context(self.window)
        except BackendUnavailableError:
            self._drop_window()
            raise
        self.window.PushContext()
        try:
            self.max_side = int(vtkTextureObject.GetMaximumTextureSize(self.window))
        finally:
            self.window.PopContext()

    # -- problem -------------------------------------------------------------------------
    def set_problem(self, problem: Problem) -> None:
        """Upload the problem's vertex data; GL objects are re-created only if its size changes.

        Raises
        ------
        InvalidArgumentError
            The problem has a specular term but no eye position.
        BackendUnavailableError
            The problem needs a texture larger than the driver's maximum.
        """
        if problem.effects.specular and problem.eye is None:
            raise InvalidArgumentError("the specular term needs an eye position")
        side = texture_side(problem.n)
        if side > self.max_side:
            raise BackendUnavailableError(
                f"{problem.n} vertices need a {side}x{side} texture; this GL allows "
                f"{self.max_side}x{self.max_side}"
            )
        with self._context():
            self._passes.upload(problem, side)
        super().set_problem(problem)

    # -- evaluation ------------------------------------------------------------------------
    def data_terms(self, lights: LightArrays, softness: float = 0.0) -> np.ndarray:
        """(2,) float: ``sum w |seen(c, t) - t|`` over group 0 (hit) and group 1 (other)."""
        check_lights(lights)
        self.evaluations += 1
        if self._require_problem().n == 0:
            return np.zeros(2)
        self._passes.take_shadows(lights)  # before our context is current: a bake renders
        with self._context():
            out = self._passes.data_terms(lights, softness)
        return out.astype(float)

    def intensities(self, lights: LightArrays, softness: float = 0.0) -> np.ndarray:
        """(n,) float unclamped intensities of the problem's vertices (float32 precision)."""
        check_lights(lights)
        if self._require_problem().n == 0:
            return np.zeros(0)
        self._passes.take_shadows(lights)  # before our context is current: a bake renders
        with self._context():
            out = self._passes.intensities(lights, softness)
        return out.astype(float)

    def data_terms_and_grad(self, lights: LightArrays, softness: float, abs_eps: float):
        """Smoothed data terms and their gradient, as :class:`NumpyBackend`'s (float32).

        Returns
        -------
        sums : (2,) float
            ``sum w (sqrt(r^2 + eps^2) - eps)`` over hit and other vertices.
        grad : LightGradient
            Of ``sums.sum()``: position, direction (m, 3), intensity, cone (m,).
        """
        check_lights(lights)
        self.evaluations += 1
        m = lights.m
        grad = LightGradient(np.zeros((m, 3)), np.zeros((m, 3)), np.zeros(m), np.zeros(m))
        if self._require_problem().n == 0:
            return np.zeros(2), grad
        self._passes.take_shadows(lights)  # before our context is current: a bake renders
        with self._context():
            sums = self._passes.gradient(lights, softness, abs_eps, grad)
        return sums, grad

    def _require_problem(self) -> Problem:
        if self._closed:
            raise BackendUnavailableError("the GPU backend is closed")
        if self.problem is None:
            raise InvalidArgumentError("set_problem() must be called before evaluating")
        return self.problem

    # -- GL context handling -----------------------------------------------------------------
    def _context(self):
        return _BoundContext(self)

    @property
    def textures(self) -> list:
        """The ``vtkTextureObject`` s of the current problem size (for reuse checks)."""
        buffers = self._passes.buffers
        return [] if buffers is None else buffers.all_textures()

    def close(self) -> None:
        """Release every GL object (and the own window); the backend is unusable afterwards."""
        if self._closed:
            return
        self._closed = True
        if self.window is not None and self.window.GetInitialized():
            self.window.PushContext()
            try:
                self._passes.release()
            finally:
                self.window.PopContext()
        # A finalised window has already freed the textures and framebuffers with its context.
        self._passes.forget()
        self._drop_window()
        super().close()

    def _drop_window(self) -> None:
        if self.owns_window and self.window is not None:
            self.window.Finalize()
        self.window = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001, S110 - interpreter shutdown: VTK may already be gone
            pass


class _BoundContext:
    """Make the backend's context current and push/pop VTK's GL state around a block."""

    def __init__(self, backend: GpuBackend):
        self.backend = backend

    def __enter__(self):
        b = self.backend
        if b._closed or b.window is None:
            raise BackendUnavailableError("the GPU backend is closed")
        if not b.window.GetInitialized():
            raise BackendUnavailableError("the render window was finalised (plotter closed?)")
        if threading.get_ident() != b.thread:
            raise BackendUnavailableError(
                "the GPU backend's GL context belongs to the thread that created it"
            )
        b.window.PushContext()
        self.state = b.window.GetState()
        self.state.Push()
        return self

    def __exit__(self, *exc):
        b = self.backend
        b._passes.programs.release_vaos()
        self.state.Pop()
        b.window.PopContext()
        return False
