"""Headless Debian chromium through playwright, for the screenshot, the bench and the e2e test.

Uses the system browser at ``/usr/bin/chromium`` (LIBRARY_NOTES "Browser tests of a viser page");
``playwright install`` is never needed. WebGL renders on SwiftShader (CPU).
"""

from __future__ import annotations

import contextlib
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from app.errors import BrowserMissing

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]


@contextlib.contextmanager
def chromium(width: int = 1280, height: int = 800) -> Iterator[Any]:
    """A playwright browser context on the system chromium (fresh profile, given viewport)."""
    if not CHROMIUM.exists():
        raise BrowserMissing(
            f"{CHROMIUM} is missing: install it with `apt-get install -y chromium` "
            "(never `playwright install`)"
        )
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="playground-chromium-") as profile:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                profile,
                executable_path=str(CHROMIUM),
                headless=True,
                args=CHROMIUM_ARGS,
                viewport={"width": width, "height": height},
            )
            try:
                yield ctx
            finally:
                ctx.close()


def open_playground(ctx: Any, url: str, viser_server: Any, timeout: float = 60.0) -> Any:
    """Open ``url`` in a new page and wait until the viser server sees the client connected."""
    before = set(viser_server.get_clients())
    page = ctx.new_page()
    page.goto(url)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if set(viser_server.get_clients()) - before:
            page.wait_for_selector("canvas", timeout=timeout * 1000)
            return page
        time.sleep(0.1)
    raise TimeoutError(f"no viser client connected from {url} within {timeout} s")
