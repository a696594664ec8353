"""Lights files: atomic saves, one light limit for save and load, bounded reads."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from crayon_vtk import LightFileError, Spotlight, load_lights, save_lights
from crayon_vtk.exchange.light_file import MAX_FILE_BYTES, MAX_LIGHTS, load_fixed_lights
from crayon_vtk.files.safe_io import atomic_write, read_regular
from crayon_vtk.model.scene_lights import FixedLight

from .conftest import ROOT

#: Lights per stress rig: about 9 kB of JSON, more than one small write.
STRESS_LIGHTS = 30


def rig(tag: int, n: int = 2) -> list[Spotlight]:
    """``n`` spotlights whose first x coordinate is ``tag`` (which rig a load returned)."""
    return [
        Spotlight(position=(float(tag), 1.0, 3.0 + i), focal_point=(0, 0, 0), intensity=0.5)
        for i in range(n)
    ]


def fixed(n: int) -> list[FixedLight]:
    return [FixedLight("camera", (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), True, 0.3, (1, 1, 1))] * n


# -- one limit for save and load ---------------------------------------------------------------
def test_save_refuses_more_lights_than_load_reads(tmp_path):
    path = tmp_path / "rig.json"
    save_lights(path, rig(1, MAX_LIGHTS))  # the limit itself is fine, both ways
    assert len(load_lights(path)) == MAX_LIGHTS
    with pytest.raises(LightFileError, match=f"{MAX_LIGHTS + 1} lights exceed the limit"):
        save_lights(path, rig(2, MAX_LIGHTS + 1))
    assert load_lights(path) == rig(1, MAX_LIGHTS)  # the refused save changed nothing


def test_save_refuses_more_fixed_lights_than_load_reads(tmp_path):
    path = tmp_path / "rig.json"
    save_lights(path, rig(1), fixed_lights=fixed(MAX_LIGHTS))
    assert len(load_fixed_lights(path)) == MAX_LIGHTS
    with pytest.raises(LightFileError, match=f"{MAX_LIGHTS + 1} fixed lights exceed"):
        save_lights(tmp_path / "new.json", rig(1), fixed_lights=fixed(MAX_LIGHTS + 1))
    assert not (tmp_path / "new.json").exists()


def test_save_refuses_a_fixed_light_load_would_refuse(tmp_path):
    moon = FixedLight("moon", (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), True, 0.3, (1, 1, 1))
    with pytest.raises(LightFileError, match="fixed light 0 is malformed"):
        save_lights(tmp_path / "rig.json", rig(1), fixed_lights=[moon])
    nan = FixedLight("scene", (0.0, float("nan"), 1.0), (0.0, 0.0, 0.0), True, 0.3, (1, 1, 1))
    with pytest.raises(LightFileError, match="not writable as JSON"):
        save_lights(tmp_path / "rig.json", rig(1), fixed_lights=[nan])
    assert os.listdir(tmp_path) == []


def test_a_fixed_light_that_is_not_an_object_is_refused_by_name(tmp_path):
    path = tmp_path / "rig.json"
    save_lights(path, rig(1), fixed_lights=fixed(1))
    doc = json.loads(path.read_text())
    doc["fixed_lights"] = [7]
    path.write_text(json.dumps(doc))
    with pytest.raises(LightFileError, match="fixed light 0 is malformed"):
        load_fixed_lights(path)


# -- atomic saves ---------------------------------------------------------------------------------
def test_save_keeps_the_mode_of_an_existing_file(tmp_path):
    path = tmp_path / "rig.json"
    path.write_text("{}")
    path.chmod(0o600)
    save_lights(path, rig(1))
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_lights(path) == rig(1)


def test_a_new_file_gets_the_umask_mode_not_mkstemps(tmp_path):
    old = os.umask(0o027)
    try:
        save_lights(tmp_path / "rig.json", rig(1))
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "rig.json").stat().st_mode) == 0o640


def test_save_through_a_symlink_replaces_its_target(tmp_path):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "rig.json"
    save_lights(target, rig(1))
    link = tmp_path / "link.json"
    link.symlink_to(target)
    save_lights(link, rig(2))
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert load_lights(target) == rig(2)
    assert sorted(os.listdir(tmp_path / "real")) == ["rig.json"]


def test_a_failed_save_leaves_no_temporary_file(tmp_path):
    folder = tmp_path / "rig.json"
    folder.mkdir()  # os.replace cannot put a file over a folder
    with pytest.raises(OSError):
        save_lights(folder, rig(1))
    assert os.listdir(tmp_path) == ["rig.json"] and os.listdir(folder) == []
    with pytest.raises(OSError):
        atomic_write(tmp_path / "missing" / "rig.json", b"x")  # no folder to write in
    assert os.listdir(tmp_path) == ["rig.json"]


STRESS_WORKER = r"""
import json, sys
from crayon_vtk import Spotlight, load_lights, save_lights, LightFileError

path, first, count, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])

def rig(tag):
    return [Spotlight(position=(float(tag), 1.0, 3.0 + i), focal_point=(0, 0, 0), intensity=0.5)
            for i in range(n)]

bad = []
for tag in range(first, first + count):
    try:
        save_lights(path, rig(tag))
    except Exception as exc:
        bad.append(f"save {tag}: {type(exc).__name__}: {exc}")
    try:
        got = load_lights(path)
        if got != rig(int(got[0].position[0])):
            bad.append(f"load after {tag}: not a saved rig")
    except Exception as exc:
        bad.append(f"load after {tag}: {type(exc).__name__}: {exc}")
print(json.dumps(bad))
"""


def _stress_thread(path: Path, first: int, count: int, bad: list) -> None:
    for tag in range(first, first + count):
        try:
            save_lights(path, rig(tag, STRESS_LIGHTS))
        except Exception as exc:  # a save that fails on a neighbour's rename counts as bad
            bad.append(f"save {tag}: {type(exc).__name__}: {exc}")
        try:
            got = load_lights(path)
            if got != rig(int(got[0].position[0]), STRESS_LIGHTS):
                bad.append(f"load after {tag}: not a saved rig")
        except Exception as exc:
            bad.append(f"load after {tag}: {type(exc).__name__}: {exc}")


def test_overlapping_saves_and_loads_see_whole_rigs_only(tmp_path):
    """1,000 saves and 1,000 loads of one path from 4 threads and 2 processes at once."""
    path = tmp_path / "rig.json"
    save_lights(path, rig(0, STRESS_LIGHTS))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", STRESS_WORKER, str(path), str(first), "250", str(STRESS_LIGHTS)],
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        for first in (1000, 2000)
    ]
    bad: list[str] = []
    threads = [
        threading.Thread(target=_stress_thread, args=(path, 1 + 125 * i, 125, bad))
        for i in range(4)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not any(t.is_alive() for t in threads), "a save or load hung"
    for proc in procs:
        out, _ = proc.communicate(timeout=60)
        assert proc.returncode == 0
        bad += json.loads(out.strip().splitlines()[-1])
    assert bad == [], f"{len(bad)} bad saves/loads, first: {bad[:3]}"
    assert load_lights(path) == rig(int(load_lights(path)[0].position[0]), STRESS_LIGHTS)
    assert os.listdir(tmp_path) == ["rig.json"]  # no temporary file left behind


# -- bounded reads --------------------------------------------------------------------------------
def test_load_refuses_a_fifo_without_blocking(tmp_path):
    fifo = tmp_path / "rig.json"
    os.mkfifo(fifo)
    errors: list = []

    def load() -> None:
        try:
            load_lights(fifo)
        except Exception as exc:
            errors.append(exc)

    thread = threading.Thread(target=load, daemon=True)
    thread.start()
    thread.join(timeout=10)
    if thread.is_alive():  # unblock the reader before failing
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        thread.join(timeout=10)
        pytest.fail("load_lights blocked on a FIFO")
    assert len(errors) == 1 and isinstance(errors[0], LightFileError)
    assert "not a regular file" in str(errors[0])


DEV_ZERO = r"""
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))  # the old read filled memory
from crayon_vtk import load_lights, LightFileError
try:
    load_lights("/dev/zero")
except LightFileError as exc:
    print("refused:", exc)
"""


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_load_refuses_dev_zero_unread():
    out = subprocess.run(
        [sys.executable, "-c", DEV_ZERO],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert out.returncode == 0, out.stderr[-500:]
    assert "refused: /dev/zero: not a regular file" in out.stdout


def test_load_refuses_an_oversized_file_and_a_directory(tmp_path):
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (MAX_FILE_BYTES + 1))
    with pytest.raises(LightFileError, match="exceed the limit"):
        load_lights(big)
    with pytest.raises(LightFileError, match="not a regular file"):
        load_lights(tmp_path)
    with pytest.raises(LightFileError, match="cannot read"):
        load_lights(tmp_path / "missing.json")


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="no /proc")
def test_read_stops_past_the_limit_whatever_stat_says():
    # /proc files are regular files that stat as 0 bytes and hold more
    assert os.stat("/proc/self/maps").st_size == 0
    with pytest.raises(LightFileError, match="more than 100 bytes"):
        read_regular("/proc/self/maps", 100, LightFileError)
    assert len(read_regular("/proc/self/maps", 1 << 24)) > 100
