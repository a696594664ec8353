"""The package type-checks: mypy, with pyproject.toml's ``[tool.mypy]``, finds zero errors.

A user's type checker reads crayon-vtk's annotations (``py.typed``, PEP 561), so they must say
what the code does. mypy runs in-process (``mypy.api.run``) on the source tree, with its cache
in pytest's cache folder: about 11 s cold, 1 s warm.
"""

from __future__ import annotations

import os
import sys

import pytest

from .conftest import ROOT

if os.environ.get("CI", "").lower() != "true":  # under CI a missing mypy fails collection
    pytest.importorskip("mypy", reason="needs mypy (the dev dependency group)")
import mypy.api  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - the dev group's Python is 3.11+
    tomllib = pytest.importorskip("tomli", reason="needs tomllib (3.11) or tomli")

PYPROJECT = ROOT / "pyproject.toml"


def mypy_config() -> dict:
    """pyproject.toml's ``[tool.mypy]`` table (empty without one)."""
    with open(PYPROJECT, "rb") as f:
        return tomllib.load(f).get("tool", {}).get("mypy", {})


def test_mypy_config_is_strict_where_it_counts():
    """Untyped functions are checked too, stale ignores are errors, and no global switch
    hides a missing import: each untyped dependency is named in an override."""
    config = mypy_config()
    assert config.get("check_untyped_defs") is True
    assert config.get("warn_unused_ignores") is True
    assert config.get("python_version") == "3.10"  # the lowest Python pyproject supports
    assert "ignore_missing_imports" not in config
    ignored = {
        module
        for override in config.get("overrides", [])
        if override.get("ignore_missing_imports")
        for module in override["module"]
    }
    assert {"vtkmodules.*", "qtpy.*", "pyvistaqt.*", "trame.*", "wslink.*"} <= ignored
    assert not any(module.startswith("crayon_vtk") for module in ignored)


def test_package_has_no_mypy_errors(request):
    """``mypy`` on crayon_vtk/ with the project's config: exit 0, no ``error:`` line."""
    cache = request.config.cache.mkdir("mypy")
    stdout, stderr, status = mypy.api.run(
        [
            "--config-file",
            str(PYPROJECT),
            "--cache-dir",
            str(cache),
            "--no-error-summary",
            "--hide-error-context",
            str(ROOT / "crayon_vtk"),
        ]
    )
    errors = [line for line in stdout.splitlines() if ": error:" in line]
    assert not stderr.strip(), stderr
    assert errors == [], f"{len(errors)} mypy errors:\n" + "\n".join(errors)
    assert status == 0, stdout
