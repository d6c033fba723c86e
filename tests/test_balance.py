"""Balance room without physics: estimate identities, validated settings, push input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.errors import InvalidScenario
from app.scenario import parse_scenario
from sim.balance.controller import BalanceController, balance_controller
from sim.balance.detector import DetectorConfig
from sim.balance.errors import BalanceError
from sim.balance.reflex import ReflexGains
from sim.balance.stabiliser import StabiliserGains
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Translate
from sim.physics.errors import PhysicsError
from sim.physics.walk import walk
from sim.physics.world import KinematicWorld, Push
from sim.robot.model import NAO_LIP_HEIGHT

PARAMS = GaitParams(com_height=NAO_LIP_HEIGHT)


@pytest.mark.parametrize("req", [Translate(0.5, 0.1), Rotate(math.radians(80.0))])
def test_kinematic_world_is_the_plan(req) -> None:
    """The robot *is* the plan: p_req equals the LIP ZMP, the ZMP offset is 0, the margin > 0."""
    c = BalanceController(PARAMS)
    walk([req], mode="kinematic", params=PARAMS, pose=(1.0, -2.0, 0.7), controller=c)
    s = c.summary()
    assert len(c.history) > 50
    for st in c.history:
        assert np.hypot(*st.dcm_error) < 2e-5, st  # posture tolerance 1e-5 m, twice
        assert np.hypot(*st.zmp_offset) < 2e-5, st
    assert s.min_margin > 0.01
    assert s.flag_times == ()
    assert s.max_slip < 1e-9 and s.max_yaw_slip < 1e-9


def test_stabiliser_sends_the_plan_when_there_is_no_error() -> None:
    """Zero DCM error (kinematic world): every corrected sample equals the planned one (the
    flag never rises, so the reflex never fires)."""
    c = balance_controller(PARAMS, feedback=True)
    sent = []

    class Spy(BalanceController):
        def command(self, sample, engine):
            out = c.command(sample, engine)
            tilt = c.foot_tilt()
            sent.append((sample, out, np.zeros((2, 2)) if tilt is None else tilt))
            return out

        def observe(self, sample, m, world):
            c.observe(sample, m, world)

    walk([Translate(0.4)], mode="kinematic", params=PARAMS, controller=Spy(PARAMS))
    assert len(sent) > 50
    for a, b, tilt in sent:
        assert np.max(np.abs(tilt)) < 1e-6
        np.testing.assert_array_equal(a.com, b.com)
        np.testing.assert_array_equal(a.left_foot, b.left_foot)
        np.testing.assert_array_equal(a.right_foot, b.right_foot)
    assert c.reflexes == [] and c.stabiliser.reflex_gains.enabled


@pytest.mark.parametrize(
    "kw",
    [
        {"k_step": -1.0},
        {"k_com": math.nan},
        {"max_com_shift": 1e300},
        {"deadband": -1e-300},
        {"capture_step": 1},
        {"decay": 1.5},
    ],
)
def test_bad_gains_are_refused(kw) -> None:
    with pytest.raises(BalanceError, match=next(iter(kw))):
        StabiliserGains(**kw)


@pytest.mark.parametrize(
    "kw",
    [
        {"max_step_offset": 1e300},
        {"max_step_offset_lat": -1e-300},
        {"max_step_offset": math.nan},
        {"enabled": 1},
    ],
)
def test_bad_reflex_gains_are_refused(kw) -> None:
    with pytest.raises(BalanceError, match=next(iter(kw))):
        ReflexGains(**kw)
    with pytest.raises(BalanceError, match="needs the stabiliser"):
        BalanceController(PARAMS, reflex=ReflexGains())


@pytest.mark.parametrize("kw", [{"margin": -0.1}, {"hold": 0}, {"release_ticks": 1.5}])
def test_bad_detector_settings_are_refused(kw) -> None:
    with pytest.raises(BalanceError, match=next(iter(kw))):
        DetectorConfig(**kw)


@pytest.mark.parametrize(
    ("force", "duration", "match"),
    [
        ((1e300, 0.0, 0.0), 0.1, "above"),
        ((math.nan, 0.0, 0.0), 0.1, "finite"),
        ((10.0, 0.0), 0.1, "finite"),
        ((10.0, 0.0, 0.0), 1e-300, "duration"),
        ((10.0, 0.0, 0.0), 1e300, "duration"),
    ],
)
def test_bad_pushes_are_refused(force, duration, match) -> None:
    with KinematicWorld(PARAMS) as w:
        w.reset()
        with pytest.raises(PhysicsError, match=match):
            w.push(np.array(force), duration)
        assert w.push(np.array([10.0, 0.0, 0.0]), 0.1) == 0.0  # no dynamics: ignored
    assert Push(1.0, (3.0, 4.0, 0.0), 0.1).impulse == pytest.approx(0.5)


PUSH_SCENARIO = """
name = "push"
[robot]
x = -1.0
y = 0.0
[[goals]]
x = 1.0
y = 0.0
[[events]]
t = 3.0
action = "push"
fx = 20.0
fy = -5.0
duration = 0.1
"""


def test_push_event_is_read() -> None:
    sc = parse_scenario(PUSH_SCENARIO)
    (ev,) = sc.events
    assert ev.action == "push" and ev.force == (20.0, -5.0, 0.0) and ev.duration == 0.1


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("fx = 20.0", "fx = 1e300", "fx"),
        ("duration = 0.1", "duration = 1e-300", "duration"),
        ("duration = 0.1", "duration = 0.1\nstrength = 3", "strength"),
        ("fy = -5.0", "fy = 900.0\nfz = 900.0", "fx"),
    ],
)
def test_bad_push_events_are_refused(old, new, key) -> None:
    with pytest.raises(InvalidScenario, match=key):
        parse_scenario(PUSH_SCENARIO.replace(old, new))


def test_push_button_command_is_robot_relative_and_checked() -> None:
    from app.ui.handlers import PUSH_UI_DURATION, UiInputError, push_command

    c = push_command(math.pi / 2, "forward", 1.0)  # robot faces +y: forward is +y
    assert c.fx == pytest.approx(0.0, abs=1e-9) and c.fy == pytest.approx(1.0 / PUSH_UI_DURATION)
    c = push_command(0.0, "right", 2.0)
    assert c.fy == pytest.approx(-2.0 / PUSH_UI_DURATION) and c.duration == PUSH_UI_DURATION
    for bad in ((0.0, "up", 1.0), (0.0, "left", math.inf), (0.0, "left", 1e300)):
        with pytest.raises(UiInputError):
            push_command(*bad)


def test_session_push_and_balance_switch() -> None:
    """Physics: a push acts and the stabiliser switches off; kinematic: a push is refused."""
    from app import commands as C
    from app.scenario import load_scenario
    from app.session import Session

    k = Session(load_scenario("paper_fig3_forward"), mode="kinematic", planning="sync")
    try:
        k.submit(C.Push(10.0, 0.0, 0.1))
        k.tick()
        assert any("physics mode" in e.message for e in k.all_events if e.kind == "error")
        assert k.snapshot().balance is None
    finally:
        k.stop()
    s = Session(load_scenario("paper_fig3_forward"), mode="physics", planning="sync")
    try:
        s.submit(C.Play())
        s.submit(C.Push(30.0, 0.0, 0.1))
        s.submit(C.Push(1e300, 0.0, 0.1))
        s.submit(C.SetBalance(False))
        for _ in range(3):
            s.tick()
        assert np.linalg.norm(s.measurement.push) == pytest.approx(30.0)
        assert any("above" in e.message for e in s.all_events if e.kind == "error")
        tel = s.snapshot()
        assert tel.balance is not None and tel.stabilise is False
        assert s.balance.stabiliser is None
    finally:
        s.stop()


def test_balance_plot_reads_the_recorded_estimate() -> None:
    """Physics session: the recorder keeps margin, ZMP offset and flag per tick and the Balance
    folder's plot shows them in mm; kinematic mode records NaN (no estimate)."""
    from app import commands as C
    from app.scenario import load_scenario
    from app.session import Session
    from app.ui.plots import FLAG_HEIGHT_MM, balance_series

    s = Session(load_scenario("paper_fig3_forward"), mode="physics", planning="sync")
    try:
        s.submit(C.Play())
        for _ in range(40):
            s.tick()
        rec = s.telemetry_log.recording()
        st = s.balance.state
        t, margin, sag, lat, flag = balance_series(rec, window=6.0)
        assert len(t) == len(rec) >= 30
        assert margin[-1] == pytest.approx(1e3 * st.margin)
        assert (sag[-1], lat[-1]) == pytest.approx(tuple(1e3 * st.zmp_offset))
        assert np.all(np.isfinite(margin[-20:])) and np.all(margin[-20:] > 0.0)  # standing/walking
        assert set(np.unique(flag)) <= {0.0, FLAG_HEIGHT_MM} and flag[-1] == 0.0
        t2 = balance_series(rec, window=0.1)[0]
        assert t2[-1] == t[-1] and t2[0] >= t[-1] - 0.1 - 1e-9
    finally:
        s.stop()
    k = Session(load_scenario("paper_fig3_forward"), mode="kinematic", planning="sync")
    try:
        k.submit(C.Play())
        for _ in range(5):
            k.tick()
        assert np.all(np.isnan(balance_series(k.telemetry_log.recording())[1]))
    finally:
        k.stop()


def test_capture_bound_is_where_the_lip_dcm_reaches_the_sole_edge() -> None:
    """J* of ``sim.balance.bench``: integrating ξ̇ = ω(ξ − e) + F/(mω) through the push from the
    plan's ξ_0 (fine Euler steps, independent of the closed form) ends on the sole's outer edge
    e at J*; only lateral pushes towards the stance side have a bound."""
    from sim.balance.bench import PUSH_DURATION, WALK, capture_bound, push_times
    from sim.physics.geometry import sole_corners
    from sim.robot.model import NAO

    times = push_times()
    t = times["early left support"]
    assert capture_bound((1.0, 0.0), t) is None  # sagittal: a step can catch it
    assert capture_bound((0.0, 1.0), times["early right support"]) is None  # towards the swing
    j = capture_bound((0.0, 1.0), t)
    r = walk([WALK], mode="kinematic", params=PARAMS)
    s = next(s for s in r.samples if s.t >= t - 1e-9)
    assert s.support == "left"
    w = math.sqrt(9.81 / PARAMS.com_height)
    edge = float(np.max(sole_corners(*s.left_foot[:2], s.left_foot[3])[:, 1]))
    m = NAO.total_mass

    def end(impulse: float) -> float:
        xi, n = float(s.com[1] + s.com_vel[1] / w), 20000
        dt = PUSH_DURATION / n
        for _ in range(n):
            xi += dt * (w * (xi - edge) + impulse / PUSH_DURATION / (m * w))
        return xi - edge

    assert abs(end(j)) < 1e-4  # m: on the edge
    assert end(1.01 * j) > 0.0 > end(0.99 * j)
    assert capture_bound((0.0, 1.0), times["late left support"]) > j  # ξ_0 farther from the edge


def test_histories_are_bounded_and_the_summary_still_covers_the_whole_walk(monkeypatch) -> None:
    """A live session ticks for hours: the controller keeps only its last HISTORY_TICKS states
    and the estimator its last SLIP_HISTORY stances, while the summary (least margin, flagged
    share, largest slips) still covers every tick since the reset: with histories of 20 ticks
    and 2 stances it equals the summary of an unbounded run of the same walk."""
    import sim.balance.controller as ctl_mod
    import sim.balance.estimate as est_mod

    reqs = [Translate(0.6, 0.1), Rotate(math.radians(60.0))]
    full = BalanceController(PARAMS)
    walk(reqs, mode="kinematic", params=PARAMS, controller=full)
    monkeypatch.setattr(ctl_mod, "HISTORY_TICKS", 20)
    monkeypatch.setattr(est_mod, "SLIP_HISTORY", 2)
    small = BalanceController(PARAMS)
    walk(reqs, mode="kinematic", params=PARAMS, controller=small)
    assert len(full.history) > 100 and len(small.history) == 20
    assert len(small.estimator.stance_slips) == 2 < len(full.estimator.stance_slips)
    assert small.summary() == full.summary()
    assert small.summary().min_margin == min(s.margin for s in full.history)
