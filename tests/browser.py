"""Debian's headless Chromium driven by Selenium with Debian's chromedriver, for the
designer's browser test and its latency benchmark. Nothing is downloaded: both binaries
come from the Debian packages ``chromium`` and ``chromium-driver`` (``.ci/system-deps.sh``
installs them)."""

from __future__ import annotations

import shutil
from pathlib import Path

from cpo.core.errors import InputError

# the network is closed on CI machines: without these Chromium keeps trying to reach Google
FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


def binaries() -> tuple[str | None, str | None]:
    """(chromium, chromedriver) paths, None where missing."""
    return shutil.which("chromium") or shutil.which("chromium-browser"), shutil.which("chromedriver")


def chromium(profile_dir: Path, size: tuple[int, int] = (1400, 900)):
    """A Selenium Chrome driver on Debian's Chromium with a fresh profile in ``profile_dir``;
    the caller quits it."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    browser, driver = binaries()
    if not (browser and driver):
        raise InputError("Debian's chromium and chromium-driver are needed (apt-get install chromium chromium-driver)")
    opts = Options()
    for a in (*FLAGS, f"--user-data-dir={profile_dir}", f"--window-size={size[0]},{size[1]}"):
        opts.add_argument(a)
    opts.binary_location = browser
    return webdriver.Chrome(options=opts, service=Service(driver))


def close_notices(drv, settle_s: float = 0.5) -> int:
    """Close the notifications viser's page shows (on a machine without a GPU, its
    "Software WebGL rendering detected": the client raises it unconditionally and has no
    option to leave it out), so a screenshot shows the page as a user with a GPU sees it.
    Returns how many were closed."""
    import time

    from selenium.webdriver.common.by import By

    buttons = drv.find_elements(By.CSS_SELECTOR, ".mantine-Notification-closeButton")
    for b in buttons:
        b.click()
    if buttons:
        time.sleep(settle_s)  # the notification's closing animation
    return len(buttons)
