"""numpydoc's validator over the public API, with the checks pyvista enforces.

The public API: every name in ``crayon_vtk.__all__``, and the public classes and functions of
each module that docs/api.rst documents from (``crayon_vtk.model.scene``, ...); for a class,
also its public methods and properties defined in crayon-vtk (not those inherited from
Python, numpy or VTK).

The checks (:data:`CHECKS`) are pyvista's ``[tool.numpydoc_validation]`` (pyproject.toml of
pyvista 0.4x: ``all`` but the codes listed there), plus ``GL08`` (an object without a
docstring), which pyvista leaves to ruff's D1 rules and crayon-vtk does not run.
"""

from __future__ import annotations

import importlib
import inspect
import os
import re

import pytest

import crayon_vtk

from .conftest import ROOT

if os.environ.get("CI", "").lower() != "true":  # under CI a missing numpydoc fails collection
    pytest.importorskip("numpydoc", reason="needs numpydoc (the dev dependency group)")
import numpydoc.validate as numpydoc_validate  # noqa: E402
from numpydoc.docscrape import get_doc_object  # noqa: E402

#: The codes pyvista does not enforce (its pyproject.toml says why, one line each).
PYVISTA_SKIPS = frozenset(
    "ES01 EX01 GL01 GL02 GL03 GL06 GL07 GL08 GL09 PR03 PR04 PR05 PR06 PR07 PR08 PR09 PR10 "
    "RT02 SA01 SA04 SS05 YD01".split()
)
#: Every code numpydoc knows, less pyvista's skips, plus GL08 (no docstring at all).
CHECKS = frozenset(code for code in numpydoc_validate.ERROR_MSGS if code not in PYVISTA_SKIPS) | {
    "GL08"
}


def _api_modules() -> list[str]:
    """The modules docs/api.rst documents objects from (``crayon_vtk.model.scene``, ...)."""
    text = (ROOT / "docs" / "api.rst").read_text()
    modules = set()
    for dotted in re.findall(r"::\s+(crayon_vtk(?:\.\w+)+)", text):
        modules.add(dotted.rsplit(".", 1)[0])
    return sorted(modules)


def _own_members(cls) -> list[str]:
    """Public methods and properties ``cls`` (or a crayon-vtk base) defines."""
    names = []
    for klass in cls.__mro__:
        if not klass.__module__.startswith("crayon_vtk"):
            continue
        for name, value in vars(klass).items():
            if name.startswith("_") or name in names:
                continue
            if inspect.isfunction(value) or isinstance(value, (property, classmethod)):
                names.append(name)
            elif isinstance(value, staticmethod):
                names.append(name)
    return names


def _objects() -> dict[str, object]:
    """Qualified name -> object for every object of the public API."""
    found: dict[str, object] = {}
    for name in crayon_vtk.__all__:
        obj = getattr(crayon_vtk, name)
        found[f"{obj.__module__}.{obj.__qualname__}"] = obj
    for module_name in _api_modules():
        module = importlib.import_module(module_name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module_name:
                continue
            if inspect.isclass(obj) or inspect.isfunction(obj):
                found[f"{module_name}.{obj.__qualname__}"] = obj
    for qualname, obj in list(found.items()):
        if inspect.isclass(obj):
            for member in _own_members(obj):
                found[f"{qualname}.{member}"] = obj
    return found


class _Validator(numpydoc_validate.Validator):
    """numpydoc's validator, for an object named by its import path.

    numpydoc looks for the ``def`` line of a property to read ``# numpydoc ignore`` comments;
    a property made by a factory (``LightDesigner.scene = _delegate(...)``) has none, and
    numpydoc 1.8-1.11 raises StopIteration there: such a property has no ignore comment.
    """

    def __init__(self, obj_name):
        super().__init__(get_doc_object(numpydoc_validate.Validator._load_obj(obj_name)))

    @property
    def source_file_def_line(self):
        try:
            return super().source_file_def_line
        except StopIteration:
            return None


def validate(qualname: str) -> dict:
    """numpydoc's report on ``qualname`` (``{"errors": [(code, message), ...], ...}``)."""
    return numpydoc_validate.validate(qualname, validator_cls=_Validator)


def _issues(qualname: str) -> list[tuple[str, str]]:
    """``(code, message)`` of every check in :data:`CHECKS` that ``qualname`` fails."""
    result = validate(qualname)
    return [(code, msg) for code, msg in result["errors"] if code in CHECKS]


OBJECTS = sorted(_objects())


def test_the_api_is_collected():
    """The collection reaches every documented module and the designer's mixed-in calls."""
    names = set(OBJECTS)
    assert "crayon_vtk.session.designer.LightDesigner.solve" in names
    assert "crayon_vtk.model.scene.read_scene" in names
    assert "crayon_vtk.files.safe_io.atomic_write" in names
    assert len(names) > 100


@pytest.mark.parametrize("qualname", OBJECTS)
def test_docstring_passes_numpydoc(qualname):
    issues = _issues(qualname)
    assert not issues, "\n".join(f"{qualname}: {c} {m}" for c, m in issues)


def test_the_validator_flags_a_bad_docstring():
    """The checks catch what they are for: an undocumented parameter, no summary period."""
    codes = {code for code, _ in validate(f"{__name__}._bad")["errors"]} & CHECKS
    assert {"PR01", "SS03"} <= codes, codes


def _bad(x, y):
    """Add two numbers

    Parameters
    ----------
    x : float
        The first.

    Returns
    -------
    float
        The sum.
    """
    return x + y
