"""The Python API as a script uses it (helper audit, 2026-12-25): what the docstrings promise
holds for the inputs a user passes, and a refusal is a named error that names the argument."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import planner
from planner import Field, decompose, integrate, plan_path
from sim.balance.errors import BalanceError
from sim.balance.stabiliser import StabiliserGains
from sim.gait import GaitError, GaitParams, Rotate, Translate, WalkEngine
from sim.physics.errors import PhysicsError
from sim.physics.walk import walk
from sim.reals import show


def test_a_leg_longer_than_one_request_is_split_and_still_lands_on_the_goal():
    """A 40 x 40 m field (inside FIELD_LIMITS) gives a 68 m diagonal; Translate caps a request
    at 50 m, and decompose raised a GaitError from inside Translate."""
    f = Field("robocup3d", 40, 40, 2.1, 0.6, 0.8, 1.8, 3.9, 2.0, 5.0)
    p = plan_path(f, [], (-24, -24, 0), (24, 24, 0), seed=1, max_iterations=500)
    assert p.status == "exact" and p.length > 50.0
    reqs = decompose(p, GaitParams())
    assert all(abs(r.forward) <= 50.0 for r in reqs if isinstance(r, Translate))
    end = integrate(reqs, p.waypoints[0])
    assert math.dist(end[:2], (24.0, 24.0)) < 1e-9


def test_a_request_while_walking_is_checked_against_the_gait_that_walks_it():
    """After set_params while walking, a request joins the running walk (walked with the
    current gait) but was checked against the next one: a 26 T_C step time was taken."""
    low = GaitParams(com_height=0.1, gravity=30.0)  # 13 T_C = 0.75 s
    high = dataclasses.replace(low, com_height=1.0)  # 13 T_C = 2.37 s
    slow = Translate(1.0, step_time=1.5)
    e = WalkEngine(low)
    with pytest.raises(GaitError, match="pendulum time constants"):
        e.request(slow)  # standing: the gait that walks it is low
    e.request(Translate(2.0))
    for _ in range(40):
        e.step()
    e.set_params(high)  # from the next walk start
    with pytest.raises(GaitError, match="pendulum time constants"):
        e.request(slow)  # it would join the running low walk
    standing = WalkEngine(low)
    standing.set_params(high)
    standing.request(slow)  # from standing the next walk starts with high
    e2 = WalkEngine(high)
    e2.request(Translate(2.0))
    for _ in range(40):
        e2.step()
    e2.set_params(low)
    e2.request(slow)  # joins the running high walk: accepted (it was refused)


def test_walk_takes_a_generator_of_requests_and_refuses_what_is_none():
    """A generator was used up by the end pose and nothing was walked (N=0, no error)."""
    r = walk((q for q in [Translate(0.1)]), "kinematic")
    assert len(r.samples) > 10 and r.position_error < 0.01
    with pytest.raises(PhysicsError, match="walk needs walk requests, got 5"):
        walk(5, "kinematic")
    with pytest.raises(PhysicsError, match="params must be GaitParams"):
        walk([Translate(0.1)], "kinematic", {})


def test_a_huge_yaw_is_wrapped_so_turns_still_turn():
    """At yaw 1e300 a turn added nothing (1e300 + 1 == 1e300): the engine ended where it began
    and integrate(decompose(path)) missed the goal by 8.6 m."""
    p = plan_path(Field.robocup3d(), [], (-3, 0, 1e300), (3, 0, -1e300), seed=1)
    assert abs(p.waypoints[0, 2]) <= math.pi and abs(p.waypoints[-1, 2]) <= math.pi
    end = integrate(decompose(p, GaitParams()), p.waypoints[0])
    assert math.dist(end[:2], (3.0, 0.0)) < 1e-9
    e = WalkEngine(pose=(0.0, 0.0, 1e300))
    y0 = e.pose[2]
    e.request(Rotate(1.0))
    e.run_until_standing()
    assert e.pose[2] - y0 == pytest.approx(1.0, abs=1e-6)


def test_numbers_as_numpy_gives_them_and_huge_ones_are_named_errors():
    """np.int64(1) was "must be a number"; 10**400 escaped as OverflowError; a bool was a gain."""
    assert Translate(np.int64(1)).forward == 1.0 and type(Translate(np.float32(1)).forward) is float
    assert type(GaitParams(step_time=np.float32(0.24)).step_time) is float
    with pytest.raises(GaitError, match=r"Translate.forward must be finite, got ~1e\+400"):
        Translate(10**400)
    with pytest.raises(GaitError, match=r"GaitParams.alpha must lie in .* got ~1e\+400"):
        GaitParams(alpha=10**400)
    with pytest.raises(BalanceError, match="StabiliserGains.k_step must lie in"):
        StabiliserGains(k_step=True)
    with pytest.raises(GaitError, match="max_time must be finite and > 0, got True"):
        WalkEngine().run_until_standing(True)
    assert show(-(10**400)) == "-~1e+400" and show("x" * 60).endswith("...")


def test_an_off_field_message_stays_short_and_the_reference_route_is_exported():
    message = plan_path(Field.robocup3d(), [], (1e300, 0), (3, 0), seed=1).message
    assert message.startswith("start (1e+300, 0.000) is off the field") and len(message) < 150
    assert plan_path(Field.robocup3d(), [], (10**400, 0), (3, 0)).message == (
        "start is not a finite number"
    )
    assert planner.shortest_path_length(Field.robocup3d(), [], (0, 0), (3, 4)) == pytest.approx(5)
    assert {"shortest_path", "shortest_path_length"} <= set(planner.__all__)


def test_arguments_of_the_wrong_type_are_named_errors():
    """None or a dict for params, a bad start pose, an int for a request, a string for a
    detector: AttributeError, IndexError or TypeError from deep inside (the detector's only at
    its first tick)."""
    from planner import InvalidPlanRequest, estimate_time
    from sim.balance.controller import BalanceController
    from sim.balance.errors import BalanceError

    with pytest.raises(InvalidPlanRequest, match="decompose: params must be GaitParams"):
        decompose([[0.0, 0.0], [1.0, 1.0]], None)
    with pytest.raises(InvalidPlanRequest, match="estimate_time: params must be GaitParams"):
        estimate_time([Translate(1.0)], {})
    with pytest.raises(InvalidPlanRequest, match="estimate_time: expected walk requests"):
        estimate_time([1, 2], GaitParams())
    with pytest.raises(InvalidPlanRequest, match="integrate: start_pose must be a sequence"):
        integrate([Translate(1.0)], None)
    with pytest.raises(InvalidPlanRequest, match="integrate: start_pose must be finite"):
        integrate([], (0.0, 0.0, math.nan))
    assert integrate([Translate(1.0)], (0.0, 0.0)) == (1.0, 0.0, 0.0)
    for kw, says in (
        ({"params": None}, "params must be GaitParams"),
        ({"params": GaitParams(), "gains": "x"}, "gains must be StabiliserGains"),
        ({"params": GaitParams(), "detector": "x"}, "detector must be DetectorConfig"),
    ):
        with pytest.raises(BalanceError, match=says):
            BalanceController(**kw)
