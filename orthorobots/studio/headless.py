"""Driving the studio's page in headless Chromium with selenium: what the tests, the latency benchmark and the
documentation's screenshot share.  The only module of orthorobots that imports selenium (the ``test`` extra).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

__all__ = ["CHROMIUM_FLAGS", "chromium", "move_slider", "open_page", "wait_for"]

#: Chromium's headless flags (software WebGL for meshcat, no network of its own, a fresh profile per run).
CHROMIUM_FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-extensions", "--disable-dev-shm-usage")


def chromium(width: int = 1400, height: int = 860):
    """A selenium driver of headless Chromium (Debian's ``chromium`` and ``chromium-driver``) that keeps the
    console's messages (``driver.get_log("browser")``); ``driver.profile`` is its profile folder, removed by
    :func:`close`.

    Raises
    ------
    FileNotFoundError
        When ``chromium`` or ``chromedriver`` is not installed.
    """
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_exe = shutil.which("chromedriver")
    if exe is None or driver_exe is None:
        raise FileNotFoundError("chromium and chromedriver are needed (apt-get install -y chromium chromium-driver)")
    profile = Path(tempfile.mkdtemp(prefix="orthorobots-chromium-"))
    options = Options()
    options.binary_location = exe
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(driver_exe), options=options)
    driver.profile = profile
    return driver


def close(driver) -> None:
    """Quit the browser and remove its profile."""
    try:
        driver.quit()
    finally:
        shutil.rmtree(driver.profile, ignore_errors=True)


def wait_for(driver, script: str, timeout: float = 60.0, every: float = 0.02):
    """Run ``script`` (JavaScript returning a value) until its value is truthy; return it.

    Raises
    ------
    TimeoutError
        With the last value.
    """
    deadline = time.monotonic() + timeout
    value = None
    while time.monotonic() < deadline:
        value = driver.execute_script(script)
        if value:
            return value
        time.sleep(every)
    raise TimeoutError(f"{script!r} still {value!r} after {timeout:g} s")


def open_page(driver, url: str, timeout: float = 120.0) -> dict:
    """Load the studio's page and wait until its section and its 3D view are drawn; return ``window.studio``'s
    counters."""
    driver.get(url)
    return wait_for(driver, "const s = window.studio; return s && s.drawn.section >= 1 && s.drawn.scene >= 1 && "
                            "!s.busy.section && !s.busy.scene && s.drawn", timeout)


def move_slider(driver, name: str, value: float, scene: bool = True, timeout: float = 60.0) -> int:
    """Move the slider of ``name`` (a length or ``kmin``) to ``value`` as a user's drag does (an ``input``
    event), wait until the page has repainted the section and the readout (and the 3D view, with ``scene``),
    and return the move's sequence number.  The page itself says when (``window.studio.whenDrawn``: one WebDriver
    round trip per move, and no polling that would compete with the page for the processor)."""
    driver.set_script_timeout(timeout)
    return int(driver.execute_async_script(
        "const done = arguments[arguments.length - 1], s = window.studio;"
        "const r = document.getElementById(arguments[0] + '-range'); r.value = arguments[1];"
        "r.dispatchEvent(new Event('input', {bubbles: true}));"
        "s.whenDrawn(s.seq, arguments[2]).then(done);", name, value, scene))
