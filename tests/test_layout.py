"""The package's layout: imports run one way, from the parts that paint down to the files.

Each module's imports (at module level and inside functions) are read with ``ast``. A module
may import its own part and any part below it, never a part above or beside it, so the
numerics (files, model, solve) never pull in a window, Qt or the session.
"""

from __future__ import annotations

import ast
from pathlib import Path

import crayon_vtk

PACKAGE = Path(crayon_vtk.__file__).parent
#: Each part and the parts it may import (errors and data are leaves everyone may use).
MAY_IMPORT = {
    "files": set(),
    "model": {"files"},
    "exchange": {"model", "files"},
    "solve": {"model", "files"},
    "session": {"solve", "exchange", "model", "files"},
    "ui": {"session", "solve", "exchange", "model", "files"},
    "apps": {"ui", "session", "solve", "exchange", "model", "files"},  # cli, demo, __main__
}
LEAVES = {"errors", "data", "glsl"}
#: Modules at the top of the package and the part they belong to.
TOP_LEVEL = {
    "cli": "apps",
    "demo": "apps",
    "__main__": "apps",
    "report": "apps",
    "errors": None,
    "data": None,
}


def _modules():
    return sorted(
        p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE
    )


def _part_of(dotted: list[str]) -> str | None:
    """The part of ``crayon_vtk.<dotted>`` (None: a leaf, or the package root)."""
    if not dotted:
        return "root"
    head = dotted[0]
    if head in MAY_IMPORT:
        return head
    if head in LEAVES:
        return None
    return TOP_LEVEL.get(head, head)


def _imported(path: Path) -> list[tuple[int, list[str]]]:
    """(line, crayon_vtk-relative dotted parts) of every crayon_vtk import in ``path``."""
    own = list(path.relative_to(PACKAGE).with_suffix("").parts)
    package = own[:-1] if path.name != "__init__.py" else own[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = base + (node.module.split(".") if node.module else [])
            elif node.module and node.module.split(".")[0] == "crayon_vtk":
                target = node.module.split(".")[1:]
            else:
                continue
            if not node.module and node.level:  # from . import name: maybe a module
                for alias in node.names:
                    sub = target + [alias.name]
                    known = (
                        PACKAGE.joinpath(*sub).with_suffix(".py").exists()
                        or PACKAGE.joinpath(*sub).is_dir()
                    )
                    out.append((node.lineno, sub if known else target))
            else:
                out.append((node.lineno, target))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "crayon_vtk":
                    out.append((node.lineno, parts[1:]))
    return out


def _violations():
    bad = []
    for path in _modules():
        rel = path.relative_to(PACKAGE).with_suffix("").parts
        here = _part_of(list(rel))
        if here is None or here == "root":
            continue
        for line, target in _imported(path):
            there = _part_of(target)
            if there is None or there == here:
                continue
            if there == "root" or there not in MAY_IMPORT[here]:
                bad.append(
                    f"{path.relative_to(PACKAGE)}:{line} ({here}) imports "
                    f"crayon_vtk.{'.'.join(target)} ({there})"
                )
    return bad


def test_every_module_belongs_to_a_part():
    loose = [
        p.name for p in PACKAGE.glob("*.py") if p.stem not in TOP_LEVEL and p.name != "__init__.py"
    ]
    assert not loose, f"modules outside the parts: {loose}"
    for part in MAY_IMPORT:
        if part != "apps":
            init = PACKAGE / part / "__init__.py"
            assert init.exists() and ast.get_docstring(ast.parse(init.read_text())), part


def test_imports_run_from_higher_parts_to_lower_ones():
    assert _violations() == []


def test_the_check_sees_an_upward_import(tmp_path, monkeypatch):
    """The check itself: a model module that imports the session is reported."""
    fake = tmp_path / "crayon_vtk"
    (fake / "model").mkdir(parents=True)
    (fake / "session").mkdir()
    (fake / "__init__.py").write_text("")
    (fake / "model" / "__init__.py").write_text('"""m."""')
    (fake / "session" / "__init__.py").write_text('"""s."""')
    (fake / "session" / "designer.py").write_text("")
    (fake / "model" / "mesh.py").write_text(
        "def f():\n    from ..session.designer import LightDesigner\n"
    )
    monkeypatch.setitem(globals(), "PACKAGE", fake)
    assert _violations() == [
        "model/mesh.py:2 (model) imports crayon_vtk.session.designer (session)"
    ]


#: No class longer than this many lines (issue 26: one job each).
MAX_CLASS_LINES = 400


def test_no_class_is_longer_than_400_lines():
    long = []
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_CLASS_LINES:
                    long.append(f"{path.relative_to(PACKAGE)}: {node.name} {lines} lines")
    assert long == []
