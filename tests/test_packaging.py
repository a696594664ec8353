"""The wheel carries the GLSL sources and the entry points; the installed package finds them."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out), str(ROOT)],
        check=True,
    )
    (path,) = out.glob("crayon_vtk-*.whl")
    return path


def test_wheel_contains_every_glsl_source(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    sources = sorted(p.name for p in (ROOT / "glsl").glob("*.glsl"))
    assert sources, "no GLSL sources in glsl/"
    packaged = sorted(
        Path(n).name for n in names if n.startswith("crayon_vtk/glsl/") and n.endswith(".glsl")
    )
    assert packaged == sources
    with zipfile.ZipFile(wheel) as z:
        for name in sources:
            assert z.read(f"crayon_vtk/glsl/{name}").decode() == (ROOT / "glsl" / name).read_text()


def test_wheel_declares_entry_points(wheel):
    with zipfile.ZipFile(wheel) as z:
        ep = next(n for n in z.namelist() if n.endswith("entry_points.txt"))
        text = z.read(ep).decode()
    assert (
        "[pyvista.plotter_components]" in text and "crayon = crayon_vtk.plotter_component" in text
    )
    assert "crayon-vtk = crayon_vtk.cli:main" in text


def test_installed_package_loads_its_shaders(tmp_path):
    """Outside the checkout (so the installed distribution is imported), the shader sources load."""
    code = (
        "import crayon_vtk, importlib.resources as r; "
        "print(crayon_vtk.__file__); "
        "print(len(r.files('crayon_vtk.glsl').joinpath('shade_fs.glsl').read_text()))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True
    )
    location, size = out.stdout.split()
    assert int(size) > 500
    assert Path(location).exists()
