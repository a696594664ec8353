"""crayon-vtk: sketch-guided inverse lighting for PyVista/VTK.

Paint where a mesh should be brighter or darker; get positional spotlights back.
"""

from .designer import LightDesigner
from .errors import (
    BackendUnavailableError,
    CrayonError,
    InvalidArgumentError,
    InvalidLightError,
    InvalidMaterialError,
    InvalidMeshError,
    InvalidStrokeError,
    LightFileError,
    SolveError,
)
from .light_file import load_lights, save_lights
from .material import Material
from .mesh import PreparedMesh
from .shading import Effects
from .solver import SolveOptions, SolveResult
from .spotlight import Spotlight

__version__ = "0.1.0"

__all__ = [
    "BackendUnavailableError",
    "CrayonError",
    "Effects",
    "InvalidArgumentError",
    "InvalidLightError",
    "InvalidMaterialError",
    "InvalidMeshError",
    "InvalidStrokeError",
    "LightDesigner",
    "LightFileError",
    "Material",
    "PreparedMesh",
    "SolveError",
    "SolveOptions",
    "SolveResult",
    "Spotlight",
    "load_lights",
    "save_lights",
]
