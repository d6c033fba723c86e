"""plan_path on seeded 22-robot fields: collision-free paths, statuses, reproducibility."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from planner import (
    PLANNERS,
    Disc,
    Field,
    InvalidObstacle,
    InvalidPlanRequest,
    PathStatus,
    UnknownPlanner,
    plan_path,
)
from planner.bench import narrow_gap_field, robot_field

ROBOT_R = 0.2
CLEAR = 0.05

#: Planner iterations per run: tests that need a path bound the planner by iterations, not time.
ITERATIONS = 20_000


def independent_min_clearance(field: Field, obstacles: list[Disc], wp: np.ndarray) -> float:
    """Least clearance [m] along the polyline, sampled every 1 cm: plain numpy, no planner code."""
    pts = [wp[:1, :2]]
    for a, b in zip(wp[:-1, :2], wp[1:, :2], strict=True):
        n = max(2, math.ceil(np.hypot(*(b - a)) / 0.01) + 1)
        pts.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    p = np.vstack(pts)
    discs = [(o.x, o.y, o.radius) for o in obstacles] + [
        (o.x, o.y, o.radius) for o in field.goal_posts()
    ]
    c = np.array(discs)
    d = np.hypot(p[:, None, 0] - c[None, :, 0], p[:, None, 1] - c[None, :, 1]) - c[None, :, 2]
    worst = d.min() - (ROBOT_R + CLEAR)
    hx = 0.5 * field.length + field.border - ROBOT_R
    hy = 0.5 * field.width + field.border - ROBOT_R
    inside = min((hx - np.abs(p[:, 0])).min(), (hy - np.abs(p[:, 1])).min())
    return float(min(worst, inside))


@pytest.mark.parametrize("planner", PLANNERS)
def test_paths_are_collision_free_on_seeded_fields(planner: str) -> None:
    for seed in range(6):
        fld, obs, start, goal = robot_field(seed)
        # seeded and iteration-bounded: that every planner finds a path is planner quality
        path = plan_path(
            fld, obs, start, goal, planner=planner, seed=seed + 1, max_iterations=300,
            time_limit=10.0,
        )  # fmt: skip
        assert path.status == PathStatus.EXACT, path
        wp = path.waypoints
        np.testing.assert_allclose(wp[0, :2], start[:2], atol=1e-9)
        np.testing.assert_allclose(wp[-1, :2], goal[:2], atol=1e-9)
        assert independent_min_clearance(fld, obs, wp) >= -1e-9, (seed, path)
        seg = np.hypot(*np.diff(wp[:, :2], axis=0).T)
        assert path.length == pytest.approx(seg.sum(), abs=1e-9)
        assert path.length >= math.dist(start[:2], goal[:2]) - 1e-9
        assert 0.0 <= path.time_to_first_solution <= path.total_time


def test_waypoint_yaws_follow_travel_direction() -> None:
    fld, obs, _, _ = robot_field(3)
    path = plan_path(
        fld, obs, (-12.0, 0.0, 0.7), (12.0, 0.0, -2.0), seed=5, max_iterations=ITERATIONS
    )
    assert path.status == PathStatus.EXACT, path
    wp = path.waypoints
    assert wp[0, 2] == pytest.approx(0.7)
    assert wp[-1, 2] == pytest.approx(-2.0)
    d = np.diff(wp[:, :2], axis=0)
    np.testing.assert_allclose(wp[1:-1, 2], np.arctan2(d[1:, 1], d[1:, 0]), atol=1e-12)


def test_narrow_gap_is_found_and_respected() -> None:
    fld, obs, start, goal = narrow_gap_field()
    path = plan_path(
        fld, obs, start, goal, planner="RRTConnect", seed=11, max_iterations=ITERATIONS
    )
    assert path.status == PathStatus.EXACT, path
    assert independent_min_clearance(fld, obs, path.waypoints) >= -1e-9
    # the only way through is the opening at y = 1 m
    wp = path.waypoints
    i = int(np.flatnonzero(np.diff(np.sign(wp[:, 0])) != 0)[0])
    a, b = wp[i, :2], wp[i + 1, :2]
    y_cross = a[1] + (b[1] - a[1]) * (0.0 - a[0]) / (b[0] - a[0])
    assert abs(y_cross - 1.0) <= 0.06 + 1e-9


@pytest.mark.parametrize(
    ("start", "goal", "status", "words"),
    [
        ((math.nan, 0.0, 0.0), (12.0, 0.0, 0.0), PathStatus.INVALID_START, "not a finite number"),
        ((-12.0, 0.0, 0.0), (12.0, math.inf), PathStatus.INVALID_GOAL, "not a finite number"),
        ((-12.0, 0.0, 0.0), (16.0, 0.0, 0.0), PathStatus.INVALID_GOAL, "off the field"),
        ((-12.0, 10.35, 0.0), (12.0, 0.0, 0.0), PathStatus.INVALID_START, "off the field"),
        ((-12.0, 0.0, 0.0), (5.1, 2.0, 0.0), PathStatus.INVALID_GOAL, "inside an obstacle"),
        ((5.0, 2.3, 0.0), (12.0, 0.0, 0.0), PathStatus.INVALID_START, "inside an obstacle"),
        ((-12.0, 0.0, 0.0), (15.0, 1.05, 0.0), PathStatus.INVALID_GOAL, "inside an obstacle"),
    ],
)
def test_invalid_start_and_goal_give_status(start, goal, status, words) -> None:  # noqa: ANN001
    obs = [Disc(5.0, 2.0, 0.25)]
    path = plan_path(Field.robocup3d(), obs, start, goal, time_limit=0.05)
    assert path.status == status
    assert words in path.message
    assert path.waypoints.shape == (0, 3)
    assert not path.ok and math.isinf(path.length)


def test_enclosed_goal_gives_no_path() -> None:
    ring = [
        Disc(5.0 + 1.0 * math.cos(a), 1.0 * math.sin(a), 0.2)
        for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)
    ]
    path = plan_path(Field.robocup3d(), ring, (-12, 0, 0), (5.0, 0.0, 0.0), time_limit=0.1)
    assert path.status in (PathStatus.NO_PATH, PathStatus.APPROXIMATE)
    if path.status == PathStatus.APPROXIMATE:
        assert math.dist(path.waypoints[-1, :2], (5.0, 0.0)) > 0.5


def test_bad_arguments_raise_value_error() -> None:
    fld = Field.robocup3d()
    with pytest.raises(UnknownPlanner, match="unknown planner 'A\\*'"):
        plan_path(fld, [], (0, 0), (1, 1), planner="A*")
    assert issubclass(UnknownPlanner, ValueError)
    for kw in (
        {"time_limit": 0.0},
        {"time_limit": math.nan},
        {"max_iterations": 0},
        {"robot_radius": -0.1},
        {"clearance": math.nan},
        {"seed": -3},
    ):
        with pytest.raises(InvalidPlanRequest, match=next(iter(kw))):
            plan_path(fld, [], (0, 0), (1, 1), **kw)
    with pytest.raises(InvalidPlanRequest, match="2 or 3 values"):
        plan_path(fld, [], (0, 0, 0, 0), (1, 1))
    with pytest.raises(
        InvalidObstacle, match=r"Disc.radius = 0 is outside its allowed range \(0, 3\] m"
    ):
        Disc(0.0, 0.0, 0.0)


def test_ball_is_an_obstacle_only_when_asked() -> None:
    ball = Disc(0.0, 0.0, 0.042, is_ball=True)
    fld = Field.robocup3d()
    kw = {"seed": 2, "max_iterations": ITERATIONS}
    avoided = plan_path(fld, [ball], (-3, 0, 0), (3, 0, 0), **kw)
    ignored = plan_path(fld, [ball], (-3, 0, 0), (3, 0, 0), avoid_ball=False, **kw)
    # around the ball grown by the robot's radius and clearance, r = 0.292 m: tangents from
    # both ends and the arc between them, 6.0284 m (the straight line is 6 m)
    r, d = 0.042 + 0.2 + 0.05, 3.0
    around = 2 * math.sqrt(d * d - r * r) + 2 * r * math.asin(r / d)
    assert avoided.status == PathStatus.EXACT, avoided
    assert around - 1e-6 <= avoided.length <= 1.05 * around  # the default planner's 5 %
    assert ignored.status == PathStatus.EXACT
    assert ignored.length == pytest.approx(6.0, abs=1e-9)


_SCRIPT = """
import sys
from planner import plan_path
from planner.bench import robot_field
fld, obs, s, g = robot_field(4)
for name in ("RRTConnect", "RRT*", "BIT*", "PRM*"):
    p = plan_path(fld, obs, s, g, planner=name, seed=1234, max_iterations=300, time_limit=10.0)
    sys.stdout.write(name + " " + p.waypoints.tobytes().hex() + "\\n")
"""


def test_same_seed_and_iteration_bound_reproduce_the_path() -> None:
    runs = [
        subprocess.run(
            [sys.executable, "-c", _SCRIPT], capture_output=True, text=True, check=True
        ).stdout
        for _ in range(2)
    ]
    assert runs[0] == runs[1]
    assert len(runs[0].splitlines()) == 4
    # within one process: reseeding resets OMPL's seed generator, so repeats match too
    fld, obs, s, g = robot_field(4)
    a = plan_path(fld, obs, s, g, planner="RRT*", seed=99, max_iterations=300, time_limit=10.0)
    b = plan_path(fld, obs, s, g, planner="RRT*", seed=99, max_iterations=300, time_limit=10.0)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    assert a.seed == b.seed == 99
    c = plan_path(fld, obs, s, g, planner="RRT*", seed=100, max_iterations=300, time_limit=10.0)
    assert c.waypoints.shape != a.waypoints.shape or not np.array_equal(c.waypoints, a.waypoints)
    # PRM* grows its roadmap in this thread and queries it frozen (planner.ompl_planner,
    # "Seeding"): the same in one process too, and under the same seed only
    a = plan_path(fld, obs, s, g, planner="PRM*", seed=99, max_iterations=100, time_limit=10.0)
    b = plan_path(fld, obs, s, g, planner="PRM*", seed=99, max_iterations=100, time_limit=10.0)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    c = plan_path(fld, obs, s, g, planner="PRM*", seed=100, max_iterations=100, time_limit=10.0)
    assert c.waypoints.shape != a.waypoints.shape or not np.array_equal(c.waypoints, a.waypoints)


_REPEAT_SCRIPT = """
from planner import plan_path
from planner.bench import robot_field
fld, obs, s, g = robot_field(2)
for k in range(3):
    for name in ("RRTConnect", "RRT*"):
        p = plan_path(fld, obs, s, g, planner=name, seed=k + 1, max_iterations=200)
        assert p.ok, p
    plan_path(fld, obs, s, g, planner="RRTConnect", time_limit=0.05)
print("done")
"""


def test_repeated_plans_do_not_spam_the_reseed_error() -> None:
    # OMPL writes its log to the C stderr (fd 2): only a subprocess sees what a user would see.
    out = subprocess.run(
        [sys.executable, "-c", _REPEAT_SCRIPT], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "done"
    assert "Random number generation already started" not in out.stderr, out.stderr
    assert "Error" not in out.stderr, out.stderr


_LEAK_SCRIPT = """
from planner import PLANNERS, plan_path
from planner.bench import robot_field
fld, obs, s, g = robot_field(1)
for name in PLANNERS:
    p = plan_path(fld, obs, s, g, planner=name, seed=1, max_iterations=100)
    assert p.ok and p.states > 0, p
print("done")
"""


def test_plans_leave_no_ompl_objects_alive_at_exit() -> None:
    # nanobind reports at exit every bound object still alive then; BIT*'s planner data kept its
    # samples, and through them the space information, validator and scene, until exit
    # (planner.ompl_planner.NO_PLANNER_DATA): 25-37 "leaked" lines on stderr, ~1 MB per plan.
    out = subprocess.run(
        [sys.executable, "-c", _LEAK_SCRIPT], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "done"
    assert "nanobind: leaked" not in out.stderr, out.stderr
