"""GL objects of the GPU backend: float textures, render targets with their framebuffers, and
the set of them one problem size needs (vertex data, reduction pyramids, shadow factors).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from vtkmodules.vtkCommonCore import VTK_FLOAT
from vtkmodules.vtkRenderingOpenGL2 import vtkOpenGLFramebufferObject, vtkTextureObject

from ...errors import BackendUnavailableError

#: Per-vertex data textures: points, normals, reflect(V, N), exposure, and for a scene's
#: colours diffuse and specular (made when a problem has them).
DATA_TEXTURES = 6

_FLOAT = VTK_FLOAT
_GL_COLOR_BUFFER_BIT = 0x00004000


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
    """Rows of a ``side``-wide texture that hold the first ``n`` texels (at least 1).

    Examples
    --------
    >>> [used_rows(n, 4) for n in (0, 1, 4, 5, 16)]
    [1, 1, 1, 2, 4]
    """
    return max(1, -(-n // side))


def float_texture(window, side: int, comps: int, data: np.ndarray | None = None):
    """A ``side`` x ``side`` float texture with nearest filtering (texels are read exactly).

    Parameters
    ----------
    window : vtkOpenGLRenderWindow
        Whose context holds the texture (current while this runs).
    side, comps : int
        Texels a side and components per texel (1 to 4).
    data : (side * side, comps) float32 array, optional
        Initial texels; default: allocated, undefined.
    """
    tex = vtkTextureObject()
    tex.SetContext(window)
    fill_texture(tex, side, comps, data)
    return tex


def fill_texture(tex, side: int, comps: int, data: np.ndarray | None) -> None:
    """(Re)allocate ``tex`` as ``side`` x ``side`` x ``comps`` floats, from ``data`` if given.

    ``data`` is a (side * side, comps) float32 array or None.
    """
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


def download(texture, tuples: int, comps: int) -> np.ndarray:
    """(tuples * comps,) float32: the first ``tuples`` texels of ``texture``, read back."""
    pbo = texture.Download()
    out = np.empty(tuples * comps, dtype=np.float32)
    if pbo is None or not pbo.Download1D(_FLOAT, out, tuples, comps, 0):
        raise BackendUnavailableError("reading the GPU result back failed")
    return out


@dataclass
class RenderTarget:
    """Float textures of one size with the framebuffer that renders into all of them."""

    textures: list[vtkTextureObject]
    fbo: vtkOpenGLFramebufferObject
    side: int

    @property
    def texture(self):
        """The first texture (a single-target pass's output)."""
        return self.textures[0]

    @classmethod
    def create(cls, window, side: int, comps: int, count: int = 1) -> RenderTarget:
        """``count`` ``side`` x ``side`` x ``comps`` float textures behind one framebuffer.

        Raises
        ------
        BackendUnavailableError
            The driver cannot render into such a framebuffer.
        """
        textures = [float_texture(window, side, comps) for _ in range(count)]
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
        """Bind the framebuffer with every texture as a draw buffer."""
        self.fbo.Bind()
        self.fbo.ActivateDrawBuffers(len(self.textures))

    def release(self, window) -> None:
        """Free the framebuffer and textures (``window``'s context current)."""
        self.fbo.ReleaseGraphicsResources(window)
        for tex in self.textures:
            tex.ReleaseGraphicsResources(window)


def create_pyramid(window, side: int, count: int, comps: int = 4) -> list[RenderTarget]:
    """Render targets of sides ``side``, ``side / 2``, ..., 1 with ``count`` textures each."""
    levels = []
    while side >= 1:
        levels.append(RenderTarget.create(window, side, comps, count))
        side //= 2
    return levels


@dataclass
class ProblemBuffers:
    """GL objects of one problem size: vertex data textures and the reduction pyramid."""

    side: int
    data: list  # points+target, normals+weight, reflect(V, N)+group, exposure: RGBA32F each
    levels: list  # RenderTarget of sides side, side/2, ..., 1 (RG32F)
    #: two R32F RenderTargets, only for > MAX_LIGHTS lights
    accum: list = field(default_factory=list)
    #: GRAD_TARGETS RGBA32F textures per level, side .. 1; made by the first gradient call
    grad_levels: list = field(default_factory=list)
    #: SHADOW_TEXTURES RGBA32F textures of shadow factors, 4 lights each; made for shadows
    shadow: list = field(default_factory=list)

    @classmethod
    def create(cls, window, side: int) -> ProblemBuffers:
        """The data textures and the RG32F value pyramid of a ``side`` x ``side`` problem."""
        data = [float_texture(window, side, 4) for _ in range(DATA_TEXTURES - 2)]
        return cls(side, data, create_pyramid(window, side, 1, comps=2))

    def upload(self, window, arrays: list[np.ndarray]) -> None:
        """Fill the data textures from (side * side, 4) float32 ``arrays``, adding any missing."""
        while len(self.data) < len(arrays):  # a scene's colours: two more
            self.data.append(float_texture(window, self.side, 4))
        for tex, arr in zip(self.data, arrays):
            fill_texture(tex, self.side, 4, arr)

    def targets(self) -> list:
        """Every RenderTarget made so far."""
        return self.levels + self.accum + self.grad_levels

    def all_textures(self) -> list:
        """Every ``vtkTextureObject`` made so far."""
        return self.data + self.shadow + [tex for t in self.targets() for tex in t.textures]

    def clear(self, window) -> None:
        """Zero every render target once per problem (the passes leave unused rows alone)."""
        state = window.GetState()
        for target in self.targets():
            target.bind()
            target.fbo.Start(target.side, target.side)
            state.vtkglColorMask(1, 1, 1, 1)
            state.vtkglClearColor(0.0, 0.0, 0.0, 0.0)
            state.vtkglClear(_GL_COLOR_BUFFER_BIT)

    def release(self, window) -> None:
        """Free every texture and framebuffer (``window``'s context current)."""
        for tex in self.data + self.shadow:
            tex.ReleaseGraphicsResources(window)
        for target in self.targets():
            target.release(window)
