"""The crayon in a notebook: a real ipykernel driven through jupyter_client."""

import os
import time

import pytest

from .conftest import ROOT
from .test_web_browser import driver  # noqa: F401  (fixture)

if os.environ.get("CI", "").lower() != "true":  # under CI a missing web extra fails collection
    pytest.importorskip("trame_rca", reason="needs the web extra")
    pytest.importorskip("jupyter_client", reason="needs jupyter_client")
    pytest.importorskip("ipykernel", reason="needs ipykernel")
import ipykernel  # noqa: E402, F401
import jupyter_client  # noqa: E402, F401
import trame_rca  # noqa: E402, F401


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    """A python3 kernel running in the worktree; ``run(code) -> stdout`` (errors raise)."""
    from jupyter_client.manager import start_new_kernel

    # an existing empty folder: trame-vtklocal (pulled in by trame-pyvista) then downloads nothing
    env = dict(os.environ, VTK_WASM_DIR_OVERRIDE=str(tmp_path_factory.mktemp("no-wasm")))
    km, kc = start_new_kernel(kernel_name="python3", cwd=str(ROOT), env=env)

    def run(code, timeout=120):
        msg_id = kc.execute(code)
        out, error = [], None
        while True:
            msg = kc.get_iopub_msg(timeout=timeout)
            if msg["parent_header"].get("msg_id") != msg_id:
                continue
            kind, content = msg["msg_type"], msg["content"]
            if kind == "stream" and content["name"] == "stdout":
                out.append(content["text"])
            elif kind == "error":
                error = f"{content['ename']}: {content['evalue']}"
            elif kind == "status" and content["execution_state"] == "idle":
                break
        if error:
            raise AssertionError(error)
        return "".join(out)

    run(
        "import numpy as np, pyvista as pv\n"
        "from vtkmodules.vtkWebCore import vtkWebApplication, vtkWebInteractionEvent\n"
        "pl = pv.Plotter(notebook=True, window_size=(400, 300))\n"
        "d = pl.crayon.enable(pv.Sphere(theta_resolution=60, phi_resolution=60))\n"
    )
    yield run
    kc.stop_channels()
    km.shutdown_kernel(now=True)


def test_server_backend_paints_and_keeps_the_camera(kernel):
    out = kernel(
        "w = pl.show(jupyter_backend='server', return_viewer=True)\n"
        "web_app = vtkWebApplication()\n"
        "def ev(buttons, x, y):  # what trame-vtk's remote view sends (x, y in [0, 1])\n"
        "    e = vtkWebInteractionEvent(); e.SetButtons(buttons); e.SetX(x); e.SetY(y)\n"
        "    web_app.HandleInteractionEvent(pl.render_window, e)\n"
        "def drag():\n"
        "    ev(1, 0.42, 0.5)\n"
        "    for x in np.linspace(0.42, 0.58, 8): ev(1, x, 0.5)\n"
        "    ev(0, 0.58, 0.5)\n"
        "cam = np.array(pl.camera_position.to_list())\n"
        "pl.crayon.set_pen('bright')\n"
        "drag()\n"
        "moved = np.abs(np.array(pl.camera_position.to_list()) - cam).max()\n"
        "print('RESULT', len(d.pending_strokes), moved)\n"
        "pl.crayon.set_pen(None)\n"
        "drag()\n"
        "moved = np.abs(np.array(pl.camera_position.to_list()) - cam).max()\n"
        "print('RESULT', len(d.pending_strokes), moved)\n"
    )
    (pending, moved), (pending_rotate, moved_rotate) = (
        line.split()[1:] for line in out.splitlines() if line.startswith("RESULT")
    )
    assert int(pending) == 1 and float(moved) == 0.0
    assert int(pending_rotate) == 1 and float(moved_rotate) > 0.01
    kernel("pl.crayon.clear_strokes()")


def test_client_mode_is_refused_with_a_reason(kernel):
    with pytest.raises(AssertionError, match="WebRenderingError: painting needs server rendering"):
        kernel("import crayon_vtk.ui.web as web\nweb.show(pl, mode='client')")


def test_panel_beside_the_view_paints_from_the_browser(kernel, driver):  # noqa: F811
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    out = kernel(
        "import crayon_vtk.ui.web as web\n"
        "panel = web.show(pl, width=400, height=300)\n"
        "pl.crayon.set_pen(None)\n"
        "pl.crayon.report('panel shown')\n"  # no stale stroke message from an earlier test
        "print('URL', panel.src)\n"
    )
    url = next(line.split()[1] for line in out.splitlines() if line.startswith("URL"))
    assert url.startswith("http://127.0.0.1:")
    wait = WebDriverWait(driver, 60, poll_frequency=0.05)  # generous: CI machines are shared
    driver.get(url)
    view = wait.until(lambda d: d.find_element(By.ID, "crayon-view"))
    wait.until(lambda d: view.find_elements(By.CSS_SELECTOR, "img[src^='blob:']"), "no first image")
    status = driver.find_element(By.ID, "crayon-status")
    driver.find_element(By.ID, "crayon-bright").click()
    wait.until(lambda d: "pen: bright" in status.text, "Bright not applied")
    chain = ActionChains(driver, duration=50).move_to_element_with_offset(view, -40, 0)
    chain.click_and_hold()
    for _ in range(8):
        chain.move_by_offset(10, 0)
    chain.release().perform()
    wait.until(lambda d: "1 pending" in status.text, "no stroke recorded")
    out = kernel("print('RESULT', len(d.pending_strokes), pl.crayon.pen)")  # the kernel's state
    assert next(line for line in out.splitlines() if line.startswith("RESULT")) == "RESULT 1 bright"
    t_solve = time.monotonic()
    driver.find_element(By.ID, "crayon-solve").click()
    wait.until(lambda d: status.text.startswith(("solved", "rejected")), "no solve")
    print(f"notebook panel: Solve click to status {time.monotonic() - t_solve:.2f} s")
    out = kernel("print('RESULT', len(d.pending_strokes), pl.crayon.message)")
    result = next(line.split() for line in out.splitlines() if line.startswith("RESULT"))
    assert result[1] == "0" and result[2] in ("solved:", "rejected:"), status.text
