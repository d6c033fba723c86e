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

from app.scenario import TimedEvent, list_scenarios, load_scenario
from app.session import Session
from planner import decompose, estimate_time, integrate
from sim.gait import GaitParams, Rotate, Translate, WalkEngine
from sim.gait.footsteps import EPS
from sim.gait.frames import wrap_angle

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
    assert est == pytest.approx(m.time_to_reach, rel=0.05, abs=P.sample_time)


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
    assert est == pytest.approx(samples[-1].t, rel=0.05, abs=P.sample_time)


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
