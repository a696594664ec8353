"""crayon-vtk: sketch-guided inverse lighting for PyVista/VTK.

Paint where a mesh should be brighter or darker; get positional spotlights back.

The public names load on first use (PEP 562), so pyvista's ``plotter.crayon`` entry point
imports no numerics until a design starts.
"""

from importlib import import_module

from .errors import (
    BackendUnavailableError,
    CrayonError,
    InvalidArgumentError,
    InvalidLightError,
    InvalidMaterialError,
    InvalidMeshError,
    InvalidOptionError,
    InvalidPictureError,
    InvalidStrokeError,
    LightFileError,
    SolveCancelled,
    SolveError,
    WebMessageError,
)

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_LAZY = {
    "Effects": ".shading",
    "LightDesigner": ".designer",
    "Material": ".material",
    "PreparedMesh": ".mesh",
    "SolveOptions": ".solver",
    "SolveResult": ".solver",
    "Spotlight": ".spotlight",
    "load_lights": ".light_file",
    "save_lights": ".light_file",
}

__all__ = [
    "BackendUnavailableError",
    "CrayonError",
    "Effects",
    "InvalidArgumentError",
    "InvalidLightError",
    "InvalidMaterialError",
    "InvalidMeshError",
    "InvalidOptionError",
    "InvalidPictureError",
    "InvalidStrokeError",
    "LightDesigner",
    "LightFileError",
    "Material",
    "PreparedMesh",
    "SolveCancelled",
    "SolveError",
    "SolveOptions",
    "SolveResult",
    "Spotlight",
    "WebMessageError",
    "load_lights",
    "save_lights",
]


#: Submodules reachable as attributes (``cv.render.set_scene_lights``), loaded on first use.
_SUBMODULES = {
    "backends", "camera", "data", "demo", "designer", "light_file", "light_sphere", "match",
    "material", "mesh", "mesh_file", "objective", "picture_file", "pixel_probe", "problem",
    "raycast", "render", "safe_io", "sampling", "shading", "solver", "spotlight", "strokes",
    "target", "visibility", "web", "web_guard",
}  # fmt: skip


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name], __name__), name)
    elif name in _SUBMODULES:
        value = import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'crayon_vtk' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip this hook
    return value


def __dir__():
    return __all__
