"""The telemetry recorder, the pause-and-scrub timeline and the CSV export, on a real Session
(kinematic world, real OMPL plan) and a real viser server."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
import viser

from app.commands import Pause, Play
from app.errors import InvalidArgument
from app.session import Session
from app.telemetry import (
    HISTORY_COLUMNS,
    RECORD_SECONDS,
    RECORD_UNITS,
    TelemetryRecorder,
)
from app.ui import handlers as h
from app.ui.plots import force_series
from app.ui.timeline import (
    Timeline,
    csv_filename,
    instant_telemetry,
    scrub_time,
    support_polygon,
)


@pytest.fixture(scope="module")
def walked() -> tuple[Session, list]:
    """A kinematic cross_field session after 6 s of walking, with what the world measured at
    every tick (to check the recording against)."""
    s = Session.from_name("cross_field", mode="kinematic", planning="sync")
    s.submit(Play())
    measured = []
    for _ in range(300):
        s.tick()
        m = s.measurement
        measured.append((s.t, m, s.pose.copy(), s.gait_sample))
    yield s, measured
    s.stop()


def test_recording_holds_every_tick_as_measured(walked) -> None:
    s, measured = walked
    rec = s.telemetry_log.recording()
    assert len(rec) == len(measured) == 300
    assert rec.columns[: len(HISTORY_COLUMNS)] == HISTORY_COLUMNS
    assert rec.columns[len(RECORD_UNITS) :] == tuple(f"q_{n}" for n in s.measurement.joint_names)
    np.testing.assert_allclose(rec.times, [t for t, *_ in measured], atol=1e-12)
    for i in (0, 137, 299):
        t, m, pose, sample = measured[i]
        inst = rec.instant(i)
        assert inst.t == pytest.approx(t, abs=1e-12)
        np.testing.assert_allclose(inst.base_position, m.base_position, atol=1e-12)
        np.testing.assert_allclose(inst.base_wxyz, m.base_wxyz, atol=1e-12)
        np.testing.assert_allclose(inst.joint_angles, m.joint_angles, atol=1e-12)
        np.testing.assert_allclose(inst.foot_force, (m.force_left, m.force_right), atol=1e-9)
        assert inst.foot_contact == (m.contact_left, m.contact_right)
        np.testing.assert_allclose(inst.feet, m.feet, atol=1e-12)
        np.testing.assert_allclose(inst.pose, pose, atol=1e-12)
        np.testing.assert_allclose(inst.zmp_lip, sample.zmp_lip[:2], atol=1e-12)
        # the support polygon rebuilt from the recorded soles is the one the world measured
        np.testing.assert_allclose(inst.sole_corners, m.sole_corners, atol=1e-12)
        np.testing.assert_allclose(
            support_polygon(inst.sole_corners, inst.foot_contact), m.support_polygon, atol=1e-9
        )
    # the forces carry the robot's weight (kinematic world: shared by the loaded feet)
    total = rec.column("force_left") + rec.column("force_right")
    assert np.ptp(total) < 1e-6 and 40.0 < total[0] < 60.0
    # a walk has single-support ticks with one foot in the air
    contact = rec.column("contact_left") + rec.column("contact_right")
    assert (contact == 1).sum() > 50 and (contact == 2).sum() > 10


def test_snapshot_history_is_the_recordings_tail(walked) -> None:
    s, _ = walked
    tel = s.snapshot()
    rec = s.telemetry_log.recording()
    np.testing.assert_array_equal(tel.history, rec.history[-tel.history.shape[0] :])
    assert tel.history.shape == (300, len(HISTORY_COLUMNS))  # 6 s < the 10 s snapshot window
    m = s.measurement
    np.testing.assert_allclose(tel.foot_force, (m.force_left, m.force_right))
    assert tel.foot_contact == (m.contact_left, m.contact_right)
    np.testing.assert_allclose(tel.feet, m.feet)


def test_the_buffer_is_fixed_size_and_keeps_the_last_60_s(walked) -> None:
    s, measured = walked
    _t, m, pose, sample = measured[-1]
    rec = TelemetryRecorder(0.02, m.joint_names)
    data = rec._data
    for k in range(10_000):  # 200 s of ticks
        rec.append(0.02 * (k + 1), sample, m, pose)
    assert rec._data is data and data.shape[0] == rec.capacity == 3001
    r = rec.recording()
    assert len(r) == rec.capacity
    assert r.span == pytest.approx(RECORD_SECONDS, abs=1e-9) and RECORD_SECONDS >= 60.0
    assert r.times[-1] == pytest.approx(200.0) and np.all(np.diff(r.times) > 0)
    assert r.times[0] == pytest.approx(140.0)  # 200 s - 60 s: older ticks were overwritten
    part = rec.recording(5.0, t_end=170.0)
    assert part.times[0] == pytest.approx(165.0) and part.times[-1] == pytest.approx(170.0)
    assert len(part) == 251
    with pytest.raises(ValueError):
        r.data[0, 0] = 1.0  # read-only copy
    for bad in (0.0, -1.0, math.nan, 1e300, 1e-300):
        with pytest.raises(InvalidArgument):
            TelemetryRecorder(bad, m.joint_names)


def test_csv_has_units_and_one_row_per_tick(walked) -> None:
    s, _ = walked
    rec = s.telemetry_log.recording()
    rows = list(csv.reader(io.StringIO(rec.to_csv())))
    header, body = rows[0], rows[1:]
    assert header[:3] == ["t [s]", "com_x [m]", "com_y [m]"]
    assert "force_left [N]" in header and "contact_right [0/1]" in header
    assert all(c.endswith("]") and " [" in c for c in header)
    assert len(body) == len(rec) and all(len(r) == len(header) for r in body)
    values = np.array([[float(v) for v in r] for r in body])
    np.testing.assert_allclose(values, rec.data, rtol=1e-8, atol=1e-12, equal_nan=True)
    assert csv_filename(s.snapshot()).startswith("telemetry_cross_field_kinematic_t")


def test_scrub_time_clamps_and_refuses_in_words(walked) -> None:
    s, _ = walked
    rec = s.telemetry_log.recording()
    newest, oldest = rec.times[-1], rec.times[0]
    assert scrub_time(rec, 0.0) == newest
    assert scrub_time(rec, -1.0) == pytest.approx(newest - 1.0)
    assert scrub_time(rec, -60.0) == oldest and scrub_time(rec, -1e300) == oldest
    for bad in (0.5, 1e300, math.nan, math.inf):
        with pytest.raises(h.UiInputError, match="scrub offset"):
            scrub_time(rec, bad)


def test_instant_shows_the_recorded_robot_and_markers(walked) -> None:
    s, measured = walked
    tel, rec = s.snapshot(), s.telemetry_log.recording()
    t, m, pose, sample = measured[200]
    shown = instant_telemetry(tel, rec, t)
    assert shown.t == pytest.approx(t)
    np.testing.assert_allclose(shown.base_position, m.base_position)
    np.testing.assert_allclose(shown.joint_angles, m.joint_angles)
    np.testing.assert_allclose(shown.com_measured, m.com)
    np.testing.assert_allclose(shown.gait.zmp_desired, sample.zmp_desired[:2])
    np.testing.assert_allclose(shown.gait.zmp_lip, sample.zmp_lip[:2])
    np.testing.assert_allclose(shown.gait.com[:2], sample.com[:2])
    np.testing.assert_allclose(shown.support_polygon, m.support_polygon, atol=1e-9)
    assert shown.history[-1, 0] == pytest.approx(t) and shown.history[0, 0] >= t - 6.0 - 1e-9
    np.testing.assert_array_equal(shown.target, tel.target)  # the plan stays the live one
    assert shown.path.shape == tel.path.shape
    # Status at the instant: its distance to the target and its speed (they were the live
    # ones), the speed over the 0.5 s before it from the measured poses
    assert shown.distance_to_goal == pytest.approx(np.hypot(*(pose[:2] - tel.target[:2])))
    t0, _m0, pose0, _s0 = measured[200 - 25]
    walked_speed = float(np.hypot(*(pose[:2] - pose0[:2]))) / (t - t0)
    assert shown.speed == pytest.approx(walked_speed, rel=1e-9) and shown.speed > 0.1
    assert shown.speed != tel.speed and shown.distance_to_goal != tel.distance_to_goal


def test_force_series_windows_and_pads() -> None:
    t = np.arange(0.0, 10.0, 0.02)
    f = np.full(t.shape, 25.0)
    tt, fl, fr = force_series(t, f, 2 * f, window=6.0)
    assert tt[0] >= 4.0 - 1e-9 and tt[-1] == t[-1] and np.all(fr == 50.0)
    tt, fl, fr = force_series(np.zeros(0), np.zeros(0), np.zeros(0))
    assert tt.shape == (2,) and np.all(np.isnan(fl))
    with pytest.raises(InvalidArgument):
        force_series(t, f[:-1], f)


def test_timeline_scrubs_when_paused_and_returns_to_live_on_play() -> None:
    s = Session.from_name("cross_field", mode="kinematic", planning="sync")
    srv = viser.ViserServer(host="127.0.0.1", port=8317, verbose=False)
    errors: list[str] = []

    def guarded(fn):
        def run(event=None):
            try:
                fn(event)
            except h.UiInputError as e:
                errors.append(str(e))

        return run

    try:
        tl = Timeline(srv, lambda: s.telemetry_log, s.snapshot, guarded)
        assert tl.slider.disabled and tl.view(s.snapshot()) is s.snapshot()
        s.submit(Play())
        for _ in range(150):
            s.tick()
        live = s.snapshot()
        assert tl.view(live) is live and tl.slider.disabled  # playing: live, no scrubbing
        s.submit(Pause())
        s.tick()
        live = s.snapshot()
        assert tl.view(live) is live and not tl.slider.disabled
        tl.slider.value = -1.0
        shown = tl.view(live)
        rec = s.telemetry_log.recording()
        i = rec.index_at(live.t - 1.0)
        assert shown.t == pytest.approx(live.t - 1.0, abs=0.011)
        np.testing.assert_allclose(shown.base_position, rec.instant(i).base_position)
        assert not np.allclose(shown.base_position, live.base_position, atol=0.05)
        assert "-1.00 s" in tl.label.content
        assert tl.plot_rows(shown).times[-1] == pytest.approx(shown.t)
        s.submit(Play())
        s.tick()
        live = s.snapshot()
        assert tl.view(live) is live and tl.slider.value == 0.0 and tl.slider.disabled
        with pytest.raises(h.UiInputError, match="no browser tab"):
            tl._send_csv(None)  # a click with no browser tab behind it: refused in words
        assert errors == []
    finally:
        srv.stop()
        s.stop()


def test_force_plot_shows_both_feet_from_the_recording(walked) -> None:
    from app.ui.plots import LivePlots

    s, measured = walked
    srv = viser.ViserServer(host="127.0.0.1", port=8323, verbose=False)
    try:
        plots = LivePlots(srv)
        plots.update(s.telemetry_log.recording(6.0))
        t, left, right = plots.handles["force"].data
        _t, m, _pose, _sample = measured[-1]
        assert t[-1] == pytest.approx(measured[-1][0])
        assert (left[-1], right[-1]) == pytest.approx((m.force_left, m.force_right))
        assert t[0] >= t[-1] - 6.0 - 1e-9 and len(t) <= plots.max_points
        y_t = plots.handles["y"].data[0]
        assert y_t[-1] == pytest.approx(t[-1])  # the position plots end at the same instant
    finally:
        srv.stop()


@pytest.mark.physics
def test_a_recorded_fall_replays_the_support_polygon_the_world_measured() -> None:
    """Scrubbing back to a fall shows the soles where they were: the recorder keeps each sole's
    ground corners (``Measurement.sole_corners``), so the replayed support polygon equals the
    measured one even with a sole rolled onto its edge (an open-loop 4 N s leftward push, the
    robot tipping over the left sole), where flat soles under the recorded ankles lie up to
    3.4 cm off (tests/test_balance_physics.py)."""
    from sim.balance.bench import PAPER, PUSH_DURATION, WALK
    from sim.balance.controller import BalanceController
    from sim.physics.walk import walk
    from sim.physics.world import Push

    seen = []

    class Recorder(BalanceController):
        def observe(self, sample, m, world) -> None:
            super().observe(sample, m, world)
            seen.append((sample, m))

    f = 4.0 / PUSH_DURATION
    push = Push(1.75, (0.0, f, 0.0), PUSH_DURATION)
    assert walk([WALK], params=PAPER, controller=Recorder(PAPER), pushes=[push]).fell
    rec = TelemetryRecorder(PAPER.sample_time, seen[0][1].joint_names)
    for sample, m in seen:
        rec.append(m.t, sample, m, m.pose)
    recording = rec.recording()
    tilted = 0
    for i, (_, m) in enumerate(seen):
        inst = recording.instant(i)
        np.testing.assert_allclose(
            support_polygon(inst.sole_corners, inst.foot_contact), m.support_polygon, atol=1e-9
        )
        ankles = np.linalg.norm(inst.sole_corners.mean(axis=1) - inst.feet[:, :2], axis=1)
        tilted += bool(np.any(ankles > 0.01))
    assert tilted >= 5  # ticks with a sole's centre over 1 cm from its ankle's projection
