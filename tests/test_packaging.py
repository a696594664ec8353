"""The wheel carries the GLSL sources and the entry points; the installed package finds them.

The wheel is built from a clone made with ``core.symlinks=false`` (as on Windows), so a
symlink anywhere in the package layout would arrive as a text file and fail these tests.
"""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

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
