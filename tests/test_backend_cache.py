"""The "auto" backend's cache file: a bad one is ignored with one warning, writes are atomic."""

from __future__ import annotations

import json
import os
import threading
import warnings

import pytest

from crayon_vtk import backends


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh cache folder, process cache and warning flag; the cache file's path."""
    monkeypatch.setenv("CRAYON_VTK_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(backends, "_AUTO_CACHE", {})
    monkeypatch.setattr(backends, "_CACHE_WARNED", False, raising=False)
    return backends.cache_file()


def record(choice="numpy", numpy_s=1e-3, gpu_s=2e-3, n=257):
    return {"n": n, "numpy_s": numpy_s, "gpu_s": gpu_s, "choice": choice}


def machine_doc(entry) -> str:
    return json.dumps({backends._machine(): {"512": entry}})


BAD_CACHES = {
    "a list": "[]",
    "a machine holding a string": json.dumps({backends._machine(): "fast"}),
    "a class holding a string": machine_doc("gpu"),
    "a record without choice": machine_doc({"n": 257, "numpy_s": 1.0, "gpu_s": 1.0}),
    "an unknown choice": machine_doc(record(choice="tpu")),
    "seconds as text": machine_doc(record(choice="gpu", numpy_s="slow")),
    "negative seconds": machine_doc(record(gpu_s=-1.0)),
    "a size class that is not a number": json.dumps({backends._machine(): {"big": record()}}),
    "truncated JSON": machine_doc(record())[:-7],
    "not UTF-8": b"\xff\xfe{}",
}


@pytest.mark.parametrize("why", sorted(BAD_CACHES))
def test_a_malformed_cache_is_ignored_with_a_warning(cache, why):
    content = BAD_CACHES[why]
    cache.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.warns(RuntimeWarning, match="ignoring the cache"):
        assert backends._read_cache() == {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert backends._read_cache() == {}  # once a process


def test_a_well_formed_cache_is_read_back(cache):
    cache.write_text(machine_doc(record(choice="gpu", numpy_s=3e-3, gpu_s=1e-3)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert backends._read_cache()[backends._machine()]["512"]["choice"] == "gpu"


def test_a_cache_that_is_a_fifo_or_a_folder_is_ignored_unread(cache, monkeypatch):
    os.mkfifo(cache)
    got = []
    reader = threading.Thread(target=lambda: got.append(backends._read_cache()), daemon=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader.start()
        reader.join(timeout=10)
    if reader.is_alive():
        os.close(os.open(cache, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("reading the cache blocked on a FIFO")
    assert got == [{}]
    os.unlink(cache)
    cache.mkdir()
    monkeypatch.setattr(backends, "_CACHE_WARNED", False, raising=False)
    with pytest.warns(RuntimeWarning, match="not a regular file"):
        assert backends._read_cache() == {}


@pytest.mark.gl
def test_auto_measures_through_a_malformed_cache_and_rewrites_it(gl_context, cache):
    cache.write_text(json.dumps({backends._machine(): []}))
    with pytest.warns(RuntimeWarning, match="ignoring the cache"):
        backend = backends.make_backend("auto", 300)
    assert backend.name in ("numpy", "gpu")
    backend.close()
    stored = json.loads(cache.read_text())[backends._machine()]["512"]  # rewritten, valid
    assert stored["choice"] == backend.name and stored["n"] == backends.timed_size(512)


def test_overlapping_cache_writes_never_show_a_partial_file(cache):
    entries = {f"machine {i}": {str(256 << j): record() for j in range(12)} for i in range(20)}
    bad, stop = [], threading.Event()

    def write(count: int) -> None:
        for _ in range(count):
            backends._write_cache(entries)

    def read() -> None:
        while not stop.is_set():
            try:
                if json.loads(cache.read_bytes()) != entries:
                    bad.append("another document")
            except (OSError, ValueError) as exc:
                bad.append(type(exc).__name__)

    backends._write_cache(entries)
    writers = [threading.Thread(target=write, args=(100,)) for _ in range(3)]
    reader = threading.Thread(target=read)
    reader.start()
    for t in writers:
        t.start()
    for t in writers:
        t.join(timeout=60)
    stop.set()
    reader.join(timeout=60)
    assert bad == [] and sorted(os.listdir(cache.parent)) == [cache.name]
