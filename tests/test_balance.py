"""Balance room without physics: estimate identities, validated settings, push input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.errors import InvalidScenario
from app.scenario import parse_scenario
from sim.balance.controller import BalanceController, balance_controller
from sim.balance.detector import DetectorConfig, LossDetector
from sim.balance.errors import BalanceError
from sim.balance.estimate import BalanceState, Estimator
from sim.balance.reflex import ReflexGains
from sim.balance.stabiliser import StabiliserGains
from sim.gait.engine import WalkEngine
from sim.gait.frames import wrap_angle
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Translate
from sim.gait.types import GaitSample
from sim.physics.errors import PhysicsError
from sim.physics.geometry import convex_hull, signed_distance_inside, sole_corners
from sim.physics.sensing import Contacts, Inertial, make_measurement
from sim.physics.walk import walk
from sim.physics.world import KinematicWorld, Push
from sim.robot.model import NAO_LIP_HEIGHT
from sim.robot.posture import solve_posture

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
        {"on_reach": "yes"},
    ],
)
def test_bad_reflex_gains_are_refused(kw) -> None:
    with pytest.raises(BalanceError, match=next(iter(kw))):
        ReflexGains(**kw)
    with pytest.raises(BalanceError, match="needs the stabiliser"):
        BalanceController(PARAMS, reflex=ReflexGains())


@pytest.mark.parametrize(
    "kw",
    [{"margin": -0.1}, {"hold": 0}, {"release_ticks": 1.5}, {"deep_margin": 1e300},
     {"deep_margin": 0.01}],
)  # fmt: skip
def test_bad_detector_settings_are_refused(kw) -> None:
    with pytest.raises(BalanceError, match=next(iter(kw))):
        DetectorConfig(**kw)


def _flags(
    ticks: list[tuple[float, float]], config: DetectorConfig | None = None, support: str = "left"
) -> list[float]:
    """Flag rise times of a :class:`LossDetector` fed (margin, COP margin) [mm] at 50 Hz."""
    d = LossDetector(config)
    z = np.zeros(2)
    for k, (m, cop) in enumerate(ticks):
        st = BalanceState(
            t=0.02 * (k + 1), dcm=z, dcm_plan=z, dcm_error=z, dcm_error_plan=z, zmp_offset=z,
            required_zmp=z, margin=1e-3 * m, cop_margin=1e-3 * cop, slip=np.zeros((2, 2)),
            tilt=0.0, gyro=np.zeros(3), support=support,
        )  # fmt: skip
        d.update(st)
    return d.raised_at


#: Measured (margin, COP margin) [mm] after two landings in the physics soccer matches at their
#: own gait, which the robots walk on (sim/balance/detector.py): soccer_crossing robot 0,
#: 6.70-6.84 s, a bounce: the required ZMP 1.4-1.9 cm outside for 7 ticks, the COP on the sole's
#: edge; soccer_2v2 robot 0, 25.46-25.62 s: 0.6 cm to 1.8 cm outside over 8 ticks, until the
#: swing foot lands.
LANDINGS = [
    [(-15.8, math.nan), (-13.7, 0.0), (-15.1, 0.0), (-15.5, 0.0), (-14.7, 0.0), (-15.0, 0.0),
     (-18.8, 0.0), (78.3, 0.0)],
    [(-6.2, 0.0), (-10.9, 0.0), (-12.4, 0.0), (-13.3, 0.0), (-14.1, 0.0), (-15.1, 0.0),
     (-16.3, 0.0), (-17.7, 0.0), (62.5, 0.0)],
]  # fmt: skip
#: ... and after a 4.25 N s forward push at 1.62 s in early left support (bench walk, feedback)
PUSHED = [(39.3, 0.0), (20.7, 0.0), (-58.2, 0.1), (-112.7, -0.4)]
#: ... and the start quintic of a walk at the `fast` preset (T1 0.08 s, double support, 0-0.08 s)
START_FAST = [(-123.7, 23.6), (80.0, 0.0), (-130.8, 0.0), (57.1, 19.6)]


def test_the_flag_ignores_a_shallow_landing_and_rises_at_once_on_a_deep_push() -> None:
    """A required ZMP up to 1.9 cm outside (landings the robots walk on) raises no flag; one
    2.5 cm or more outside with the COP at the edge raises it at that tick in single support,
    one 2 cm outside after ``hold`` ticks, a COP well inside never. The thresholds before (1 cm,
    no deep rule) flagged both landings and the push a tick later."""
    old = DetectorConfig(margin=0.01, deep_margin=0.2)
    for ticks in LANDINGS:
        assert _flags(ticks) == []
        assert _flags(ticks, old) != []
    assert _flags(PUSHED) == pytest.approx([0.06])
    assert _flags(PUSHED, old) == pytest.approx([0.08])
    assert _flags([(-22.0, 0.0)]) == [] and _flags([(-22.0, 0.0)] * 2) == pytest.approx([0.04])
    assert _flags([(-26.0, 0.0)]) == pytest.approx([0.02])
    assert _flags([(-58.2, 15.0)] * 3) == []  # the COP well inside: the ankles can still act
    # in double support (a start or end quintic) the hold applies: the `fast` preset's start
    assert _flags(START_FAST, support="double") == []
    assert _flags(START_FAST) != []
    assert _flags([(-130.8, 0.0)] * 2, support="double") == pytest.approx([0.04])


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
mode = "physics"  # a push needs physics (refused at load in a kinematic file)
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


def test_after_a_fall_the_session_says_how_to_walk_on_and_replan_now_does() -> None:
    """A fall ends a run that does not allow one; live, the robot stood where it fell and did
    nothing, with no word of how to go on. Replan now walks on from there."""
    from app import commands as C
    from app.scenario import load_scenario
    from app.session import Session

    s = Session(load_scenario("cross_field"), mode="physics", planning="sync")
    try:
        s.submit(C.Play())
        for _ in range(100):
            s.tick()
        s.submit(C.Push(0.0, 200.0, 0.05))  # 10 N s sideways: a fall
        for _ in range(300):
            s.tick()
            if s.metrics.falls:
                break
        assert s.metrics.falls == 1 and "Replan now" in s.snapshot().notice
        here = s.pose.copy()
        for _ in range(50):
            s.tick()
        assert np.hypot(*(s.pose[:2] - here[:2])) < 0.01  # it stands
        s.submit(C.ReplanNow())
        for _ in range(200):
            s.tick()
        assert np.hypot(*(s.pose[:2] - here[:2])) > 0.3 and s.metrics.falls == 1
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


def _dcm_after_push(s, edge: float, impulse: float, n: int = 20000) -> float:  # noqa: ANN001
    """Lateral DCM [m] at the end of the bench's push of ``impulse`` [N s] from sample ``s``,
    the ZMP held on the stance sole's edge ``edge``: ξ̇ = ω(ξ − e) + F/(mω), fine Euler steps
    (independent of the bench's closed forms)."""
    from sim.balance.bench import PUSH_DURATION
    from sim.robot.model import NAO

    w, m = math.sqrt(9.81 / PARAMS.com_height), NAO.total_mass
    xi, dt = float(s.com[1] + s.com_vel[1] / w), PUSH_DURATION / n
    for _ in range(n):
        xi += dt * (w * (xi - edge) + impulse / PUSH_DURATION / (m * w))
    return xi


def test_capture_bound_is_where_the_lip_dcm_reaches_the_sole_edge() -> None:
    """J* of ``sim.balance.bench``: integrating ξ̇ = ω(ξ − e) + F/(mω) through the push from the
    plan's ξ_0 (fine Euler steps, independent of the closed form) ends on the sole's outer edge
    e at J*; only lateral pushes towards the stance side have a bound."""
    from sim.balance.bench import WALK, capture_bound, push_times
    from sim.physics.geometry import sole_corners

    times = push_times()
    t = times["early left support"]
    assert capture_bound((1.0, 0.0), t) is None  # sagittal: a step can catch it
    assert capture_bound((0.0, 1.0), times["early right support"]) is None  # towards the swing
    j = capture_bound((0.0, 1.0), t)
    r = walk([WALK], mode="kinematic", params=PARAMS)
    s = next(s for s in r.samples if s.t >= t - 1e-9)
    assert s.support == "left"
    edge = float(np.max(sole_corners(*s.left_foot[:2], s.left_foot[3])[:, 1]))

    def end(impulse: float) -> float:
        return _dcm_after_push(s, edge, impulse) - edge

    assert abs(end(j)) < 1e-4  # m: on the edge
    assert end(1.01 * j) > 0.0 > end(0.99 * j)
    assert capture_bound((0.0, 1.0), times["late left support"]) > j  # ξ_0 farther from the edge


def test_two_step_bound_is_where_the_outer_step_just_catches_the_dcm() -> None:
    """J₂ of ``sim.balance.bench``: integrating the LIP (fine Euler steps, independent of the
    closed form) through the push with the ZMP on the stance sole's outer edge e, then the outer
    foot's swing with the ZMP on the inner sole's edge, ends on the outer sole's new edge e + R
    at J₂; J₂ ≥ J*, equal to it when the step is too slow to gain anything."""
    from sim.balance.bench import (
        TWO_STEP_REACH,
        TWO_STEP_SWING,
        WALK,
        capture_bound,
        push_times,
        two_step_bound,
    )
    from sim.physics.geometry import sole_corners

    times = push_times()
    t = times["early left support"]
    assert two_step_bound((1.0, 0.0), t) is None
    j_star, j2 = capture_bound((0.0, 1.0), t), two_step_bound((0.0, 1.0), t)
    assert j2 > j_star
    assert two_step_bound((0.0, 1.0), t, swing_time=0.5) == j_star  # e^{-ωT}(R + W) < W
    r = walk([WALK], mode="kinematic", params=PARAMS)
    k = next(i for i, s in enumerate(r.samples) if s.t >= t - 1e-9)
    s = r.samples[k]
    land = next(q for q in r.samples[k:] if q.support != "left")
    w = math.sqrt(9.81 / PARAMS.com_height)
    edge = float(np.max(sole_corners(*s.left_foot[:2], s.left_foot[3])[:, 1]))
    inner = float(np.max(sole_corners(*land.right_foot[:2], land.right_foot[3])[:, 1]))

    def end(impulse: float) -> float:
        xi, n = _dcm_after_push(s, edge, impulse), 20000
        dt = TWO_STEP_SWING / n
        for _ in range(n):
            xi += dt * w * (xi - inner)
        return xi - (edge + TWO_STEP_REACH)

    assert abs(end(j2)) < 2e-4  # m: on the new edge
    assert end(1.01 * j2) > 0.0 > end(0.99 * j2)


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


def _rot2(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def _matrix_estimate(sample, m, plan_to_field, omega):
    """The estimator's quantities in the 2×2 matrix form the float code replaced."""
    pyaw = float(plan_to_field[2])
    feet_p = (sample.left_foot, sample.right_foot)
    if sample.support == "double":
        sp = 0.5 * (feet_p[0][:2] + feet_p[1][:2])
        sm = 0.5 * (m.feet[0, :2] + m.feet[1, :2])
        yaw_p = 0.5 * (feet_p[0][3] + feet_p[1][3])
        yaw_m = m.feet[0, 3] + 0.5 * wrap_angle(float(m.feet[1, 3] - m.feet[0, 3]))
    else:
        k = ("left", "right").index(sample.support)
        sp, sm = feet_p[k][:2], m.feet[k, :2]
        yaw_p, yaw_m = feet_p[k][3], m.feet[k, 3]
    rot = _rot2(wrap_angle(float(yaw_m - (yaw_p + pyaw)))) @ _rot2(pyaw)
    xi = m.com[:2] + m.com_vel[:2] / omega
    xi_p = sample.com[:2] + sample.com_vel[:2] / omega
    dcm_plan = sm + rot @ (xi_p - sp)
    p_req = xi - rot @ (xi_p - sample.zmp_lip)
    down = [
        sole_corners(m.feet[k, 0], m.feet[k, 1], m.feet[k, 3])
        for k in range(2)
        if (m.contact_left, m.contact_right)[k] or feet_p[k][2] <= 1e-6
    ]
    poly = convex_hull(np.vstack(down)) if down else np.zeros((0, 2))
    return {
        "dcm_plan": dcm_plan,
        "required_zmp": p_req,
        "dcm_error_plan": rot.T @ (xi - dcm_plan),
        "zmp_offset": _rot2(-float(yaw_m)) @ ((m.cop - sm) - rot @ (sample.zmp_lip - sp)),
        "margin": signed_distance_inside(poly, p_req) if len(poly) >= 3 else math.nan,
        "cop_margin": signed_distance_inside(poly, m.cop) if len(poly) >= 3 else math.nan,
        "foot_yaw_error": np.array(
            [wrap_angle(float(m.feet[k, 3] - feet_p[k][3] - pyaw)) for k in range(2)]
        ),
    }


def test_estimator_floats_match_the_matrix_form() -> None:
    """The estimator's written-out 2×2 products equal the matrix form they replaced to 1e-12 m
    (rad) on random samples and measurements (numpy's products fuse multiply-adds)."""
    rng = np.random.default_rng(11)
    est = Estimator(NAO_LIP_HEIGHT)
    posture = solve_posture(
        np.array([0.0, 0.0, 0.26]),
        np.array([0.0, 0.05, 0.0, 0.0]),
        np.array([0.0, -0.05, 0.0, 0.0]),
    )
    zero3 = np.zeros(3)
    for n in range(500):
        support = ("left", "right", "double")[n % 3]
        x, y, yaw = rng.uniform(-3.0, 3.0, 3)
        lift = rng.uniform(0.0, 0.02, 2) * (rng.uniform(size=2) < 0.5)
        if support != "double":
            lift[("left", "right").index(support)] = 0.0
        lf = np.array([x, y + 0.05, lift[0], yaw + rng.normal(0.0, 0.2)])
        rf = np.array([x, y - 0.05, lift[1], yaw + rng.normal(0.0, 0.2)])
        com, vel = np.r_[x, y, 0.32] + rng.normal(0, 0.02, 3), rng.normal(0.0, 0.3, 3)
        zmp = np.array([x, y]) + rng.normal(0.0, 0.03, 2)
        sample = GaitSample(0.02 * n, "step", support, com, vel, zmp, zmp, lf, rf, None)
        ptf = rng.uniform(-3.0, 3.0, 3)
        feet = np.array([lf, rf]) + rng.normal(0.0, 0.01, (2, 4))
        feet[:, 3] += ptf[2]
        on = (bool(rng.uniform() < 0.8), bool(rng.uniform() < 0.8))
        cop = np.array([x, y]) + rng.normal(0.0, 0.05, 2) if any(on) else np.full(2, np.nan)
        nan2 = np.full(2, np.nan)
        contacts = Contacts(on=on, forces=(20.0 * on[0], 20.0 * on[1]), cops=(nan2, nan2), cop=cop)
        q = rng.normal(size=4)
        m = make_measurement(
            t=0.02 * n,
            base=com + rng.normal(0.0, 0.01, 3),
            orn_xyzw=q / np.linalg.norm(q),
            yaw=float(feet[0, 3]),
            com=com + rng.normal(0, 0.01, 3),
            contacts=contacts,
            tilt=0.0,
            q=posture.joint_angles,
            feet=feet,
            posture=posture,
            inertial=Inertial(gyro=zero3, com_vel=vel + rng.normal(0, 0.05, 3), push=zero3),
        )
        st = est.update(sample, m, ptf)
        ref = _matrix_estimate(sample, m, ptf, est.omega)
        for name, want in ref.items():
            np.testing.assert_allclose(getattr(st, name), want, rtol=0, atol=1e-12, err_msg=name)


def test_stabiliser_floats_match_the_numpy_forms() -> None:
    """The stabiliser's float helpers equal the numpy forms they replaced to 1e-12 m (rad) on
    random vectors: the ellipse and norm clips, the lever rule, the landing levelling and the
    capture-step target (with a real swing segment of the engine)."""
    from sim.balance import stabiliser as stb

    def clip_ellipse(v, yaw, limits):
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = c * v[0] + s * v[1], -s * v[0] + c * v[1]
        a, b = limits
        r = math.hypot(x / a, y / b)
        return v if r <= 1.0 else v / r

    def clip_norm(v, limit):
        n = float(np.hypot(*v))
        return v if n <= limit or n == 0.0 else v * (limit / n)

    rng = np.random.default_rng(17)
    g = StabiliserGains()
    st = stb.Stabiliser(g, NAO_LIP_HEIGHT, PARAMS.sample_time, ReflexGains())
    engine = WalkEngine(PARAMS)
    engine.request(Translate(1.0))
    sample = engine.step()
    while not (engine.segment.swing is not None and engine.segment.kind == "lip"):
        sample = engine.step()
    seg = engine.segment
    k = ("left", "right").index(seg.swing)
    for _ in range(2000):
        v, yaw = rng.normal(0.0, 0.1, 2), rng.uniform(-4.0, 4.0)
        limits = tuple(rng.uniform(0.01, 0.2, 2))
        close = dict(rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            stb._clip_ellipse(*v, yaw, limits), clip_ellipse(v, yaw, limits), **close
        )
        lim = rng.uniform(0.0, 0.15)
        np.testing.assert_allclose(stb._clip_norm(*v, lim), clip_norm(v, lim), **close)
        a, b, p = rng.normal(size=(3, 2))
        d = b - a
        lam = float(np.clip(np.dot(p - a, d) / max(np.dot(d, d), 1e-12), 0, 1))
        assert stb._lever(tuple(a), tuple(b), tuple(p)) == pytest.approx(lam, abs=1e-12)
        tilt = rng.normal(0.0, 0.1, 2)
        soft = np.sign(tilt) * np.maximum(0.0, np.abs(tilt) - g.tilt_deadband)
        state = _state_with(torso_tilt=tilt)
        np.testing.assert_allclose(
            st._level(state), np.clip(-g.k_level * soft, -g.max_tilt, g.max_tilt), **close
        )
        # the capture-step target (stabiliser._capture_target before the float form)
        st.feet_offset = rng.normal(0.0, 0.03, (2, 2))
        e, t_left = rng.normal(0.0, 0.03, 2), rng.uniform(0.0, 0.3)
        stance = 1 - k
        base = (1.0 - g.decay) * st.feet_offset[stance]
        syaw = float((sample.left_foot, sample.right_foot)[stance][3])
        limits = (g.max_step_offset, g.max_step_offset_lat)
        target = base + clip_ellipse(g.k_step * math.exp(st.omega * t_left) * e, syaw, limits)
        land = np.array((seg.left1, seg.right1)[k][:2]) + target
        st_pos = (
            np.array((sample.left_foot, sample.right_foot)[stance][:2]) + st.feet_offset[stance]
        )
        lat = np.array([-math.sin(syaw), math.cos(syaw)])
        side = 1.0 if k == 0 else -1.0
        dist = side * float(np.dot(land - st_pos, lat))
        if dist < g.min_spacing:
            target = target + side * (g.min_spacing - dist) * lat
        bn = float(np.hypot(*base))
        want = clip_ellipse(target, syaw, (limits[0] + bn, limits[1] + bn))
        np.testing.assert_allclose(
            st._capture_target(sample, seg, k, tuple(e), t_left), want, **close
        )
        # the reflex's reach trigger: the ordinary clip would shorten the asked correction
        asked = g.k_step * math.exp(st.omega * t_left) * e
        c, s = math.cos(syaw), math.sin(syaw)
        sag, lat_ = c * asked[0] + s * asked[1], c * asked[1] - s * asked[0]
        r = math.hypot(sag / limits[0], lat_ / limits[1])
        if abs(r - 1.0) > 1e-9:
            assert st._beyond_reach(sample, k, tuple(e), t_left) == (r > 1.0)


def _state_with(**kw) -> BalanceState:
    z2 = np.zeros(2)
    fields = dict(
        t=0.0,
        dcm=z2,
        dcm_plan=z2,
        dcm_error=z2,
        dcm_error_plan=z2,
        zmp_offset=z2,
        required_zmp=z2,
        margin=0.1,
        cop_margin=0.1,
        slip=np.zeros((2, 2)),
        tilt=0.0,
        gyro=np.zeros(3),
    )
    fields.update(kw)
    return BalanceState(**fields)


@pytest.mark.parametrize(
    ("open_loop", "feedback", "bound", "two_step", "verdict"),
    [
        (2.0, 4.0, None, None, "met"),  # exactly twice
        (2.0, 3.9, None, None, "short"),
        (1.25, 1.75, 2.29, None, "bounded"),  # J* < 2.5, no two-step bound known
        (1.25, 1.75, 2.29, 3.38, "short"),  # J2 leaves room: a two-step capture might do
        (2.75, 2.625, 3.20, 4.29, "bounded"),  # the bench's late-left push: J2 < 5.5
        (1.25, 1.75, 2.6, None, "short"),  # J* leaves room: the reaction is what falls short
        (1.25, 2.6, 2.29, 2.4, "met"),  # beyond J2: survival need not be monotone, met is met
    ],
)
def test_the_balance_bench_names_a_push_goal_the_capture_bound_rules_out(
    open_loop: float, feedback: float, bound: float | None, two_step: float | None, verdict: str
) -> None:
    from sim.balance.bench import Threshold

    row = Threshold("lateral +y", "early left support", 1.62, open_loop, feedback, bound, two_step)
    assert row.verdict == verdict


BALANCE_SCENARIO = (
    PUSH_SCENARIO.split("[[events]]")[0]
    + """[balance]
k_step = 0.7
max_steer_deg = 8.0
capture_step = false
"""
)


def test_a_scenarios_balance_table_sets_the_sessions_gains() -> None:
    from dataclasses import replace

    from app.scenario import SESSION_GAINS
    from app.session import Session

    sc = parse_scenario(BALANCE_SCENARIO, "b.toml")
    want = replace(SESSION_GAINS, k_step=0.7, max_steer=math.radians(8.0), capture_step=False)
    assert sc.balance == want
    assert parse_scenario(PUSH_SCENARIO).balance == SESSION_GAINS  # no table: path hold off
    assert SESSION_GAINS == StabiliserGains(path_lookahead=0.0)
    s = Session(sc.with_mode("physics"), planning="sync")
    try:
        assert s.balance is not None and s.balance.stabiliser.gains == want
    finally:
        s.stop()


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        ("k_step = 0.7", "k_step = 9.0", "balance.k_step", "must lie in [0.0, 3.0]"),
        ("k_step = 0.7", "k_step = 1e300", "balance.k_step", "must lie in"),
        ("k_step = 0.7", "deadband = -1e-300", "balance.deadband", "must lie in"),
        ("max_steer_deg = 8.0", "max_steer_deg = 45.0", "balance.max_steer_deg", "in degrees"),
        ("max_steer_deg = 8.0", "max_steer = 0.1", "balance.max_steer", "unknown key"),
        ("capture_step = false", "capture_step = 1", "balance.capture_step", "true or false"),
        ("k_step = 0.7", 'k_step = "high"', "balance.k_step", "expected a number"),
    ],
)
def test_a_bad_balance_table_names_file_line_and_key(old, new, key, words) -> None:
    text = BALANCE_SCENARIO.replace(old, new)
    with pytest.raises(InvalidScenario) as e:
        parse_scenario(text, "b.toml")
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if ln.startswith(new.split()[0]))
    assert (e.value.path, e.value.key, e.value.line) == ("b.toml", key, line)
    assert words in str(e.value)


def test_a_push_while_paused_says_it_waits_and_a_scrubbed_instant_shows_its_own_balance():
    """Physics session. A push made while paused was accepted in silence and landed at Play;
    now a notice says it waits, and another says when it acted. Scrubbed, the Balance readout
    showed the live estimate ("balanced" beside a recorded fall): an instant shows the margin,
    ZMP offset and flag recorded then."""
    from app import commands as C
    from app.scenario import load_scenario
    from app.session import Session
    from app.session_commands import PUSH_ACTED, PUSH_WAITING
    from app.ui.gui import balance_markdown
    from app.ui.timeline import instant_telemetry

    s = Session(load_scenario("paper_fig3_forward"), mode="physics", planning="sync")
    try:
        for _ in range(3):
            s.submit(C.StepOnce())
            s.tick()
        t0 = s.t
        s.submit(C.Push(20.0, 0.0, 0.05))
        s.tick()  # paused: the command is applied, the world does not step
        assert s.t == t0 and s.notice == PUSH_WAITING
        s.submit(C.StepOnce())
        s.tick()
        assert s.t > t0 and s.notice == PUSH_ACTED
        for _ in range(10):
            s.submit(C.StepOnce())
            s.tick()
        tel = s.snapshot()
        rec = s.telemetry_log.recording()
        row = rec.instant(1)
        inst = instant_telemetry(tel, rec, row.t)
        assert inst.balance is None and inst.recorded_balance == tuple(row.balance)
        assert inst.balance_flag == row.balance_flag
        text = balance_markdown(inst)
        assert f"recorded at t {row.t:.2f} s" in text
        assert f"**margin** {round(1e3 * row.balance[0]) + 0:+d} mm" in text
    finally:
        s.stop()
