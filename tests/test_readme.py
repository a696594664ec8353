"""The README's Python code blocks run, headless, as a user would paste them.

Each ```python block of README.md runs on its own (its own namespace, in a temporary folder
that holds the mesh files it names), offscreen. A block that needs a display or a notebook
kernel is marked in the README by ``<!-- no-test: REASON -->`` on the line right above it
and is skipped with that reason. After a block has run, the check named for it (if any)
asserts on what it left behind: the numbers and pictures a user would look at.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv

from .conftest import ROOT, mesh_path

README = ROOT / "README.md"
#: file names the README's blocks use -> the real mesh given in their place
FILES = {
    "pelvis.ply": "pelvis_left_vhf.ply",
    "femur.ply": "femur_left_vhf.ply",
    "sacrum.ply": "sacrum_vhf.ply",
    "heptoroid.ply": "heptoroid.ply",
}
NO_TEST = re.compile(r"^<!--\s*no-test:\s*(?P<reason>.*?)\s*-->$")
#: the blocks the README may mark no-test: keep this list short and honest
MAY_SKIP = ('pl.show(jupyter_backend="server")',)


@dataclass(frozen=True)
class Block:
    """One fenced ```python block: its first code line's number (1-based), its code and the
    reason of a ``no-test`` marker right above its fence (``None``: it runs)."""

    line: int
    code: str
    skip: str | None


def python_blocks(text: str) -> list[Block]:
    """Every ```python block of a Markdown ``text``, in order.

    Parameters
    ----------
    text : str
        The Markdown source.

    Returns
    -------
    list of Block
    """
    lines = text.splitlines()
    blocks, i = [], 0
    while i < len(lines):
        if lines[i].strip() != "```python":
            i += 1
            continue
        marker = NO_TEST.match(lines[i - 1].strip()) if i else None
        end = lines.index("```", i + 1)
        code = "\n".join(lines[i + 1 : end]) + "\n"
        blocks.append(Block(i + 2, code, marker["reason"] if marker else None))
        i = end + 1
    return blocks


BLOCKS = python_blocks(README.read_text(encoding="utf-8"))


def run_block(block: Block, folder: Path) -> dict:
    """Run ``block`` in ``folder`` with the mesh files it names; its namespace afterwards."""
    for name, real in FILES.items():
        if f'"{name}"' in block.code:
            (folder / name).symlink_to(mesh_path(real))
    namespace = {"__name__": "__main__"}
    # the file name makes a traceback point at the README's line
    exec(compile(block.code, f"{README}:{block.line}", "exec"), namespace)  # noqa: S102
    return namespace


def model_pixels(img: np.ndarray, background) -> np.ndarray:
    """(h, w) bool: the pixels of ``img`` (h, w, 3) that differ from ``background`` (3,)."""
    img = np.asarray(img)[..., :3].astype(float)
    return np.any(np.abs(img - np.asarray(background, dtype=float)) > 2, axis=-1)


def check_script(ns: dict, folder: Path) -> None:
    """The script: both strokes met, the after picture shows the new rig, the file loads."""
    res = ns["res"]
    assert res.compliance["bright"] >= 0.8 and res.compliance["dark"] >= 0.8, res.compliance
    before, after = ns["before"], ns["after"]
    background = before[0, 0]
    model = model_pixels(before, background)
    change = np.abs(after.astype(float) - before)[model].mean()
    assert change > 1.0, f"the after picture is the old one (mean change {change:.3f}/255)"
    assert len(cv.load_lights(folder / "rig.json")) == len(ns["lights"]) >= 2


def check_component(ns: dict, folder: Path) -> None:
    """plotter.crayon: the replayed stroke was met; disable() gave back the light kit."""
    d, p, res = ns["d"], ns["p"], ns["res"]
    assert res.compliance["bright"] >= 0.8, res.compliance
    assert d.lights != [d.default_light()], "the solve changed no light"
    kit = [light.light_type for light in p.renderer.lights]
    assert kit == [pv.Light.HEADLIGHT] + 4 * [pv.Light.CAMERA_LIGHT], kit


def check_scene(ns: dict, folder: Path) -> None:
    """The scene: three parts, the sacrum where its matrix put it, a light added."""
    d, sacrum = ns["d"], ns["sacrum"]
    assert set(np.unique(d.mesh["crayon_part"])) == {0, 1, 2}
    moved = d.mesh.points[d.mesh["crayon_part"] == 2]
    offset = moved.mean(axis=0) - np.asarray(sacrum.points).mean(axis=0)
    np.testing.assert_allclose(offset, (0.12, 0.0, -0.02), atol=0.01)
    assert ns["d"].colors().shape == (d.mesh.n_points, 3)
    assert any(light.positional for light in ns["p"].renderer.lights)


def check_shadows(ns: dict, folder: Path) -> None:
    """Shadows: followed from the plotter (d), forced on a mesh (forced)."""
    assert ns["d"].shadows is True and ns["forced"].shadows is True


def check_match(ns: dict, folder: Path) -> None:
    """match_image: the error to the picture fell, by the rounds it reports."""
    history = ns["res"].history
    assert len(history) >= 2 and history[-1] < 0.7 * history[0], history


def check_rigs(ns: dict, folder: Path) -> None:
    """Rigs out: a physical rig, its glTF lights, a pvpython script, a path-traced picture."""
    import json

    d = ns["d"]
    assert all(s.intensity >= 0 for s in d.lights) and len(d.lights) >= 1
    doc = json.loads((folder / "pelvis.gltf").read_text())
    lights = doc["extensions"]["KHR_lights_punctual"]["lights"]
    assert len(lights) == len(d.lights)
    compile((folder / "rig.py").read_text(), "rig.py", "exec")
    picture = ns["picture"]
    assert picture.shape == (96, 96, 4) and np.isfinite(picture).all()
    assert picture[..., 3].mean() > 0.05  # the model covers part of the view


#: a line that names the block -> what to assert after it ran
CHECKS = {
    'd = cv.LightDesigner("pelvis.ply", material=': check_script,
    "d = p.crayon.enable(mesh)": check_component,
    "d = p.crayon.enable()": check_scene,
    "p.enable_shadows()": check_shadows,
    "res = match_image(": check_match,
    'cv.export_gltf(d, "pelvis.gltf"': check_rigs,
}


def test_marker_applies_to_the_next_block_only():
    text = "intro\n<!-- no-test: needs a notebook -->\n```python\na = 1\n```\n\n```python\nb\n```\n"
    first, second = python_blocks(text)
    assert (first.line, first.code, first.skip) == (4, "a = 1\n", "needs a notebook")
    assert (second.line, second.skip) == (8, None)


def test_skips_are_few_and_named():
    skipped = [b for b in BLOCKS if b.skip is not None]
    assert len(BLOCKS) >= 6
    for block in skipped:
        assert block.skip, f"README.md:{block.line}: a no-test marker without a reason"
        assert any(s in block.code for s in MAY_SKIP), f"README.md:{block.line} is skipped"


def test_every_check_names_one_running_block():
    for key in CHECKS:
        hits = [b.line for b in BLOCKS if key in b.code and b.skip is None]
        assert len(hits) == 1, f"check {key!r} matches README blocks at lines {hits}"


@pytest.mark.gl
@pytest.mark.parametrize("block", BLOCKS, ids=[f"README.md:{b.line}" for b in BLOCKS])
def test_readme_block_runs(block, tmp_path, monkeypatch):
    if block.skip is not None:
        pytest.skip(f"README.md:{block.line}: {block.skip}")
    monkeypatch.chdir(tmp_path)
    try:
        ns = run_block(block, tmp_path)
        for key, check in CHECKS.items():
            if key in block.code:
                check(ns, tmp_path)
    finally:
        pv.close_all()
