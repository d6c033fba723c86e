"""Fuzz the public constructors: any value gives the owning package's named error or an object.

Values are drawn from the kinds a hostile user tries: NaN, ±inf, 0, ±1e-300, ±1e300, bools,
strings, None, huge ints. Every call must return (or raise its named error) quickly; a raw
TypeError, OverflowError or ZeroDivisionError is a defect. Deterministic (derandomized).
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from planner import Box, Disc, Field, plan_path
from planner.errors import PlannerError
from sim.gait import GaitError, GaitParams, Rotate, Translate, WalkEngine
from sim.gait.params import PARAM_RANGES

WILD = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1e-300, -1e-300, 1e300, -1e300]),
    st.floats(allow_nan=False, allow_infinity=False, width=64),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.sampled_from(["12", "", None, (), [1, 2]]),
)
#: ``deadline`` is a hang guard, not a speed goal: an accepted example walks the engine (up to
#: 120 s simulated) and took 1.8 s on a re-run and 2.6 s in a loaded fresh-clone CI, which a 2 s
#: deadline failed (2026-12-25).
FUZZ = settings(max_examples=150, deadline=10_000, derandomize=True)


@FUZZ
@given(st.sampled_from(sorted(PARAM_RANGES)), WILD)
def test_gait_params(name, value):
    try:
        p = GaitParams(**{name: value})
    except GaitError as e:
        assert name in str(e) and len(str(e)) < 200
    else:
        e = WalkEngine(p)
        e.request(Translate(0.1))
        e.run_until_standing(60.0)


@FUZZ
@given(st.sampled_from(["forward", "sideways", "step_time", "turn", "speed"]), WILD)
def test_translate(name, value):
    kw = {"forward": 0.1, name: value}
    try:
        req = Translate(**kw)
    except GaitError as e:  # the request validates itself and names the field
        assert f"Translate.{name}" in str(e)
        return
    e = WalkEngine()
    try:
        e.request(req)
    except GaitError as err:  # a walk the engine cannot make says why
        assert str(err), name
        return
    e.run_until_standing(120.0)


@FUZZ
@given(st.sampled_from(["angle", "center_x", "step_time"]), WILD)
def test_rotate(name, value):
    kw = {"angle": 0.5, name: value}
    try:
        req = Rotate(**kw)
    except GaitError as e:
        assert f"Rotate.{name}" in str(e)
        return
    try:
        WalkEngine().request(req)
    except GaitError as err:
        assert str(err), name


@FUZZ
@given(st.sampled_from(["disc", "box"]), st.integers(0, 3), WILD)
def test_obstacles(kind, i, value):
    args = [1.0, 1.0, 0.3] if kind == "disc" else [1.0, 1.0, 0.3, 0.4, 0.0]
    args[min(i, len(args) - 1)] = value
    try:
        ob = Disc(*args) if kind == "disc" else Box(*args)
    except PlannerError:
        return
    plan_path(Field.robocup3d(), [ob], (-5.0, 0.0), (5.0, 1.0), seed=1, max_iterations=2000)


@FUZZ
@given(st.sampled_from(["time_limit", "robot_radius", "clearance", "seed", "start", "goal"]), WILD)
def test_plan_path_arguments(name, value):
    kw = {"seed": 1, "max_iterations": 2000}
    start, goal = (-5.0, 0.0), (5.0, 1.0)
    if name == "start":
        start = value
    elif name == "goal":
        goal = value
    else:
        kw[name] = value
    try:
        plan_path(Field.robocup3d(), [], start, goal, **kw)
    except PlannerError as e:  # the refusal names the argument
        assert name in str(e), str(e)
