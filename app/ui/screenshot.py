"""Save screenshots of the running playground: ``python -m app.ui.screenshot [out.png]``.

Starts the playground (default scenario), opens it in headless chromium at 1440 × 900, and does
what a user would: closes the software-WebGL notice, ticks "Follow robot", presses Play, lets
the robot walk a few seconds in the view the page opened on (the overview), and writes the page
to ``static/screenshot.png`` (for the README). Then it presses the "Feet" camera button, pauses,
and writes ``static/screenshot-feet.png`` (the soles with the ZMP and COP discs). Last it starts
the ``soccer_2v2`` match, closes the notice, presses Play and the "Field" camera button, and
writes ``static/screenshot-soccer.png`` after a few seconds of play. No camera is set by this
script: the views are the GUI's.

The status line and the event log start with emoji (✅, ⚠️): install an emoji font for the
browser first (Debian: ``apt-get install -y fonts-noto-color-emoji``), or they show as boxes.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from app.ui.browser import chromium, open_playground
from app.ui.server import serve

STATIC = Path(__file__).resolve().parents[2] / "static"
OUT = STATIC / "screenshot.png"


def take_screenshot(
    out: Path = OUT,
    feet_out: Path | None = None,
    scenario: str | None = None,
    walk_seconds: float = 6.0,
    port: int = 8620,
) -> list[Path]:
    """Write the overview after ``walk_seconds`` [s] of walking to ``out`` and, if
    ``feet_out`` is given, the feet view to it; returns the paths written."""
    server = serve(port=port, scenario=scenario, block=False)
    written = []
    try:
        with chromium(width=1440, height=900) as ctx:
            page = _open(ctx, server)
            page.get_by_text("Follow robot").click()
            page.get_by_role("button", name="Play").click()
            time.sleep(walk_seconds)
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
            written.append(out)
            if feet_out is not None:
                page.get_by_role("button", name="Feet", exact=True).click()
                time.sleep(0.5)
                page.get_by_role("button", name="Pause").click()
                time.sleep(2.0)
                page.screenshot(path=str(feet_out))
                written.append(feet_out)
    finally:
        server.stop()
    return written


def take_match_screenshot(
    out: Path, scenario: str = "soccer_2v2", play_seconds: float = 8.0, port: int = 8621
) -> Path:
    """Write the whole field of the ``scenario`` match after ``play_seconds`` [s] to ``out``."""
    server = serve(port=port, scenario=scenario, block=False)
    try:
        with chromium(width=1440, height=900) as ctx:
            page = _open(ctx, server)
            page.get_by_role("button", name="Play").click()
            page.get_by_role("button", name="Field", exact=True).click()
            time.sleep(play_seconds)
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
    finally:
        server.stop()
    return out


def _open(ctx, server):  # noqa: ANN001, ANN202 - a playwright context and page
    page = open_playground(ctx, server.url, server.viser)
    time.sleep(1.0)
    # The "software WebGL" notice would cover part of the field.
    close = page.locator(".mantine-Notification-closeButton")
    for i in range(close.count()):
        close.nth(i).click()
    return page


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    feet = out.with_name(out.stem + "-feet" + out.suffix)
    for path in take_screenshot(out, feet_out=feet):
        print(path)
    print(take_match_screenshot(out.with_name(out.stem + "-soccer" + out.suffix)))


if __name__ == "__main__":
    main()
