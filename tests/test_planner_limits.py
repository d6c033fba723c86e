"""Hostile planner inputs (issue 11): each raises a named ``ValueError`` subclass naming the value
and its allowed range, before any planning (the cases that used to hang now return at once)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from planner import (
    Box,
    Disc,
    Field,
    InvalidField,
    InvalidObstacle,
    InvalidPlanRequest,
    PlannerError,
    plan_path,
)
from planner.limits import FIELD_LIMITS, MAX_OBSTACLES, OBSTACLE_LIMITS, PLAN_LIMITS
from planner.reference import shortest_path

F = Field.robocup3d()
START, GOAL = (-5.0, 0.0), (5.0, 1.0)


def plan(**kw: object):  # noqa: ANN201 - a Path
    """``plan_path`` on F from START to GOAL, any argument overridden by ``kw``."""
    args = {"field": F, "obstacles": [], "start": START, "goal": GOAL, "max_iterations": 200}
    args.update(kw)
    return plan_path(**args)


# (what, call, error type, words the message must contain: the field and its range)
CASES = [
    (
        "1 km disc",
        lambda: plan(obstacles=[Disc(0.0, 0.0, 1e3)]),
        InvalidObstacle,
        ("Disc.radius", "1000", "(0, 3] m"),
    ),
    (
        "10 km box",
        lambda: plan(obstacles=[Box(0.0, 0.0, 1e4, 1e4)]),
        InvalidObstacle,
        ("Box.size_x", "10000", "(0, 40] m"),
    ),
    (
        "10 km robot",
        lambda: plan(robot_radius=1e4),
        InvalidPlanRequest,
        ("robot_radius", "10000", "(0, 1] m"),
    ),
    (
        "10 km clearance",
        lambda: plan(clearance=1e4),
        InvalidPlanRequest,
        ("clearance", "10000", "[0, 1] m"),
    ),
    (
        "11-day budget",
        lambda: plan(time_limit=1e6),
        InvalidPlanRequest,
        ("time_limit", "1e+06", "(0, 60] s"),
    ),
    (
        "1e300 m field",
        lambda: dataclasses.replace(F, length=1e300),
        InvalidField,
        ("Field.length", "1e+300", "[3, 40] m"),
    ),
    ("no field", lambda: plan(field=None), InvalidPlanRequest, ("field", "NoneType")),
    (
        "no obstacle list",
        lambda: plan(obstacles=None),
        InvalidPlanRequest,
        ("obstacles", "NoneType"),
    ),
    (
        "64-bit seed",
        lambda: plan(seed=2**64),
        InvalidPlanRequest,
        ("seed", str(2**64), "1..4294967295"),
    ),
    (
        "overflowing disc",
        lambda: Disc(1e308, 0.0, 1e308),
        InvalidObstacle,
        ("Disc.x", "1e+308", "[-100, 100] m"),
    ),
    (
        "bool field length",
        lambda: dataclasses.replace(F, length=True),
        InvalidField,
        ("Field.length", "True", "[3, 40] m"),
    ),
    (
        "bool budget",
        lambda: plan(time_limit=True),
        InvalidPlanRequest,
        ("time_limit", "True", "(0, 60] s"),
    ),
    (
        "bool obstacle radius",
        lambda: Disc(0.0, 0.0, True),
        InvalidObstacle,
        ("Disc.radius", "True", "(0, 3] m"),
    ),
    (
        "bool robot radius",
        lambda: plan(robot_radius=True),
        InvalidPlanRequest,
        ("robot_radius", "True", "(0, 1] m"),
    ),
    (
        "bool obstacle coordinate",
        lambda: Box(True, 0.0, 1.0, 1.0),
        InvalidObstacle,
        ("Box.x", "True", "[-100, 100] m"),
    ),
    (
        "bool start coordinate",
        lambda: plan(start=(True, 0.0)),
        InvalidPlanRequest,
        ("start", "True"),
    ),
    ("string start", lambda: plan(start="12"), InvalidPlanRequest, ("start", "'12'")),
    (
        "too many obstacles",
        lambda: plan(obstacles=[Disc(0.0, 9.0, 0.1)] * (MAX_OBSTACLES + 1)),
        InvalidPlanRequest,
        ("obstacles", str(MAX_OBSTACLES)),
    ),
    (
        "zero seed",
        lambda: plan(seed=0),
        InvalidPlanRequest,
        ("seed", "0", "1..4294967295"),
    ),
    (
        "1e9 iterations",
        lambda: plan(max_iterations=10**9),
        InvalidPlanRequest,
        ("max_iterations", "1000000000", "1..10000000"),
    ),
]


@pytest.mark.parametrize(("what", "call", "error", "words"), CASES, ids=[c[0] for c in CASES])
def test_bad_input_raises_named_error_with_range(what, call, error, words) -> None:  # noqa: ANN001
    with pytest.raises(error) as info:
        call()
    assert isinstance(info.value, PlannerError) and isinstance(info.value, ValueError)
    msg = str(info.value)
    for w in words:
        assert w in msg, (what, msg)
    assert len(msg) < 160, msg


def test_forged_obstacle_is_caught_at_planning() -> None:
    # a frozen dataclass can still be changed with object.__setattr__: plan_path re-checks
    d = Disc(0.0, 0.0, 0.3)
    object.__setattr__(d, "radius", 1e6)
    with pytest.raises(InvalidObstacle, match=r"Disc.radius = 1e\+06 .* \(0, 3\] m"):
        plan(obstacles=[d])
    fld = Field.spl()
    object.__setattr__(fld, "border", math.nan)
    with pytest.raises(InvalidField, match=r"Field.border = nan .* \[0, 5\] m"):
        plan(field=fld)


def test_reference_checks_the_same_inputs() -> None:
    with pytest.raises(InvalidPlanRequest, match=r"robot_radius = 10000 .* \(0, 1\] m"):
        shortest_path(F, [], START, GOAL, robot_radius=1e4)
    with pytest.raises(InvalidPlanRequest, match="start"):
        shortest_path(F, [], "12", GOAL)


def test_a_rejected_call_changes_nothing() -> None:
    # same seed and iteration bound before and after a rejected call give the same path
    obs = [Disc(0.0, 0.3, 0.3), Box(2.0, 0.0, 0.2, 2.0)]
    before = plan(obstacles=obs, seed=7)
    with pytest.raises(InvalidPlanRequest):
        plan(obstacles=obs, seed=2**64)
    after = plan(obstacles=obs, seed=7)
    assert before.ok
    np.testing.assert_array_equal(before.waypoints, after.waypoints)
    assert obs == [Disc(0.0, 0.3, 0.3), Box(2.0, 0.0, 0.2, 2.0)]


def test_values_at_the_limits_are_accepted() -> None:
    lim = OBSTACLE_LIMITS
    Disc(lim["x"].lo, lim["y"].hi, lim["radius"].hi)
    Box(0.0, 0.0, lim["size_x"].hi, lim["size_y"].hi, lim["yaw"].lo)
    dataclasses.replace(F, length=FIELD_LIMITS["length"].hi, width=FIELD_LIMITS["width"].lo)
    # numpy scalars are numbers; a wall covering the field plans (no path) instead of hanging
    wall = Box(np.float64(0.0), 0.0, lim["size_x"].hi, lim["size_y"].hi)
    p = plan(
        obstacles=[wall],
        seed=PLAN_LIMITS["seed"].hi,
        robot_radius=PLAN_LIMITS["robot_radius"].hi,
        clearance=PLAN_LIMITS["clearance"].hi,
        start=np.array([-5.0, 0.0]),
    )
    assert p.status == "invalid_start"
    assert "inside an obstacle" in p.message


def test_non_finite_pose_is_still_a_status() -> None:
    # NaN/inf poses keep their invalid_start/invalid_goal status (callers rely on it)
    assert plan(start=(math.nan, 0.0)).status == "invalid_start"
    assert plan(goal=(1e308, 0.0)).status == "invalid_goal"


def test_derived_seeds_stay_in_the_planners_seed_range() -> None:
    """One derivation for a replan's, a retry's and a match decision's seed (planner.limits)."""
    from planner.limits import PLAN_LIMITS, SEED_STRIDE, derive_seed

    bound = PLAN_LIMITS["seed"]
    assert derive_seed(7, 0) == 8 and derive_seed(7, 3 * SEED_STRIDE) == 8 + 3 * SEED_STRIDE
    for base in (1, 2**32 - 2, 2**32 - 1):
        for k in (0, 1, SEED_STRIDE, 10**12):
            seed = derive_seed(base, k)
            assert isinstance(seed, int) and bound.contains(seed), (base, k, seed)
    assert derive_seed(2**32 - 1, 0) != derive_seed(2**32 - 1, 1)
