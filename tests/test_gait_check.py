"""Validated gait changes (issue 15): a gait the legs cannot walk is refused before it applies,
the previous gait stays in force and walks; the session never needs Reset.

Kinematic mode, synchronous planning, one session for the whole sweep (never reset): each gait
slider at 5 points across its UI range (one at a time, the others at the scenario's gait), then
50 seeded random combinations of all sliders.
"""

from __future__ import annotations

import math
import random
from dataclasses import replace

import numpy as np
import pytest

from app import commands as C
from app.gaitcheck import gait_refusal
from app.scenario import load_scenario
from app.session import Session
from app.ui.handlers import GAIT_SLIDERS
from sim.gait import GaitParams

#: Simulated seconds of the short walk after each change; the walk must cover at least
#: WALK_MIN [m] (feet mid-point) or reach its target 0.3 m ahead.
WALK_SECONDS = 3.0
WALK_MIN = 0.01


def _params(base: GaitParams, values: dict[str, float]) -> GaitParams:
    changes = {GAIT_SLIDERS[k][0]: v * GAIT_SLIDERS[k][4] for k, v in values.items()}
    return replace(base, **changes)


def _short_walk(s: Session) -> None:
    """A 0.3 m walk ahead (and 0.1 m left, 17° turn) from where the robot stands."""
    x, y, yaw = (float(v) for v in s.pose)
    c, sn = math.cos(yaw), math.sin(yaw)
    n_events = len(s.all_events)
    walked = s.metrics.distance_walked
    s.submit(C.SetTarget(x + 0.3 * c - 0.1 * sn, y + 0.3 * sn + 0.1 * c, yaw + 0.3))
    s.playing = True
    for _ in range(round(WALK_SECONDS / s.params.sample_time)):
        s.tick()
        if s.finished:
            break
    s.playing = False
    bad = [e for e in s.all_events[n_events:] if e.kind in ("error", "no_path", "fell")]
    assert not bad, (s.params, bad)
    assert s.finished or s.metrics.distance_walked - walked >= WALK_MIN, s.params


def _change(s: Session, params: GaitParams) -> bool:
    """Submit the change; True if applied, False if refused (then the previous gait holds)."""
    while not s.engine.is_standing:  # finish the last walk: the change applies at once
        s.playing = True
        s.tick()
    before = s.params
    n_events = len(s.all_events)
    s.submit(C.SetGait(params))
    s.tick()
    if s.params == params:
        return True
    assert s.params == before
    errors = [e.message for e in s.all_events[n_events:] if e.kind == "error"]
    assert len(errors) == 1 and errors[0].startswith("gait change refused"), errors
    assert gait_refusal(params) in errors[0]
    return False


def _grid() -> list[dict[str, float]]:
    cases = []
    for label, (_name, lo, hi, _step, _scale) in GAIT_SLIDERS.items():
        cases += [{label: v} for v in np.linspace(lo, hi, 5)]
    rng = random.Random(15)
    for _ in range(50):
        cases.append({k: rng.uniform(lo, hi) for k, (_n, lo, hi, _s, _c) in GAIT_SLIDERS.items()})
    return cases


@pytest.fixture(scope="module")
def session():
    s = Session(load_scenario("paper_fig3_forward").with_mode("kinematic"), planning="sync")
    yield s
    s.stop()


def test_every_slider_sweep_walks_or_is_refused_and_never_needs_reset(session):
    s = session
    base = s.params
    outcomes = {"applied": 0, "refused": 0}
    for values in _grid():
        params = _params(base, values)
        applied = _change(s, params)
        outcomes["applied" if applied else "refused"] += 1
        _short_walk(s)  # the new gait, or the previous one after a refusal
        assert _change(s, base)  # back to the scenario's gait (it passes the dry run)
    # both branches are exercised: the sweep is not all-pass or all-refuse
    assert outcomes["applied"] >= 10 and outcomes["refused"] >= 5, outcomes


def test_the_reported_gait_is_refused_with_the_leg_reason():
    base = load_scenario("cross_field").gait
    reason = gait_refusal(replace(base, step_time=0.4, max_step_x=0.12))
    assert reason is not None and reason.startswith("UnreachablePose"), reason
    assert gait_refusal(base) is None


def test_a_lower_walk_height_lengthens_the_legs_reach():
    """ℓx 0.12 m at T_st 0.20 s is out of the legs' reach at the model's 0.26 m walk height and
    walkable at 0.24 m (more knee bend, longer horizontal reach of the 0.2029 m leg)."""
    long_steps = replace(load_scenario("cross_field").gait, step_time=0.20, max_step_x=0.12)
    reason = gait_refusal(long_steps)
    assert reason is not None and "hip-ankle distance" in reason, reason
    assert gait_refusal(replace(long_steps, walk_height=0.24)) is None


def test_a_lone_straight_walk_out_of_reach_is_refused_although_the_chain_passes():
    """The check walks Translate(10 l_x) alone before its chain (gaitcheck docstring): a long
    straight walk ends at the ankle-pitch limit where the chain's short walks do not (found by a
    seeded search of 300 random gaits)."""
    from app.gaitcheck import SINGLE_STEPS, _dry_run, dry_run_chain
    from app.scenario import load_preset
    from sim.gait import Translate, WalkEngine
    from sim.physics.world import World, standing_sample

    long_steps = replace(
        load_preset("fast"), step_time=0.241, max_step_x=0.118, phase1_time=0.11,
        com_height=0.269, walk_height=0.233, max_step_y=0.067,
    )  # fmt: skip

    def dry(p, chain):
        with World(p, mode="kinematic") as w:
            w.reset((0.0, 0.0, 0.0), standing_sample((0.0, 0.0, 0.0), p))
            return _dry_run(WalkEngine(p), w, chain, p.sample_time)

    assert dry(long_steps, dry_run_chain(long_steps)) is None
    reason = dry(long_steps, [Translate(SINGLE_STEPS * long_steps.max_step_x)])
    assert reason is not None and "AnklePitch" in reason and "alone" in reason, reason
    assert gait_refusal(long_steps) == reason
    assert gait_refusal(replace(long_steps, walk_height=0.245)) is None  # less knee bend


def test_a_gait_change_moves_the_standing_robot_to_its_walk_height_gradually():
    """A session applying a gait with another walk height lowers the standing robot to it at the
    world's rate (no torso drop in one tick), then walks at that height."""
    from sim.physics.world import WALK_HEIGHT_RATE

    s = Session(load_scenario("paper_fig3_forward").with_mode("kinematic"), planning="sync")
    assert s.world.walk_height == s.params.walk_height == 0.26
    assert _change(s, replace(s.params, walk_height=0.24))
    zs = [s.measurement.com[2]]
    for _ in range(25):
        s.tick()
        zs.append(s.measurement.com[2])
    assert max(-np.diff(zs)) <= WALK_HEIGHT_RATE * s.params.sample_time + 2e-5
    assert zs[-1] == pytest.approx(0.24, abs=1e-4)
    _short_walk(s)
    assert s.measurement.com[2] == pytest.approx(0.24, abs=1e-4)
    s.stop()
