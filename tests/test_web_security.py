"""The served page refuses hostile websocket messages: a real server, a real websocket client.

The server runs ``crayon_vtk.ui.web.serve`` in a subprocess on 127.0.0.1 at a free port, so a crash
shows as a dead process. On SIGUSR1 it writes a snapshot (trame state, the designer's pending
strokes and lights, the render window's size, the adapter's refusal counts) that the tests
compare before and after. The client speaks wslink's protocol (msgpack in chunks) with aiohttp.
"""

import asyncio
import json
import math
import os
import queue
import random
import signal
import subprocess
import sys
import threading
import time
from urllib.parse import parse_qs, urlsplit

import pytest

if os.environ.get("CI", "").lower() != "true":  # under CI a missing web extra fails collection
    pytest.importorskip("trame_rca", reason="needs the web extra")

import aiohttp  # noqa: E402
import msgpack  # noqa: E402
import pyvista as pv  # noqa: E402
from wslink.chunking import UnChunker, generate_chunks  # noqa: E402

from crayon_vtk.errors import WebMessageError  # noqa: E402
from crayon_vtk.ui.web_guard import (  # noqa: E402
    MAX_PIXELS,
    DragLock,
    clean_event,
    clean_size,
    clean_state_changes,
    exposure_warning,
    origin_allowed,
)

from .conftest import ROOT  # noqa: E402

W, H = 800, 600  # the served view (web.VIEW_SIZE)
NAN, INF = float("nan"), float("inf")
HARNESS = r"""
import asyncio, json, os, signal, sys
from crayon_vtk import web

def snapshot(app, out):
    d = app.plotter.crayon.designer
    data = {
        "state": json.loads(json.dumps(app.state.to_dict(), default=repr)),
        "strokes": [[s.pen, s.ids.tolist()] for s in d.pending_strokes],
        "lights": [s.to_dict() for s in d.lights],
        "window": list(app.plotter.render_window.GetSize()),
        "radius": app.plotter.crayon.radius_px,
        "refused": dict(getattr(app.adapter, "refused", {})),
    }
    with open(out + ".tmp", "w") as f:
        json.dump(data, f)
    os.replace(out + ".tmp", out)

def ready(app):
    loop = asyncio.get_running_loop()
    loop.add_signal_handler(signal.SIGUSR1, snapshot, app, sys.argv[2])
    print("harness ready", flush=True)  # SIGUSR1 would end the process before this

web.serve(sys.argv[1], host="127.0.0.1", port=0, ready=ready)
"""


class Server:
    """The subprocess: ``url``, ``port``, ``secret``, ``origin``; ``snapshot()``; ``alive``."""

    def __init__(self, tmp):
        mesh = tmp / "sphere.ply"
        pv.Sphere(theta_resolution=60, phi_resolution=60).save(mesh)
        (tmp / "harness.py").write_text(HARNESS)
        self._snap = str(tmp / "snapshot.json")
        self.proc = subprocess.Popen(
            [sys.executable, str(tmp / "harness.py"), str(mesh), self._snap],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.log: list[str] = []
        lines: queue.Queue = queue.Queue()

        def pump():
            for line in self.proc.stdout:
                self.log.append(line)
                lines.put(line)

        threading.Thread(target=pump, daemon=True).start()
        deadline, self.url, ready = time.monotonic() + 90, None, False
        while not ready and time.monotonic() < deadline and self.proc.poll() is None:
            try:
                line = lines.get(timeout=1)
            except queue.Empty:
                continue
            if "serving on " in line:
                self.url = line.split("serving on ")[1].strip()
            ready = ready or "harness ready" in line
        if self.url is None or not ready:
            self.stop()
            pytest.fail("the server printed no URL:\n" + "".join(self.log))
        parts = urlsplit(self.url)
        self.port = parts.port
        # the URL carries the session's secret; without one, trame's public default
        self.secret = parse_qs(parts.query).get("secret", ["wslink-secret"])[0]
        self.origin = f"http://127.0.0.1:{self.port}"

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def snapshot(self) -> dict:
        if os.path.exists(self._snap):
            os.remove(self._snap)
        assert self.alive, "server died:\n" + "".join(self.log[-30:])
        os.kill(self.proc.pid, signal.SIGUSR1)
        deadline = time.monotonic() + 15
        while not os.path.exists(self._snap):
            assert time.monotonic() < deadline and self.alive, "no snapshot"
            time.sleep(0.05)
        with open(self._snap) as f:
            return json.load(f)

    def stop(self):
        if self.alive:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("web-security"))
    yield s
    s.stop()


class Client:
    """One websocket connection speaking wslink: ``hello``, ``call``, ``send_raw``."""

    def __init__(self, session, ws):
        self.session, self.ws = session, ws
        self._n = 0
        self._unchunker = UnChunker()
        self._unchunker.set_max_message_size(1 << 31)

    @classmethod
    async def open(cls, server, *, secret=None, origin=None, hello=True):
        session = aiohttp.ClientSession()
        try:
            ws = await session.ws_connect(
                f"ws://127.0.0.1:{server.port}/ws",
                origin=server.origin if origin is None else origin or None,
                max_msg_size=0,
                timeout=aiohttp.ClientWSTimeout(ws_receive=10, ws_close=5),
            )
        except BaseException:
            await session.close()
            raise
        client = cls(session, ws)
        if hello:
            reply = await client.hello(server.secret if secret is None else secret)
            if "error" in reply:
                await client.close()
                raise PermissionError(reply["error"])
        return client

    async def close(self):
        await self.ws.close()
        await self.session.close()

    async def send(self, message: dict) -> None:
        for chunk in generate_chunks(msgpack.packb(message), 4 << 20):
            await self.ws.send_bytes(chunk)

    async def send_raw(self, frame: bytes) -> None:
        await self.ws.send_bytes(frame)

    async def _reply(self, rpc_id, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = await self.ws.receive(timeout=max(0.05, deadline - time.monotonic()))
            if msg.type != aiohttp.WSMsgType.BINARY:
                raise ConnectionError(f"websocket {msg.type.name}")
            full = self._unchunker.process_chunk(msg.data)
            if full is not None and full.get("id") == rpc_id:
                return full
        raise TimeoutError(rpc_id)

    async def hello(self, secret) -> dict:
        rpc_id = "system:c0:0"
        msg = {
            "wslink": "1.0",
            "id": rpc_id,
            "method": "wslink.hello",
            "args": [{"secret": secret}],
        }
        await self.send({**msg, "kwargs": {}})
        return await self._reply(rpc_id, 10)

    async def call(self, method, args=(), kwargs=None, timeout=10) -> dict:
        self._n += 1
        rpc_id = f"rpc:test:{self._n}"
        msg = {"wslink": "1.0", "id": rpc_id, "method": method, "args": list(args)}
        await self.send({**msg, "kwargs": kwargs or {}})
        return await self._reply(rpc_id, timeout)

    async def event(self, event: dict) -> dict:
        return await self.call("trame.rca.event", ["crayon", "anonymous", event])


def refused(reply: dict) -> bool:
    """A reply that says no: a wslink error or the guard's ``{"refused": ...}``."""
    result = reply.get("result")
    return "error" in reply or (isinstance(result, dict) and "refused" in result)


def pointer(kind, x, y, down=False, **fields) -> dict:
    """A pointer event as trame-rca's page sends it (captured from Chromium)."""
    left = int(down or kind == "LeftButtonPress")
    event = {"w": W, "h": H, "type": kind, "action": "down" if left else "up", "x": x, "y": y}
    event.update(buttonLeft=left, buttonMiddle=0, buttonRight=0)
    event.update(shiftKey=0, altKey=0, ctrlKey=0, metaKey=0, **fields)
    return event


def drag_events(y, xs) -> list[dict]:
    return (
        [pointer("LeftButtonPress", xs[0], y)]
        + [pointer("MouseMove", x, y, down=True) for x in xs[1:]]
        + [pointer("LeftButtonRelease", xs[-1], y)]
    )


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 120))


# -- the guard's pure checks ------------------------------------------------------------------


@pytest.mark.parametrize(
    "field, value",
    [("x", "abc"), ("x", None), ("x", [1]), ("w", "big"), ("x", True), ("y", NAN), ("x", -1)]
    + [("x", W + 1), ("h", 0), ("w", 5000), ("shiftKey", 2), ("ctrlKey", "1"), ("type", "Tap")],
)
def test_a_mangled_pointer_field_is_refused_by_name(field, value):
    event = pointer("MouseMove", 10, 20)
    with pytest.raises(WebMessageError, match=field if field != "type" else "event type"):
        clean_event({**event, field: value})


def test_a_clean_event_has_only_known_fields_and_a_release_ends_on_the_edge():
    clean = clean_event({**pointer("MouseMove", 10, 20), "evil": "x" * 1000})
    assert set(clean) == {
        "type",
        "x",
        "y",
        "w",
        "h",
        "shiftKey",
        "altKey",
        "ctrlKey",
        "metaKey",
    } | {
        "buttonLeft",
        "buttonMiddle",
        "buttonRight",
    }
    release = clean_event(pointer("LeftButtonRelease", -30, H + 40))
    assert (release["x"], release["y"]) == (0.0, H)
    assert clean_event({"type": "StartInteractionEvent"}) is None
    assert clean_event({"type": "KeyDown", "key": "Enter", "pokedRenderer": 1}) == {
        "type": "KeyDown",
        "key": "Enter",
    }


@pytest.mark.parametrize("size", [{"w": 800, "h": 600, "p": -1}, {"w": 4097, "h": 600, "p": 1}])
def test_sizes_out_of_bounds_are_refused(size):
    with pytest.raises(WebMessageError):
        clean_size(size)


def test_state_writes_outside_the_allowed_keys_refuse_the_whole_update():
    ok = {"radius": lambda v: float(v)}
    assert clean_state_changes([{"key": "radius", "value": 5}], ok) == {"radius": 5.0}
    bad = [{"key": "radius", "value": 5}, {"key": "trame__template_main", "value": "<b/>"}]
    with pytest.raises(WebMessageError, match="trame__template_main"):
        clean_state_changes(bad, ok)


def test_drag_lock_keeps_other_clients_out_until_release():
    lock = DragLock()
    press, move = pointer("LeftButtonPress", 1, 1), pointer("MouseMove", 2, 2)
    assert lock.check("a", press) is None
    assert lock.check("b", press) == "busy" and lock.check("b", move) == "busy"
    assert lock.check("a", pointer("LeftButtonRelease", 3, 3)) is None
    assert lock.check("b", move) is None
    assert lock.check("b", pointer("LeftButtonRelease", 3, 3)) == "stray release"


def test_origins_and_the_network_warning():
    assert origin_allowed("http://127.0.0.1:9", "127.0.0.1:9", "127.0.0.1", 9)
    assert not origin_allowed("http://127.0.0.1:8", "127.0.0.1:9", "127.0.0.1", 9)
    assert not origin_allowed(None, "127.0.0.1:9", "127.0.0.1", 9)
    assert not origin_allowed("http://rebound.example:9", "rebound.example:9", "0.0.0.0", 9)
    assert exposure_warning("127.0.0.1") is None and exposure_warning("::1") is None
    assert "anyone on the network" in exposure_warning("0.0.0.0")


# -- the audit's reproducers against a real server --------------------------------------------


def test_mangled_pointer_events_are_refused_and_the_server_lives(server):
    before = server.snapshot()

    async def go():
        c = await Client.open(server)
        try:
            bad = [{"x": "abc"}, {"x": None}, {"x": [1]}, {"w": "big"}]
            replies = [await c.event(pointer("LeftButtonPress", 300, 300) | f) for f in bad]
            state = await c.call("trame.state.get")
        finally:
            await c.close()
        return replies, state

    replies, state = run(go())
    assert all(refused(r) for r in replies), replies
    assert "result" in state and server.alive
    after = server.snapshot()
    assert after["refused"].get("invalid", 0) - before["refused"].get("invalid", 0) == 4
    assert {k: after[k] for k in ("strokes", "lights", "window")} == {
        k: before[k] for k in ("strokes", "lights", "window")
    }


def test_size_messages_are_bounded(server):
    async def size(c, w, h, p):
        return await c.call("trame.rca.size", ["crayon", "anonymous", {"w": w, "h": h, "p": p}])

    async def go():
        c = await Client.open(server)
        try:
            refusals = [await size(c, W, H, p) for p in (-1, 0, NAN, 5)]
            big = await size(c, 4000, 4000, 1)
            big_window = server.snapshot()["window"]
            back = await size(c, W, H, 1)
        finally:
            await c.close()
        return refusals, big, big_window, back

    refusals, big, big_window, back = run(go())
    assert all(refused(r) for r in refusals), refusals
    assert not refused(big) and not refused(back)
    print("4000 x 4000 CSS px asked -> render window", big_window)
    assert big_window[0] * big_window[1] <= MAX_PIXELS
    assert big_window[0] == pytest.approx(big_window[1], abs=1)  # the aspect is kept
    assert server.snapshot()["window"] == [W, H] and server.alive


def test_a_client_cannot_stop_the_server(server):
    async def go():
        c = await Client.open(server)
        try:
            replies = [
                await c.call("application.exit"),
                await c.call("application.exit.later", [0]),
            ]
        finally:
            await c.close()
        await asyncio.sleep(1.0)
        c = await Client.open(server)  # a new visitor still gets the page
        try:
            return replies, await c.call("trame.state.get")
        finally:
            await c.close()

    replies, state = run(go())
    assert all(refused(r) for r in replies) and server.alive
    assert "result" in state


def test_the_secret_and_the_origin_are_required(server):
    async def go():
        outcomes = {}
        try:
            c = await Client.open(server, secret="wslink-secret")
            outcomes["public secret"] = "accepted"
            await c.close()
        except PermissionError as exc:
            outcomes["public secret"] = str(exc)
        for name, origin in (("foreign", "http://evil.example"), ("none", "")):
            try:
                c = await Client.open(server, origin=origin)
                await c.close()
            except aiohttp.WSServerHandshakeError as exc:
                outcomes[f"{name} origin"] = exc.status
        c = await Client.open(server)  # the page's own origin and secret
        try:
            outcomes["own"] = "result" in await c.call("trame.state.get")
        finally:
            await c.close()
        return outcomes

    outcomes = run(go())
    assert "Authentication failed" in outcomes.pop("public secret")
    assert outcomes == {"foreign origin": 403, "none origin": 403, "own": True}
    assert len(server.secret) >= 40  # token_urlsafe(32)


def test_state_writes_are_limited_to_a_valid_radius(server):
    script = "<img src=x onerror=alert(1)>"

    async def go():
        c = await Client.open(server)
        try:
            template = (await c.call("trame.state.get"))["result"]["state"]["trame__template_main"]
            writes = [
                [{"key": "trame__template_main", "value": script}],
                [{"key": "trame__title", "value": script}],
                [{"key": "status", "value": script}],
                *([{"key": "radius", "value": v}] for v in (1000, NAN, "12", True, [5], 0.5)),
            ]
            replies = [await c.call("trame.state.update", [w]) for w in writes]
            good = await c.call("trame.state.update", [[{"key": "radius", "value": 20}]])
        finally:
            await c.close()
        visitor = await Client.open(server)
        try:
            later = (await visitor.call("trame.state.get"))["result"]["state"]
        finally:
            await visitor.close()
        return template, replies, good, later

    template, replies, good, later = run(go())
    assert all(refused(r) for r in replies), replies
    assert later["trame__template_main"] == template and script not in json.dumps(later)
    assert not refused(good)
    snap = server.snapshot()
    assert snap["radius"] == 20 and snap["state"]["radius"] == 20


def test_one_drag_per_client(server):
    xs_a = list(range(340, 470, 10))  # across the sphere above its centre
    xs_b = list(range(340, 470, 10))
    ya, yb = 340, 250

    async def go():
        a, b = await Client.open(server), await Client.open(server)
        try:
            await a.event({"type": "KeyDown", "key": "l"})  # the bright pen
            da, db = drag_events(ya, xs_a), drag_events(yb, xs_b)
            replies_b = []
            for ea, eb in zip(da, db):  # two overlapping drags, event by event
                await a.event(ea)
                replies_b.append(await b.event(eb))
            alone = [await a.event(e) for e in da]  # the same drag again, alone
            # a client that leaves mid-drag: its drag ends, the other may then paint
            for e in da[:4]:
                await a.event(e)
        finally:
            await a.close()
        await asyncio.sleep(0.5)
        try:
            after_leave = [await b.event(e) for e in db]
        finally:
            await b.close()
        return replies_b, alone, after_leave

    before = server.snapshot()
    replies_b, alone, after_leave = run(go())
    after = server.snapshot()
    new = after["strokes"][len(before["strokes"]) :]
    assert all("dropped" in (r.get("result") or {}) for r in replies_b), replies_b[:3]
    assert not any(refused(r) for r in alone + after_leave)
    assert len(new) == 4, [len(s[1]) for s in new]  # overlapped, alone, left mid-drag, B's
    overlapped, retraced, _, b_alone = (set(s[1]) for s in new)
    print("overlapped drag", len(overlapped), "vertices; the same drag alone", len(retraced))
    assert overlapped == retraced  # nothing of B's drag got into A's stroke
    assert not (b_alone & retraced)  # B's own drag, once A left, is its own stroke
    dropped = {k: after["refused"].get(k, 0) - before["refused"].get(k, 0) for k in ("busy",)}
    assert dropped["busy"] == len(replies_b) - 1  # B's last release came after A's


# -- the fuzz ---------------------------------------------------------------------------------

BAD_NUMBERS = ["abc", None, [1], {}, True, NAN, INF, -INF, "", 1e300]
BAD_FIELD = {
    "x": BAD_NUMBERS + [-1, W + 1],
    "y": BAD_NUMBERS + [-1, H + 1],
    "w": BAD_NUMBERS + [0, -5, 5000],
    "h": BAD_NUMBERS + [0, -5, 5000],
    "shiftKey": [2, -1, "1", 0.5, None, [0], NAN],
    "ctrlKey": [2, "0", 1.5, {}],
    "altKey": [3, None],
    "buttonLeft": [7, "1"],
    "type": ["Bogus", "", None, 7, "keydown", "Tap", "LongTap", "Pinch", "StartPan", "Rotate"],
}
BAD_SIZE = {"w": BAD_NUMBERS + [0, 5000], "h": BAD_NUMBERS + [-1], "p": BAD_NUMBERS + [-1, 0, 5]}
BAD_METHODS = [
    "application.exit",
    "application.exit.later",
    "trame.rca.push",
    "trame.rca.drop",
    "trame.force.push",
    "trame.rca.reset",
    "trame.rca.video.codecs",
    "trame.rca.video.negotiate",
    "",
    "nope",
    "wslink.hello",
]
STATE_KEYS = ["trame__template_main", "trame__title", "trame__client_only", "status", "lights"]
STATE_KEYS += ["pen", "keys", "x" * 100, "", None, 5]
STATE_VALUES = ["<script>alert(1)</script>", None, NAN, -1, 1000, "12", True, [5], {"a": 1}]
BAD_KEYS = [None, 5, "", "x" * 100, ["l"], {}, True, NAN]
BAD_RADIUS = [NAN, INF, -1, 0.5, 61, 1000, "12", True, None, [5]]


def _mangled_pointer(rng) -> dict:
    kind = rng.choice(["MouseMove", "LeftButtonPress", "RightButtonPress", "MouseWheel"])
    event = pointer(kind, rng.uniform(0, W), rng.uniform(0, H))
    if kind == "MouseWheel":
        event["spinY"] = rng.choice([NAN, "1", 1e9, None])  # always bad: one mangle at least
    for field in rng.sample(sorted(BAD_FIELD), rng.randint(1, 3)):
        event[field] = rng.choice(BAD_FIELD[field])
    return event


def _state_write(rng) -> list:
    pick = rng.random()
    if pick < 0.4:
        return [{"key": "radius", "value": rng.choice(BAD_RADIUS)}]
    if pick < 0.7:
        return [{"key": rng.choice(STATE_KEYS), "value": rng.choice(STATE_VALUES)}]
    if pick < 0.85:  # a valid change beside a forbidden one: the whole update is refused
        return [{"key": "radius", "value": 7}, {"key": rng.choice(STATE_KEYS), "value": 1}]
    return rng.choice(["x", 5, None, [], [1], [{"k": 1}], [{"key": "radius", "value": 7}] * 17])


def fuzz_call(rng):
    """One hostile RPC ``(method, args, kwargs)``: each one must be refused."""
    kind = rng.randrange(9)
    if kind == 0:
        return "trame.rca.event", ["crayon", "anonymous", _mangled_pointer(rng)], {}
    if kind == 1:
        event = {"type": rng.choice(["KeyDown", "KeyPress"]), "key": rng.choice(BAD_KEYS)}
        event = rng.choice([event, "x", 5, None, [], {"key": "l"}])
        return "trame.rca.event", ["crayon", "anonymous", event], {}
    if kind == 2:
        size = {"w": W, "h": H, "p": 1}
        field = rng.choice(sorted(BAD_SIZE))
        size[field] = rng.choice(BAD_SIZE[field])
        return "trame.rca.size", ["crayon", "anonymous", rng.choice([size, size, "big", None])], {}
    if kind == 3:  # a good event or size with the wrong area, origin or arity
        event = pointer("MouseMove", 10, 10)
        args = rng.choice(
            [["nope", "anonymous", event], [None, "a", event], ["crayon", 5, event], ["crayon"]]
            + [["crayon", "anonymous", event, 1], []]
        )
        return rng.choice(["trame.rca.event", "trame.rca.size"]), args, {}
    if kind == 4:
        return rng.choice(BAD_METHODS), rng.choice([[], [0], ["crayon", "x", {}]]), {}
    if kind == 5:
        return "trame.state.update", [_state_write(rng)], {}
    if kind == 6:
        name = rng.choice(["nope", None, 5, "x" * 100, "trigger__1", "trigger__5"])
        targs = [1] if isinstance(name, str) and name.startswith("trigger__") else []
        return "trame.trigger", [name, targs, {}], rng.choice([{}, {"a": 1}])
    if kind == 7:
        name = rng.choice(["server_ready", "server_exited", "server_start", "", None, 5, "x"])
        return "trame.lifecycle.update", [name], {}
    return "trame.error.client", [rng.choice([None, 5, "x" * 5000, ["a"]])], {}


def fuzz_frame(rng) -> bytes:
    """One malformed websocket frame (the connection may close on it)."""
    header = (2**32 - 1).to_bytes(4, "little")  # a message claiming 4 GB
    return rng.choice(
        [
            bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40))),
            next(generate_chunks(b"\xc1\xc1\xc1", 0)),  # not msgpack
            next(generate_chunks(msgpack.packb([1, 2, 3]), 0)),
            next(generate_chunks(msgpack.packb({"method": "trame.state.get"}), 0)),
            next(generate_chunks(msgpack.packb({"id": "rpc:x:1"}), 0)),
            next(generate_chunks(msgpack.packb({"id": 5, "method": 7}), 0)),
            b"\x00\x00\x00\x01" + b"\x00" * 4 + header + b"\x00",
        ]
    )


def test_fuzz_of_hostile_messages(server):
    seed = int(os.environ.get("CRAYON_FUZZ_SEED", "20261220"))
    n_messages = 300
    print(f"fuzz seed {seed}, {n_messages} messages (CRAYON_FUZZ_SEED to replay)")
    rng = random.Random(seed)
    before = server.snapshot()

    async def visible_state():
        c = await Client.open(server)
        try:
            return (await c.call("trame.state.get"))["result"]["state"]
        finally:
            await c.close()

    async def go():
        seen_before = await visible_state()
        counts = {"refused": 0, "accepted": [], "frames": 0, "reconnects": 0}
        c = await Client.open(server)
        try:
            for _ in range(n_messages):
                if rng.random() < 0.1:
                    await c.send_raw(fuzz_frame(rng))
                    counts["frames"] += 1
                    continue
                method, args, kwargs = fuzz_call(rng)
                try:
                    reply = await c.call(method, args, kwargs, timeout=10)
                except (ConnectionError, TimeoutError, aiohttp.ClientError):
                    await c.close()  # a malformed frame closed it: connect again, resend
                    c = await Client.open(server)
                    counts["reconnects"] += 1
                    reply = await c.call(method, args, kwargs, timeout=10)
                if refused(reply):
                    counts["refused"] += 1
                else:
                    counts["accepted"].append((method, repr(args)[:200], reply))
        finally:
            await c.close()
        return seen_before, counts, await visible_state()

    seen_before, counts, seen_after = run(go())
    print({k: v if k != "accepted" else len(v) for k, v in counts.items()})
    assert server.alive, "the server crashed:\n" + "".join(server.log[-30:])
    assert counts["accepted"] == [], counts["accepted"][:5]
    assert counts["refused"] + counts["frames"] == n_messages
    after = server.snapshot()
    for key in ("state", "strokes", "lights", "window", "radius"):
        assert _same(after[key], before[key]), key
    assert _same(seen_after, seen_before)


def _same(a, b) -> bool:
    """Equal JSON values, NaN equal to NaN."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_a_non_loopback_host_warns_on_stderr(tmp_path):
    mesh = tmp_path / "sphere.ply"
    pv.Sphere(theta_resolution=20, phi_resolution=20).save(mesh)
    proc = subprocess.Popen(
        [sys.executable, "-m", "crayon_vtk", "serve", str(mesh), "--host", "0.0.0.0"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    log, deadline = [], time.monotonic() + 90
    try:  # read until the server says where it serves (the warning comes before)
        while time.monotonic() < deadline and not any("serving on" in x for x in log):
            try:
                log.append(lines.get(timeout=1))
            except queue.Empty:
                assert proc.poll() is None, "".join(log)
    finally:
        proc.kill()
        proc.wait(timeout=20)
    warning = [x for x in log if "WARNING" in x]
    assert warning and "anyone on the network" in warning[0], "".join(log)
