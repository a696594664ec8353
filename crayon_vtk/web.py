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

Examples
--------
>>> import pyvista as pv
>>> from crayon_vtk.web import build_app, press_event
>>> p = pv.Plotter(off_screen=True)
>>> app = build_app(p, pv.Sphere(theta_resolution=40, phi_resolution=40), view_size=(300, 300))
>>> p.crayon.set_pen("bright", radius_px=12)
>>> at = dict(y=150, w=300, h=300)
>>> drag = [press_event("LeftButtonPress", x=130, **at)]
>>> drag += [press_event("MouseMove", x=x, **at) for x in range(135, 175, 5)]
>>> drag += [press_event("LeftButtonRelease", x=170, **at)]
>>> for e in drag:
...     app.adapter.on_interaction("crayon", e)
>>> len(p.crayon.designer.pending_strokes)
1
>>> for kind in ("KeyDown", "KeyPress", "KeyUp"):  # one press of Enter as the page sends it
...     app.adapter.on_interaction("crayon", press_event(kind, key="Enter"))
>>> app.state.status.split(":")[0], len(p.crayon.designer.pending_strokes)
('solved', 0)
>>> p.close()
"""

from __future__ import annotations

import sys
from itertools import count

import pyvista as pv

from .errors import CrayonError
from .plotter_component import KEYS, MAX_RADIUS_PX, MIN_RADIUS_PX

#: Browser key names (``KeyboardEvent.key``) that differ from the crayon's VTK keysyms.
BROWSER_KEYS = {"Enter": "Return", "[": "bracketleft", "]": "bracketright"}
#: Rendering modes that keep the picture on the server, where the strokes are recorded.
SERVER_MODES = ("server",)
#: Page size of the view in CSS pixels (the render window follows it).
VIEW_SIZE = (800, 600)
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
    >>> crayon_key({"key": "Enter"}), crayon_key({"key": "q"})
    ('Return', None)
    """
    key = event.get("key")
    key = BROWSER_KEYS.get(key, key)
    return key if key in KEYS else None


def _make_adapter_class():
    from trame_rca.utils import RcaViewAdapter

    class CrayonViewAdapter(RcaViewAdapter):
        """trame-rca's view adapter with the crayon's keys: each runs once per press.

        Key-down events of :data:`~crayon_vtk.plotter_component.KEYS` (browser names mapped by
        :data:`BROWSER_KEYS`) run the crayon's key action; every other key event is dropped.
        Pointer events go to VTK's remote interaction adapter as trame-rca sends them.
        """

        def __init__(self, window, name, *, plotter, on_change, **kwargs):
            super().__init__(window, name, **kwargs)
            self._plotter = plotter
            self._on_change = on_change

        def on_interaction(self, origin, event):
            kind = event.get("type", "")
            if kind.lower().startswith("key"):
                key = crayon_key(event)
                if kind == "KeyDown" and key is not None:
                    crayon = self._plotter.crayon
                    try:
                        crayon.key_action(key)()
                    except CrayonError as exc:
                        crayon.report(str(exc))
                    self._on_change()
                return
            super().on_interaction(origin, event)

    return CrayonViewAdapter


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
                    min=MIN_RADIUS_PX,
                    max=min(MAX_RADIUS_PX, 60),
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
    plotter = pv.Plotter(off_screen=True, theme=pv.themes.DarkTheme())  # the model stands out
    # the page lists the keys and the status itself, beside the view
    app = build_app(plotter, mesh, show_help=False, show_status=False, **designer_options)

    def on_ready(**_):
        print(f"crayon-vtk: serving on http://{host}:{app.server.port}/", flush=True)
        if ready is not None:
            ready(app)

    app.server.controller.on_server_ready.add(on_ready)
    try:
        app.server.start(
            host=host, port=port, open_browser=False, show_connection_info=False, timeout=0
        )
    finally:
        plotter.close()


def show(plotter, *, mode="server", width=None, height=None):
    """Show the crayon page for ``plotter`` in a notebook cell (a trame server in the kernel).

    The same view, buttons, lights list and status line as ``crayon-vtk serve``. Painting needs
    server rendering; ``plotter.show(jupyter_backend="server")`` paints too (no keys, no brush
    cursor), while ``"client"`` draws with vtk.js in the browser where a drag only rotates.

    Parameters
    ----------
    plotter : pyvista.Plotter
        With ``plotter.crayon.enable(mesh)`` done.
    mode : {"server"}
        Anything else raises: client-side rendering cannot paint.
    width, height : int, optional
        Size of the view in pixels (default :data:`VIEW_SIZE`).

    Returns
    -------
    IPython.display.IFrame
        Its ``src`` is the page's URL; ``.app`` is the :class:`CrayonWebApp`.

    Raises
    ------
    WebRenderingError
        For a client-side mode, or without the web extra.
    """
    if mode not in SERVER_MODES:
        raise WebRenderingError(
            f"painting needs server rendering: mode={mode!r} renders in the browser, where a "
            "drag only rotates the camera; use mode='server' (or "
            "plotter.show(jupyter_backend='server'))"
        )
    _require_trame()
    from IPython.display import IFrame

    size = (width or VIEW_SIZE[0], height or VIEW_SIZE[1])
    app = build_app(plotter, view_size=size)
    _launch_in_kernel(app.server)
    frame = IFrame(f"http://127.0.0.1:{app.server.port}/", size[0] + 340, size[1] + 100)
    frame.app = app
    return frame


def _launch_in_kernel(server) -> None:
    """Start ``server`` as a task of the kernel's running event loop and wait until it listens."""
    import asyncio
    import threading

    try:
        asyncio.get_running_loop()
    except RuntimeError:
        raise WebRenderingError(
            "show() runs in a notebook kernel; in a script use crayon_vtk.web.serve"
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
