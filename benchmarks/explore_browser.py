"""The explorer in a real browser: Voila serves it, headless Chromium drags a slider, screenshots are saved.

Usage::

    apt-get install -y chromium chromium-driver        # Debian's browser and its WebDriver
    .venv/bin/pip install -e ".[explore]" voila selenium
    .venv/bin/python benchmarks/explore_browser.py     # writes explore_before.png, explore_after.png to ./browser

A notebook of two lines (``app = av.explore("absorber")`` and ``app``) is
written to a new temporary folder and served by Voila on 127.0.0.1 (a free
port; a live kernel behind it).  Chromium (headless, through Selenium and
Debian's chromedriver: no browser is downloaded) opens the page, waits for
the sliders and the figure, takes a screenshot, drags the handle of the xi
slider 80 pixels to the right with the mouse and waits until the kernel has answered:
the slider's readout and the status line change and the figure's image is
replaced.  Then it takes the second screenshot and prints the readout and
status before and after.  It exits non-zero, saying what did not happen,
when a step times out.  Voila and the browser are stopped at the end.
"""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

NOTEBOOK = {
    "cells": [{"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [],
               "source": "import avabsorber as av\n\napp = av.explore(\"absorber\")\napp"}],
    "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}},
    "nbformat": 4, "nbformat_minor": 5,
}
SLIDER = "xi"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_http(url: str, seconds: float, server: subprocess.Popen) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if server.poll() is not None:
            raise SystemExit(f"voila ended with status {server.returncode} before serving {url}")
        try:
            with urllib.request.urlopen(url, timeout=5):
                return
        except OSError:
            time.sleep(0.5)
    raise SystemExit(f"voila did not answer at {url} within {seconds:.0f} s")


def _driver(width: int, height: int):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    browser = shutil.which("chromium") or "/usr/bin/chromium"
    chromedriver = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 f"--window-size={width},{height}"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(chromedriver), options=options)


def _slider(driver, name: str):
    """The widget box of the slider whose label is ``name`` (ipywidgets 8 markup)."""
    from selenium.webdriver.common.by import By

    for box in driver.find_elements(By.CSS_SELECTOR, ".widget-slider"):
        label = box.find_elements(By.CSS_SELECTOR, ".widget-label")
        if label and label[0].text.strip() == name:
            return box
    raise SystemExit(f"no slider labelled {name!r} on the page")


def _readout(box) -> str:
    from selenium.webdriver.common.by import By

    return box.find_element(By.CSS_SELECTOR, ".widget-readout").text.strip()


def _status(driver) -> str:
    from selenium.webdriver.common.by import By

    texts = [e.text for e in driver.find_elements(By.CSS_SELECTOR, ".widget-html") if "least J" in e.text
             or "failed" in e.text or "refused" in e.text]
    return texts[0].strip() if texts else ""


def _image_source(driver) -> str:
    from selenium.webdriver.common.by import By

    images = driver.find_elements(By.CSS_SELECTOR, ".widget-image")
    return images[0].get_attribute("src") if images else ""


def _until(what: str, test, seconds: float):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        value = test()
        if value:
            return value
        time.sleep(0.25)
    raise SystemExit(f"timed out after {seconds:.0f} s waiting for {what}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="browser", help="folder of the screenshots (made if missing)")
    parser.add_argument("--drag", type=int, default=80, help="pixels the xi handle is dragged (right: positive)")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds each step may take")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix="avabsorber-explore-browser-"))
    (folder / "explore.ipynb").write_text(json.dumps(NOTEBOOK))
    port = _free_port()
    url = f"http://127.0.0.1:{port}/"
    server = subprocess.Popen([sys.executable, "-m", "voila", "explore.ipynb", "--no-browser", f"--port={port}",
                               "--Voila.ip=127.0.0.1", "--VoilaConfiguration.show_tracebacks=True"], cwd=folder,
                              stdout=subprocess.DEVNULL, stderr=open(folder / "voila.log", "w"))
    driver = None
    try:
        _wait_http(url, args.timeout, server)
        driver = _driver(1400, 1000)
        t0 = time.monotonic()
        driver.get(url)
        from selenium.webdriver.common.action_chains import ActionChains
        from selenium.webdriver.common.by import By

        box = _until("the xi slider", lambda: _slider_or_none(driver), args.timeout)
        source = _until("the figure", lambda: _image_source(driver), args.timeout)
        status = _until("the status line", lambda: _status(driver), args.timeout)
        print(f"page ready in {time.monotonic() - t0:.1f} s: {SLIDER} = {_readout(box)}; {status}")
        driver.save_screenshot(str(out / "explore_before.png"))
        before = _readout(box)
        handle = box.find_element(By.CSS_SELECTOR, ".noUi-handle")
        t1 = time.monotonic()
        ActionChains(driver).click_and_hold(handle).move_by_offset(args.drag, 0).release().perform()
        _until("the readout to change", lambda: _readout(box) != before, args.timeout)
        _until("a new figure", lambda: _image_source(driver) not in ("", source), args.timeout)
        _until("a new status line", lambda: _status(driver) not in ("", status), args.timeout)
        print(f"after the drag ({time.monotonic() - t1:.1f} s to the new figure): {SLIDER} = {_readout(box)}; "
              f"{_status(driver)}")
        driver.save_screenshot(str(out / "explore_after.png"))
        print(f"wrote {out / 'explore_before.png'} and {out / 'explore_after.png'}")
        return 0
    finally:
        if driver is not None:
            driver.quit()
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
        shutil.rmtree(folder, ignore_errors=True)


def _slider_or_none(driver):
    try:
        return _slider(driver, SLIDER)
    except SystemExit:
        return None


if __name__ == "__main__":
    sys.exit(main())
