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

#: Modules owned by other changes of issue 31; only their objects may be PENDING.
OTHERS = ("cli", "errors", "model.scene", "model.mesh", "session.", "solve.solver", "__init__")
#: Issues in files owned by other changes of issue 31, being fixed in the same change:
#: ``(object name without "crayon_vtk.", codes)``. Empty this when they land; add nothing.
_PENDING = (
    ("model.mesh.PreparedMesh.map_input_ids", "PR01 RT01"),
    ("model.mesh.PreparedMesh.n_faces", "GL08"),
    ("model.mesh.PreparedMesh.n_points", "GL08"),
    ("model.scene.Scene", "PR01"),
    ("model.scene.ScenePart", "PR01"),
    ("model.scene.has_shadow_pass", "PR01 RT01"),
    ("model.scene.is_scene_source", "PR01 RT01"),
    ("model.scene.read_parts", "SS06 PR01 RT01"),
    ("model.scene.read_scene", "RT03"),
    ("session.designer.LightDesigner.add_to", "PR01 RT01"),
    ("session.designer.LightDesigner.camera", "RT01"),
    ("session.designer.LightDesigner.can_redo", "GL08"),
    ("session.designer.LightDesigner.can_undo", "GL08"),
    ("session.designer.LightDesigner.clear_strokes", "GL08"),
    ("session.designer.LightDesigner.colors", "RT03"),
    ("session.designer.LightDesigner.default_light", "GL08"),
    ("session.designer.LightDesigner.dofs", "PR01 RT01"),
    ("session.designer.LightDesigner.effects", "PR01 RT01"),
    ("session.designer.LightDesigner.load", "PR01"),
    ("session.designer.LightDesigner.match_image", "PR02"),
    ("session.designer.LightDesigner.paint", "PR01 RT01"),
    ("session.designer.LightDesigner.prepared_part", "SS06 PR01 RT01"),
    ("session.designer.LightDesigner.redo", "RT01"),
    ("session.designer.LightDesigner.refresh_scene", "RT01"),
    ("session.designer.LightDesigner.rendered_lights", "RT01"),
    ("session.designer.LightDesigner.repeat_last", "SS06 PR01 RT01"),
    ("session.designer.LightDesigner.save", "SS06 PR01 RT01"),
    ("session.designer.LightDesigner.set_dofs", "PR01"),
    ("session.designer.LightDesigner.shadow_maps", "SS06 RT01"),
    ("session.designer.LightDesigner.solve", "RT01"),
    ("session.designer.LightDesigner.solve_options", "SS06 PR01 RT01"),
    ("session.designer.LightDesigner.undo", "RT01"),
    ("solve.solver.SolveOptions", "PR01"),
    ("solve.solver.SolveOptions.from_options", "PR01"),
    ("solve.solver.SolveResult", "PR01"),
)
PENDING = frozenset(
    (f"crayon_vtk.{name}", code) for name, codes in _PENDING for code in codes.split()
)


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
    issues = [(c, m) for c, m in _issues(qualname) if (qualname, c) not in PENDING]
    assert not issues, "\n".join(f"{qualname}: {c} {m}" for c, m in issues)


def test_pending_issues_are_still_real_and_only_in_others_files():
    """Every PENDING entry is a current issue (a fixed one must leave), in another's file."""
    stale = sorted(p for p in PENDING if p[1] not in {c for c, _ in _issues(p[0])})
    assert not stale, f"fixed, remove from PENDING: {stale}"
    mine = sorted(n for n, _ in PENDING if not n.removeprefix("crayon_vtk.").startswith(OTHERS))
    assert not mine, f"only other changes' files may be PENDING: {mine}"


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
