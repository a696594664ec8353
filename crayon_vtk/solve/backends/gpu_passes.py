"""The GPU backend's passes on one problem: upload, shading (in MAX_LIGHTS chunks), gradient
(in GRAD_LIGHTS chunks) and the 2x2 sum pyramid that reduces them to the few texels read back.
"""

from __future__ import annotations

import numpy as np

from ...model.appearance import Appearance
from ...model.shading import LightArrays
from .base import Problem
from .gpu_programs import (
    DATA_NAMES,
    GRAD_LIGHTS,
    GRAD_TARGETS,
    MAX_LIGHTS,
    SHADOW_TEXTURES,
    ProgramCache,
)
from .gpu_resources import (
    DATA_TEXTURES,
    ProblemBuffers,
    RenderTarget,
    create_pyramid,
    download,
    fill_texture,
    float_texture,
    used_rows,
)
from .gpu_uploads import set_light_uniforms, shadow_data, vertex_data

#: Each fragment of the gradient pass sums a GRAD_BLOCK x GRAD_BLOCK tile of vertices, so
#: its seven targets start at half the vertex texture's side: the pyramid's largest 2x2
#: pass over seven targets (a third of the pass's time on llvmpipe) is not drawn.
GRAD_BLOCK = 2
#: The gradient pyramid stops at this side and the host sums its texels in float64: fewer
#: passes over seven targets, and the last levels of the sum in double precision.
GRAD_READBACK_SIDE = 64


class GpuPasses:
    """The shading, gradient and reduction passes over one problem's GL objects.

    Every method but :meth:`take_shadows` and :meth:`forget` runs with ``window``'s context
    current (the backend's ``_BoundContext``).

    Parameters
    ----------
    window : vtkOpenGLRenderWindow
        Whose context holds the textures, framebuffers and programs.

    Attributes
    ----------
    problem : Problem or None
        The problem last uploaded.
    buffers : ProblemBuffers or None
        Its GL objects (re-created only when the texture side changes).
    shadow : (n, m) float32 array or None
        This evaluation's shadow factors (``Problem.shadows``).
    """

    def __init__(self, window):
        self.window = window
        self.programs = ProgramCache(window)
        self.problem: Problem | None = None
        self.buffers: ProblemBuffers | None = None
        self.shadow: np.ndarray | None = None

    # -- problem and GL objects ------------------------------------------------------------
    @property
    def _problem(self) -> Problem:
        """The uploaded problem: every pass follows :meth:`upload`."""
        assert self.problem is not None, "upload() comes before a pass"
        return self.problem

    @property
    def _buffers(self) -> ProblemBuffers:
        """The uploaded problem's GL objects: every pass follows :meth:`upload`."""
        assert self.buffers is not None, "upload() comes before a pass"
        return self.buffers

    def upload(self, problem: Problem, side: int) -> None:
        """Upload ``problem``'s vertex data into ``side`` x ``side`` textures; zero the targets."""
        if self.buffers is None or self.buffers.side != side:
            self.release_buffers()
            self.buffers = ProblemBuffers.create(self.window, side)
        self.buffers.upload(self.window, vertex_data(problem, side))
        self.buffers.clear(self.window)
        self.problem = problem

    def release_buffers(self) -> None:
        """Free the problem's textures and framebuffers."""
        if self.buffers is not None:
            self.buffers.release(self.window)
            self.buffers = None

    def release(self) -> None:
        """Free every GL object: the buffers and the passes' VAOs."""
        self.release_buffers()
        self.programs.release_vaos()

    def forget(self) -> None:
        """Drop every GL object without a GL call (a finalised window has freed them)."""
        self.buffers = None
        self.programs.clear()

    def take_shadows(self, lights: LightArrays) -> None:
        """Ask ``Problem.shadows`` for the rig's (n, m) factors, or None without shadows.

        Call it before the context is made current: a bake renders in the maps' own window.
        """
        shadows = self._problem.shadows
        if shadows is None or lights.m == 0:
            self.shadow = None
        else:
            self.shadow = np.asarray(shadows.factors(lights), dtype=np.float32)

    # -- evaluations -----------------------------------------------------------------------
    def data_terms(self, lights: LightArrays, softness: float) -> np.ndarray:
        """(2,) float32: the shading pass reduced to its 1x1 texel (hit, other)."""
        self.shade(lights, softness, intensity=False)
        self.reduce()
        return download(self._buffers.levels[-1].texture, 1, 2)

    def intensities(self, lights: LightArrays, softness: float) -> np.ndarray:
        """(n,) float32 unclamped intensities, read back from the shading pass's texture."""
        self.shade(lights, softness, intensity=True)
        side = self._buffers.side
        out = download(self._buffers.levels[0].texture, side * side, 2)
        return out.reshape(-1, 2)[: self._problem.n, 0]

    def gradient(self, lights: LightArrays, softness: float, abs_eps: float, grad) -> np.ndarray:
        """(2,) float smoothed data terms; their gradient is written into ``grad``.

        Parameters
        ----------
        grad : LightGradient
            Zeros of the rig's shape: position, direction (m, 3), intensity, cone (m,).
        """
        m = lights.m
        sums = np.zeros(2)
        if not self._buffers.grad_levels:
            side = max(self._buffers.side // GRAD_BLOCK, 1)
            self._buffers.grad_levels = create_pyramid(self.window, side, GRAD_TARGETS)
            self._buffers.clear(self.window)
        fused = m <= GRAD_LIGHTS  # the gradient pass sums c itself: no shading pass
        if not fused:
            self.shade(lights, softness, intensity=True)
        levels = self._buffers.grad_levels
        top = next(t for t in levels if t.side <= GRAD_READBACK_SIDE)
        levels = levels[: levels.index(top) + 1]
        texels = top.side * top.side
        for k, start in enumerate(range(0, max(m, 1), GRAD_LIGHTS)):
            stop = min(start + GRAD_LIGHTS, m)
            self._grad_pass(lights, start, stop, softness, abs_eps, fused)
            self.reduce(levels)
            out = np.array(
                [
                    download(tex, texels, 4).reshape(texels, 4).sum(axis=0, dtype=float)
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
        return sums

    # -- the passes ------------------------------------------------------------------------
    def _grad_pass(self, lights, start, stop, softness, abs_eps, fused) -> None:
        p = self._problem
        e = p.effects
        key = (
            "grad",
            e.specular,
            e.cone,
            e.attenuation,
            self.shadow is not None,
            self._per_vertex,
            fused,
        )
        program = self.programs.get(key).bind()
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
        set_light_uniforms(program, lights, start, stop, sine=True, chroma=self._per_vertex)
        inputs = dict(zip(DATA_NAMES[: self._data_count()], self._buffers.data))
        if not fused:
            inputs["u_c"] = self._buffers.levels[0].texture
        if self.shadow is not None:
            inputs["u_shadow0"] = self._upload_shadow(start, stop, 1)[0]
        self.programs.draw(key, program, inputs, target, -(-used_rows(p.n, side) // block))

    def shade(self, lights: LightArrays, softness: float, intensity: bool) -> None:
        """Render the shading pass(es) into level 0: one pass per MAX_LIGHTS lights."""
        buffers = self._buffers
        starts = list(range(0, max(lights.m, 1), MAX_LIGHTS))
        if len(starts) > 1 and not buffers.accum:
            buffers.accum = [RenderTarget.create(self.window, buffers.side, 1) for _ in range(2)]
            buffers.clear(self.window)
        base = None
        for k, start in enumerate(starts):
            last = k == len(starts) - 1
            target = buffers.levels[0] if last else buffers.accum[k % 2]
            stop = min(start + MAX_LIGHTS, lights.m)
            self._shade_pass(lights, start, stop, softness, intensity or not last, base, target)
            base = target

    def _shade_pass(self, lights, start, stop, softness, intensity, base, target) -> None:
        p = self._problem
        key = (
            "shade",
            p.effects.specular,
            p.effects.cone,
            p.effects.attenuation,
            self.shadow is not None,
            self._per_vertex,
            intensity,
            base is not None,
        )
        program = self.programs.get(key).bind()
        program.SetUniformi("u_n", p.n)
        program.SetUniformi("u_side", target.side)
        for name, value in self._material_uniforms(ambient=True) + [("u_softness", softness)]:
            program.SetUniformf(name, float(value))
        set_light_uniforms(program, lights, start, stop, chroma=self._per_vertex)
        inputs = dict(zip(DATA_NAMES[: self._data_count()], self._buffers.data))
        if base is not None:
            inputs["u_base"] = base.texture
        if self.shadow is not None:
            textures = self._upload_shadow(start, stop, SHADOW_TEXTURES)
            inputs.update({f"u_shadow{k}": tex for k, tex in enumerate(textures)})
        self.programs.draw(key, program, inputs, target, used_rows(p.n, target.side))

    def reduce(self, levels=None) -> None:
        """Sum 2x2 blocks level by level down to the 1x1 texel (every target of a level)."""
        levels = self._buffers.levels if levels is None else levels
        key = ("reduce", len(levels[0].textures))
        rows = used_rows(self._problem.n, levels[0].side)
        for src, dst in zip(levels[:-1], levels[1:]):
            rows = (rows + 1) // 2
            program = self.programs.get(key).bind()
            inputs = {f"u_source{k}": tex for k, tex in enumerate(src.textures)}
            self.programs.draw(key, program, inputs, dst, rows)

    # -- pass inputs -----------------------------------------------------------------------
    @property
    def _per_vertex(self) -> bool:
        """Whether the problem's surface is a per-vertex Appearance (a user's scene)."""
        return isinstance(self._problem.material, Appearance)

    def _data_count(self) -> int:
        return DATA_TEXTURES if self._per_vertex else DATA_TEXTURES - 2

    def _material_uniforms(self, *, ambient: bool) -> list:
        """A uniform Material's coefficients (a per-vertex one comes in textures)."""
        if self._per_vertex:
            return []
        m = self._problem.material
        out = [("u_diffuse", m.diffuse), ("u_specular", m.specular), ("u_power", m.specular_power)]
        return ([("u_ambient", m.ambient)] if ambient else []) + out

    def _upload_shadow(self, start: int, stop: int, count: int) -> list:
        """The first ``count`` shadow textures, holding lights ``start:stop``."""
        buffers = self._buffers
        while len(buffers.shadow) < SHADOW_TEXTURES:
            buffers.shadow.append(float_texture(self.window, buffers.side, 4))
        data = shadow_data(self.shadow, start, stop, buffers.side, count)
        for tex, arr in zip(buffers.shadow, data):
            fill_texture(tex, buffers.side, 4, arr)
        return buffers.shadow[:count]
