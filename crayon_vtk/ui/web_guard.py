"""What a web page may send the crayon's server: events, view sizes, state writes, origins.

Pure checks, free of trame: each ``clean_*`` function takes what arrived over the websocket and
returns a new, well-typed value built only from the fields it knows, or raises
:class:`~crayon_vtk.errors.WebMessageError` naming what was wrong. Nothing a page sends reaches
VTK's native event adapter (which aborts the process on a wrongly typed field) without passing
through here. :class:`DragLock` keeps one drag per client.

Bounds chosen
-------------
* View size: ``w`` and ``h`` in [1, :data:`MAX_SIDE`] CSS pixels (4096 covers any monitor's CSS
  width); the picture is further capped at :data:`MAX_PIXELS` device pixels (one 4K screen,
  33 MB per RGBA frame), so no size message can make the server render a gigapixel window.
* Pixel ratio in [:data:`MIN_PIXEL_RATIO`, :data:`MAX_PIXEL_RATIO`]: trame-rca's page sends
  ``max(1, devicePixelRatio)``; phones and HiDPI screens reach 3 to 4. Above 4 the browser scales
  the picture instead; below 0.5 a 10-pixel view would render under 5 device pixels.
* Pointer positions in [0, w] x [0, h]. A release outside the view is moved onto its edge
  instead of dropped, so a drag that leaves the view still ends.

Examples
--------
>>> clean_event({"type": "MouseMove", "x": 10, "y": 20.5, "w": 300, "h": 200})["y"]
20.5
>>> clean_event({"type": "MouseMove", "x": "abc", "y": 0, "w": 300, "h": 200})
Traceback (most recent call last):
...
crayon_vtk.errors.WebMessageError: event field x must be a finite number in [0, 300], got 'abc'
>>> clean_size({"w": 800, "h": 600, "p": -1})
Traceback (most recent call last):
...
crayon_vtk.errors.WebMessageError: size field p must be a finite number in [0.5, 4], got -1
"""

from __future__ import annotations

import ipaddress
import math
import re
from collections.abc import Callable, Mapping
from urllib.parse import urlsplit

from ..errors import InvalidOptionError, WebMessageError

#: Largest view side the page may ask for, in CSS pixels.
MAX_SIDE = 4096
#: Device pixel ratios the page may ask for.
MIN_PIXEL_RATIO, MAX_PIXEL_RATIO = 0.5, 4.0
#: Most device pixels the server renders for the page (a 4K screen).
MAX_PIXELS = 3840 * 2160
#: Longest key name (``KeyboardEvent.key``: ``"ArrowLeft"``, ``"Enter"``, one character, ...).
MAX_KEY_LENGTH = 32
#: Largest wheel step (vtk.js normalises one notch to about 1).
MAX_SPIN = 100.0
#: Longest name of an area, origin, trigger or state key.
MAX_NAME_LENGTH = 64
#: Most state changes in one ``trame.state.update``.
MAX_STATE_CHANGES = 16

PRESS_KINDS = ("LeftButtonPress", "MiddleButtonPress", "RightButtonPress")
RELEASE_KINDS = ("LeftButtonRelease", "MiddleButtonRelease", "RightButtonRelease")
#: Events with a position that go on to VTK (what trame-rca's page sends for a mouse or pen).
POINTER_KINDS = ("MouseMove", "MouseWheel", *PRESS_KINDS, *RELEASE_KINDS)
#: Key events: the crayon handles them in Python, they never reach VTK.
KEY_KINDS = ("KeyDown", "KeyPress", "KeyUp")
#: Events the page sends that VTK ignores (``NoEvent``): accepted, not forwarded.
NOOP_KINDS = ("StartInteractionEvent", "EndInteractionEvent", "StartMouseWheel", "EndMouseWheel")
#: Modifier and button flags of a pointer event: 0 or 1.
FLAGS = ("shiftKey", "altKey", "ctrlKey", "metaKey", "buttonLeft", "buttonMiddle", "buttonRight")
#: Hosts that listen on every interface.
WILDCARD_HOSTS = ("0.0.0.0", "::", "")
#: Longest server-proxy prefix (``pyvista.global_theme.trame.server_proxy_prefix``).
MAX_PREFIX_LENGTH = 1024
#: Characters a proxy prefix may hold: RFC 3986's unreserved and path characters without
#: quotes, ``?`` or ``#`` (the prefix goes into an ``<iframe src="...">`` unescaped).
_PREFIX_CHARS = re.compile(r"[A-Za-z0-9\-._~:/@!$&()*+,;=%]*")


def _show(value) -> str:
    """A short repr of ``value`` for an error message (a page may send megabytes)."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def number(value, name: str, lo: float, hi: float) -> float:
    """``value`` as a float if it is a finite int or float (not a bool) in [lo, hi].

    Raises
    ------
    WebMessageError
        Otherwise, naming ``name`` and the bounds.
    """
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and lo <= value <= hi):
        raise WebMessageError(
            f"{name} must be a finite number in [{lo:g}, {hi:g}], got {_show(value)}"
        )
    return float(value)


def name_string(value, name: str, max_length: int = MAX_NAME_LENGTH) -> str:
    """``value`` if it is a non-empty str of at most ``max_length`` characters."""
    if not (isinstance(value, str) and 0 < len(value) <= max_length):
        raise WebMessageError(
            f"{name} must be a string of 1 to {max_length} characters, got {_show(value)}"
        )
    return value


def _flag(value, name: str) -> int:
    """A modifier or button flag: exactly 0 or 1 (booleans are the key events' form)."""
    if value in (0, 1) and isinstance(value, (int, bool)):
        return int(value)
    raise WebMessageError(f"{name} must be 0 or 1, got {_show(value)}")


def _require_dict(value, what: str) -> dict:
    if not isinstance(value, dict):
        raise WebMessageError(f"{what} must be an object, got {_show(value)}")
    return value


def _pointer(event: dict, kind: str) -> dict:
    """The clean form of a pointer event: type, x, y, w, h, flags (and spinY for the wheel)."""
    w = number(event.get("w"), "event field w", 1, MAX_SIDE)
    h = number(event.get("h"), "event field h", 1, MAX_SIDE)
    x, y = event.get("x"), event.get("y")
    if kind in RELEASE_KINDS:  # a drag that left the view must still end: onto the edge
        x = min(max(number(x, "event field x", -MAX_SIDE, 2 * MAX_SIDE), 0.0), w)
        y = min(max(number(y, "event field y", -MAX_SIDE, 2 * MAX_SIDE), 0.0), h)
    clean = {
        "type": kind,
        "x": number(x, "event field x", 0, w),
        "y": number(y, "event field y", 0, h),
        "w": w,
        "h": h,
    }
    for flag in FLAGS:
        clean[flag] = _flag(event.get(flag, 0), f"event field {flag}")
    if kind == "MouseWheel":
        clean["spinY"] = number(event.get("spinY"), "event field spinY", -MAX_SPIN, MAX_SPIN)
    return clean


def clean_event(event) -> dict | None:
    """The clean copy of an interaction event, ``None`` for a no-op kind.

    Parameters
    ----------
    event : dict
        As trame-rca's page sends it: ``type``; for pointer kinds ``x``, ``y`` (VTK y-up, CSS
        pixels), ``w``, ``h``, modifier and button flags; ``spinY`` for the wheel; ``key`` for
        key kinds.

    Returns
    -------
    dict or None
        Pointer events: ``type, x, y, w, h`` (floats) and every flag of :data:`FLAGS` (0/1);
        key events: ``type, key``. ``None`` for :data:`NOOP_KINDS`.

    Raises
    ------
    WebMessageError
        For an unknown type or a field of the wrong type or out of bounds.
    """
    event = _require_dict(event, "event")
    kind = event.get("type")
    if kind in NOOP_KINDS:
        return None
    if kind in KEY_KINDS:
        key = name_string(event.get("key"), "event field key", MAX_KEY_LENGTH)
        return {"type": kind, "key": key}
    if kind in POINTER_KINDS:
        return _pointer(event, kind)
    raise WebMessageError(f"event type {_show(kind)} is not one the page sends")


def clean_size(size) -> tuple[float, float, float]:
    """The ``(w, h, p)`` of a ``trame.rca.size`` message: CSS width, height, pixel ratio.

    Raises
    ------
    WebMessageError
        If a field is missing, of the wrong type or out of the bounds in the module notes.
    """
    size = _require_dict(size, "size")
    return (
        number(size.get("w"), "size field w", 1, MAX_SIDE),
        number(size.get("h"), "size field h", 1, MAX_SIDE),
        number(size.get("p"), "size field p", MIN_PIXEL_RATIO, MAX_PIXEL_RATIO),
    )


def clean_state_changes(changes, validators: Mapping[str, Callable]) -> dict:
    """The ``{key: value}`` a ``trame.state.update`` may write, every value validated.

    Parameters
    ----------
    changes : list of dict
        ``[{"key": str, "value": ...}, ...]`` as trame's client sends them.
    validators : mapping
        Key -> function returning the clean value (raising :class:`WebMessageError`).

    Raises
    ------
    WebMessageError
        If any change is malformed, names a key outside ``validators`` or has a bad value:
        the whole update is refused, so the state is left as it was.
    """
    if not isinstance(changes, list) or not 0 < len(changes) <= MAX_STATE_CHANGES:
        raise WebMessageError(
            f"state changes must be a list of 1 to {MAX_STATE_CHANGES}, got {_show(changes)}"
        )
    clean = {}
    for change in changes:
        change = _require_dict(change, "state change")
        key = change.get("key")
        if not isinstance(key, str) or key not in validators:
            raise WebMessageError(f"the page may not write state key {_show(key)}")
        clean[key] = validators[key](change.get("value"))
    return clean


class DragLock:
    """One drag at a time: the client that presses a button owns the pointer until it lets go.

    Events of other clients (pointer and keys) are refused meanwhile, so two tabs cannot weave
    their drags into one stroke; so is a release of a button nobody pressed.

    Examples
    --------
    >>> lock = DragLock()
    >>> press = {"type": "LeftButtonPress", "x": 5.0, "y": 5.0}
    >>> lock.check("a", press), lock.check("b", press)
    (None, 'busy')
    >>> [e["type"] for e in lock.forget("a")], lock.busy
    (['LeftButtonRelease'], False)
    """

    def __init__(self):
        self.holder = None
        self._held: dict[str, dict] = {}  # press kind -> the holder's latest pointer event

    @property
    def busy(self) -> bool:
        """Whether a client holds a button down."""
        return bool(self._held)

    def check(self, client, event: dict) -> str | None:
        """``None`` if ``client`` may send ``event`` now (and record it), else why not.

        Returns
        -------
        None, ``"busy"`` (another client holds a drag) or ``"stray release"``.
        """
        if self._held and client != self.holder:
            return "busy"
        kind = event["type"]
        if kind in PRESS_KINDS:
            self.holder = client
            self._held[kind] = event
        elif kind in RELEASE_KINDS:
            if self._held.pop(kind.replace("Release", "Press"), None) is None:
                return "stray release"
        elif kind == "MouseMove" and self._held:
            self._held = dict.fromkeys(self._held, event)
        return None

    def forget(self, client) -> list[dict]:
        """``client`` left: free the lock; return the releases that end its drag (maybe none)."""
        if not self._held or client != self.holder:
            return []
        releases = [
            {**last, "type": kind.replace("Press", "Release")} for kind, last in self._held.items()
        ]
        self.holder, self._held = None, {}
        return releases


def is_loopback(host: str) -> bool:
    """Whether ``host`` is reachable from this machine only (``localhost``, 127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a name: it may resolve to any interface


def exposure_warning(host: str) -> str | None:
    """The warning to print when the page listens beyond loopback, else ``None``."""
    if is_loopback(host):
        return None
    return (
        f"crayon-vtk: WARNING: listening on {host!r}: anyone on the network who can reach this "
        "machine can open the page; the secret in the URL is then the only guard. Share the URL "
        "only with people you trust, and prefer --host 127.0.0.1 with an SSH tunnel."
    )


def server_origin(host: str, port: int) -> str:
    """``http://host:port`` as a browser writes it in the ``Origin`` header (IPv6 in brackets)."""
    return f"http://[{host}]:{port}" if ":" in host else f"http://{host}:{port}"


def _is_ip(name) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


def origin_allowed(origin, host_header, bind_host: str, port: int) -> bool:
    """Whether a websocket handshake with ``Origin: origin`` comes from the page itself.

    Bound to one address, only ``http://bind_host:port`` is the page's own origin. Bound to
    every interface (``0.0.0.0``), the page is wherever the browser reached it: the origin
    must then be ``http://`` + the request's ``Host`` header, on ``port`` and with an IP
    address (a domain name could be rebound to this machine by another site's DNS).

    Examples
    --------
    >>> origin_allowed("http://127.0.0.1:8080", "127.0.0.1:8080", "127.0.0.1", 8080)
    True
    >>> origin_allowed("http://evil.example", "127.0.0.1:8080", "127.0.0.1", 8080)
    False
    >>> origin_allowed("http://10.0.0.5:8080", "10.0.0.5:8080", "0.0.0.0", 8080)
    True
    """
    if not isinstance(origin, str):
        return False
    if bind_host not in WILDCARD_HOSTS:
        return origin == server_origin(bind_host, port)
    if not isinstance(host_header, str) or origin != f"http://{host_header}":
        return False
    try:
        parts = urlsplit(origin)
        return parts.port == port and _is_ip(parts.hostname)
    except ValueError:
        return False


def clean_proxy_prefix(prefix) -> str:
    """The server-proxy prefix as pyvista's theme holds it, checked; ends with ``/`` unless empty.

    pyvista builds a proxied page address as ``prefix + port + path``
    (``trame_pyvista.jupyter.build_url``), so the prefix is either a path on the notebook server
    (``"/proxy/"``, JupyterHub's ``"/user/<name>/proxy/"``) or an absolute ``http(s)://`` URL.
    ``None`` and ``False`` mean no prefix, as in pyvista. A missing trailing ``/`` is added.

    Parameters
    ----------
    prefix : str or None or bool
        ``pyvista.global_theme.trame.server_proxy_prefix`` or the caller's override.

    Returns
    -------
    str
        The prefix, ``""`` for none.

    Raises
    ------
    InvalidOptionError
        For a prefix that is not a string, is too long, holds characters outside a URL path
        (quotes, spaces, ``?``, ``#``), is scheme-relative (``//host``), or an absolute URL
        that is not ``http(s)://host/...`` or carries a user name.

    Examples
    --------
    >>> clean_proxy_prefix("/user/ada/proxy"), clean_proxy_prefix(None)
    ('/user/ada/proxy/', '')
    """
    if prefix is None or prefix is False:
        return ""
    if not isinstance(prefix, str) or len(prefix) > MAX_PREFIX_LENGTH:
        raise InvalidOptionError(
            f"server_proxy_prefix must be a string of at most {MAX_PREFIX_LENGTH} characters, "
            f"got {_show(prefix)}"
        )
    if not _PREFIX_CHARS.fullmatch(prefix) or prefix.startswith("//"):
        raise InvalidOptionError(
            f"server_proxy_prefix must be a URL path or an http(s) URL, got {_show(prefix)}"
        )
    parts = urlsplit(prefix)
    if parts.scheme and (
        parts.scheme not in ("http", "https") or not parts.hostname or "@" in parts.netloc
    ):
        raise InvalidOptionError(
            f"server_proxy_prefix must be http(s)://host/..., got {_show(prefix)}"
        )
    return prefix if prefix.endswith("/") or not prefix else prefix + "/"


def _host_port(host_header: str) -> int | None:
    """The port a ``Host`` header names, ``None`` if it names none (or is malformed)."""
    try:
        return urlsplit(f"//{host_header}").port
    except ValueError:
        return None


def proxied_origin_allowed(origin, host_header, port: int, prefix: str) -> bool:
    """Whether a handshake with ``Origin: origin`` comes from the page as served by a proxy.

    Behind a server proxy (jupyter-server-proxy on JupyterHub or Binder) the browser loads the
    page from the notebook server, so its ``Origin`` is the notebook server's, not
    ``http://127.0.0.1:port``. The proxy forwards the browser's headers, ``Host`` included, after
    the notebook server checked the ``Origin`` against it and the user's login. So:

    * with an absolute ``prefix`` (``https://hub.example/user/ada/proxy/``) the origin must be
      the prefix's own (``https://hub.example``);
    * with a path prefix the notebook server's address is unknown to the kernel: the origin
      must be ``http(s)://`` + the forwarded ``Host``, and that ``Host`` must not name this
      server's ``port`` (a browser that reaches this server directly names its port, and a page
      on a rebound domain would pass a plain same-origin test).

    The hello's secret is checked after this, in every case.

    Parameters
    ----------
    origin : str or None
        The handshake's ``Origin`` header.
    host_header : str or None
        The handshake's ``Host`` header (as the proxy forwarded it).
    port : int
        The port this server listens on.
    prefix : str
        The checked proxy prefix (:func:`clean_proxy_prefix`).

    Returns
    -------
    bool
        Whether the handshake may go on to the secret's check.

    Examples
    --------
    >>> proxied_origin_allowed("https://hub.example", "hub.example", 8080, "/user/ada/proxy/")
    True
    >>> proxied_origin_allowed("http://evil.example", "hub.example", 8080, "/user/ada/proxy/")
    False
    >>> proxied_origin_allowed("http://rebound.example:8080", "rebound.example:8080", 8080, "/p/")
    False
    >>> proxied_origin_allowed("https://hub.example", "x", 8080, "https://hub.example/p/")
    True
    """
    if not isinstance(origin, str):
        return False
    parts = urlsplit(prefix)
    if parts.scheme:
        return origin == f"{parts.scheme}://{parts.netloc.lower()}"
    if not isinstance(host_header, str) or not host_header:
        return False
    if origin not in (f"http://{host_header}", f"https://{host_header}"):
        return False
    named = _host_port(host_header)
    default = 443 if origin.startswith("https:") else 80
    return (default if named is None else named) != port
