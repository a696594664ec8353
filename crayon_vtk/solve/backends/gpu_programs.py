"""Fragment programs of the GPU passes: the GLSL sources with their defines, compiled from the
window's shader cache, kept per pass key, and drawn as full-screen quads into render targets.
"""

from __future__ import annotations

from importlib import resources

from vtkmodules.vtkRenderingOpenGL2 import vtkOpenGLRenderUtilities, vtkOpenGLVertexArrayObject

from ...errors import BackendUnavailableError
from ...model.shading import Effects
from .gpu_resources import RenderTarget

#: Lights per shader pass; a rig with more is evaluated in several passes whose
#: intensities are accumulated before the clamp (the clamp makes data terms non-additive).
MAX_LIGHTS = 16
#: Shadow-factor textures a shading pass reads: four lights each, MAX_LIGHTS in all.
SHADOW_TEXTURES = MAX_LIGHTS // 4
#: Sampler names of the per-vertex data textures, in upload order.
DATA_NAMES = ("u_points", "u_normals", "u_extra", "u_expo", "u_diffuse_rgb", "u_specular_rgb")
#: Lights per gradient pass: 8 derivative floats each in two RGBA targets, plus one target
#: for the value, is 7 of the 8 draw buffers OpenGL 3.2 guarantees.
GRAD_LIGHTS = 3
GRAD_TARGETS = 1 + 2 * GRAD_LIGHTS

_GL_SCISSOR_TEST = 0x0C11


def _shader_source(name: str) -> str:
    return resources.files("crayon_vtk.glsl").joinpath(name).read_text(encoding="utf-8")


class FullScreenPass:
    """A full-screen fragment program from the window's shader cache, with its VAO.

    Parameters
    ----------
    window : vtkOpenGLRenderWindow
        Whose shader cache compiles the program.
    fragment : str
        GLSL source of the fragment shader.
    """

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
        """Draw the full-screen quad with the bound program."""
        self.vao.Bind()
        vtkOpenGLRenderUtilities.DrawFullScreenQuad()
        self.vao.Release()

    def release_vao(self) -> None:
        """Free the VAO's GL name (the context current); the next bind prepares it again."""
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


class ProgramCache:
    """The fragment programs of one window, one :class:`FullScreenPass` per pass key.

    A key is ``("reduce", targets)``, ``("grad", specular, cone, attenuation, shadows,
    per_vertex, fused)`` or ``("shade", specular, cone, attenuation, shadows, per_vertex,
    intensity, has_base)``: each names one set of defines of its GLSL source.

    Parameters
    ----------
    window : vtkOpenGLRenderWindow
        Whose shader cache compiles the programs and whose state the draws set.
    """

    def __init__(self, window):
        self.window = window
        self._passes: dict = {}

    def get(self, key) -> FullScreenPass:
        """The pass of ``key``, made (not yet compiled) on first use."""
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
            self._passes[key] = FullScreenPass(self.window, source)
        return self._passes[key]

    def draw(self, key, program, inputs: dict, target: RenderTarget, rows: int) -> None:
        """Draw pass ``key`` into the first ``rows`` rows of ``target``.

        Rows past them are never written after ``ProblemBuffers.clear``, so they stay 0:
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

    def release_vaos(self) -> None:
        """Free every pass's VAO (the context current), as after each evaluation."""
        for p in self._passes.values():
            p.release_vao()

    def clear(self) -> None:
        """Forget every pass."""
        self._passes.clear()
