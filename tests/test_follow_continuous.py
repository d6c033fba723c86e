"""Following a planned path continuously (app/follower.py, planner/decompose.py).

Kinematic mode unless said otherwise: the engine's own poses, so the numbers are exact up to the
sample time; physics numbers are in tests/test_session.py (every shipped scenario).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_decompose_requests import distance_to_polyline

from app.follower import path_arc_length
from app.scenario import TimedEvent, list_scenarios, load_scenario
from app.session import Session
from planner import decompose, estimate_time, integrate
from planner.decompose import CORNER_BULGE
from sim.gait import GaitParams, Rotate, Translate, WalkEngine
from sim.gait.footsteps import EPS
from sim.gait.frames import wrap_angle
from sim.gait.stepping import corner_cut

P = GaitParams()


def run(sc, mode="kinematic") -> Session:
    s = Session(sc.with_mode(mode), planning="sync")
    s.run_headless()
    return s


def with_retargets(times: list[float], goals: list[tuple[float, float, float]], base="tour"):
    sc = load_scenario(base)
    g = sc.goals[0]
    events = tuple(
        TimedEvent(t, "retarget", x, y, yaw) for t, (x, y, yaw) in zip(times, goals, strict=True)
    )
    return replace(sc, goals=(g,), events=events)


@pytest.mark.parametrize(
    "name, times",
    [
        ("during a turn", [0.9]),  # the first request turns the robot towards the goal
        ("during the start", [0.1]),
        ("during the halt", [None]),  # filled in below: just before the walk ends
        ("5 re-targets 0.5 s apart", [2.0, 2.5, 3.0, 3.5, 4.0]),
    ],
)
def test_retarget_reaches_without_extra_replans(name, times):
    goals = [(-2.5, -1.5, math.radians(150.0)), (-3.0, -1.0, 1.0), (-2.0, -1.2, 2.0),
             (-3.5, -2.0, -2.5), (-2.8, -1.6, 2.6)]  # fmt: skip
    if times == [None]:
        first = run(with_retargets([], []))
        times = [first.metrics.time_to_reach - 0.3]
    sc = with_retargets(times, goals[-len(times) :])
    s = run(sc)
    m = s.metrics
    assert m.reached and not m.fell, s.all_events
    assert m.replans == len(times), [e.message for e in s.all_events]
    assert m.final_heading_error_deg <= 2.0
    assert m.stops == 0
    assert all(d <= P.step_time + 1e-6 for d in m.reentry_delays), m.reentry_delays


#: How far [ticks] ``estimate_time`` may be from the walk: its primitives' durations are not
#: rounded to the sample time, and a single request uses the standstill model's T(0). Measured
#: 2026-12-25: chains 0.0-2.6 ticks short (150 random paths, the shipped scenarios), single
#: translations and turns 0.1-3.1 ticks short (200 random ones).
EST_TICKS = 4

WALKED = [
    n
    for n in list_scenarios()
    if not load_scenario(n).events
    and load_scenario(n).success.expect == "reached"
    and load_scenario(n).soccer is None
]


@pytest.mark.parametrize("name", WALKED)
def test_estimate_time_agrees_with_the_engine(name):
    sc = load_scenario(name)
    s = Session(sc.with_mode("kinematic"), planning="sync")
    est = s._plan.estimated_time if s._plan else 0.0
    s.run_headless()
    m = s.metrics
    assert m.reached and m.replans == 0
    # within EST_TICKS of the walk; the 5 % allowed before was up to 4.3 s on cross_field
    assert est == pytest.approx(m.time_to_reach, rel=0.0, abs=EST_TICKS * P.sample_time)


def walk_chain(reqs, start):
    e = WalkEngine(P, pose=start)
    e.request(reqs[0])
    for r in reqs[1:]:
        e.follow(r)
    samples = e.run_until_standing(600.0)
    return e, samples


@settings(max_examples=30, deadline=None)
@given(
    pts=st.lists(
        st.tuples(st.floats(-4, 4), st.floats(-4, 4)), min_size=2, max_size=6, unique=True
    ),
    yaws=st.tuples(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi)),
)
def test_decomposition_is_a_walkable_chain(pts, yaws):
    xy = np.array(pts)
    wp = np.column_stack([xy, np.zeros(len(xy))])
    wp[-1, 2] = yaws[1]
    start = (float(wp[0, 0]), float(wp[0, 1]), yaws[0])
    reqs = decompose(wp, P, start_yaw=yaws[0])
    if not reqs:
        return
    end = integrate(reqs, start)
    assert math.dist(end[:2], wp[-1, :2]) <= 1e-3
    assert abs(math.degrees(wrap_angle(end[2] - yaws[1]))) <= 0.1
    for r in reqs:
        if isinstance(r, Translate):
            ln = math.hypot(r.forward, r.sideways)
            if ln > 1.0:
                assert abs(r.sideways) <= 0.3 * ln, r
    e, samples = walk_chain(reqs, start)
    assert math.dist(e.pose[:2], end[:2]) <= 1e-3
    assert abs(wrap_angle(e.pose[2] - end[2])) <= math.radians(0.1)
    # every step within the engine's limits, measured in the frame of the foot it lands next to
    steps = [f for f in e.footsteps if f.executed]
    last = {"left": steps[0], "right": steps[1]}
    for f in steps[2:]:
        prev = last[f.side]
        other = last["right" if f.side == "left" else "left"]
        heading = prev.yaw + 0.5 * wrap_angle(f.yaw - prev.yaw)  # the swing's mean direction
        dx, dy = f.x - prev.x, f.y - prev.y
        along = math.cos(heading) * dx + math.sin(heading) * dy
        # ℓx per half step (eq 18); a foot that also turns by Δψ carries its ankle, at most a
        # wide stance's w from the robot's mid-line, a further w·|Δψ| along its arc
        slack = P.turn_half_spacing * abs(wrap_angle(f.yaw - prev.yaw)) + 1e-9
        assert abs(along) <= 2 * (P.max_step_x + EPS) + slack, f
        c, s = math.cos(other.yaw), math.sin(other.yaw)
        gap = -s * (f.x - other.x) + c * (f.y - other.y)
        assert abs(gap) <= P.turn_foot_spacing + P.max_step_y + 1e-3, f
        assert abs(wrap_angle(f.yaw - other.yaw)) <= P.max_step_turn + 1e-6, f
        last[f.side] = f
    est = estimate_time(reqs, P)
    assert est == pytest.approx(samples[-1].t, rel=0.0, abs=EST_TICKS * P.sample_time)


def test_chained_decomposition_faces_forward_on_long_legs():
    # a 4 m leg at 25 degrees off the start heading is turned into, not crabbed
    wp = np.array([[0.0, 0.0, 0.0], [4 * math.cos(0.44), 4 * math.sin(0.44), 0.44]])
    reqs = decompose(wp, P)
    assert isinstance(reqs[0], Rotate)
    assert all(abs(r.sideways) < 1e-9 for r in reqs if isinstance(r, Translate))
    chained, stop_and_go = estimate_time(reqs, P), estimate_time(reqs, P, chained=False)
    assert chained < stop_and_go - 0.5


def test_final_heading_is_taken_on_the_approach():
    wp = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, math.radians(20.0)]])
    reqs = decompose(wp, P)
    assert not any(isinstance(r, Rotate) for r in reqs), reqs
    assert isinstance(reqs[-1], Translate) and reqs[-1].turn == pytest.approx(math.radians(20))


@pytest.mark.parametrize("deg", [10.0, 20.0, 30.0])
def test_a_corner_between_forward_legs_is_walked_on_an_arc(deg):
    # two 3 m legs with a corner of deg between them: walked without a turn in place, to the
    # same end pose, sooner, and never further than CORNER_BULGE from the planned polyline
    th = math.radians(deg)
    wp = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3 + 3 * math.cos(th), 3 * math.sin(th), th]])
    rounded, in_place = decompose(wp, P), decompose(wp, P, round_corners=False)
    assert [type(r) for r in in_place] == [Translate, Rotate, Translate]
    assert not any(isinstance(r, Rotate) for r in rounded), rounded
    arc = next(r for r in rounded if r.turn != 0.0)
    assert arc.turn == pytest.approx(th, abs=1e-12)
    e_r, s_r = walk_chain(rounded, (0.0, 0.0, 0.0))
    e_p, s_p = walk_chain(in_place, (0.0, 0.0, 0.0))
    assert math.dist(e_r.pose[:2], wp[-1, :2]) <= 1e-3
    assert abs(wrap_angle(e_r.pose[2] - th)) <= math.radians(0.1)
    # measured: 22.16 s with the turn in place, 21.62 s on the arc (0.54 s, the turn's pair of
    # steps and its stop and restart, against the arc's longer steps)
    assert s_r[-1].t <= s_p[-1].t - 0.4, (s_r[-1].t, s_p[-1].t)
    com = np.array([smp.com[:2] for smp in s_r])
    worst = max(distance_to_polyline(c, wp[:, :2]) for c in com)
    # the COM sways up to 1.7 cm off the path with the turn in place (LIP), and the arc adds at
    # most CORNER_BULGE (measured 1.9 / 3.0 / 4.1 cm at 10 / 20 / 30 deg)
    assert worst <= CORNER_BULGE + 0.02, worst


def test_a_sharp_corner_is_still_turned_in_place():
    # 90 degrees: the shortest arc with full steps passes 22 cm inside the corner, beyond
    # CORNER_BULGE, so the turn stays in place
    wp = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 3.0, math.pi / 2]])
    reqs = decompose(wp, P)
    assert any(isinstance(r, Rotate) for r in reqs)
    assert all(r.turn == 0.0 for r in reqs[:-1] if isinstance(r, Translate))


def test_a_corner_with_a_short_leg_is_still_turned_in_place():
    # the arc needs corner_cut(20 deg) = 0.14 m of each leg; a 0.1 m leg cannot give it
    th = math.radians(20.0)
    wp = np.array(
        [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1 + 3 * math.cos(th), 3 * math.sin(th), th]]
    )
    assert corner_cut(th, P) > 0.1
    assert isinstance(decompose(wp, P)[1], Rotate)


def test_arc_length_along_the_path_is_looked_for_in_its_window():
    # a U: out 4 m, across 1 m, back; the point (2, 0.9) is nearest to the way back (s = 7),
    # but within [0, 3] it is nearest to (2, 0) (s = 2), and a window beyond the point's
    # own stretch is clamped to its start
    wp = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]])
    assert path_arc_length(wp, (2.0, 0.9)) == pytest.approx(7.0)
    assert path_arc_length(wp, (2.0, 0.9), hi=3.0) == pytest.approx(2.0)
    assert path_arc_length(wp, (2.0, -0.1), lo=3.0, hi=3.5) == pytest.approx(3.0)
    assert path_arc_length(wp, (4.2, 0.5), lo=1.0) == pytest.approx(4.5)


@settings(max_examples=200, deadline=None)
@given(
    m=st.tuples(st.floats(-15, 15), st.floats(-10, 10), st.floats(-math.pi, math.pi)),
    e=st.tuples(st.floats(-15, 15), st.floats(-10, 10), st.floats(-math.pi, math.pi)),
    d=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.2, 0.2)),
)
def test_goal_check_at_a_leg_end_uses_the_drift_not_the_plan_map_twice(m, e, d) -> None:
    """At a leg's end the follower judges the goal from D ∘ M⁻¹ ∘ expected: with no drift
    (D = M) that is the plan's expected field pose whatever M is, and a drift δ (D = δ ∘ M)
    moves it by exactly δ. Before, D ∘ expected put M in twice: a plan map 0.2 m off
    identity read as 0.2 m from every intermediate goal (the stall below)."""
    from app.follower import measured_end_pose
    from sim.gait.frames import compose

    here = measured_end_pose(m, m, e)
    assert np.allclose(here[:2], e[:2], atol=1e-9)
    assert abs(wrap_angle(here[2] - e[2])) < 1e-9
    moved = measured_end_pose(compose(d, *m), m, e)
    want = compose(d, *e)
    assert np.allclose(moved[:2], want[:2], atol=1e-9)
    assert abs(wrap_angle(moved[2] - want[2])) < 1e-9


FAR_GOALS = """name = "two goals far from the field origin"
time_limit = 80.0

[robot]
x = 8.0
y = 4.0

[[goals]]
x = 10.0
y = 4.0
yaw_deg = 0.0

[[goals]]
x = 10.0
y = 6.0
yaw_deg = 90.0
"""


def test_intermediate_goal_is_judged_where_the_robot_is_after_a_yaw_slip() -> None:
    """A 6° slip of the robot's frame about its feet at t = 1 s (what the stabiliser's foot
    corrections and yaw slip do in physics) makes the engine → field map differ from the
    identity. The intermediate goal 9 m from the field origin must still be judged where the
    robot is: 0 mm off. Before, the map entered twice, the slip rotated the expected pose about
    the field origin, and goal 1 read ~0.2 m / 6° off: the follower re-planned to it over and
    over (the optimiser's unseen 10 m tour stalled that way for 90 s with the fast preset)."""
    from app.scenario import parse_scenario

    sc = parse_scenario(FAR_GOALS, "far_goals.toml").with_mode("kinematic")
    s = Session(sc, planning="sync")
    slipped = False
    while not s.finished and s.t < sc.time_limit:
        s.playing = True
        s.tick()
        if not slipped and s.t > 1.0:
            w, here, d = s.world, s.world.measure_pose(), math.radians(6.0)
            c, sn = math.cos(d), math.sin(d)
            px, py, pyaw = w.plan_to_field
            rx, ry = px - here[0], py - here[1]
            w.plan_to_field = np.array(
                [here[0] + c * rx - sn * ry, here[1] + sn * rx + c * ry, pyaw + d]
            )
            slipped = True
    passed = [e.message for e in s.all_events if e.kind == "reached"]
    stalls = [e.message for e in s.all_events if "from the goal: replanning" in e.message]
    assert s.metrics.reached and not stalls, (passed, stalls[:3])
    assert passed[0] == "goal 1 passed: 0 mm, 0.0 deg", passed
