"""decompose / integrate / estimate_time: round trip, limits, and the time-aware choice."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import EmptyPath, PlannerError, decompose, estimate_time, integrate, plan_path
from planner.bench import robot_field
from planner.decompose import (
    CORNER_BULGE,
    merge_collinear,
    rotate_time,
    translate_time,
    wrap_angle,
)
from sim.gait import GaitParams, Rotate, Translate, nb_steps
from sim.gait.footsteps import EPS
from sim.gait.frames import compose, se2_exp, se2_log
from sim.gait.requests import MAX_ANGLE, MAX_CENTER_X, MAX_DISTANCE
from sim.gait.stepping import corner_cut

P = GaitParams()


def replay(requests: list, start: tuple[float, float, float]) -> np.ndarray:
    poses = [start]
    for r in requests:
        poses.append(integrate([r], poses[-1]))
    return np.array(poses)


def assert_within_limits(requests: list, params: GaitParams) -> None:
    for r in requests:
        if isinstance(r, Translate):
            assert abs(r.forward) <= MAX_DISTANCE and abs(r.sideways) <= MAX_DISTANCE
            n = nb_steps(r.forward, r.sideways, params.max_step_x, params.max_step_y)
            assert abs(r.forward) / n <= params.max_step_x + EPS
            assert abs(2.0 * r.sideways / n) <= 2.0 * params.max_step_y + 2 * EPS
            assert 0.5 * abs(2.0 * r.sideways / n) <= params.max_step_y + EPS
        else:
            assert isinstance(r, Rotate)
            assert abs(r.angle) <= math.pi + 1e-12 and abs(r.angle) <= MAX_ANGLE
            assert r.center_x == 0.0 and abs(r.center_x) <= MAX_CENTER_X


def assert_reproduces(path_wp: np.ndarray, requests: list, start_yaw: float) -> None:
    start = (float(path_wp[0, 0]), float(path_wp[0, 1]), start_yaw)
    end = integrate(requests, start)
    assert math.dist(end[:2], path_wp[-1, :2]) <= 1e-3
    assert abs(math.degrees(wrap_angle(end[2] - path_wp[-1, 2]))) <= 0.1
    # every path waypoint lies within the 5 mm merge tolerance of the walked path, and a rounded
    # corner's arc within CORNER_BULGE of it; the walked path never leaves the planned one by more
    walked = walked_path(requests, start)
    arcs = any(isinstance(r, Translate) and r.turn != 0.0 for r in requests)
    tol = 0.005 + (CORNER_BULGE if arcs else 0.0) + 1e-9
    assert max(distance_to_polyline(p, walked) for p in path_wp[:, :2]) <= tol
    assert max(distance_to_polyline(p, path_wp[:, :2]) for p in walked) <= tol


def walked_path(requests: list, start: tuple[float, float, float]) -> np.ndarray:
    """The robot's (x, y) along ``requests``: request ends, and every arc sampled each 1 cm
    (constant twist, sim/gait/stepping.py section 3)."""
    pts = [start[:2]]
    pose = start
    for r in requests:
        if isinstance(r, Translate) and r.turn != 0.0:
            twist = se2_log(r.forward, r.sideways, r.turn)
            n = max(2, math.ceil(math.hypot(r.forward, r.sideways) / 0.01))
            pts += [compose(pose, *se2_exp(twist, k / n))[:2] for k in range(1, n)]
        pose = integrate([r], pose)
        pts.append(pose[:2])
    return np.array(pts, dtype=float)


def distance_to_polyline(p: np.ndarray, line: np.ndarray) -> float:
    if len(line) == 1:
        return float(np.hypot(*(p - line[0])))
    a, b = line[:-1], line[1:]
    d = b - a
    l2 = np.maximum((d * d).sum(axis=1), 1e-300)
    t = np.clip(((p - a) * d).sum(axis=1) / l2, 0.0, 1.0)
    return float(np.hypot(*(a + t[:, None] * d - p).T).min())


def test_round_trip_on_planned_paths() -> None:
    for seed in range(5):
        fld, obs, s, g = robot_field(seed)
        path = plan_path(fld, obs, s, (g[0], g[1], 1.2), seed=seed + 1, max_iterations=20_000)
        assert path.ok, path
        reqs = decompose(path, P, start_yaw=-0.4)
        assert_reproduces(path.waypoints, reqs, -0.4)
        assert_within_limits(reqs, P)
        assert estimate_time(reqs, P) > 0.0


@settings(max_examples=60, deadline=None)
@given(
    pts=st.lists(
        st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=2, max_size=8, unique=True
    ),
    yaws=st.tuples(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi)),
)
def test_round_trip_property(pts: list, yaws: tuple[float, float]) -> None:
    xy = np.array(pts)
    wp = np.column_stack([xy, np.zeros(len(xy))])
    wp[-1, 2] = yaws[1]
    reqs = decompose(wp, P, start_yaw=yaws[0])
    assert_within_limits(reqs, P)
    start = (float(wp[0, 0]), float(wp[0, 1]), yaws[0])
    end = integrate(reqs, start)
    assert math.dist(end[:2], wp[-1, :2]) <= 1e-3
    assert abs(math.degrees(wrap_angle(end[2] - yaws[1]))) <= 0.1


def test_short_sidestep_beats_turning() -> None:
    wp = np.array([[0.0, 0.0, 0.0], [0.0, 0.3, 0.0]])
    reqs = decompose(wp, P)
    assert reqs == [Translate(0.0, 0.3)] or (
        len(reqs) == 1 and isinstance(reqs[0], Translate) and abs(reqs[0].forward) < 1e-12
    )
    turn_walk_turn = [Rotate(math.pi / 2), Translate(0.3, 0.0), Rotate(-math.pi / 2)]
    assert estimate_time(reqs, P) < estimate_time(turn_walk_turn, P)


def test_long_lateral_segment_is_turned_into() -> None:
    wp = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, math.pi / 2]])
    reqs = decompose(wp, P)
    assert isinstance(reqs[0], Rotate) and reqs[0].angle == pytest.approx(math.pi / 2)
    assert isinstance(reqs[1], Translate) and reqs[1].forward == pytest.approx(3.0)
    assert len(reqs) == 2
    assert estimate_time(reqs, P) < estimate_time([Translate(0.0, 3.0), Rotate(math.pi / 2)], P)


def test_collinear_points_merge_into_one_request() -> None:
    xy = np.array([[0.0, 0.0], [1.0, 0.002], [2.0, -0.001], [3.0, 0.0]])
    assert len(merge_collinear(xy, 0.005)) == 2
    wp = np.column_stack([xy, np.zeros(4)])
    assert decompose(wp, P) == [Translate(3.0, 0.0)]
    assert len(decompose(wp, P, merge_tol=0.0)) > 1


def test_cost_model_numbers() -> None:
    # 1 m forward: N = 15, start 0.24 + 0.12, 16 primitives of 0.24, halt 0.12 + 0.24
    assert translate_time(1.0, 0.0, P) == pytest.approx(0.24 + 0.12 + 16 * 0.24 + 0.12 + 0.24)
    # 90 deg costs much more than 40 deg: the engine turns with more, smaller steps
    assert rotate_time(math.pi / 2, P) > rotate_time(math.radians(40), P) + 0.36
    assert estimate_time([], P) == 0.0


def test_bad_input() -> None:
    with pytest.raises(EmptyPath):
        decompose(np.zeros((0, 3)), P)
    with pytest.raises(PlannerError, match="NaN"):
        decompose(np.array([[0.0, 0.0, 0.0], [math.nan, 1.0, 0.0]]), P)
    with pytest.raises(PlannerError, match="shape"):
        decompose(np.zeros((3, 4)), P)
    with pytest.raises(PlannerError, match="start_yaw"):
        decompose(np.zeros((2, 3)), P, start_yaw=math.inf)
    with pytest.raises(PlannerError, match="expected Translate or Rotate"):
        integrate([object()], (0.0, 0.0, 0.0))


def test_integrate_rotation_about_offset_centre() -> None:
    end = integrate([Rotate(math.pi / 2, center_x=0.5)], (1.0, 2.0, 0.0))
    assert end == pytest.approx((1.5, 1.5, math.pi / 2), abs=1e-12)


@pytest.mark.parametrize(
    "req",
    [
        Translate(1.0, 0.0),
        Translate(0.0, 0.3),
        Translate(0.3, 0.1),
        Translate(-0.2, -0.05),
        Rotate(math.pi / 2),
        Rotate(-0.5),
    ],
)
def test_estimate_matches_the_engine(req: Translate | Rotate) -> None:
    from sim.gait import WalkEngine

    engine = WalkEngine(P)
    engine.request(req)
    samples = engine.run_until_standing()
    actual = samples[-1].t
    est = estimate_time([req], P)
    assert abs(est - actual) <= max(0.05 * actual, P.step_time), (req, est, actual)


@pytest.mark.parametrize(
    ("deg", "d"), [(10.0, 0.140), (20.0, 0.141), (30.0, 0.215), (40.0, 0.219), (45.0, 0.295)]
)
def test_corner_cut_at_and_just_above_multiples_of_the_arc_turn_step(deg: float, d: float) -> None:
    # planner.decompose module docstring: d = 0.140 / 0.141 / 0.215 / 0.295 m at 10 / 20 / 30 /
    # 45 deg with the default gait (40 deg: 2 x 20 deg, 2*2 + 2 steps of 0.07 m); a heading
    # change one ulp above a multiple of the 20 deg arc step (20 deg from a heading difference is
    # 0.34906585039886595 rad, Δ_arc 0.3490658503988659) needs no extra opening step: it was
    # 0.212 m at 20 deg.
    assert math.degrees(P.arc_turn_max) == 20.0
    a = math.radians(deg)
    for turn in (a, math.nextafter(a, 1.0), math.nextafter(a, 0.0), -math.nextafter(a, 1.0)):
        assert corner_cut(turn, P) == pytest.approx(d, abs=5e-4), (deg, turn)
