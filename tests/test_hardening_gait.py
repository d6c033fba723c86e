"""Extreme-but-finite gait inputs are refused by name, with their range, and change nothing."""

from __future__ import annotations

import math

import pytest

from sim.gait import GaitError, GaitParams, Translate, WalkEngine
from sim.gait.params import PARAM_RANGES

CASES = [
    {"step_time": 1e6},
    {"com_height": 1e-9},
    {"gravity": 1e6},
    {"turn_step_time": 1e6},
    {"com_height": 1e300},
    {"max_step_x": 1e-9},
    {"max_step_y": 1e-300},
    {"alpha": 1e300},
    {"sample_time": 1e-300},
]


@pytest.mark.parametrize("kw", CASES, ids=lambda kw: next(iter(kw)))
def test_extreme_gait_values_are_refused_with_their_range(kw):
    name = next(iter(kw))
    with pytest.raises(GaitError) as info:
        GaitParams(**kw)
    msg = str(info.value)
    lo, hi = PARAM_RANGES[name]
    assert name in msg and f"{lo:.4g}" in msg and f"{hi:.4g}" in msg
    assert len(msg) < 120


@pytest.mark.parametrize("value", [math.nan, -1.0, 1e6])
def test_forged_params_are_refused_by_the_engine(value):
    forged = GaitParams()
    object.__setattr__(forged, "step_time", value)
    e = WalkEngine(GaitParams())
    e.request(Translate(0.2))
    for _ in range(10):
        e.step()
    before = (e.t, e.pose, e.params)
    with pytest.raises(GaitError, match="step_time"):
        e.set_params(forged)
    with pytest.raises(GaitError, match="step_time"):
        WalkEngine(forged)
    assert (e.t, e.pose, e.params) == before
    e.run_until_standing()
    assert math.hypot(e.pose[0] - 0.2, e.pose[1]) < 1e-3


def test_every_field_has_a_range():
    from dataclasses import fields

    assert {f.name for f in fields(GaitParams)} == set(PARAM_RANGES)
    GaitParams(**{k: lo for k, (lo, hi) in PARAM_RANGES.items() if k != "sample_time"})


def test_a_long_walk_keeps_bounded_histories(monkeypatch):
    import sim.gait.engine as eng

    monkeypatch.setattr(eng, "MAX_EXECUTED", 10)
    monkeypatch.setattr(eng, "MAX_LOG", 8)
    e = WalkEngine(GaitParams())
    ids = [e.request(Translate(0.2))] + [e.follow(Translate(0.2)) for _ in range(20)]
    e.run_until_standing(120.0)
    log = e.request_log
    assert len(log) <= 8 and ids[-1] in log and log[ids[-1]].status == "finished"
    assert len([f for f in e.footsteps if f.executed]) == 10
    assert math.hypot(e.pose[0] - 4.2, e.pose[1]) < 1e-3


def test_a_segment_of_unknown_nature_is_refused_by_name():
    from sim.gait.frames import Frame
    from sim.gait.segments import Nature, shift_segment

    feet = ((0.0, 0.05, 0.0), (0.0, -0.05, 0.0))
    ok = dict(c0=(0.0, 0.0), c1=(0.0, 0.01), feet=feet, tc=0.17)
    assert shift_segment(Frame(0, 0, 0), "s", 0.0, 0.1, **ok, nature="rotate").nature is (
        Nature.ROTATE
    )
    with pytest.raises(GaitError, match="nature must be one of translate, rotate, step"):
        shift_segment(Frame(0, 0, 0), "s", 0.0, 0.1, **ok, nature="hop")
