"""Balance feedback in PyBullet: no false alarms on the acceptance walks, early alarms on pushes.

The acceptance walks of tests/test_physics_walks.py and tests/test_physics_continuous.py are
walked once here with the stabiliser and the reflex on and must still pass their own criteria
with the loss-of-balance flag low throughout and no capture step beyond the ordinary step's
reach (so the reflex never fires). Pushes are 0.1 s long
at the torso, mid-way through a 2 m forward walk (t = 2.0 s, early single support of the right
foot), each an impulse the open-loop walk does not survive.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.balance.bench import LEAD_GOAL
from sim.balance.controller import BalanceController, balance_controller
from sim.balance.reflex import ReflexGains
from sim.balance.stabiliser import StabiliserGains
from sim.gait.bench import course_requests
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Translate
from sim.physics.walk import walk
from sim.physics.world import Push
from sim.robot.model import NAO_LIP_HEIGHT

PARAMS = GaitParams(com_height=NAO_LIP_HEIGHT)
P30 = GaitParams(com_height=NAO_LIP_HEIGHT, max_step_turn=math.radians(30.0))
R = 2.0 / (math.pi / 2)
WALKS = {
    "forward 1 m": ([Translate(1.0)], False, PARAMS),
    "backward 0.5 m": ([Translate(-0.5)], False, PARAMS),
    "left 0.3 m": ([Translate(0.0, 0.3)], False, PARAMS),
    "right 0.3 m": ([Translate(0.0, -0.3)], False, PARAMS),
    "turn 90 deg": ([Rotate(math.pi / 2)], False, PARAMS),
    "turn 180 deg": ([Rotate(math.pi)], False, PARAMS),
    "arc 2 m, +90 deg": ([Translate(R, R, turn=math.pi / 2)], False, P30),
    "chain T-R-T": ([Translate(0.6), Rotate(-math.pi / 2), Translate(0.5, 0.1)], True, P30),
    "5 m course, rounded": (course_requests("rounded", P30), True, P30),
}
PUSH_T, PUSH_DURATION = 2.0, 0.1
#: (direction, impulse [N s], start [s], duration [s]) of pushes that topple the open-loop walk.
#: The third is the bench's 50 ms push late in left support: the required ZMP is 6.3 cm outside
#: for one tick (1.80 s), then the support changes; the robot then tips over a sole while the
#: COP stays 2-3 cm inside the support polygon, so only the deep rule flags it (the 2-tick hold
#: alone never did: sim/balance/detector.py).
FALLS = {
    "forward 3 N s": ((1.0, 0.0), 3.0, PUSH_T, PUSH_DURATION),
    "right 3 N s": ((0.0, -1.0), 3.0, PUSH_T, PUSH_DURATION),
    "left 4 N s, 50 ms at 1.75 s": ((0.0, 1.0), 4.0, 1.75, 0.05),
}


def _push(
    direction: tuple[float, float],
    impulse: float,
    t: float = PUSH_T,
    duration: float = PUSH_DURATION,
) -> Push:
    f = impulse / duration
    return Push(t, (f * direction[0], f * direction[1], 0.0), duration)


@pytest.fixture(scope="module")
def stabilised() -> dict:
    out = {}
    for name, (reqs, chain, prm) in WALKS.items():
        c = balance_controller(prm, feedback=True)
        r = walk(reqs, params=prm, chain=chain, controller=c)
        out[name] = (r, c.summary(), list(c.reflexes))
    print("\nwalk (stabiliser on)  fell  pos err  yaw err  COP in  least margin  flags  slip")
    for name, (r, s, _) in out.items():
        print(
            f"{name:20s} {r.fell!s:5s} {100 * r.position_error:5.1f}cm "
            f"{math.degrees(r.yaw_error):5.1f}deg {r.cop_inside_fraction:6.3f} "
            f"{1e3 * s.min_margin:7.1f}mm {len(s.flag_times):3d} "
            f"{1e3 * s.max_slip:.1f}mm/{math.degrees(s.max_yaw_slip):.1f}deg"
        )
    return out


@pytest.mark.physics
@pytest.mark.parametrize("name", list(WALKS))
def test_walks_pass_with_the_stabiliser_and_never_flag(stabilised, name) -> None:
    r, s, reflexes = stabilised[name]
    assert not r.fell, r
    assert r.position_error <= 0.10 and r.yaw_error <= math.radians(10.0), r
    assert r.cop_inside_fraction >= 0.95, r
    assert s.flag_times == (), s  # no false positive
    assert reflexes == [], reflexes  # nor a reflex started by the capture step's reach
    assert s.min_margin > 0.0, s


@pytest.mark.physics
@pytest.mark.parametrize("name", list(FALLS))
def test_flag_rises_at_least_0_2_s_before_an_open_loop_fall(name) -> None:
    direction, impulse, t_push, duration = FALLS[name]
    c = BalanceController(PARAMS)
    push = _push(direction, impulse, t_push, duration)
    r = walk([Translate(2.0)], params=PARAMS, controller=c, pushes=[push])
    assert r.fell, r
    t_fall = r.t[-1]
    flags = c.summary().flag_times
    print(f"\n{name}: flags at {flags} s, fall at {t_fall:.2f} s")
    assert flags and flags[0] >= t_push
    assert t_fall - flags[0] >= LEAD_GOAL


@pytest.mark.physics
def test_a_sole_rolled_onto_its_edge_has_its_cop_on_the_edge_of_the_support_polygon() -> None:
    """The open-loop 4 N s leftward push of ``FALLS``: the robot tips over the left sole's outer
    edge. In every tick with one sole loaded and tilted more than 10° (its centre, the ankle
    lowered along the foot's z axis, more than FOOT_HEIGHT·sin 10° = 7.8 mm from the ankle's
    ground projection), the measured COP lies within 1 mm of the edge of that sole's polygon
    made from its measured corners (``Measurement.sole_corners``, what the estimate and the
    world's support polygon use): the ankles are at their limit, as the detector's saturation
    test asks. The polygon of a flat sole at the ankle's ground projection (``feet``, used
    before) put it 0.6 to 3.4 cm inside."""
    from sim.physics.geometry import corners_hull, flat_sole_corners, signed_distance_inside
    from sim.robot.model import FOOT_HEIGHT

    seen = []

    class Recorder(BalanceController):
        def observe(self, sample, m, world) -> None:
            super().observe(sample, m, world)
            seen.append(m)

    direction, impulse, t_push, duration = FALLS["left 4 N s, 50 ms at 1.75 s"]
    push = _push(direction, impulse, t_push, duration)
    assert walk([Translate(2.0)], params=PARAMS, controller=Recorder(PARAMS), pushes=[push]).fell
    at_soles, at_ankles = [], []
    for m in seen:
        on = [k for k in range(2) if (m.contact_left, m.contact_right)[k]]
        if len(on) != 1:
            continue
        k = on[0]
        centre = m.sole_corners[k].mean(axis=0)
        if np.hypot(*(centre - m.feet[k, :2])) < FOOT_HEIGHT * math.sin(math.radians(10)):
            continue
        cop = tuple(m.cop_left if k == 0 else m.cop_right)
        at_soles.append(signed_distance_inside(corners_hull(m.sole_corners, [k]).tolist(), cop))
        flat = corners_hull(flat_sole_corners(m.feet), [k])
        at_ankles.append(signed_distance_inside(flat.tolist(), cop))
    print(
        f"\n{len(at_soles)} ticks: COP inside by {np.round(1e3 * np.array(at_soles), 1)} mm at "
        f"its corners, {np.round(1e3 * np.array(at_ankles), 1)} mm at the ankles"
    )
    assert len(at_soles) >= 5
    assert all(abs(d) <= 0.001 for d in at_soles)
    assert min(at_ankles) > 0.005 and max(at_ankles) > 0.03


@pytest.mark.physics
def test_the_benchs_detection_sweep_flags_every_3_n_s_fall_at_least_0_2_s_ahead() -> None:
    """``playground bench balance``'s detection sweep, cut to two instants (early left and early
    right support, 0.05 s before each) and 3 N s: in all four directions the walk falls open
    loop at least once, and every fall is flagged after its push and 0.2 s or more before it."""
    from sim.balance.bench import detection_leads

    leads = detection_leads(instants=2, impulses=(3.0,))
    falls = [x for x in leads if x.t_fall is not None]
    print("\n" + "\n".join(f"{x}: lead {x.lead}" for x in leads))
    assert len(leads) == 8 and {x.direction for x in falls} == {x.direction for x in leads}
    assert all(x.t_flag is not None and x.t_flag >= x.t_push for x in falls)
    assert all(x.lead >= LEAD_GOAL for x in falls)


@pytest.mark.physics
def test_stabiliser_survives_a_push_that_topples_the_open_loop_walk() -> None:
    """Backward 3 N s: open loop falls; stabilised, the walk stands and reaches its goal."""
    push = _push((-1.0, 0.0), 3.0)
    ol = walk([Translate(2.0)], params=PARAMS, controller=BalanceController(PARAMS), pushes=[push])
    c = balance_controller(PARAMS, feedback=True)
    fb = walk([Translate(2.0)], params=PARAMS, controller=c, pushes=[push])
    print(f"\nbackward 3 N s: open loop {ol}, stabilised {fb}")
    assert ol.fell
    assert not fb.fell and fb.position_error <= 0.10, fb


@pytest.mark.physics
def test_full_turn_with_the_papers_40_deg_steps() -> None:
    """360° in place, 40° steps at T_st 0.18 s (open loop: 253°): within 10° and 10 cm, no
    fall, support-sole yaw slip ≤ 5° in every stance."""
    assert PARAMS.max_step_turn == pytest.approx(math.radians(40.0))
    assert PARAMS.turn_step_time == pytest.approx(0.18)
    c = balance_controller(PARAMS, feedback=True)
    r = walk([Rotate(2.0 * math.pi)], params=PARAMS, controller=c)
    s = c.summary()
    yaws = np.unwrap([m.pose[2] for m in r.measurements])
    print(f"\n360 deg: turned {math.degrees(yaws[-1] - yaws[0]):.1f} deg, {r}, {s}")
    assert not r.fell
    assert r.position_error <= 0.10 and r.yaw_error <= math.radians(10.0), r
    assert abs(yaws[-1] - yaws[0] - 2.0 * math.pi) <= math.radians(10.0)  # not 0° or 720°
    assert s.max_yaw_slip <= math.radians(5.0), s
    assert s.flag_times == () and c.reflexes == []


@pytest.mark.physics
def test_backward_two_metres_keeps_the_cop_in_the_sole() -> None:
    """Backward 2 m (open loop: COP outside the sole in 7 % of single support): ≤ 1 %."""
    c = balance_controller(PARAMS, feedback=True)
    r = walk([Translate(-2.0)], params=PARAMS, controller=c)
    print(f"\nbackward 2 m: {r}")
    assert not r.fell and r.position_error <= 0.10, r
    assert 1.0 - r.cop_inside_fraction <= 0.01, r
    assert c.summary().flag_times == () and c.reflexes == []


@pytest.mark.physics
@pytest.mark.parametrize(
    ("direction", "impulse", "t_push"),
    [((1.0, 0.0), 3.0, 1.62), ((0.0, 1.0), 2.5, 1.86)],
    ids=["sagittal 3 N s, early left support", "lateral 2.5 N s, early right support"],
)
def test_pushed_walk_survives_and_reaches_its_goal_only_with_feedback(
    direction, impulse, t_push
) -> None:
    """50 ms pushes as in ``playground bench balance`` (its criterion: no fall, goal within
    10 cm after at most one correction walk from the measured pose, as the session replans)."""
    from sim.balance.bench import survives

    assert not survives(impulse, direction, t_push, feedback=False)
    assert survives(impulse, direction, t_push, feedback=True)


@pytest.mark.physics
def test_capture_step_reflex_catches_a_push_the_stabiliser_alone_does_not() -> None:
    """Sagittal 3.75 N s (50 ms) in early left support: open loop and the stabiliser alone
    fall; with the reflex the flag's rise starts capture steps, the running request resumes (it
    is never replaced), the robot stays up and reaches its goal within 10 cm, after at most one
    correction walk from its measured pose (``playground bench balance``'s criterion).

    Where the capture steps leave the robot is not physics but round-off: adding 1e-15 rad to
    every joint target moves the end of the reflex walk from 5 to 18 cm off its goal (four
    capture steps instead of six), while open loop and the stabiliser alone fall in every such
    run. So the goal is judged as the session judges it, after its correction walk.
    """
    from sim.balance.bench import PUSH_DURATION, WALK, correction
    from sim.physics.world import World

    t_push, f = 1.62, 3.75 / PUSH_DURATION
    push = Push(t_push, (f, 0.0, 0.0), PUSH_DURATION)
    stab = BalanceController(PARAMS, StabiliserGains())
    assert walk([WALK], params=PARAMS, controller=BalanceController(PARAMS), pushes=[push]).fell
    assert walk([WALK], params=PARAMS, controller=stab, pushes=[push]).fell
    assert stab.reflexes == []
    c = balance_controller(PARAMS, feedback=True)
    with World(PARAMS) as w:
        r = walk([WALK], params=PARAMS, world=w, controller=c, pushes=[push])
        flags, reflexes = c.summary().flag_times, list(c.reflexes)
        print(f"\nreflex: {r}, flags {flags}, " + "; ".join(e.describe() for e in reflexes))
        assert not r.fell, r
        assert reflexes and flags and min(reflexes[0].t, flags[0]) >= t_push
        assert {s.request_id for s in r.samples} - {None} == {1}  # the one request, resumed
        here = r.final_pose
        if r.position_error > 0.10:
            c.reset()
            reqs = correction(r.final_pose, r.target)
            fix = walk(reqs, params=PARAMS, world=w, controller=c, reset=False)
            assert not fix.fell, fix
            here = w.measure_pose()
    assert float(np.hypot(*(here[:2] - r.target[:2]))) <= 0.10, (r, here)


@pytest.mark.physics
def test_the_deep_rule_raises_the_flag_in_time_for_its_reflex_to_catch_twice_the_open_loop_push():
    """Sagittal 4.25 N s (50 ms) in early left support, twice that phase's open-loop threshold
    (2.125 N s, ``playground bench balance``). The second measurement after the push (1.66 s)
    puts the required ZMP 5.8 cm outside the support: the deep rule raises the flag there, and the
    reflex it starts (1.68 s, on a swing landing at 1.80 s) catches the push without the reach
    trigger. With the two-tick hold alone (``deep_margin`` 0.2 m) the flag rises at 1.68 s, its
    reflex starts at 1.70 s and the same walk falls; the reach trigger starts it at 1.68 s
    either way (sim/balance/detector.py, sim/balance/reflex.py "Trigger"; the bench's
    criterion)."""
    from sim.balance.bench import survives
    from sim.balance.detector import DetectorConfig

    flag_only, hold_only = ReflexGains(on_reach=False), DetectorConfig(deep_margin=0.2)
    assert survives(4.25, (1.0, 0.0), 1.62, feedback=True, reflex=flag_only)
    assert not survives(4.25, (1.0, 0.0), 1.62, feedback=True, reflex=flag_only, detector=hold_only)
    assert survives(4.25, (1.0, 0.0), 1.62, feedback=True, detector=hold_only)
    assert survives(4.25, (1.0, 0.0), 1.62, feedback=True)


#: A fast gait whose forward walks drift sideways (T_st 0.165 s, l_x 0.112 m, walk height
#: 0.236 m): sim/balance/stabiliser.py, "Path hold".
FAST = GaitParams(
    com_height=0.30, step_time=0.165, turn_step_time=0.188, max_step_x=0.112,
    max_step_y=0.087, max_step_turn=math.radians(38.0), phase1_time=0.14, walk_height=0.2365,
)  # fmt: skip


@pytest.mark.physics
def test_path_hold_steers_a_drifting_fast_walk_back_onto_its_path() -> None:
    """Translate(1) + Translate(3) chained at ``FAST``: without the path hold the robot ends
    17.5 cm off its goal with its heading held (every comparison of the stabiliser is relative
    to the measured support); steering the swing soles by atan(e/D) ends it 5.9 cm off, within
    the 10 cm a walk must end in, the heading within 5 degrees, and no fall. (Where a fast walk
    ends is chaotic: rounding these gains to the preset's digits moves both ends by cm.)"""
    reqs = [Translate(1.0), Translate(3.0)]
    off = StabiliserGains(path_lookahead=0.0)
    free = walk(reqs, params=FAST, chain=True, controller=BalanceController(FAST, off))
    held = walk(reqs, params=FAST, chain=True, controller=balance_controller(FAST, True))
    print(f"\npath hold off: {free}\npath hold on: {held}")
    assert not free.fell and not held.fell
    assert abs(free.final_pose[1]) > 0.10
    assert held.position_error < 0.10 and abs(math.degrees(held.yaw_error)) < 5.0


REFLEX_SCENARIO = """
name = "push_reflex"
mode = "physics"
[robot]
x = -1.0
y = 0.0
[[goals]]
x = 1.5
y = 0.0
[[events]]
t = 3.2
action = "push"
fx = 60.0
fy = 0.0
duration = 0.05
"""


@pytest.mark.physics
def test_session_records_reflexes_and_still_reaches_the_goal(tmp_path) -> None:
    """A 3 N s forward push in a session run: the flag rises, capture-step reflexes follow
    (``reflex`` events, ``metrics.json`` ``reflexes``) and the robot reaches its goal."""
    import json

    from app.runner import play
    from app.scenario import parse_scenario

    out = play(parse_scenario(REFLEX_SCENARIO), tmp_path)
    m = json.loads((tmp_path / "metrics.json").read_text())
    print(f"\nsession push: {out.verdict}, flags {m['balance_flags']}, reflexes {m['reflexes']}")
    assert out.ok and m["reached"] and not m["fell"], out.verdict
    assert m["balance_flags"] and m["reflexes"]
    assert min(m["reflexes"][0], m["balance_flags"][0]) >= 3.2
    assert m["final_position_error"] <= 0.05


@pytest.mark.physics
def test_foot_wrenches_carry_the_weight_standing() -> None:
    """The ankle force-torque sensors (issue item 6's twisting torque): standing, the legs
    push the feet down with the weight of everything above them, and the robot does not turn.

    Judged over a 1 s window after 0.5 s of settling, not at one tick: the contact solver's
    vertical force swings by +/-5 % from tick to tick, and its mean over T equals the weight
    above the feet plus m·Δv_z/T, so 1 % bounds the COM's vertical velocity change over the
    window by 0.1 m/s. The twist of each foot alone is not asserted: both feet are clamped to
    the ground by friction and the legs are position-controlled, so the pair of opposite twists
    they hold is statically indeterminate; its size follows the joint targets' round-off
    (0.01 to 1.8 N m per foot measured when every target moves by 1e-15 rad). What physics
    fixes is that the robot does not turn: its yaw drifts by less than 0.5 deg over the window.
    """
    from sim.physics.world import World, standing_sample
    from sim.robot.model import NAO

    with World(PARAMS) as w:
        w.reset()
        assert not np.any(w.foot_wrenches())  # the first call switches the sensors on
        s = standing_sample((0.0, 0.0, 0.0), PARAMS)
        for _ in range(25):
            w.tick(s)
        yaw0 = w.measure_pose()[2]
        wrenches = []
        for _ in range(50):
            w.tick(s)
            wrenches.append(w.foot_wrenches())
        yaw_drift = w.measure_pose()[2] - yaw0
    wr = np.mean(wrenches, axis=0)
    above = (NAO.total_mass - 2.0 * NAO.link("LFoot").mass) * 9.81
    print(
        f"\nankle wrenches standing (1 s mean): {np.round(wr, 3)}; weight above the feet "
        f"{above:.2f} N; yaw drift {math.degrees(yaw_drift):.4f} deg"
    )
    assert np.all(wr[:, 2] < 0.0)  # both legs push their foot down
    assert wr[:, 2].sum() == pytest.approx(-above, rel=0.01)
    assert abs(math.degrees(yaw_drift)) < 0.5


@pytest.mark.physics
def test_a_steady_torso_asks_less_twist_of_the_support_sole() -> None:
    """Issue 12 item 6 (sim/gait/segments.py "Torso yaw"): the same 360° with 40° steps at
    T_st 0.18 s, stabiliser on, with the torso turning at a constant rate over each swing and
    with it held at the feet's mean yaw. The support sole's twisting torque (|τ|/μNr: 1 is what
    a uniformly pressed sole can hold) drops by at least a quarter at the 95th percentile, its
    peak is no higher, and the turn still ends within 10°. (The peak is one tick of 152; with
    the upper body folded into the torso link it is 0.61 against 0.70, before 0.63 against
    0.90, the steady torso's own numbers within 0.02 of before.)"""
    from sim.balance.bench import TwistProbe
    from sim.physics.client import WorldConfig
    from sim.physics.world import World

    twist = {}
    for steady in (True, False):
        c = balance_controller(PARAMS, True, TwistProbe)
        with World(PARAMS, config=WorldConfig(steady_torso_yaw=steady)) as w:
            r = walk([Rotate(2.0 * math.pi)], params=PARAMS, world=w, controller=c)
        assert not r.fell and r.yaw_error <= math.radians(10.0), (steady, r)
        twist[steady] = (np.percentile(c.ratios, 95), max(c.ratios))
    print(f"\ntwist p95 / peak: steady {twist[True]}, at the feet's mean {twist[False]}")
    assert twist[True][0] <= 0.75 * twist[False][0], twist
    assert twist[True][1] <= twist[False][1], twist


def _fast_halt(ramp: bool) -> tuple[float, float]:
    """A Stop 1.3 s into the shipped ``fast`` preset's 3 m walk, stabiliser on: the largest
    torso pitch [rad] from the Stop until standing, and the COM's distance [m] from the feet
    mid-point 0.5 s after (the robot must not fall)."""
    from app.presets import preset_command
    from sim.gait.engine import WalkEngine
    from sim.gait.requests import Stop
    from sim.physics.world import World

    ch = preset_command("fast")
    prm = ch.params
    with World(prm) as w:
        c = balance_controller(prm, True, gains=ch.balance)
        eng = WalkEngine(prm, halt_ramp=ramp)
        eng.request(Translate(3.0))
        pitch, stopped = 0.0, False
        while not (stopped and eng.is_standing):
            if not stopped and eng.t >= 1.3 - 1e-9:
                eng.request(Stop())
                stopped = True
            s = eng.step()
            m = w.tick(c.command(s, eng), c.foot_tilt())
            c.observe(s, m, w)
            assert not m.fell and eng.t < 10.0
            if stopped:
                pitch = max(pitch, abs(float(c.state.torso_tilt[1])))
        for _ in range(25):
            m = w.tick(s, c.foot_tilt())
            c.observe(s, m, w)
        mid = 0.5 * (m.feet[0][:2] + m.feet[1][:2])
        return pitch, float(np.hypot(*(m.com[:2] - mid)))


def test_a_halt_from_the_fast_cruise_stops_over_the_feet_in_physics() -> None:
    """sim/gait/translation.py "A halt from a cruise": halting half a step on, the robot stops
    upright over its feet (measured: torso pitch 4.5°, COM 0.1 cm from the feet mid-point); the
    paper's halt at the next step let the COM run past the feet and the torso pitched 16.6°
    (COM 12.2 cm off). Bounds: half that pitch, a quarter of the sole's half length."""
    pitch, off = _fast_halt(ramp=True)
    assert pitch < math.radians(8.0) and off < 0.02
    old_pitch, old_off = _fast_halt(ramp=False)
    assert old_pitch > math.radians(12.0) and old_off > 0.05
