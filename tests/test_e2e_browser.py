"""End to end: a real headless chromium drives the playground page against a real Session."""

from __future__ import annotations

import io
import math
import time
from collections.abc import Callable

import numpy as np
import pytest

from app.ui import handlers as h
from app.ui.browser import CHROMIUM, chromium, open_playground

pytestmark = pytest.mark.browser


def wait_for(pred: Callable[[], bool], timeout: float = 15.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return False


@pytest.fixture(scope="module")
def playground():
    if not CHROMIUM.exists():
        pytest.fail(
            f"{CHROMIUM} is missing: `apt-get install -y chromium` (not playwright install)"
        )
    from app.ui.server import serve

    server = serve(port=8660, mode="kinematic", block=False)
    try:
        with chromium(width=1280, height=800) as ctx:
            page = open_playground(ctx, server.url, server.viser)
            yield server, page
    finally:
        server.stop()


def test_page_connects_and_canvas_renders(playground) -> None:
    from PIL import Image

    server, page = playground
    assert len(server.viser.get_clients()) == 1
    time.sleep(2.0)  # SwiftShader needs a moment for the first frames
    png = page.locator("canvas").first.screenshot()
    img = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
    # A blank canvas has one grey level; grass, lines, robot and sky give a wide spread.
    assert img.std() > 10.0, f"canvas looks blank (grey-level std {img.std():.2f})"
    assert len(np.unique(img.astype(int))) > 20


def test_play_moves_the_robot(playground) -> None:
    server, page = playground
    before = np.asarray(server.session.snapshot().pose, dtype=float).copy()
    page.get_by_role("button", name="Play").click()
    assert wait_for(lambda: server.session.snapshot().playing), "Play did not reach the session"

    def moved() -> bool:
        now = np.asarray(server.session.snapshot().pose, dtype=float)
        return float(np.hypot(*(now[:2] - before[:2]))) > 0.02

    assert wait_for(moved, timeout=30.0), "the robot did not move 2 cm after Play"


def test_dropdown_change_reaches_the_session(playground) -> None:
    server, page = playground
    page.get_by_role("combobox", name="Algorithm").click()
    page.get_by_role("option", name="BIT*").click()
    assert wait_for(lambda: server.session.snapshot().planner_name == "BIT*")
    assert server.gui.planner.value == "BIT*"


def test_slider_change_reaches_the_session(playground) -> None:
    server, page = playground
    before = server.session.snapshot().clearance
    slider = page.get_by_role("slider").nth(1)  # Budget, Clearance (Gait folder is collapsed)
    assert float(slider.get_attribute("aria-valuenow")) == pytest.approx(before)
    slider.focus()
    for _ in range(3):
        page.keyboard.press("ArrowRight")
    assert wait_for(lambda: server.session.snapshot().clearance > before + 1e-9), (
        f"clearance stayed at {server.session.snapshot().clearance} m"
    )


def test_moving_the_target_gives_a_new_plan(playground) -> None:
    server, _page = playground
    old = np.asarray(server.session.snapshot().path, dtype=float).copy()
    x, y, yaw = 3.5, -2.0, math.radians(-60.0)
    server.scene.target.position = (x, y, 0.0)  # the browser's gizmo moves too
    server._on_target("end", np.array([x, y, 0.0]), h.wxyz_from_yaw(yaw))

    def new_plan() -> bool:
        p = np.asarray(server.session.snapshot().path, dtype=float).reshape(-1, 3)
        changed = p.shape != old.shape or not np.allclose(p, old)
        return changed and p.shape[0] >= 2 and math.hypot(p[-1, 0] - x, p[-1, 1] - y) < 0.05

    assert wait_for(new_plan, timeout=10.0), "no new plan to the moved target"
    tel = server.session.snapshot()
    assert np.allclose(tel.target[:2], (x, y), atol=1e-6)
    assert math.degrees(abs(tel.target[2] - yaw)) < 0.1


def test_bad_target_shows_a_message_and_the_server_keeps_going(playground) -> None:
    server, page = playground
    target_before = np.asarray(server.session.snapshot().target).copy()
    server._on_target("end", np.array([99.0, 0.0, 0.0]), h.wxyz_from_yaw(0.0))
    assert "off the field" in server.gui.status_md.content
    page.get_by_text("off the field").first.wait_for(timeout=5000)
    assert np.allclose(server.session.snapshot().target, target_before)
    frames = server.frames
    assert wait_for(lambda: server.frames > frames + 10)
