"""Tests that need system libraries beyond Python: skipped with the reason where the libraries are absent,
failed instead where ``CUBESTUDY_REQUIRE_SYSTEM_LIBS=1`` (as .ci/run sets it, after installing them), so CI
runs every test."""

from __future__ import annotations

import os
import shutil

import pytest

STRICT = "CUBESTUDY_REQUIRE_SYSTEM_LIBS"


def require(available: bool, what: str, reason: str) -> None:
    """Go on where ``available``; else skip with ``reason`` (fail under CUBESTUDY_REQUIRE_SYSTEM_LIBS=1)."""
    if available:
        return
    message = f"{what}: {reason}"
    if os.environ.get(STRICT) == "1":
        pytest.fail(f"{message} ({STRICT}=1: a missing system library fails the test)")
    pytest.skip(message)


def require_vtk_rendering() -> None:
    from plotting.offscreen import INSTALL_COMMAND, vtk_offscreen

    support = vtk_offscreen()
    require(support.available, "needs VTK off-screen rendering", f"{support.reason}; {INSTALL_COMMAND}")


def chromium_binaries() -> tuple[str, str]:
    """Paths of chromium and chromedriver (skips or fails, as ``require``, where they are missing)."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    require(bool(browser and driver), "needs headless Chromium",
            "chromium or chromedriver not found; apt-get install -y chromium chromium-driver")
    return browser, driver
