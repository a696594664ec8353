"""The wheel carries the GLSL sources and the entry points; the installed package finds them.

The wheel is built from a clone made with ``core.symlinks=false`` (as on Windows), so a
symlink anywhere in the package layout would arrive as a text file and fail these tests.
"""

import ast
import email.message
import email.parser
import importlib.metadata
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
SHADERS = ROOT / "crayon_vtk" / "glsl"


def _git(*args, cwd=ROOT) -> str:
    return subprocess.run(
        ["git", *args], cwd=cwd, capture_output=True, text=True, check=True
    ).stdout


@pytest.fixture(scope="module")
def symlink_free_clone(tmp_path_factory) -> Path:
    """A clone of this checkout's HEAD with ``core.symlinks=false``."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        reason = "not a git checkout: cannot clone it without symlinks"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(reason + "; CI=true requires one")
        pytest.skip(reason)
    dest = tmp_path_factory.mktemp("clone") / "crayon-vtk"
    subprocess.run(
        ["git", "clone", "-q", "-c", "core.symlinks=false", str(ROOT), str(dest)], check=True
    )
    return dest


@pytest.fixture(scope="module")
def wheel(symlink_free_clone, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out)]
        + [str(symlink_free_clone)],
        check=True,
    )
    (path,) = out.glob("crayon_vtk-*.whl")
    return path


def test_no_symlinks_are_tracked():
    """Git stores a symlink as mode 120000; none may be part of the project."""
    links = [line for line in _git("ls-files", "-s").splitlines() if line.startswith("120000")]
    assert links == []


def test_shaders_are_real_files_inside_the_package():
    sources = sorted(SHADERS.glob("*.glsl"))
    assert {p.name for p in sources} >= {"shade_fs.glsl", "reduce_fs.glsl", "grad_fs.glsl"}
    assert not SHADERS.is_symlink() and not any(p.is_symlink() for p in sources)


def test_wheel_contains_every_glsl_source(wheel, symlink_free_clone):
    names = zipfile.ZipFile(wheel).namelist()
    glsl = symlink_free_clone / "crayon_vtk" / "glsl"
    sources = sorted(p.name for p in glsl.glob("*.glsl"))
    assert len(sources) >= 3, "no GLSL sources in the clone's crayon_vtk/glsl/"
    packaged = sorted(
        Path(n).name for n in names if n.startswith("crayon_vtk/glsl/") and n.endswith(".glsl")
    )
    assert packaged == sources
    with zipfile.ZipFile(wheel) as z:
        for name in sources:
            text = z.read(f"crayon_vtk/glsl/{name}").decode()
            assert text == (glsl / name).read_text()
            # fragment programs have a main; the rest are spliced into them (cos_power.glsl)
            assert ("void main()" in text) == name.endswith("_fs.glsl"), name


def test_wheel_declares_entry_points(wheel):
    with zipfile.ZipFile(wheel) as z:
        ep = next(n for n in z.namelist() if n.endswith("entry_points.txt"))
        text = z.read(ep).decode()
    assert (
        "[pyvista.plotter_components]" in text
        and "crayon = crayon_vtk.ui.plotter_component" in text
    )
    assert "crayon-vtk = crayon_vtk.cli:main" in text


def test_installed_wheel_loads_its_shaders(wheel, tmp_path):
    """The wheel unpacked on its own (no checkout on the path) finds its shader sources."""
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = (
        "import crayon_vtk, importlib.resources as r; "
        "print(crayon_vtk.__file__); "
        "print(len(r.files('crayon_vtk.glsl').joinpath('shade_fs.glsl').read_text()))"
    )
    env = dict(os.environ, PYTHONPATH=str(site))
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    location, size = out.stdout.split()
    assert Path(location).is_relative_to(site)
    assert int(size) > 500


# --- the wheel's metadata (PEP 639 licence, classifiers, URLs, one version, extras) ---

#: Tools for working on crayon-vtk: they belong in the dev dependency group, never in an extra.
DEV_TOOLS = {"ruff", "mypy", "numpydoc", "black", "flake8", "pre-commit", "pylint"}
PROJECT_URL = "https://github.com/crayon-vtk/crayon-vtk"


@pytest.fixture(scope="module")
def metadata(wheel) -> email.message.Message:
    """The wheel's ``*.dist-info/METADATA``, parsed (core metadata is an RFC 822 message)."""
    with zipfile.ZipFile(wheel) as z:
        (name,) = [n for n in z.namelist() if n.endswith(".dist-info/METADATA")]
        return email.parser.Parser().parsestr(z.read(name).decode())


def _pyproject(checkout: Path) -> dict:
    tomllib = pytest.importorskip("tomllib", reason="reading TOML needs Python 3.11")
    return tomllib.loads((checkout / "pyproject.toml").read_text())


def _requirements(metadata) -> list[Requirement]:
    return [Requirement(r) for r in metadata.get_all("Requires-Dist") or []]


def _extra_names(metadata) -> dict[str, set[str]]:
    """Extra -> the canonical names of the distributions it adds."""
    out = {extra: set() for extra in metadata.get_all("Provides-Extra") or []}
    for req in _requirements(metadata):
        for extra in out:
            if req.marker is not None and req.marker.evaluate({"extra": extra}):
                out[extra].add(canonicalize_name(req.name))
    return out


def test_wheel_ships_the_licence_file_and_py_typed(wheel, symlink_free_clone, metadata):
    names = zipfile.ZipFile(wheel).namelist()
    assert "crayon_vtk/py.typed" in names  # PEP 561: type checkers read the annotations
    licences = [n for n in names if n.endswith(".dist-info/licenses/LICENSE")]
    assert len(licences) == 1, names
    text = zipfile.ZipFile(wheel).read(licences[0]).decode()
    assert text == (symlink_free_clone / "LICENSE").read_text()
    assert text.startswith("MIT License")
    assert "Copyright (c) 2026 the crayon-vtk developers" in text
    assert metadata.get_all("License-File") == ["LICENSE"]


def test_wheel_declares_an_spdx_licence_expression(metadata):
    """PEP 639: Metadata-Version 2.4, ``License-Expression: MIT``, no legacy licence fields."""
    assert Version(metadata["Metadata-Version"]) >= Version("2.4")
    assert metadata["License-Expression"] == "MIT"
    assert metadata["License"] is None
    assert not [c for c in metadata.get_all("Classifier") if c.startswith("License ::")]


def test_wheel_classifiers_cover_typing_topic_os_and_python(metadata):
    classifiers = set(metadata.get_all("Classifier"))
    assert {
        "Typing :: Typed",
        "Topic :: Scientific/Engineering :: Visualization",
        "Operating System :: OS Independent",
    } <= classifiers
    prefix = "Programming Language :: Python :: 3."
    minors = sorted(int(c[len(prefix) :]) for c in classifiers if c.startswith(prefix))
    requires = SpecifierSet(metadata["Requires-Python"])
    # every listed Python is allowed, the oldest allowed is listed, and so is CI's 3.11
    assert minors and all(f"3.{m}" in requires for m in minors)
    assert f"3.{minors[0] - 1}" not in requires and 11 in minors
    assert minors == list(range(minors[0], minors[-1] + 1))  # no gaps
    assert metadata["Keywords"] and "pyvista" in metadata["Keywords"].split(",")


def test_wheel_names_the_project_urls(metadata):
    urls = dict(u.split(", ", 1) for u in metadata.get_all("Project-URL") or [])
    assert set(urls) >= {"Documentation", "Source", "Issues"}
    assert urls["Source"] == PROJECT_URL and urls["Issues"] == PROJECT_URL + "/issues"
    assert all(u.startswith(PROJECT_URL) for u in urls.values())


def test_one_version_source_read_by_the_build_and_the_package(
    wheel, symlink_free_clone, metadata, tmp_path
):
    """pyproject.toml writes no version of its own; the wheel's equals ``__version__``."""
    project = _pyproject(symlink_free_clone)["project"]
    assert "version" not in project and "version" in project["dynamic"]
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = (
        "import crayon_vtk, importlib.metadata as m; "
        "print(crayon_vtk.__version__, m.version('crayon-vtk'))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=dict(os.environ, PYTHONPATH=str(site)),
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.split() == [metadata["Version"]] * 2
    assert Version(metadata["Version"]) >= Version("0.1.0")


def test_vtk_is_pinned_to_a_tested_range_that_holds_the_vtk_in_use(metadata):
    """shadow_map.py mirrors VTK internals: a lower and an upper bound, and this VTK inside."""
    (vtk,) = [r for r in _requirements(metadata) if r.name == "vtk"]
    operators = {s.operator for s in vtk.specifier}
    assert ">=" in operators and "<" in operators, str(vtk.specifier)
    assert vtk.specifier.contains(importlib.metadata.version("vtk"))


def test_qt_extras_go_through_qtpy_with_a_binding_each(metadata):
    extras = _extra_names(metadata)
    assert extras["qt"] >= {"pyvistaqt", "qtpy", "pyqt6"} and "pyside6" not in extras["qt"]
    assert extras["pyside6"] >= {"pyvistaqt", "qtpy", "pyside6"}
    assert "pyqt6" not in extras["pyside6"]
    # the binding is the user's choice only if no module imports one itself
    direct = []
    for path in (ROOT / "crayon_vtk").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom):
                modules = [node.module or ""]
            elif isinstance(node, ast.Import):
                modules = [a.name for a in node.names]
            else:
                continue
            direct += [f"{path.name}: {m}" for m in modules if m.startswith(("PyQt", "PySide"))]
    assert direct == []


def test_no_dev_tool_in_any_extra_and_the_dev_group_has_them(metadata, symlink_free_clone):
    extras = _extra_names(metadata)
    assert {"qt", "pyside6", "web", "test"} <= set(extras)
    assert {e: n & DEV_TOOLS for e, n in extras.items() if n & DEV_TOOLS} == {}
    assert {"pytest", "pytest-qt", "pytest-xvfb", "hypothesis", "build"} <= extras["test"]
    groups = _pyproject(symlink_free_clone)["dependency-groups"]
    dev = {canonicalize_name(Requirement(r).name): Requirement(r) for r in groups["dev"]}
    assert set(dev) >= {"ruff", "mypy", "numpydoc"}
    assert dev["mypy"].specifier.contains("1.10") and not dev["mypy"].specifier.contains("1.9")
    assert dev["numpydoc"].specifier.contains("1.8")
    assert not dev["numpydoc"].specifier.contains("1.7")
