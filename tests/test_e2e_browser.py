"""End to end: a real headless chromium drives the playground page against a real Session."""

from __future__ import annotations

import io
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from app.commands import Pause, Play
from app.pacing import wait_for
from app.telemetry import RECORD_SECONDS
from app.ui import camera as cam
from app.ui import handlers as h
from app.ui.browser import CHROMIUM, chromium, open_playground
from app.ui.entry import entry_text
from app.ui.viewer import CAMERA_BUTTONS

pytestmark = pytest.mark.browser


def events_quiet(server, seconds: float) -> bool:
    """No new session event for ``seconds`` [s] (checked by polling for that long)."""
    before = server.session.snapshot().events[-1:]
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if server.session.snapshot().events[-1:] != before:
            return False
        time.sleep(0.05)
    return True


#: Share of the canvas the robot must cover in a view meant to show it (issue 15).
MIN_ROBOT_SHARE = 0.005


def _shot(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"), dtype=int)


def the_tab(server):
    """The one browser tab connected to ``server`` (the module's chromium page)."""
    return next(iter(server.viser.get_clients().values()))


def robot_on_canvas(server, page) -> tuple[np.ndarray, float, tuple[int, int]]:
    """Where the tab's camera projects the robot's torso [px], the share of the page's pixels
    the robot covers, and the canvas size [px].

    The share is a rendered mask: the page with the robot minus the page with the robot hidden
    (pixels whose colour changes by more than 24 of 255), so what the GUI panel or an obstacle
    covers does not count.
    """
    c = the_tab(server).camera
    size = (int(c.image_width), int(c.image_height))
    lens = cam.Lens.for_canvas(*size, fov_y=float(c.fov), panel_px=0.0)
    torso = np.asarray(server.session.snapshot().base_position, dtype=float)[None]
    ndc, _ = cam.project(c.position, cam.axes_from_wxyz(c.wxyz), lens, torso)
    px = cam.to_pixels(ndc, *size)[0]
    shown = _shot(page)
    server.scene.robot_root.visible = False
    time.sleep(1.0)  # SwiftShader renders a frame in a few hundred ms
    hidden = _shot(page)
    server.scene.robot_root.visible = True
    time.sleep(0.5)
    share = float((np.abs(shown - hidden).max(axis=2) > 24).mean())
    if os.environ.get("PLAYGROUND_E2E_SHOTS"):  # where to keep the pictures, for a look
        from PIL import Image

        out = Path(os.environ["PLAYGROUND_E2E_SHOTS"])
        out.mkdir(parents=True, exist_ok=True)
        name = f"{time.monotonic():.0f}_{100 * share:.2f}pct.png"
        Image.fromarray(shown.astype(np.uint8)).save(out / name)
    return px, share, size


def eye_distance(server) -> float:
    """How far [m] the tab's eye is from its orbit centre, as the tab last reported."""
    c = the_tab(server).camera
    return float(np.linalg.norm(np.asarray(c.position) - np.asarray(c.look_at)))


def page_frames(page, n: int) -> None:
    """Return once the page has rendered ``n`` more animation frames: the wheel's input and the
    camera's eased motion advance per frame, so on a starved machine wall time says little."""
    page.evaluate(
        "n => new Promise(done => { let k = 0;"
        " const f = () => (++k >= n ? done(k) : requestAnimationFrame(f));"
        " requestAnimationFrame(f); })",
        n,
    )


def settled_eye_distance(server, page, timeout: float = 60.0, frames: int = 10) -> float:
    """``eye_distance`` once it holds within 0.1 % across ``frames`` rendered frames of the
    page and the report that follows them (0.3 s), twice running.

    Counting the page's own frames, not seconds: beside the parallel suite on 2 cores the
    software-rendered tab drew so rarely that the eye held still for 2.5 s of wall time and
    then took the fourth wheel step (0.965 -> 0.871 m, in CI)."""
    deadline = time.monotonic() + timeout
    last, still = eye_distance(server), 0
    while time.monotonic() < deadline:
        page_frames(page, frames)
        time.sleep(0.3)
        now = eye_distance(server)
        still = still + 1 if abs(now - last) <= 1e-3 * last else 0
        if still >= 2:
            return now
        last = now
    raise AssertionError(f"the eye never settled in {timeout:.0f} s (last {last:.3f} m)")


def assert_robot_framed(server, page, what: str, min_share: float = MIN_ROBOT_SHARE) -> None:
    px, share, (w, h_) = robot_on_canvas(server, page)
    assert 0.0 <= px[0] <= w and 0.0 <= px[1] <= h_, f"{what}: robot projects to {px} px"
    assert share >= min_share, f"{what}: the robot covers {100 * share:.3f} % of the canvas"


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
    # the page clipped to the canvas: an element screenshot waits for the canvas to be
    # "stable", which timed out (~9 s) while the 2 cores were busy with other work
    box = page.locator("canvas").first.bounding_box()
    assert box is not None and box["width"] > 0 and box["height"] > 0, box
    png = page.screenshot(clip=box)
    img = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
    # A blank canvas has one grey level; grass, lines, robot and sky give a wide spread.
    assert img.std() > 10.0, f"canvas looks blank (grey-level std {img.std():.2f})"
    assert len(np.unique(img.astype(int))) > 20


def test_robot_is_framed_on_load(playground) -> None:
    server, page = playground
    assert_robot_framed(server, page, "on load")


@pytest.mark.parametrize("label", list(CAMERA_BUTTONS))
def test_robot_is_framed_by_each_camera_preset(playground, label: str) -> None:
    server, page = playground
    page.get_by_role("button", name=label, exact=True).click()
    time.sleep(1.0)
    # The whole field from above cannot give a 0.57 m robot 0.5 % of a 1280 x 800 canvas
    # (it covers ~0.01 %): there it must be on the canvas and visible, no more.
    assert_robot_framed(server, page, label, 2e-5 if label == "Field" else MIN_ROBOT_SHARE)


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
    # Paused, so that no newer session event (an error, the goal reached) replaces the message.
    server.submit(Pause())
    assert wait_for(lambda: not server.session.snapshot().playing)
    # The earlier tests' plans (BIT*'s full-budget stage, a replan after the clearance change)
    # may still be on their way; their events would rightly replace the message. Wait for quiet.
    assert wait_for(lambda: events_quiet(server, 1.5), timeout=30.0), "session events never settle"
    target_before = np.asarray(server.session.snapshot().target).copy()
    server._on_target("end", np.array([99.0, 0.0, 0.0]), h.wxyz_from_yaw(0.0))
    assert "off the field" in server.gui.message_md.content
    try:
        page.get_by_text("off the field").first.wait_for(timeout=20000)  # 2 busy cores: slow
    except PlaywrightTimeout:
        tel = server.session.snapshot()
        raise AssertionError(
            f"message not shown; the line reads {server.gui.message_md.content!r}, "
            f"newest events {tel.events[-3:]}"
        ) from None
    assert np.allclose(server.session.snapshot().target, target_before)
    frames = server.frames
    assert wait_for(lambda: server.frames > frames + 10)


def test_follow_keeps_the_robot_framed_while_walking(playground) -> None:
    server, page = playground
    # A target far from wherever the earlier tests left the robot, so it walks for sure; no
    # clearance, so that the slider test's wider one cannot leave its start "inside an obstacle".
    server.gui.clearance.value = 0.0
    assert wait_for(lambda: server.session.snapshot().clearance == 0.0)
    start = np.asarray(server.session.snapshot().pose, dtype=float).copy()
    goal = (-12.0 if start[0] > 0.0 else 12.0, 0.0)
    server._on_target("end", np.array([*goal, 0.0]), h.wxyz_from_yaw(0.0))
    assert wait_for(lambda: np.allclose(server.session.snapshot().target[:2], goal))

    def planned_to_goal() -> bool:
        path = np.asarray(server.session.snapshot().path, dtype=float).reshape(-1, 3)
        return path.shape[0] >= 2 and math.hypot(*(path[-1, :2] - goal)) < 0.05

    assert wait_for(planned_to_goal, timeout=10.0)
    page.get_by_role("button", name="Overview", exact=True).click()
    page.get_by_text("Follow robot").click()
    assert wait_for(lambda: server.gui.viewer.follow, timeout=5.0)
    time.sleep(0.5)
    _, share0, _ = robot_on_canvas(server, page)  # the overview's scale, which following keeps
    assert share0 > 0.4 * MIN_ROBOT_SHARE, f"the overview shows {100 * share0:.3f} % robot"
    zoom0 = eye_distance(server)
    server.gui.speed.value = "×4"  # what picking ×4 in the dropdown does on the server
    page.get_by_role("button", name="Play").click()
    assert wait_for(lambda: server.session.snapshot().playing)
    # walked far enough in simulated distance (a wall-clock sleep walks less on a slow machine)
    assert wait_for(lambda: walked_from(server, start) > 1.2, timeout=60.0)
    server.submit(Pause())
    assert wait_for(lambda: not server.session.snapshot().playing)
    walked = walked_from(server, start)
    tel = server.session.snapshot()
    assert walked > 1.0, f"the robot walked only {walked:.2f} m; events {tel.events[-4:]}"
    time.sleep(0.5)
    # following keeps the eye's offset: the robot stays as large as when following began (the
    # overview of a 24 m path shows it at ~0.5 % of the canvas, so 0.5 % itself would be luck)
    least = min(MIN_ROBOT_SHARE, 0.8 * share0)
    assert_robot_framed(server, page, f"following after {walked:.1f} m", min_share=least)
    # and keeps the zoom itself: a torn read-back of the tab's camera once moved the eye from
    # 1.31 to 3.07 m off its orbit centre in 5 s (camera.EyeOffset)
    zoom1 = eye_distance(server)
    assert abs(zoom1 - zoom0) <= 0.01 * zoom0, f"following zoomed {zoom0:.3f} -> {zoom1:.3f} m"


def test_a_zoom_while_following_is_the_users_and_is_kept(playground) -> None:
    # "orbit and zoom still work" (the checkbox's hint): the mouse wheel over the canvas zooms
    # the tab's own camera, and following keeps that zoom while the robot walks on.
    server, page = playground
    if not server.gui.viewer.follow:
        page.get_by_text("Follow robot").click()
        assert wait_for(lambda: server.gui.viewer.follow, timeout=5.0)
    zoom0 = eye_distance(server)
    box = page.locator("canvas").first.bounding_box()
    assert box is not None
    page.mouse.move(box["x"] + 0.3 * box["width"], box["y"] + 0.5 * box["height"])
    for _ in range(4):
        page.mouse.wheel(0, -200)  # towards the orbit centre
        page_frames(page, 3)  # the tab takes each step in before the next
    assert wait_for(lambda: eye_distance(server) < 0.9 * zoom0, timeout=10.0), (
        f"the wheel left the eye {eye_distance(server):.3f} m off its centre (was {zoom0:.3f})"
    )
    zoom1 = settled_eye_distance(server, page)  # the wheel's last, late steps
    start = np.asarray(server.session.snapshot().pose, dtype=float).copy()
    server.submit(Play())
    assert wait_for(lambda: server.session.snapshot().playing)
    assert wait_for(lambda: walked_from(server, start) > 0.4, timeout=60.0)
    server.submit(Pause())
    assert wait_for(lambda: not server.session.snapshot().playing)
    walked = walked_from(server, start)
    assert walked > 0.3, f"the robot walked only {walked:.2f} m"
    time.sleep(0.5)
    zoom2 = eye_distance(server)
    assert abs(zoom2 - zoom1) <= 0.01 * zoom1, (
        f"following undid the zoom: {zoom1:.3f} -> {zoom2:.3f} m"
    )
    assert server.gui.viewer.sees_robot(the_tab(server)), "zoomed and following: robot left view"


def walked_from(server, start: np.ndarray) -> float:
    """How far [m] the robot is from ``start`` (x, y)."""
    return float(np.hypot(*(server.session.snapshot().pose[:2] - start[:2])))


def walk_until(server, pred: Callable[[], bool], timeout: float = 60.0) -> None:
    """Play until ``pred()`` holds (or at once when it does), then pause."""
    if not pred():
        server.submit(Play())
        assert wait_for(pred, timeout=timeout), "the session did not get there by walking"
    server.submit(Pause())
    assert wait_for(lambda: not server.session.snapshot().playing)


def test_csv_download_has_every_recorded_tick(playground) -> None:
    import csv

    server, page = playground
    walk_until(server, lambda: len(server.session.telemetry_log) > 150)
    rec = server.session.telemetry_log.recording()  # paused: nothing is added until Play
    with page.expect_download(timeout=60_000) as info:
        page.get_by_role("button", name="Download telemetry CSV").click()
    download = info.value
    assert download.suggested_filename.endswith(".csv")
    rows = list(csv.reader(open(download.path(), encoding="utf-8")))
    header, body = rows[0], rows[1:]
    assert header == [f"{c} [{u}]" for c, u in zip(rec.columns, rec.units, strict=True)]
    assert {"t [s]", "force_left [N]", "force_right [N]", "contact_left [0/1]"} <= set(header)
    assert len(body) == len(rec) > 100  # one row per recorded tick (20 ms each)
    t = np.array([float(r[0]) for r in body])
    dt = server.session.params.sample_time
    np.testing.assert_allclose(np.diff(t), dt, atol=1e-6)  # no tick missing, none twice
    np.testing.assert_allclose(t, rec.times, atol=1e-9)


def test_scrub_back_while_paused_then_play_returns_to_live(playground) -> None:
    server, page = playground
    recorder = server.session.telemetry_log

    def walked_half_a_metre() -> bool:
        rec = recorder.recording()
        if len(rec) < 2:
            return False
        xy = np.column_stack([rec.column("base_x"), rec.column("base_y")])
        return float(np.hypot(*(xy[-1] - xy[0]))) > 0.5

    walk_until(server, walked_half_a_metre)
    rec = recorder.recording()
    live = np.asarray(server.session.snapshot().base_position, dtype=float)
    oldest = rec.instant(0)
    assert np.hypot(*(oldest.base_position[:2] - live[:2])) > 0.5  # the robot walked since
    # the Scrub slider's thumb (its label is not tied to it; its range is [-60, 0] s)
    page.locator(f'[role="slider"][aria-valuemin="{-RECORD_SECONDS:g}"]').focus()
    page.keyboard.press("Home")  # to the slider's minimum: -60 s, the oldest recorded tick

    def shows(position: np.ndarray) -> bool:
        shown = np.asarray(server.scene.robot_root.position, dtype=float)
        return bool(np.allclose(shown, position, atol=1e-6))

    assert wait_for(lambda: shows(oldest.base_position), timeout=20.0), (
        f"scrub slider {server.timeline.slider.value}, robot at "
        f"{server.scene.robot_root.position}, oldest {oldest.base_position}"
    )
    assert "(-" in server.timeline.label.content
    page.get_by_role("button", name="Play").click()
    assert wait_for(lambda: server.timeline.slider.value == 0.0, timeout=20.0)
    server.submit(Pause())
    assert wait_for(lambda: not server.session.snapshot().playing)
    now = np.asarray(server.session.snapshot().base_position, dtype=float)
    assert wait_for(lambda: shows(now), timeout=5.0), "Play did not return to live"


def text_box(page, label: str):
    """The text input labelled ``label`` (viser ties a text input's label to no element, so
    ``get_by_label`` finds none: the input in the label's row)."""
    return page.locator(
        f'xpath=//label[normalize-space()="{label}"]'
        '/ancestor::div[contains(@class, "mantine-Flex-root")][1]//input'
    )


def slider_box(page, label: str):
    """The number box beside the slider labelled ``label``."""
    uuid = page.locator("label", has_text=label).first.get_attribute("for")
    return page.locator(f'[id="{uuid}"] + div input')


def test_typed_target_is_applied_and_a_bad_one_refused(playground) -> None:
    server, page = playground
    server.submit(Pause())
    tel = server.session.snapshot()
    bounds = server.bounds()
    x, y = next(
        (x, y)
        for x, y in ((-8.0, 8.0), (8.0, -8.0), (0.0, 8.5), (0.0, -8.5))
        if h.obstacle_at(x, y, tel.obstacles, 0.6) is None
    )
    x_input = text_box(page, "target x [m]")
    for _ in range(3):  # the folder starts closed; on 2 busy cores a click can come too early
        if x_input.is_visible():
            break
        page.get_by_text("Target", exact=True).click(timeout=60_000)
        x_input.wait_for(state="visible", timeout=20_000)
    for label, value in (("target x [m]", x), ("target y [m]", y), ("target yaw [deg]", 90)):
        text_box(page, label).fill(str(value))
    assert wait_for(lambda: server.gui.entry.target["yaw"].value == "90")
    page.get_by_role("button", name="Apply target").click()
    assert wait_for(lambda: np.allclose(server.session.snapshot().target[:2], (x, y)))
    assert abs(server.session.snapshot().target[2] - math.pi / 2) < 1e-9
    assert wait_for(lambda: events_quiet(server, 1.5), timeout=30.0), "session events never settle"
    # typed key by key, as a user does: viser's number box dropped the "e" and sent 1300
    x_input.click()
    page.keyboard.press("Control+a")
    page.keyboard.type("1e300", delay=50)
    assert x_input.input_value() == "1e300"
    assert wait_for(lambda: server.gui.entry.target["x"].value == "1e300")
    page.get_by_role("button", name="Apply target").click()
    try:
        page.get_by_text("target (+1e+300, ").first.wait_for(timeout=20000)
    except PlaywrightTimeout:
        tel = server.session.snapshot()
        raise AssertionError(
            f"message not shown; the line reads {server.gui.message_md.content!r}, "
            f"newest events {tel.events[-3:]}"
        ) from None
    assert "m is off the field" in server.gui.message_md.content
    assert np.allclose(server.session.snapshot().target[:2], (x, y))  # nothing changed
    shown = entry_text(x)  # the input shows the held target again, in the page too
    assert server.gui.entry.target["x"].value == shown
    assert wait_for(lambda: x_input.input_value() == shown, timeout=20.0), x_input.input_value()
    assert bounds.contains(x, y)


def test_a_value_typed_beyond_a_slider_is_refused_not_clamped(playground) -> None:
    """Clearance's number box clamps what is typed into the slider [0, 0.5] m when it loses
    focus and sends that end: "1e300" (which the box shows as 1300, its "e" dropped) applied a
    clearance of 0.5 m. The typed 1300 is what is checked now: refused (off the slider), and the
    box comes back."""
    server, page = playground
    before = server.session.snapshot().clearance
    box = slider_box(page, "Clearance [m]")
    box.click()
    page.keyboard.press("Control+a")
    page.keyboard.type("1e300", delay=50)
    assert box.input_value() == "1300"  # viser's box: digits, "." and "-" only
    page.keyboard.press("Tab")  # the box loses focus: it clamps to 0.5 and sends that
    try:
        refusal = "Clearance [m] must lie in [0, 0.5] on its slider, got 1300"
        page.get_by_text(refusal).first.wait_for(timeout=20000)
    except PlaywrightTimeout:
        raise AssertionError(
            f"no refusal; the line reads {server.gui.message_md.content!r}, clearance "
            f"{server.session.snapshot().clearance} m"
        ) from None
    assert wait_for(lambda: float(box.input_value() or "nan") == pytest.approx(before), 20.0), (
        box.input_value()
    )
    time.sleep(1.0)  # a command from a late clamp would have settled and been applied
    assert server.session.snapshot().clearance == before  # nothing changed


def test_balance_folder_shows_the_margin_plot_next_to_the_indicator(playground) -> None:
    """Issue 12: the Balance folder holds the balance-state readout and the margin/ZMP-offset
    plot, fed from the recorder (kinematic here: no estimate, the time axis still follows)."""
    server, page = playground
    walk_until(server, lambda: len(server.session.telemetry_log) > 20)
    title = page.get_by_text("balance over the last 6 s")
    for _ in range(3):  # the folder starts closed; on 2 busy cores a click can come too early
        if title.is_visible():
            break
        page.get_by_text("Balance", exact=True).click(timeout=60_000)
        title.wait_for(state="visible", timeout=20_000)
    page.get_by_text("physics mode only").first.wait_for(timeout=20_000)  # the indicator
    newest = float(server.session.telemetry_log.recording().times[-1])
    assert wait_for(lambda: abs(server.gui.balance_plot.handle.data[0][-1] - newest) < 1e-6)
    assert len(server.gui.balance_plot.handle.data) == 5


def test_a_soccer_scenario_loads_in_the_page_and_shows_every_robot(playground, caplog) -> None:
    # Last in the module: it swaps the one-robot session for a match (issue 14's UI).
    from app.soccer.live import SoccerSession

    server, page = playground
    page.get_by_role("combobox", name="Scenario").click()
    page.get_by_role("option", name="soccer_2v2").click()
    assert wait_for(lambda: isinstance(server.session, SoccerSession), timeout=30.0)
    tel = server.session.snapshot()
    assert len(tel.robots) == 4 and {r.team for r in tel.robots} == {"blue", "red"}
    page.get_by_text("blue 0 : 0 red").first.wait_for(timeout=20000)  # the score line
    # what a match refuses is greyed out in the page: Replan now (Planner), Add obstacle
    for name in ("Replan now", "Add obstacle"):
        button = page.get_by_role("button", name=name, exact=True)
        assert wait_for(button.is_disabled), name
    assert page.get_by_role("button", name="Play", exact=True).is_enabled()
    # the robot picker offers every robot; picking one shows its telemetry
    assert wait_for(lambda: len(server.gui.robot.options) == 4)
    page.get_by_role("combobox", name="Robot").click()
    page.get_by_role("option", name=server.gui.robot.options[2]).click()
    assert wait_for(lambda: server.session.snapshot().shown_robot == 2)
    tel = server.session.snapshot()
    assert np.allclose(tel.pose, tel.robots[2].pose)
    # each robot's footprints have their own checkbox (Layers folder): untick robot 3's
    box = page.get_by_label("robot 3 · red")
    for _ in range(3):  # the folder starts closed; on 2 busy cores a click can come too early
        if box.is_visible():
            break
        page.get_by_text("Layers", exact=True).click(timeout=60_000)
        box.wait_for(state="visible", timeout=20_000)
    box.dispatch_event("click")  # at the panel's foot another panel may lie over it
    assert wait_for(lambda: server.gui.footprint_boxes[3].value is False)
    assert wait_for(lambda: not server.scene.team.feet[3].visible)
    assert server.scene.team.feet[1].visible and server.scene.view.hidden_footprints == {3}
    # a gait preset picked in the Gait folder puts every robot of the match on it
    from app.presets import preset_command

    fast = preset_command("fast").params
    page.get_by_text("Gait", exact=True).click()
    page.get_by_role("combobox", name="Preset").click()
    page.get_by_role("option", name="fast").click()
    assert wait_for(lambda: all(p.params == fast for p in server.session.match.players), 30.0)
    frames = server.frames
    assert wait_for(lambda: server.frames > frames + 10)  # the scene loop goes on
    failed = [r for r in caplog.records if "scene update failed" in r.getMessage()]
    assert not failed, failed[0].exc_text  # every frame drew (plots and timeline included)
