"""Open a local HTML page in headless Chromium (Debian packages chromium and chromium-driver) through WebDriver.

``load_page`` returns what a reader would see: each image's load state, the
browser console's messages and the URL of every resource the page fetched,
and saves a full-page screenshot.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from system_libs import chromium_binaries

CHROMIUM_FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                  "--disable-background-networking", "--disable-extensions", "--disable-sync",
                  "--no-first-run", "--no-default-browser-check", "--hide-scrollbars", "--window-size=1400,1000")


@dataclass
class PageLoad:
    images: list[dict]  # src, complete, natural width and height (px)
    console: list[dict]  # level (Chromium: SEVERE, WARNING, INFO, DEBUG), message
    resources: list[str]  # URLs of the page's images, scripts, links and fetched resources
    title: str
    screenshot: Path


def load_page(page: Path, screenshot: Path) -> PageLoad:
    """Load ``page`` (a local file) in headless Chromium, wait for it, and report what loaded (skipped, or failed
    under CUBESTUDY_REQUIRE_SYSTEM_LIBS=1, without Chromium)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    browser, driver_path = chromium_binaries()
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    try:
        driver.set_page_load_timeout(60)
        driver.set_script_timeout(60)
        driver.get(Path(page).resolve().as_uri())
        driver.execute_async_script(
            "const done = arguments[arguments.length - 1];"
            "Promise.all(Array.from(document.images).map(i => i.complete ? null : "
            "new Promise(r => { i.onload = r; i.onerror = r; }))).then(() => done());")
        images = driver.execute_script(
            "return Array.from(document.images).map(i => ({src: i.getAttribute('src'), complete: i.complete, "
            "width: i.naturalWidth, height: i.naturalHeight}));")
        resources = driver.execute_script(  # resource timing skips file:// loads, so ask each element too
            "return [...performance.getEntriesByType('resource').map(e => e.name), "
            "...Array.from(document.querySelectorAll('img, script, link, iframe')).map(e => e.currentSrc || "
            "e.src || e.href)].filter(u => u && !u.startsWith('data:'));")
        height = driver.execute_script("return document.documentElement.scrollHeight;")
        driver.set_window_size(1400, min(int(height) + 100, 16000))
        driver.save_screenshot(str(screenshot))
        console = [{"level": e["level"], "message": e["message"]} for e in driver.get_log("browser")]
        return PageLoad(images, console, resources, driver.title, Path(screenshot))
    finally:
        driver.quit()
