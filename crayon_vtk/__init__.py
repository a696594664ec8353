"""crayon-vtk: sketch-guided inverse lighting for PyVista/VTK.

Paint where a mesh should be brighter or darker; get positional spotlights back.

The public names load on first use (PEP 562), so pyvista's ``plotter.crayon`` entry point
imports no numerics until a design starts.
"""

from importlib import import_module

from .errors import (
    BackendUnavailableError,
    CrayonError,
    CrayonWarning,
    ExportError,
    InvalidArgumentError,
    InvalidLightError,
    InvalidMaterialError,
    InvalidMeshError,
    InvalidOptionError,
    InvalidPictureError,
    InvalidStrokeError,
    LightFileError,
    SceneWarning,
    SolveCancelled,
    SolveError,
    SolveWarning,
    WebMessageError,
)

__version__ = "0.1.0"  # the one version source: pyproject.toml reads it (setuptools attr)

#: Public name -> the module that defines it.
_LAZY = {
    "Effects": ".model.shading",
    "LightDesigner": ".session.designer",
    "Material": ".model.material",
    "PreparedMesh": ".model.mesh",
    "Report": ".report",
    "SolveOptions": ".solve.solver",
    "SolveResult": ".solve.solver",
    "Spotlight": ".model.spotlight",
    "export_gltf": ".exchange.gltf",
    "export_pvpython": ".exchange.pvpython",
    "mitsuba_scene": ".exchange.mitsuba",
    "load_lights": ".exchange.light_file",
    "save_lights": ".exchange.light_file",
}

__all__ = [
    "BackendUnavailableError",
    "CrayonError",
    "CrayonWarning",
    "Effects",
    "ExportError",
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
    "Report",
    "SceneWarning",
    "SolveCancelled",
    "SolveError",
    "SolveOptions",
    "SolveResult",
    "SolveWarning",
    "Spotlight",
    "WebMessageError",
    "export_gltf",
    "export_pvpython",
    "load_lights",
    "mitsuba_scene",
    "save_lights",
]


#: The parts of the package (see docs/architecture.md), lowest first.
PARTS = ("files", "model", "exchange", "solve", "session", "ui")
#: Modules reachable as attributes (``cv.render.set_scene_lights``), loaded on first use: the
#: name a script uses -> where it lives.
_SUBMODULES = {
    **{part: f".{part}" for part in PARTS},
    **{m: f".files.{m}" for m in ("mesh_file", "picture_file", "safe_io")},
    **{m: f".model.{m}" for m in (
        "appearance", "camera", "material", "mesh", "pixel_probe", "raycast", "render",
        "scene", "scene_lights", "shading", "shadow_map", "spotlight", "strokes",
    )},
    **{m: f".exchange.{m}" for m in ("gltf", "light_file", "mitsuba", "portable", "pvpython")},
    **{m: f".solve.{m}" for m in (
        "backends", "light_sphere", "objective", "problem", "sampling", "solver", "target",
        "visibility",
    )},
    **{m: f".session.{m}" for m in ("designer", "match")},
    **{m: f".ui.{m}" for m in ("overlays", "plotter_component", "viewer", "web", "web_guard")},
    **{m: f".{m}" for m in ("cli", "data", "demo", "errors", "report")},
}  # fmt: skip


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name], __name__), name)
    elif name in _SUBMODULES:
        value = import_module(_SUBMODULES[name], __name__)
    else:
        raise AttributeError(f"module 'crayon_vtk' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip this hook
    return value


def __dir__():
    return __all__
