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
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
from vtkmodules.vtkCommonCore import VTK_FLOAT, reference
from vtkmodules.vtkRenderingCore import vtkRenderWindow
from vtkmodules.vtkRenderingOpenGL2 import (
    vtkOpenGLFramebufferObject,
    vtkOpenGLRenderUtilities,
    vtkOpenGLVertexArrayObject,
    vtkTextureObject,
)

from ...errors import BackendUnavailableError, InvalidArgumentError, InvalidLightError
from ...model.appearance import Appearance
from ...model.shading import Effects, LightArrays, LightGradient
from ...model.spotlight import LUMINANCE_WEIGHTS
from .base import ObjectiveBackend, Problem

#: Lights per shader pass; a rig with more is evaluated in several passes whose
#: intensities are accumulated before the clamp (the clamp makes data terms non-additive).
MAX_LIGHTS = 16
#: Shadow-factor textures a shading pass reads: four lights each, MAX_LIGHTS in all.
SHADOW_TEXTURES = MAX_LIGHTS // 4
#: Per-vertex data textures: points, normals, reflect(V, N), exposure, and for a scene's
#: colours diffuse and specular (made when a problem has them).
DATA_TEXTURES = 6
_DATA_NAMES = ("u_points", "u_normals", "u_extra", "u_expo", "u_diffuse_rgb", "u_specular_rgb")
#: Lights per gradient pass: 8 derivative floats each in two RGBA targets, plus one target
#: for the value, is 7 of the 8 draw buffers OpenGL 3.2 guarantees.
GRAD_LIGHTS = 3
GRAD_TARGETS = 1 + 2 * GRAD_LIGHTS
#: Each fragment of the gradient pass sums a GRAD_BLOCK x GRAD_BLOCK tile of vertices, so
#: its seven targets start at half the vertex texture's side: the pyramid's largest 2x2
#: pass over seven targets (a third of the pass's time on llvmpipe) is not drawn.
GRAD_BLOCK = 2
#: The gradient pyramid stops at this side and the host sums its texels in float64: fewer
#: passes over seven targets, and the last levels of the sum in double precision.
GRAD_READBACK_SIDE = 64
#: Oldest OpenGL with GLSL 1.50, texelFetch, float render targets and 8 draw buffers.
MIN_GL_VERSION = (3, 2)

_FLOAT = VTK_FLOAT
_GL_SCISSOR_TEST = 0x0C11
_GL_COLOR_BUFFER_BIT = 0x00004000


#: Largest |coordinate| (frame units) of a light the float32 pass takes: a squared distance
#: beyond 1e36 overflows float32 (3.4e38) to inf, and the shading to NaN.
MAX_LIGHT_COORDINATE = 1e18


def check_lights(lights: LightArrays) -> None:
    """Refuse, by name, light parameters the float32 pass cannot shade (it would give NaN).

    Raises
    ------
    InvalidLightError
        A non-finite position, direction, intensity, cone, exponent, attenuation or colour,
        or a position beyond :data:`MAX_LIGHT_COORDINATE`, naming the light and the field.
    """
    if lights.m == 0:
        return
    fields = {
        "position": lights.position,
        "direction": lights.direction,
        "intensity": lights.intensity,
        "cone": lights.cone,
        "exponent": lights.exponent,
        "attenuation": lights.attenuation,
        "exponent_slope": lights.exponent_slope,
        "chroma": lights.chroma,
    }
    for name, values in fields.items():
        values = np.asarray(values, dtype=float).reshape(lights.m, -1)
        bad = np.flatnonzero(~np.all(np.isfinite(values), axis=1))
        if len(bad):
            raise InvalidLightError(
                f"GPU pass: light {int(bad[0])} has a non-finite {name} {values[bad[0]].tolist()}"
            )
    reach = np.abs(np.asarray(lights.position, float)).max(axis=1)
    far = np.flatnonzero(reach > MAX_LIGHT_COORDINATE)
    if len(far):
        raise InvalidLightError(
            f"GPU pass: light {int(far[0])} at {lights.position[far[0]].tolist()} lies beyond "
            f"{MAX_LIGHT_COORDINATE:g} frame units, past what float32 shading resolves"
        )


def _shader_source(name: str) -> str:
    return resources.files("crayon_vtk.glsl").joinpath(name).read_text(encoding="utf-8")


def texture_side(n: int) -> int:
    """Side of the smallest power-of-two square texture with at least ``n`` texels.

    Examples
    --------
    >>> [texture_side(n) for n in (0, 1, 2, 4, 5, 16, 17)]
    [1, 1, 2, 2, 4, 4, 8]
    """
    side = 1
    while side * side < n:
        side *= 2
    return side


def used_rows(n: int, side: int) -> int:
    """Rows of a ``side``-wide texture that hold the first ``n`` texels (at least 1)."""
    return max(1, -(-n // side))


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


def _float_texture(window, side: int, comps: int, data: np.ndarray | None = None):
    """A ``side`` x ``side`` float texture with nearest filtering (texels are read exactly)."""
    tex = vtkTextureObject()
    tex.SetContext(window)
    _fill_texture(tex, side, comps, data)
    return tex


def _fill_texture(tex, side: int, comps: int, data: np.ndarray | None) -> None:
    tex.SetMinificationFilter(vtkTextureObject.Nearest)
    tex.SetMagnificationFilter(vtkTextureObject.Nearest)
    tex.SetWrapS(vtkTextureObject.ClampToEdge)
    tex.SetWrapT(vtkTextureObject.ClampToEdge)
    ok = (
        tex.Allocate2D(side, side, comps, _FLOAT)
        if data is None
        else tex.Create2DFromRaw(side, side, comps, _FLOAT, data)
    )
    if not ok:
        raise BackendUnavailableError(f"could not allocate a {side}x{side}x{comps} float texture")


@dataclass
class _Target:
    """Float textures of one size with the framebuffer that renders into all of them."""

    textures: list
    fbo: object
    side: int

    @property
    def texture(self):
        return self.textures[0]

    @classmethod
    def create(cls, window, side: int, comps: int, count: int = 1) -> _Target:
        textures = [_float_texture(window, side, comps) for _ in range(count)]
        fbo = vtkOpenGLFramebufferObject()
        fbo.SetContext(window)
        fbo.SaveCurrentBindingsAndBuffers()
        try:
            fbo.Bind()
            for k, tex in enumerate(textures):
                fbo.AddColorAttachment(k, tex)
            fbo.ActivateDrawBuffers(count)
            fbo.ActivateReadBuffer(0)
            complete = fbo.CheckFrameBufferStatus(vtkOpenGLFramebufferObject.GetBothMode())
        finally:
            fbo.RestorePreviousBindingsAndBuffers()
        if not complete:
            raise BackendUnavailableError(
                f"a {side}x{side} float framebuffer with {count} targets is not renderable here"
            )
        return cls(textures, fbo, side)

    def bind(self) -> None:
        self.fbo.Bind()
        self.fbo.ActivateDrawBuffers(len(self.textures))

    def release(self, window) -> None:
        self.fbo.ReleaseGraphicsResources(window)
        for tex in self.textures:
            tex.ReleaseGraphicsResources(window)


@dataclass
class _Buffers:
    """GL objects of one problem size: vertex data textures and the reduction pyramid."""

    side: int
    data: list  # points+target, normals+weight, reflect(V, N)+group, exposure: RGBA32F each
    levels: list  # _Target of sides side, side/2, ..., 1 (RG32F)
    accum: list = field(default_factory=list)  # two R32F _Targets, only for > MAX_LIGHTS lights
    #: GRAD_TARGETS RGBA32F textures per level, side .. 1; made by the first gradient call
    grad_levels: list = field(default_factory=list)
    #: SHADOW_TEXTURES RGBA32F textures of shadow factors, 4 lights each; made for shadows
    shadow: list = field(default_factory=list)

    def targets(self) -> list:
        return self.levels + self.accum + self.grad_levels

    def all_textures(self) -> list:
        return self.data + self.shadow + [tex for t in self.targets() for tex in t.textures]

    def release(self, window) -> None:
        for tex in self.data + self.shadow:
            tex.ReleaseGraphicsResources(window)
        for target in self.targets():
            target.release(window)


def _vertex_data(problem: Problem, side: int) -> list[np.ndarray]:
    """The (side*side, 4) float32 arrays uploaded per problem, zero-padded: points, normals,
    reflect(V, N), the over-exposure penalty (gain, cap) of ``Problem.exposure_gain``, and
    for a per-vertex :class:`~crayon_vtk.model.appearance.Appearance` two more: the diffuse RGB
    times the luminance weights with the base luminance (ambient and fixed lights), and the
    specular RGB times the weights with the specular power."""
    n = problem.n
    X = np.asarray(problem.points, dtype=float)
    N = np.asarray(problem.normals, dtype=float)
    vr = np.zeros((n, 3))
    if problem.effects.specular:
        # shade(): rv = reflect(L, N) . V = L . reflect(V, N); V depends on the vertex only.
        V = np.asarray(problem.eye, dtype=float)[None, :] - X
        V /= np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-300)
        vr = V - 2.0 * np.einsum("nk,nk->n", N, V)[:, None] * N
    gain = np.zeros(n) if problem.exposure_gain is None else problem.exposure_gain
    cap = np.ones(n) if problem.exposure_cap is None else problem.exposure_cap
    columns = [
        np.c_[X, problem.targets],
        np.c_[N, problem.weights],
        np.c_[vr, (np.asarray(problem.groups) != 0).astype(float)],
        np.c_[gain, cap, np.zeros((n, 2))],
    ]
    if isinstance(problem.material, Appearance):
        a, w = problem.material, np.asarray(LUMINANCE_WEIGHTS)
        columns += [
            np.c_[a.diffuse * w, a.base_luminance()],
            np.c_[a.specular * w, a.specular_power],
        ]
    out = []
    for col in columns:
        padded = np.zeros((side * side, 4), dtype=np.float32)
        padded[:n] = col
        out.append(padded)
    return out


def _shadow_data(shadow, start: int, stop: int, side: int, textures: int) -> list[np.ndarray]:
    """Shadow factors of lights ``start:stop`` as ``textures`` (side*side, 4) float32 arrays,
    four lights per texture (1 where there is no light)."""
    n = len(shadow)
    packed = np.ones((side * side, 4 * textures), dtype=np.float32)
    packed[:n, : stop - start] = shadow[:, start:stop]
    return [np.ascontiguousarray(packed[:, 4 * k : 4 * k + 4]) for k in range(textures)]


def _light_uniforms(
    lights: LightArrays, start: int, stop: int, sine: bool = False, chroma: bool = False
) -> dict:
    """Flat float32 uniform arrays for lights ``start:stop`` (``u_sin`` for the gradient)."""
    sl = slice(start, stop)

    def flat(a):
        return [float(v) for v in np.asarray(a[sl], dtype=np.float32).reshape(-1)]

    out = {
        "u_pos": (3, flat(lights.position)),
        "u_dir": (3, flat(lights.direction)),
        "u_att": (3, flat(lights.attenuation)),
        "u_int": (1, flat(lights.intensity)),
        "u_cos": (1, flat(np.cos(lights.cone))),
        "u_exp": (1, flat(lights.exponent)),
        "u_spot": (1, flat(lights.is_spot.astype(float))),
    }
    if chroma:
        out["u_chroma"] = (3, flat(lights.chroma))
    if sine:
        out["u_sin"] = (1, flat(np.sin(lights.cone)))
        out["u_eslope"] = (1, flat(lights.exponent_slope))
    return out


def _set_light_uniforms(
    program, lights: LightArrays, start: int, stop: int, sine=False, chroma=False
) -> None:
    program.SetUniformi("u_m", stop - start)
    if stop > start:
        for name, (comps, values) in _light_uniforms(lights, start, stop, sine, chroma).items():
            setter = program.SetUniform3fv if comps == 3 else program.SetUniform1fv
            setter(name, stop - start, values)


class _Pass:
    """A full-screen fragment program from the window's shader cache, with its VAO."""

    def __init__(self, window, fragment: str):
        self.window = window
        self.vertex = vtkOpenGLRenderUtilities.GetFullScreenQuadVertexShader()
        self.fragment = fragment
        self.program = None
        self.vao = vtkOpenGLVertexArrayObject()
        self._vao_ready = False

    def bind(self):
        """Compile (first time) and bind the program; returns the ``vtkShaderProgram``."""
        cache = self.window.GetShaderCache()
        if self.program is None or not self.program.GetCompiled():
            self.program = cache.ReadyShaderProgram(self.vertex, self.fragment, "")
            if self.program is None or not self.program.GetCompiled():
                raise BackendUnavailableError(
                    f"GPU objective shader failed to compile: {self._error()}"
                )
        else:
            cache.ReadyShaderProgram(self.program)
        if not self._vao_ready:
            vtkOpenGLRenderUtilities.PrepFullScreenVAO(self.window, self.vao, self.program)
            self._vao_ready = True
        return self.program

    def _error(self) -> str:
        return "" if self.program is None else str(self.program.GetError())

    def draw(self) -> None:
        self.vao.Bind()
        vtkOpenGLRenderUtilities.DrawFullScreenQuad()
        self.vao.Release()

    def release_vao(self) -> None:
        # VTK's VAO deletes its GL name in its destructor whatever context is current then;
        # dropping it while ours is current, after every evaluation, keeps that safe.
        self.vao.ReleaseGraphicsResources()
        self._vao_ready = False


def _defines(
    effects: Effects, intensity: bool = False, has_base: bool = False, *, per_vertex=False
) -> str:
    names = [
        n
        for n, on in (
            ("SPECULAR", effects.specular),
            ("CONE", effects.cone),
            ("ATTENUATION", effects.attenuation),
            ("SHADOWS", effects.shadows),
            ("OUTPUT_INTENSITY", intensity),
            ("HAS_BASE", has_base),
            ("PER_VERTEX", per_vertex),
        )
        if on
    ]
    head = [f"#define MAX_LIGHTS {MAX_LIGHTS}", f"#define GRAD_LIGHTS {GRAD_LIGHTS}"]
    return "\n".join(head + [f"#define {n}" for n in names])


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
        self._buffers: _Buffers | None = None
        self._passes: dict = {}
        self._shadow = None  # this evaluation's (n, m) shadow factors (Problem.shadows)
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
            if self._buffers is None or self._buffers.side != side:
                self._release_buffers()
                self._buffers = self._create_buffers(side)
            arrays = _vertex_data(problem, side)
            while len(self._buffers.data) < len(arrays):  # a scene's colours: two more
                self._buffers.data.append(_float_texture(self.window, side, 4))
            for tex, arr in zip(self._buffers.data, arrays):
                _fill_texture(tex, side, 4, arr)
            self._clear_targets()
        super().set_problem(problem)

    def _create_buffers(self, side: int) -> _Buffers:
        data = [_float_texture(self.window, side, 4) for _ in range(DATA_TEXTURES - 2)]
        return _Buffers(side, data, self._create_pyramid(side, 1, comps=2))

    def _create_pyramid(self, side: int, count: int, comps: int = 4) -> list:
        """Render targets of sides ``side``, ``side / 2``, ..., 1 with ``count`` textures each."""
        levels = []
        while side >= 1:
            levels.append(_Target.create(self.window, side, comps, count))
            side //= 2
        return levels

    # -- evaluation ------------------------------------------------------------------------
    def data_terms(self, lights: LightArrays, softness: float = 0.0) -> np.ndarray:
        """(2,) float: ``sum w |seen(c, t) - t|`` over group 0 (hit) and group 1 (other)."""
        check_lights(lights)
        self.evaluations += 1
        if self._require_problem().n == 0:
            return np.zeros(2)
        # before our context is made current: a bake renders in the maps' own window
        self._shadow = self._shadow_factors(lights)
        with self._context():
            self._shade(lights, softness, intensity=False)
            self._reduce()
            out = self._download(self._buffers.levels[-1].texture, 1, 2)
        return out.astype(float)

    def intensities(self, lights: LightArrays, softness: float = 0.0) -> np.ndarray:
        """(n,) float unclamped intensities of the problem's vertices (float32 precision)."""
        check_lights(lights)
        n = self._require_problem().n
        if n == 0:
            return np.zeros(0)
        # before our context is made current: a bake renders in the maps' own window
        self._shadow = self._shadow_factors(lights)
        with self._context():
            self._shade(lights, softness, intensity=True)
            side = self._buffers.side
            out = self._download(self._buffers.levels[0].texture, side * side, 2)
        return out.reshape(-1, 2)[:n, 0].astype(float)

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
        sums = np.zeros(2)
        # before our context is made current: a bake renders in the maps' own window
        self._shadow = self._shadow_factors(lights)
        with self._context():
            if not self._buffers.grad_levels:
                side = max(self._buffers.side // GRAD_BLOCK, 1)
                self._buffers.grad_levels = self._create_pyramid(side, GRAD_TARGETS)
                self._clear_targets()
            fused = m <= GRAD_LIGHTS  # the gradient pass sums c itself: no shading pass
            if not fused:
                self._shade(lights, softness, intensity=True)
            levels = self._buffers.grad_levels
            top = next(t for t in levels if t.side <= GRAD_READBACK_SIDE)
            levels = levels[: levels.index(top) + 1]
            texels = top.side * top.side
            for k, start in enumerate(range(0, max(m, 1), GRAD_LIGHTS)):
                stop = min(start + GRAD_LIGHTS, m)
                self._grad_pass(lights, start, stop, softness, abs_eps, fused)
                self._reduce(levels)
                out = np.array(
                    [
                        self._download(tex, texels, 4).reshape(texels, 4).sum(axis=0, dtype=float)
                        for tex in top.textures
                    ]
                )
                if k == 0:
                    sums = out[0, :2]
                for j in range(stop - start):
                    a, b = out[1 + 2 * j], out[2 + 2 * j]
                    grad.position[start + j] = a[:3]
                    grad.intensity[start + j] = a[3]
                    grad.direction[start + j] = b[:3]
                    grad.cone[start + j] = b[3]
        return sums, grad

    def _grad_pass(self, lights, start, stop, softness, abs_eps, fused) -> None:
        p = self.problem
        e = p.effects
        key = (
            "grad",
            e.specular,
            e.cone,
            e.attenuation,
            self._shadow is not None,
            self._per_vertex,
            fused,
        )
        program = self._pass(key).bind()
        target = self._buffers.grad_levels[0]
        side = self._buffers.side
        block = side // target.side  # vertex texels summed per output texel, per axis
        program.SetUniformi("u_n", p.n)
        program.SetUniformi("u_side", side)
        program.SetUniformi("u_block", block)
        for name, value in self._material_uniforms(ambient=fused) + [
            ("u_softness", softness),
            ("u_eps", abs_eps),
        ]:
            program.SetUniformf(name, float(value))
        _set_light_uniforms(program, lights, start, stop, sine=True, chroma=self._per_vertex)
        inputs = dict(zip(_DATA_NAMES[: self._data_count()], self._buffers.data))
        if not fused:
            inputs["u_c"] = self._buffers.levels[0].texture
        if self._shadow is not None:
            inputs["u_shadow0"] = self._upload_shadow(start, stop, 1)[0]
        self._draw(key, program, inputs, target, -(-used_rows(p.n, side) // block))

    def _require_problem(self) -> Problem:
        if self._closed:
            raise BackendUnavailableError("the GPU backend is closed")
        if self.problem is None:
            raise InvalidArgumentError("set_problem() must be called before evaluating")
        return self.problem

    def _shade(self, lights: LightArrays, softness: float, intensity: bool) -> None:
        """Render the shading pass(es) into level 0: one pass per MAX_LIGHTS lights."""
        buffers = self._buffers
        starts = list(range(0, max(lights.m, 1), MAX_LIGHTS))
        if len(starts) > 1 and not buffers.accum:
            buffers.accum = [_Target.create(self.window, buffers.side, 1) for _ in range(2)]
            self._clear_targets()
        base = None
        for k, start in enumerate(starts):
            last = k == len(starts) - 1
            target = buffers.levels[0] if last else buffers.accum[k % 2]
            stop = min(start + MAX_LIGHTS, lights.m)
            self._shade_pass(lights, start, stop, softness, intensity or not last, base, target)
            base = target

    def _shade_pass(self, lights, start, stop, softness, intensity, base, target) -> None:
        p = self.problem
        key = (
            "shade",
            p.effects.specular,
            p.effects.cone,
            p.effects.attenuation,
            self._shadow is not None,
            self._per_vertex,
            intensity,
            base is not None,
        )
        program = self._pass(key).bind()
        program.SetUniformi("u_n", p.n)
        program.SetUniformi("u_side", target.side)
        for name, value in self._material_uniforms(ambient=True) + [("u_softness", softness)]:
            program.SetUniformf(name, float(value))
        _set_light_uniforms(program, lights, start, stop, chroma=self._per_vertex)
        inputs = dict(zip(_DATA_NAMES[: self._data_count()], self._buffers.data))
        if base is not None:
            inputs["u_base"] = base.texture
        if self._shadow is not None:
            textures = self._upload_shadow(start, stop, SHADOW_TEXTURES)
            inputs.update({f"u_shadow{k}": tex for k, tex in enumerate(textures)})
        self._draw(key, program, inputs, target, used_rows(p.n, target.side))

    @property
    def _per_vertex(self) -> bool:
        """Whether the problem's surface is a per-vertex Appearance (a user's scene)."""
        return isinstance(self.problem.material, Appearance)

    def _data_count(self) -> int:
        return DATA_TEXTURES if self._per_vertex else DATA_TEXTURES - 2

    def _material_uniforms(self, *, ambient: bool) -> list:
        """A uniform Material's coefficients (a per-vertex one comes in textures)."""
        if self._per_vertex:
            return []
        m = self.problem.material
        out = [("u_diffuse", m.diffuse), ("u_specular", m.specular), ("u_power", m.specular_power)]
        return ([("u_ambient", m.ambient)] if ambient else []) + out

    def _shadow_factors(self, lights: LightArrays):
        """(n, m) float32 shadow factors of the rig (``Problem.shadows``), or None."""
        shadows = self.problem.shadows
        if shadows is None or lights.m == 0:
            return None
        return np.asarray(shadows.factors(lights), dtype=np.float32)

    def _upload_shadow(self, start: int, stop: int, count: int) -> list:
        """The first ``count`` shadow textures, holding lights ``start:stop``."""
        buffers = self._buffers
        while len(buffers.shadow) < SHADOW_TEXTURES:
            buffers.shadow.append(_float_texture(self.window, buffers.side, 4))
        data = _shadow_data(self._shadow, start, stop, buffers.side, count)
        for tex, arr in zip(buffers.shadow, data):
            _fill_texture(tex, buffers.side, 4, arr)
        return buffers.shadow[:count]

    def _reduce(self, levels=None) -> None:
        """Sum 2x2 blocks level by level down to the 1x1 texel (every target of a level)."""
        levels = self._buffers.levels if levels is None else levels
        key = ("reduce", len(levels[0].textures))
        rows = used_rows(self.problem.n, levels[0].side)
        for src, dst in zip(levels[:-1], levels[1:]):
            rows = (rows + 1) // 2
            program = self._pass(key).bind()
            inputs = {f"u_source{k}": tex for k, tex in enumerate(src.textures)}
            self._draw(key, program, inputs, dst, rows)

    def _draw(self, key, program, inputs: dict, target: _Target, rows: int) -> None:
        """Draw pass ``key`` into the first ``rows`` rows of ``target``.

        Rows past them are never written after :meth:`_clear_targets`, so they stay 0:
        the work is proportional to the vertices, not to the padded square.
        """
        for name, tex in inputs.items():
            tex.Activate()
            program.SetUniformi(name, tex.GetTextureUnit())
        target.bind()
        target.fbo.Start(target.side, target.side)  # viewport = texture; blend, depth, scissor off
        state = self.window.GetState()
        state.vtkglEnable(_GL_SCISSOR_TEST)
        state.vtkglScissor(0, 0, target.side, rows)
        self._passes[key].draw()
        for tex in inputs.values():
            tex.Deactivate()

    def _clear_targets(self) -> None:
        """Zero every render target once per problem (the passes leave unused rows alone)."""
        state = self.window.GetState()
        for target in self._buffers.targets():
            target.bind()
            target.fbo.Start(target.side, target.side)
            state.vtkglColorMask(1, 1, 1, 1)
            state.vtkglClearColor(0.0, 0.0, 0.0, 0.0)
            state.vtkglClear(_GL_COLOR_BUFFER_BIT)

    def _pass(self, key) -> _Pass:
        if key not in self._passes:
            if key[0] == "reduce":
                source = _shader_source("reduce_fs.glsl")
                source = source.replace("//CRAYON::Defines", f"#define TARGETS {key[1]}")
            elif key[0] == "grad":
                *effects, per_vertex, fused = key[1:]  # specular, cone, attenuation, shadows
                defines = _defines(Effects(*effects), per_vertex=per_vertex)
                defines += "\n#define FUSED" if fused else ""
                source = _shader_source("grad_fs.glsl").replace("//CRAYON::Defines", defines)
            else:
                _, spec, cone, att, shadows, per_vertex, intensity, has_base = key
                defines = _defines(
                    Effects(spec, cone, att, shadows), intensity, has_base, per_vertex=per_vertex
                )
                source = _shader_source("shade_fs.glsl").replace("//CRAYON::Defines", defines)
            # the shared cosine powers, spliced where a pass asks for them
            source = source.replace("//CRAYON::CosPower", _shader_source("cos_power.glsl"))
            self._passes[key] = _Pass(self.window, source)
        return self._passes[key]

    @staticmethod
    def _download(texture, tuples: int, comps: int) -> np.ndarray:
        pbo = texture.Download()
        out = np.empty(tuples * comps, dtype=np.float32)
        if pbo is None or not pbo.Download1D(_FLOAT, out, tuples, comps, 0):
            raise BackendUnavailableError("reading the GPU result back failed")
        return out

    # -- GL context handling -----------------------------------------------------------------
    def _context(self):
        return _BoundContext(self)

    @property
    def textures(self) -> list:
        """The ``vtkTextureObject`` s of the current problem size (for reuse checks)."""
        return [] if self._buffers is None else self._buffers.all_textures()

    def _release_buffers(self) -> None:
        if self._buffers is not None:
            self._buffers.release(self.window)
            self._buffers = None

    def close(self) -> None:
        """Release every GL object (and the own window); the backend is unusable afterwards."""
        if self._closed:
            return
        self._closed = True
        if self.window is not None and self.window.GetInitialized():
            self.window.PushContext()
            try:
                self._release_buffers()
                for p in self._passes.values():
                    p.release_vao()
            finally:
                self.window.PopContext()
        # A finalised window has already freed the textures and framebuffers with its context.
        self._buffers = None
        self._passes.clear()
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
        for p in b._passes.values():
            p.release_vao()
        self.state.Pop()
        b.window.PopContext()
        return False
