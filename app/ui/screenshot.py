"""Save a screenshot of the running playground: ``python -m app.ui.screenshot [out.png]``.

Starts the playground (default scenario), opens it in headless chromium, presses Play, lets the
robot walk a few seconds with a view over its shoulder, and writes the page to
``static/screenshot.png`` (for the README).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from app.ui.browser import chromium, open_playground
from app.ui.server import serve

OUT = Path(__file__).resolve().parents[2] / "static" / "screenshot.png"


def take_screenshot(
    out: Path = OUT, scenario: str | None = None, walk_seconds: float = 6.0, port: int = 8620
) -> Path:
    """Write a screenshot of the playground after ``walk_seconds`` [s] of walking to ``out``."""
    server = serve(port=port, scenario=scenario, block=False)
    try:
        with chromium(width=1440, height=900) as ctx:
            page = open_playground(ctx, server.url, server.viser)
            time.sleep(1.0)
            # The "software WebGL" notice would cover part of the field.
            close = page.locator(".mantine-Notification-closeButton")
            for i in range(close.count()):
                close.nth(i).click()
            page.get_by_role("button", name="Play").click()
            time.sleep(walk_seconds)
            tel = server.session.snapshot()
            p = np.asarray(tel.base_position, dtype=float)
            goal = np.asarray(tel.target, dtype=float)
            ahead = (goal[:2] - p[:2]) / max(float(np.linalg.norm(goal[:2] - p[:2])), 1e-6)
            look = p[:2] + 1.2 * ahead
            span = min(max(float(np.linalg.norm(goal[:2] - p[:2])), 2.0), 4.0)
            back = (p[:2] - goal[:2]) / max(np.linalg.norm(goal[:2] - p[:2]), 1e-6)
            for client in server.viser.get_clients().values():
                with client.atomic():
                    client.camera.look_at = (look[0], look[1], 0.1)
                    client.camera.position = (
                        p[0] + 0.6 * span * back[0] - 0.4 * span * back[1],
                        p[1] + 0.6 * span * back[1] + 0.4 * span * back[0],
                        0.55 * span,
                    )
            time.sleep(2.0)
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
    finally:
        server.stop()
    return out


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    print(take_screenshot(out))


if __name__ == "__main__":
    main()
