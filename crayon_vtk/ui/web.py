"""Paint in the browser: the crayon on a trame page, served or shown in a notebook.

Needs the ``web`` extra (trame, trame-vuetify, trame-rca). The page streams the picture the
server renders (trame-rca, server-side rendering) and forwards the pointer and the keys to the
plotter's interactor, where the crayon's observers turn a left drag into a stroke exactly as in
a desktop window. Client-side rendering (vtk.js) draws the scene in the browser and never sends
the drag to the server, so it cannot paint: :func:`show` refuses it with
:class:`WebRenderingError`.

Browsers name keys differently from VTK (``Enter``, ``[``, ``]``) and trame-rca sends each key
twice (key down and key press); :class:`CrayonViewAdapter` runs each crayon key once per press
and drops the others, so ``q`` or ``e`` cannot close the server's plotter.

The websocket is guarded (:class:`WebGate`): a per-session random secret that only the printed
URL carries, no handshake from another site's page (``Origin``), only the calls the page makes
(no ``application.exit``), each message checked by :mod:`crayon_vtk.ui.web_guard` before it reaches
VTK, state writes limited to the brush radius, and one drag at a time across clients.

Examples
--------
>>> import pyvista as pv
>>> from crayon_vtk.ui.web import build_app, press_event
>>> p = pv.Plotter(off_screen=True)
>>> app = build_app(p, pv.Sphere(theta_resolution=40, phi_resolution=40), view_size=(300, 300))
>>> p.crayon.set_pen("bright", radius_px=12)
>>> at = dict(y=150, w=300, h=300)
>>> drag = [press_event("LeftButtonPress", x=130, **at)]
>>> drag += [press_event("MouseMove", x=x, **at) for x in range(135, 175, 5)]
>>> drag += [press_event("LeftButtonRelease", x=170, **at)]
>>> for e in drag:
...     _ = app.adapter.on_interaction("crayon", e)
>>> len(p.crayon.designer.pending_strokes)
1
>>> for kind in ("KeyDown", "KeyPress", "KeyUp"):  # one press of Enter as the page sends it
...     _ = app.adapter.on_interaction("crayon", press_event(kind, key="Enter"))
>>> app.state.status.split(":")[0], len(p.crayon.designer.pending_strokes)
('solved', 0)
>>> p.close()
"""

from __future__ import annotations

import secrets
import sys
from collections import Counter
from itertools import count

import pyvista as pv

from ..errors import CrayonError, WebMessageError
from .plotter_component import KEYS, MAX_RADIUS_PX, MIN_RADIUS_PX
from .web_guard import (
    KEY_KINDS,
    MAX_PIXELS,
    DragLock,
    clean_event,
    clean_proxy_prefix,
    clean_size,
    clean_state_changes,
    exposure_warning,
    name_string,
    number,
    origin_allowed,
    proxied_origin_allowed,
    server_origin,
)

#: Browser key names (``KeyboardEvent.key``) that differ from the crayon's VTK keysyms.
BROWSER_KEYS = {"Enter": "Return", "[": "bracketleft", "]": "bracketright"}
#: Rendering modes that keep the picture on the server, where the strokes are recorded.
SERVER_MODES = ("server",)
#: Page size of the view in CSS pixels (the render window follows it).
VIEW_SIZE = (800, 600)
#: The brush slider's bounds in pixels: the only values the page may write to ``radius``.
RADIUS_RANGE = (MIN_RADIUS_PX, min(MAX_RADIUS_PX, 60.0))
#: Lifecycle names trame's page reports (``trame.lifecycle.update``).
CLIENT_LIFECYCLE = ("client_connected", "client_exited", "client_unmounted")
#: Largest message (bytes) an authenticated client may send; the page's are under 1 kB.
MAX_MESSAGE_BYTES = 1 << 20
_names = count()


class WebRenderingError(CrayonError):
    """The requested web view cannot paint (client-side rendering) or the web extra is missing."""


def _require_trame():
    try:
        import trame_rca  # noqa: F401
        from trame.app import get_server  # noqa: F401
    except ImportError as exc:
        raise WebRenderingError(
            "painting in the browser needs the web extra: pip install 'crayon-vtk[web]'"
        ) from exc


def press_event(kind: str, **fields) -> dict:
    """An interaction event as trame-rca's page sends it (modifier flags off by default).

    Parameters
    ----------
    kind : str
        ``"LeftButtonPress"``, ``"MouseMove"``, ``"LeftButtonRelease"``, ``"KeyDown"``,
        ``"KeyPress"``, ``"KeyUp"``.
    **fields
        ``x``, ``y`` (VTK y-up pixels), ``w``, ``h``, ``key``, ``action``, ...

    Returns
    -------
    dict
    """
    event = {"type": kind, "altKey": 0, "ctrlKey": 0, "controlKey": 0, "shiftKey": 0, "metaKey": 0}
    event.update(fields)
    return event


def crayon_key(event: dict) -> str | None:
    """The crayon keysym a browser key event stands for, or ``None`` (not a crayon key).

    Examples
    --------
    >>> crayon_key({"key": "Enter"}), crayon_key({"key": "q"}), crayon_key({"key": ["Enter"]})
    ('Return', None, None)
    """
    key = event.get("key")
    if not isinstance(key, str):  # a browser's message: anything, even unhashable
        return None
    key = BROWSER_KEYS.get(key, key)
    return key if key in KEYS else None


def _make_adapter_class():
    from trame_rca.utils import RcaViewAdapter

    class CrayonViewAdapter(RcaViewAdapter):
        """trame-rca's view adapter, checked: clean events, bounded sizes, one drag at a time.

        Every event goes through :func:`~crayon_vtk.ui.web_guard.clean_event` first; only its clean
        copy reaches VTK. Key-down events of :data:`~crayon_vtk.ui.plotter_component.KEYS` (browser
        names mapped by :data:`BROWSER_KEYS`) run the crayon's key action; other key events are
        dropped. While one client holds a button down, the other clients' events are dropped.

        Attributes
        ----------
        refused : collections.Counter
            ``"invalid"`` (malformed events and sizes), ``"busy"`` (another client's drag) and
            ``"stray release"`` (a release of a button nobody pressed).
        lock : DragLock
        """

        def __init__(self, window, name, *, plotter, on_change, **kwargs):
            super().__init__(window, name, **kwargs)
            self._plotter = plotter
            self._on_change = on_change
            self.refused: Counter[str] = Counter()
            self.lock = DragLock()
            self.max_pixel_count = MAX_PIXELS

        def on_interaction(self, origin, event, client=None) -> bool:
            """Handle one event of ``client``; return whether it was acted on.

            Raises
            ------
            WebMessageError
                If the event is malformed (nothing reaches VTK then).
            """
            try:
                clean = clean_event(event)
            except WebMessageError:
                self.refused["invalid"] += 1
                raise
            if clean is None:
                return False
            reason = self.lock.check(client, clean)
            if reason is not None:
                self.refused[reason] += 1
                return False
            if clean["type"] in KEY_KINDS:
                self._key(clean)
            else:
                super().on_interaction(origin, clean)
            return True

        def _key(self, event: dict) -> None:
            key = crayon_key(event)
            if event["type"] == "KeyDown" and key is not None:
                crayon = self._plotter.crayon
                try:
                    crayon.key_action(key)()
                except CrayonError as exc:
                    crayon.report(str(exc))
                self._on_change()

        def forget(self, client) -> None:
            """``client`` is gone: end its drag (if any) where it last was."""
            for release in self.lock.forget(client):
                super().on_interaction("crayon-web", release)

        def update_size(self, origin, size) -> None:
            """Follow the page's view size, bounded by :func:`~crayon_vtk.ui.web_guard.clean_size`.

            Raises
            ------
            WebMessageError
                If the size is malformed or out of bounds (the window keeps its size then).
            """
            try:
                w, h, p = clean_size(size)
            except WebMessageError:
                self.refused["invalid"] += 1
                raise
            super().update_size(origin, {"w": w, "h": h, "p": p})

    return CrayonViewAdapter


def _make_unchunker_class():
    from wslink.chunking import UnChunker

    class BoundedUnChunker(UnChunker):
        """wslink's message assembler, capped at :data:`MAX_MESSAGE_BYTES` after the hello.

        wslink lifts the cap to 4 GB for an authenticated client; one chunk header claiming
        that much would make the server allocate it.
        """

        def set_max_message_size(self, size):
            super().set_max_message_size(min(size, MAX_MESSAGE_BYTES))

    return BoundedUnChunker


def _call_args(args, kwargs, n: int, method: str) -> tuple:
    """The ``n`` positional arguments of an RPC call, refusing any other shape."""
    if len(args) != n or kwargs:
        raise WebMessageError(f"{method} takes {n} positional argument(s)")
    return tuple(args)


class WebGate:
    """The websocket's guard: secret, origin, allowed calls and their checks, drag ownership.

    Installed by :class:`CrayonWebApp` on its trame server before it starts:

    * the hello must carry :attr:`secret` (``secrets.token_urlsafe``; only :meth:`url` has it);
    * the handshake's ``Origin`` must be the page's own (:func:`~.web_guard.origin_allowed`),
      or, once :attr:`proxy_prefix` is set, the page's as served through the notebook server's
      proxy (:func:`~.web_guard.proxied_origin_allowed`);
    * only the calls trame's page makes are registered (see :meth:`handlers`), each checked;
      ``application.exit``, ``trame.rca.push``, ``trame.force.push`` and the rest are unknown
      methods to a client;
    * a client's events carry its connection id, so :class:`CrayonViewAdapter` keeps one drag
      per client, and a client that leaves mid-drag has its drag ended.

    Attributes
    ----------
    secret : str
    refused : collections.Counter
        Refused calls by method, and ``"origin"`` for refused handshakes.
    proxy_prefix : str or None
        The server-proxy prefix the page is shown through (:func:`show`), ``None`` without one.
    """

    def __init__(self, app):
        self.app = app
        self.secret = secrets.token_urlsafe(32)
        self.refused: Counter[str] = Counter()
        self.proxy_prefix: str | None = None
        self._web = None  # wslink's aiohttp WebAppServer, once bound
        app.server.add_protocol_to_configure(self._configure)
        app.server.controller.on_server_bind.add(self._bind)

    def url(self, host: str) -> str:
        """The page's URL on ``host``, with the secret (trame's page reads ``?secret=``)."""
        return f"{server_origin(host, self.app.server.port)}/?secret={self.secret}"

    def proxied_url(self, prefix: str) -> str:
        """The page's address through a server proxy: ``prefix + port + "/?secret=..."``.

        As pyvista's ``build_url``, with ``prefix`` checked by
        :func:`~.web_guard.clean_proxy_prefix`; from then on the proxied ``Origin`` is accepted.
        """
        self.proxy_prefix = clean_proxy_prefix(prefix)
        return f"{self.proxy_prefix}{self.app.server.port}/?secret={self.secret}"

    def origin_ok(self, origin, host_header) -> bool:
        """Whether a handshake's ``Origin`` and ``Host`` headers may go on to the hello."""
        web = self._web
        assert web is not None  # asked by the middleware that _bind installs
        port = web.get_port()
        if origin_allowed(origin, host_header, web.host, port):
            return True
        prefix = self.proxy_prefix
        return prefix is not None and proxied_origin_allowed(origin, host_header, port, prefix)

    def token_ok(self, token) -> bool:
        """Whether a hello's ``token`` is the secret (compared in constant time)."""
        return isinstance(token, str) and secrets.compare_digest(
            token.encode("utf-8", "replace"), self.secret.encode()
        )

    # -- wiring into wslink (called by trame while it starts) ------------------------------
    def _configure(self, root_protocol) -> None:
        from wslink.websocket import LinkProtocol

        gate = self

        class GateProtocol(LinkProtocol):
            # wslink asks every link protocol; one that answers replaces the default secret test
            async def validateToken(self, token, client_id):  # noqa: N802 (wslink's name)
                return gate.token_ok(token)

            def onClose(self, client_id):  # noqa: N802
                gate.app.adapter.forget(client_id)

        root_protocol.registerLinkProtocol(GateProtocol())

    def _bind(self, web) -> None:
        from wslink.backends.aiohttp import WebAppServer

        if not isinstance(web, WebAppServer):  # other backends would run unguarded
            raise WebRenderingError(f"the crayon page runs on aiohttp only, not {type(web)}")
        self._web = web
        self.app.server.protocol.updateSecret(self.secret)
        web.app.middlewares.append(self._origin_middleware())
        handlers = self.handlers()
        for ws in web._ws_handlers:
            ws.functionMap = {
                method: (obj, self._guarded(method, handlers[method], fn))
                for method, (obj, fn) in ws.functionMap.items()
                if method in handlers
            }
            self._bound_messages(ws)

    def _bound_messages(self, ws) -> None:
        unchunker, connect = _make_unchunker_class(), ws.onConnect

        async def on_connect(request, client_id):
            await connect(request, client_id)
            ws.unchunkers[client_id] = unchunker()

        ws.onConnect = on_connect

    def _origin_middleware(self):
        from aiohttp import web as aioweb

        gate = self

        @aioweb.middleware
        async def check_origin(request, handler):
            upgrade = request.headers.get("Upgrade", "").lower() == "websocket"
            if upgrade or request.path == "/ws":
                if not gate.origin_ok(request.headers.get("Origin"), request.headers.get("Host")):
                    gate.refused["origin"] += 1
                    raise aioweb.HTTPForbidden(text="crayon-vtk: websocket from another origin")
            return await handler(request)

        return check_origin

    def _guarded(self, method: str, handler, fn):
        def guarded(obj, *args, **kwargs):
            try:
                return handler(fn, obj, *args, **kwargs)
            except WebMessageError as exc:
                self.refused[method] += 1
                return {"refused": f"WebMessageError: {exc}"}

        return guarded

    # -- the calls a client may make -------------------------------------------------------
    def handlers(self) -> dict:
        """RPC method -> checked handler ``(fn, obj, *args, **kwargs)``; all others are unknown."""
        return {
            "trame.state.get": self._state_get,
            "trame.state.update": self._state_update,
            "trame.trigger": self._trigger,
            "trame.lifecycle.update": self._lifecycle,
            "trame.error.client": self._client_error,
            "trame.rca.event": self._event,
            "trame.rca.size": self._size,
        }

    def _client(self):
        return None if self._web is None else self._web.last_active_client_id

    def _state_get(self, fn, obj, *args, **kwargs):
        return fn(obj, *_call_args(args, kwargs, 0, "trame.state.get"))

    def _state_update(self, fn, obj, *args, **kwargs):
        (changes,) = _call_args(args, kwargs, 1, "trame.state.update")
        clean = clean_state_changes(changes, {"radius": self._radius})
        return fn(obj, [{"key": k, "value": v} for k, v in clean.items()])

    @staticmethod
    def _radius(value) -> float:
        return number(value, "radius", *RADIUS_RANGE)

    def _trigger(self, fn, obj, *args, **kwargs):
        name, targs, tkwargs = _call_args(args, kwargs, 3, "trame.trigger")
        name = name_string(name, "trigger name")
        if self.app.server.controller.trigger_fn(name) is None:
            raise WebMessageError(f"no trigger named {name!r}")
        if targs != [] or tkwargs != {}:  # the page's buttons pass none
            raise WebMessageError(f"trigger {name!r} takes no arguments")
        return fn(obj, name, [], {})

    def _lifecycle(self, fn, obj, *args, **kwargs):
        (name,) = _call_args(args, kwargs, 1, "trame.lifecycle.update")
        if name not in CLIENT_LIFECYCLE:
            raise WebMessageError(f"lifecycle name must be one of {CLIENT_LIFECYCLE}")
        return fn(obj, name)

    def _client_error(self, fn, obj, *args, **kwargs):
        (message,) = _call_args(args, kwargs, 1, "trame.error.client")
        return fn(obj, name_string(message, "client error message", 4096))

    def _area(self, area, origin) -> None:
        if area != self.app.adapter.area_name:
            raise WebMessageError(f"no view named {area!r}"[:80])
        name_string(origin, "event origin")

    def _event(self, fn, obj, *args, **kwargs):
        area, origin, event = _call_args(args, kwargs, 3, "trame.rca.event")
        self._area(area, origin)
        if not self.app.adapter.on_interaction(origin, event, client=self._client()):
            return {"dropped": "not acted on (another client is drawing, or a no-op event)"}
        return None

    def _size(self, fn, obj, *args, **kwargs):
        area, origin, size = _call_args(args, kwargs, 3, "trame.rca.size")
        self._area(area, origin)
        self.app.adapter.update_size(origin, size)
        return None


def _light_rows(lights) -> list[dict]:
    return [
        {
            "title": f"light {i + 1}",
            "subtitle": (
                f"intensity {s.intensity:.2f}, cone {s.cone_angle:.0f} deg, "
                f"at ({', '.join(f'{v:.2g}' for v in s.position)})"
            ),
        }
        for i, s in enumerate(lights)
    ]


class CrayonWebApp:
    """A trame page painting on ``plotter``'s crayon session: view, buttons, lights, status.

    Use :func:`build_app` to make one; :func:`serve` and :func:`show` run it.

    Attributes
    ----------
    plotter : pyvista.Plotter
    server : trame_server.Server
    adapter : CrayonViewAdapter
        Receives the page's interaction events (``adapter.on_interaction(name, event)``).
    gate : WebGate
        The websocket's guard; ``url(host)`` is the page's address with its secret.
    """

    def __init__(self, plotter, server, view_size):
        from trame.ui.vuetify3 import SinglePageLayout
        from trame.widgets import rca
        from trame.widgets import vuetify3 as v3
        from trame_rca.rca import window_wrapper
        from trame_rca.schedulers import RcaImageRenderScheduler

        self.plotter, self.server = plotter, server
        crayon = plotter.crayon
        state, ctrl = server.state, server.controller
        window = window_wrapper(plotter.render_window)
        scheduler = RcaImageRenderScheduler(
            window, target_fps=30, interactive_quality=80, still_quality=95, rca_encoder="jpeg"
        )
        self.adapter = _make_adapter_class()(
            window, "crayon", scheduler=scheduler, plotter=plotter, on_change=self.refresh
        )
        self.gate = WebGate(self)
        state.trame__title = "crayon-vtk"
        state.radius = crayon.radius_px
        state.keys = crayon.help_text
        crayon.add_listener(lambda _event: self.refresh())

        def pen(name):
            return lambda: self._run(crayon.set_pen, name)

        ctrl.crayon_bright, ctrl.crayon_dark, ctrl.crayon_rotate = (
            pen("bright"),
            pen("dark"),
            pen(None),
        )
        ctrl.crayon_solve = lambda: self._run(crayon.solve)
        ctrl.crayon_undo = lambda: self._run(crayon.undo)
        ctrl.crayon_redo = lambda: self._run(crayon.redo)

        state.change("radius")(self.on_radius)

        w, h = view_size
        with SinglePageLayout(server, full_height=True) as layout:
            layout.title.set_text("crayon-vtk")
            with layout.toolbar:
                v3.VSpacer()
                for label, action in (
                    ("Bright", "crayon_bright"),
                    ("Dark", "crayon_dark"),
                    ("Rotate", "crayon_rotate"),
                    ("Solve", "crayon_solve"),
                    ("Undo", "crayon_undo"),
                    ("Redo", "crayon_redo"),
                ):
                    v3.VBtn(label, click=getattr(ctrl, action), id=f"crayon-{label.lower()}")
                v3.VSlider(
                    v_model=("radius",),
                    min=RADIUS_RANGE[0],
                    max=RADIUS_RANGE[1],
                    step=1,
                    label="Brush",
                    hide_details=True,
                    thumb_label=True,
                    style="max-width: 220px",
                    classes="mx-4",
                    id="crayon-brush",
                )
            with layout.content, v3.VContainer(fluid=True, classes="d-flex pa-2"):
                view = rca.RemoteControlledArea(
                    name="crayon",
                    display="image",
                    send_mouse_move=True,
                    event_throttle_ms=20,
                    style=f"width: {w}px; height: {h}px; flex: none; outline: none",
                    tabindex="0",
                    id="crayon-view",
                )
                view.add_view_handler(self.adapter)
                with v3.VCard(classes="ml-2", style="min-width: 280px"):
                    v3.VCardTitle("Lights")
                    with v3.VList(density="compact", id="crayon-lights"):
                        v3.VListItem(
                            v_for="(light, i) in lights",
                            key="i",
                            title=("light.title",),
                            subtitle=("light.subtitle",),
                        )
                    v3.VCardText("{{ status }}", id="crayon-status", style="white-space: pre")
                    v3.VCardText(
                        "{{ keys }}",
                        classes="text-caption text-medium-emphasis",
                        style="white-space: pre",
                    )
        self.layout = layout
        self.refresh()

    def _run(self, action, *args):
        try:
            action(*args)
        except CrayonError as exc:
            self.plotter.crayon.report(str(exc))
        self.refresh()

    def on_radius(self, radius, **_) -> None:
        """The page's brush control moved to ``radius`` pixels."""
        if float(radius) != self.plotter.crayon.radius_px:
            self._run(self.plotter.crayon.set_radius, float(radius))

    @property
    def state(self):
        """The page's trame state: ``status`` (str), ``lights`` (list of rows), ``radius``."""
        return self.server.state

    def refresh(self) -> None:
        """Push the crayon's status, lights and brush to the page and stream a new picture."""
        crayon = self.plotter.crayon
        pen = {"bright": "bright", "dark": "dark", None: "rotate"}[crayon.pen]
        lights = [] if crayon.designer is None else crayon.designer.lights
        with self.server.state as state:
            state.status = f"{crayon.message}\npen: {pen}, brush {crayon.radius_px:g} px"
            state.lights = _light_rows(lights)
            state.radius = crayon.radius_px
            state.pen = pen
        self.adapter.schedule_render()


def _first_render(plotter) -> None:
    """Render once as ``show()`` would, so the served picture has pyvista's camera."""
    iren = plotter.iren.interactor
    if not iren.GetInitialized():
        iren.Initialize()  # an interactor that is not enabled drops every event
    if not plotter.camera_set:  # pyvista's default view, fitted to the model, not the glyphs
        plotter.camera_position = plotter.get_default_cam_pos()
        plotter.reset_camera(bounds=plotter.crayon.actor.GetBounds(), render=False)
        plotter.camera_set = True
    plotter.render_window.Render()


def build_app(plotter, mesh=None, *, name=None, view_size=VIEW_SIZE, **designer_options):
    """Make the crayon page for ``plotter`` (enabling the crayon on ``mesh`` if given).

    Parameters
    ----------
    plotter : pyvista.Plotter
        Rendered on the server; an off-screen plotter for :func:`serve`.
    mesh : pyvista.DataSet | str | pathlib.Path | LightDesigner, optional
        Passed to ``plotter.crayon.enable``; omit if the session is already enabled.
    name : str, optional
        Name of the trame server (a new one by default).
    view_size : (2,) int
        Size of the view on the page in CSS pixels.
    **designer_options
        Passed to ``plotter.crayon.enable`` (``show_help``, ``show_status``, ``lights``, ...).

    Returns
    -------
    CrayonWebApp

    Raises
    ------
    WebRenderingError
        If the web extra is not installed or the plotter has no interactor.
    """
    _require_trame()
    from trame.app import get_server

    if plotter.iren is None:
        raise WebRenderingError("the plotter has no interactor to receive the page's events")
    if mesh is not None:
        plotter.crayon.enable(mesh, **designer_options)
    elif plotter.crayon.designer is None:
        raise WebRenderingError("no crayon session: pass a mesh or call plotter.crayon.enable")
    plotter.window_size = tuple(view_size)
    _first_render(plotter)
    server = get_server(name or f"crayon-web-{next(_names)}", client_type="vue3")
    return CrayonWebApp(plotter, server, view_size)


def serve(mesh, *, host="127.0.0.1", port=0, ready=None, **designer_options) -> None:
    """Serve the crayon page for ``mesh`` until interrupted; print its URL when listening.

    The URL carries the session's secret: only who has it can use the page. A ``host`` other
    than loopback prints a warning on stderr (anyone on the network can reach the page then).

    Parameters
    ----------
    mesh : pyvista.DataSet | str | pathlib.Path
    host : str
        Interface to listen on (loopback unless told otherwise).
    port : int
        Port; 0 picks a free one.
    ready : callable, optional
        Called with the :class:`CrayonWebApp` once the server listens.
    **designer_options
        Passed to ``plotter.crayon.enable``.
    """
    warning = exposure_warning(host)
    if warning is not None:
        print(warning, file=sys.stderr, flush=True)
    plotter = pv.Plotter(off_screen=True, theme=pv.themes.DarkTheme())  # the model stands out
    # the page lists the keys and the status itself, beside the view
    app = build_app(plotter, mesh, show_help=False, show_status=False, **designer_options)

    def on_ready(**_):
        print(f"crayon-vtk: serving on {app.gate.url(host)}", flush=True)
        if ready is not None:
            ready(app)

    app.server.controller.on_server_ready.add(on_ready)
    try:
        app.server.start(
            host=host, port=port, open_browser=False, show_connection_info=False, timeout=0
        )
    finally:
        plotter.close()


def show(
    plotter,
    *,
    mode="server",
    width=None,
    height=None,
    server_proxy_enabled=None,
    server_proxy_prefix=None,
):
    """Show the crayon page for ``plotter`` in a notebook cell (a trame server in the kernel).

    The same view, buttons, lights list and status line as ``crayon-vtk serve``. Painting needs
    server rendering; ``plotter.show(jupyter_backend="server")`` paints too (no keys, no brush
    cursor), while ``"client"`` draws with vtk.js in the browser where a drag only rotates.

    Where the browser is not on the kernel's machine (JupyterHub, Binder), the page goes through
    the notebook server's ``jupyter-server-proxy``, as pyvista's trame backend does: with
    ``pyvista.global_theme.trame.server_proxy_enabled`` (set by pyvista from
    ``PYVISTA_TRAME_SERVER_PROXY_PREFIX`` or ``JUPYTERHUB_SERVICE_PREFIX``) the frame's address is
    ``server_proxy_prefix + port + "/?secret=..."``, and the websocket accepts the notebook
    server's ``Origin`` (:func:`~crayon_vtk.ui.web_guard.proxied_origin_allowed`); the secret is
    required all the same.

    Parameters
    ----------
    plotter : pyvista.Plotter
        With ``plotter.crayon.enable(mesh)`` done.
    mode : {"server"}
        Anything else raises: client-side rendering cannot paint.
    width, height : int, optional
        Size of the view in pixels (default :data:`VIEW_SIZE`).
    server_proxy_enabled : bool, optional
        Show the page through the notebook server's proxy; default
        ``pyvista.global_theme.trame.server_proxy_enabled``.
    server_proxy_prefix : str, optional
        The proxy's URL prefix (``"/proxy/"``, ``"/user/<name>/proxy/"`` or an absolute
        ``https://`` URL); default ``pyvista.global_theme.trame.server_proxy_prefix``.

    Returns
    -------
    IPython.display.IFrame
        Its ``src`` is the page's URL (with the session's secret): ``http://127.0.0.1:PORT/...``
        or, behind a proxy, ``prefix + PORT + "/..."``; ``.app`` is the :class:`CrayonWebApp`.

    Raises
    ------
    WebRenderingError
        For a client-side mode, or without the web extra.
    InvalidOptionError
        For a proxy prefix that is not a URL path or an ``http(s)`` URL
        (:func:`~crayon_vtk.ui.web_guard.clean_proxy_prefix`).
    """
    if mode not in SERVER_MODES:
        raise WebRenderingError(
            f"painting needs server rendering: mode={mode!r} renders in the browser, where a "
            "drag only rotates the camera; use mode='server' (or "
            "plotter.show(jupyter_backend='server'))"
        )
    _require_trame()
    from IPython.display import IFrame

    prefix = _proxy_prefix(server_proxy_enabled, server_proxy_prefix)  # checked before starting
    size = (width or VIEW_SIZE[0], height or VIEW_SIZE[1])
    app = build_app(plotter, view_size=size)
    _launch_in_kernel(app.server)
    src = app.gate.url("127.0.0.1") if prefix is None else app.gate.proxied_url(prefix)
    frame = IFrame(src, size[0] + 340, size[1] + 100)
    # the app rides on the IFrame, for the caller to stop it (documented under Returns)
    frame.app = app  # type: ignore[attr-defined]
    return frame


def _proxy_prefix(enabled, prefix) -> str | None:
    """The checked proxy prefix :func:`show` uses, ``None`` without a proxy.

    pyvista's rule (``trame_pyvista.jupyter.build_url``): an argument left ``None`` is read
    from ``pyvista.global_theme.trame``; the prefix counts only while the proxy is enabled.
    """
    trame = pv.global_theme.trame
    if enabled is None:
        enabled = trame.server_proxy_enabled
    if not enabled:
        return None
    return clean_proxy_prefix(trame.server_proxy_prefix if prefix is None else prefix)


def _launch_in_kernel(server) -> None:
    """Start ``server`` as a task of the kernel's running event loop and wait until it listens."""
    import asyncio
    import threading

    try:
        asyncio.get_running_loop()
    except RuntimeError:
        raise WebRenderingError(
            "show() runs in a notebook kernel; in a script use crayon_vtk.ui.web.serve"
        ) from None
    if threading.current_thread() is not threading.main_thread():
        raise WebRenderingError("show() must run on the kernel's main thread")
    import nest_asyncio2

    nest_asyncio2.apply()  # the cell runs inside the loop; waiting for the server needs nesting

    async def start():
        server.start(
            exec_mode="task",
            host="127.0.0.1",
            port=0,
            open_browser=False,
            show_connection_info=False,
            disable_logging=True,
            timeout=0,
        )
        await server.ready

    asyncio.run(start())


def main(mesh, host="127.0.0.1", port=0) -> int:
    """``crayon-vtk serve``: serve ``mesh`` until Ctrl-C."""
    try:
        serve(mesh, host=host, port=port)
    except KeyboardInterrupt:
        print("crayon-vtk: stopped", file=sys.stderr)
    return 0
