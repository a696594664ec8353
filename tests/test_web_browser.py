"""``crayon-vtk serve`` on a real mesh, painted in headless Chromium (Debian's, via selenium)."""

import io
import json
import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import pytest

from .conftest import ARTIFACTS, ROOT, mesh_path

if os.environ.get("CI", "").lower() != "true":  # under CI a missing web extra fails collection
    pytest.importorskip("trame_rca", reason="needs the web extra")

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
FLAGS = (
    "--headless=new --no-sandbox --disable-gpu --no-first-run --disable-background-networking "
    "--disable-component-update --disable-sync --window-size=1400,900"
).split()


def _require_browser():
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.path.exists(p)]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("selenium")
    if missing:
        reason = f"browser test needs {missing} (apt-get install chromium chromium-driver)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(reason + "; CI=true requires the browser")
        pytest.skip(reason)


@pytest.fixture
def server():
    """``crayon-vtk serve`` on the pelvis at a free loopback port; yields its URL."""
    mesh = mesh_path("pelvis_left_vhf.ply")
    proc = subprocess.Popen(
        [sys.executable, "-m", "crayon_vtk", "serve", str(mesh), "--port", "0"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    url, log = None, []
    deadline = time.monotonic() + 90
    while url is None and time.monotonic() < deadline and proc.poll() is None:
        try:
            line = lines.get(timeout=1)
        except queue.Empty:
            continue
        log.append(line)
        if "serving on http://127.0.0.1:" in line:
            url = line.split("serving on ")[1].strip()
    if url is None:
        proc.kill()
        pytest.fail("crayon-vtk serve printed no URL:\n" + "".join(log))
    assert "/?secret=" in url  # the session's secret: the page connects with it only
    yield url
    proc.terminate()
    proc.wait(timeout=20)


@pytest.fixture
def driver():
    _require_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in FLAGS:
        options.add_argument(flag)
    profile = tempfile.mkdtemp(prefix="crayon-chromium-")
    options.add_argument(f"--user-data-dir={profile}")
    d = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield d
    d.quit()
    shutil.rmtree(profile, ignore_errors=True)


def _rgb(png: bytes) -> np.ndarray:
    """(h, w, 3) float levels 0..255 of a PNG screenshot."""
    import matplotlib.image as mpimg

    return mpimg.imread(io.BytesIO(png), format="png")[..., :3] * 255.0


def _model_mask(rgb, background) -> np.ndarray:
    """(h, w) bool: the grey model, not the background nor the yellow glyphs or orange marks."""
    grey = np.ptp(rgb, axis=2) < 0.2 * rgb.max(axis=2) + 8  # also drops glyph and mark edges
    return grey & (np.abs(rgb.mean(axis=2) - background) > 12)


def test_paint_solve_keys_and_cursor_in_chromium(server, driver):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import WebDriverWait

    wait = WebDriverWait(driver, 30, poll_frequency=0.05)
    t0 = time.monotonic()
    driver.get(server)
    view = wait.until(lambda d: d.find_element(By.ID, "crayon-view"))
    wait.until(lambda d: view.find_elements(By.CSS_SELECTOR, "img[src^='blob:']"), "no first image")
    timings = {"page_to_first_image_s": time.monotonic() - t0}
    status = driver.find_element(By.ID, "crayon-status")
    time.sleep(0.5)  # let the first still frame replace the first interactive one
    w, h = view.size["width"], view.size["height"]

    def shot():
        return view.screenshot_as_png

    def at(x, y):  # element pixel (col, row) -> offset from the element's centre
        return int(round(x - w / 2)), int(round(y - h / 2))

    def wait_status(prefix):
        wait.until(lambda d: status.text.startswith(prefix), f"status never {prefix!r}")

    before_rgb = _rgb(shot())
    before = before_rgb.mean(axis=2)
    background = np.median(np.concatenate([before[:5].ravel(), before[-5:].ravel()]))
    model = _model_mask(before_rgb, background)
    rows, cols = np.nonzero(model)
    assert model.mean() > 0.05, "the model is not on the page"
    cy = int(np.median(rows))
    span = cols[rows == cy]
    x0, x1 = span.min() + 0.2 * np.ptp(span), span.max() - 0.2 * np.ptp(span)

    driver.find_element(By.ID, "crayon-bright").click()
    wait_status("")
    wait.until(lambda d: "pen: bright" in status.text, "Bright not applied")

    # the brush cursor follows the pointer (no button down), on the background left of the model
    hx, hy = max(40, cols.min() - 60), cy
    ActionChains(driver).move_to_element_with_offset(view, *at(hx, hy)).perform()

    def ring_radii():
        rgb = _rgb(shot())
        orange = (rgb[..., 0] > 140) & (rgb[..., 0] - rgb[..., 2] > 70)  # JPEG blurs the ring
        orows, ocols = np.nonzero(orange)
        r = np.hypot(ocols - hx, orows - hy)
        r = r[r < 30]
        return [r] if len(r) > 15 else None  # a list: WebDriverWait tests its truth

    (near,) = WebDriverWait(driver, 30, poll_frequency=0.2).until(
        lambda d: ring_radii(), "no brush cursor under the pointer"
    )
    assert np.median(near) == pytest.approx(10, abs=2.5)  # the 10 px default brush

    chain = ActionChains(driver, duration=50)
    chain.move_to_element_with_offset(view, *at(x0, cy)).click_and_hold()
    steps = 12
    for _ in range(steps):
        chain.move_by_offset(int(round((x1 - x0) / steps)), 0)
    chain.release().perform()
    t_up = time.monotonic()
    wait.until(lambda d: "1 pending" in status.text, "no stroke recorded")
    timings["pointer_up_to_status_s"] = time.monotonic() - t_up

    t_solve = time.monotonic()
    driver.find_element(By.ID, "crayon-solve").click()
    wait_status("solved")
    timings["solve_click_to_status_s"] = time.monotonic() - t_solve
    time.sleep(0.8)  # the still frame after the solve
    after_png = shot()
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(ARTIFACTS / "web_page.png"))  # the README's docs/web.png
    after_rgb = _rgb(after_png)
    after = after_rgb.mean(axis=2)

    band = np.zeros_like(model)
    band[cy - 6 : cy + 7, int(x0) : int(x1)] = True
    rows_far = rows[rows > cy + 0.6 * (rows.max() - cy)]
    far = np.zeros_like(model)
    far[rows_far.min() :, :] = True
    model_after = _model_mask(after_rgb, background)
    keep = model & model_after
    gain_band = float((after - before)[band & keep].mean())
    gain_far = float((after - before)[far & keep].mean())
    iou = float((model & model_after).sum() / (model | model_after).sum())
    # a camera move puts model pixels where the background was; new lights cannot
    outside = float((model_after & (np.abs(before - background) < 6)).sum() / model.sum())
    lights = driver.find_elements(By.CSS_SELECTOR, "#crayon-lights .v-list-item")

    # keyboard: a second stroke, Enter solves, u undoes
    chain = ActionChains(driver, duration=50)
    chain.move_to_element_with_offset(view, *at(x0, cy - 25)).click_and_hold()
    chain.move_by_offset(int(x1 - x0), 0).release().perform()
    wait.until(lambda d: "1 pending" in status.text, "no stroke recorded")
    ActionChains(driver).send_keys(Keys.ENTER).perform()
    wait_status("solved")
    solved_text = status.text
    ActionChains(driver).send_keys("u").perform()
    wait_status("undo")
    undo_text = status.text

    result = {
        **timings,
        "gain_band": gain_band,
        "gain_far": gain_far,
        "silhouette_iou": iou,
        "new_model_pixels_outside_old_silhouette": outside,
        "lights_listed": len(lights),
        "solved": solved_text,
        "undo": undo_text,
    }
    (ARTIFACTS / "web_browser.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result))

    assert gain_band - gain_far >= 10, result
    assert iou > 0.97 and outside < 0.005, result  # the camera did not move
    assert len(lights) >= 1
