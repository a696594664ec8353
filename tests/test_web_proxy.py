"""The notebook page behind a server proxy (JupyterHub, Binder): address, Origin rule, secret.

A real kernel runs ``crayon_vtk.web.show`` with pyvista's trame proxy settings set in its
theme; a websocket client then plays jupyter-server-proxy, which forwards the browser's
``Host`` and ``Origin`` headers (the notebook server's) to the page's server on 127.0.0.1.
"""

import re

import pytest

from crayon_vtk.errors import InvalidOptionError
from crayon_vtk.ui.web_guard import clean_proxy_prefix, proxied_origin_allowed

from .test_notebook import kernel  # noqa: F401  (fixture: a real ipykernel)

HUB = "hub.example.org"  # the notebook server as the browser reaches it
PREFIX = "/user/ada/proxy/"  # JUPYTERHUB_SERVICE_PREFIX + "proxy/", as pyvista builds it


# -- the pure rules ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "prefix, clean",
    [(None, ""), (False, ""), ("/proxy/", "/proxy/"), ("/user/ada/proxy", "/user/ada/proxy/")]
    + [("https://hub.example.org/user/ada/proxy/", "https://hub.example.org/user/ada/proxy/")],
)
def test_a_proxy_prefix_is_kept_as_pyvista_builds_it(prefix, clean):
    assert clean_proxy_prefix(prefix) == clean


@pytest.mark.parametrize(
    "prefix",
    ['/p/"><script>alert(1)</script>', "javascript:alert(1)//", "//evil.example/", "a b/"]
    + ["https://user@hub.example/", "/p/?x=1", "/p/#x", 8888, "/" * 2000],
)
def test_a_hostile_proxy_prefix_is_refused_by_name(prefix):
    with pytest.raises(InvalidOptionError, match="server_proxy_prefix"):
        clean_proxy_prefix(prefix)


def test_the_proxied_origin_rule():
    port = 40123
    # the page as served through the notebook server (Host forwarded by the proxy)
    assert proxied_origin_allowed(f"https://{HUB}", HUB, port, PREFIX)
    assert proxied_origin_allowed("http://localhost:8888", "localhost:8888", port, PREFIX)
    # another site's page, a missing Origin, a Host that is not the Origin's
    assert not proxied_origin_allowed("https://evil.example", HUB, port, PREFIX)
    assert not proxied_origin_allowed(None, HUB, port, PREFIX)
    assert not proxied_origin_allowed(f"https://{HUB}", None, port, PREFIX)
    # a rebound domain reaching this server directly names this server's port
    assert not proxied_origin_allowed(
        f"http://rebound.example:{port}", f"rebound.example:{port}", port, PREFIX
    )
    # an absolute prefix fixes the origin, whatever the Host says
    absolute = f"https://{HUB}/user/ada/proxy/"
    assert proxied_origin_allowed(f"https://{HUB}", "anything", port, absolute)
    assert not proxied_origin_allowed(f"http://{HUB}", HUB, port, absolute)
    assert not proxied_origin_allowed("https://evil.example", "evil.example", port, absolute)


# -- show() in a kernel under a simulated proxy -----------------------------------------------


@pytest.fixture(scope="module")
def proxied(kernel):  # noqa: F811
    """``(src, port, secret)`` of the page shown with pyvista's proxy settings on."""
    out = kernel(
        "import crayon_vtk.ui.web as web\n"
        "pv.global_theme.trame.server_proxy_enabled = True\n"
        f"pv.global_theme.trame.server_proxy_prefix = {PREFIX!r}\n"
        "panel = web.show(pl, width=400, height=300)\n"
        "print('SRC', panel.src)\n"
        "print('HTML', panel.src in panel._repr_html_())\n"
    )
    lines = dict(line.split(" ", 1) for line in out.splitlines() if " " in line)
    match = re.fullmatch(r"(.*?)(\d+)/\?secret=([\w-]+)", lines["SRC"].strip())
    assert match, lines["SRC"]
    assert lines["HTML"].strip() == "True"
    prefix, port, secret = match.groups()
    return prefix, int(port), secret


def test_show_returns_the_proxied_address(proxied):
    prefix, port, secret = proxied
    assert prefix == PREFIX  # prefix + port + path, as pyvista's build_url
    assert 1024 <= port < 65536 and len(secret) >= 40


def test_a_hostile_theme_prefix_is_refused_before_a_server_starts(kernel):  # noqa: F811
    with pytest.raises(AssertionError, match="InvalidOptionError: server_proxy_prefix"):
        kernel("web.show(pl, server_proxy_enabled=True, server_proxy_prefix='/p/\"><b>')")


async def _hello(port, *, origin, host, secret):
    """Open the websocket as the proxy forwards it; the hello's reply, or the HTTP status."""
    import aiohttp

    from .test_web_security import Client

    session = aiohttp.ClientSession()
    try:
        ws = await session.ws_connect(
            f"ws://127.0.0.1:{port}/ws",
            origin=origin,
            headers={"Host": host},
            max_msg_size=0,
            timeout=aiohttp.ClientWSTimeout(ws_receive=10, ws_close=5),
        )
    except aiohttp.WSServerHandshakeError as exc:
        await session.close()
        return exc.status
    client = Client(session, ws)
    try:
        reply = await client.hello(secret)
        if "error" in reply:
            return reply["error"]["message"]
        return "state" if "result" in await client.call("trame.state.get") else reply
    finally:
        await client.close()


def test_the_proxied_origin_with_the_secret_connects_and_without_it_is_refused(proxied):
    from .test_web_security import run

    _, port, secret = proxied
    hub = dict(origin=f"https://{HUB}", host=HUB)
    assert run(_hello(port, secret=secret, **hub)) == "state"
    assert "Authentication failed" in run(_hello(port, secret="wslink-secret", **hub))
    assert "Authentication failed" in run(_hello(port, secret="", **hub))
    # another site's page through the proxy, and the hub's Origin sent straight to the port
    assert run(_hello(port, secret=secret, origin="https://evil.example", host=HUB)) == 403
    direct = f"127.0.0.1:{port}"
    assert run(_hello(port, secret=secret, origin=f"https://{HUB}", host=direct)) == 403
    # the kernel's own machine still reaches the page directly
    assert run(_hello(port, secret=secret, origin=f"http://{direct}", host=direct)) == "state"
