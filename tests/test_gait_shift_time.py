"""Start and end shifts of translations and turns have their own T1 (GaitParams.shift_time).

The paper has one phase-1 time; a turn shifts its COM onto the wide turn stance (±w up to
0.09 m against ±a = 0.05 m), so turns keep their own ``turn_phase1_time`` as they keep their own
``turn_step_time`` (sim/gait/params.py). Checked here on the engine's own segments: a lone
translation and a lone turn (the paper's patterns), and chains through the stepping pattern that
start with one nature and end with the other; and that the planner's cost model counts the same.
"""

from __future__ import annotations

import math

import pytest

from planner.decompose import rotate_time, translate_time
from sim.gait import GaitParams, WalkEngine
from sim.gait.errors import GaitError
from sim.gait.requests import Rotate, Translate
from tests.gait_helpers import run_collect

P = GaitParams(phase1_time=0.10, turn_phase1_time=0.20)


def _shifts(requests, params=P):
    e = WalkEngine(params)
    e.request(requests[0])
    for r in requests[1:]:
        e.follow(r)
    samples, segs = run_collect(e)
    shifts = [s for s in segs if s.kind != "lip" and "shift" in s.phase]
    return shifts, samples


@pytest.mark.parametrize(
    ("requests", "start", "end"),
    [
        ((Translate(0.5),), 0.10, 0.10),
        ((Rotate(math.radians(90.0)),), 0.20, 0.20),
        ((Rotate(math.radians(90.0)), Translate(0.5)), 0.20, 0.10),
        ((Translate(0.5), Rotate(math.radians(-90.0))), 0.10, 0.20),
    ],
)
def test_start_and_end_shift_durations_follow_the_nature(requests, start, end):
    shifts, samples = _shifts(requests)
    assert len(shifts) == 2, [s.phase for s in shifts]
    assert shifts[0].T == pytest.approx(start, abs=1e-12)
    assert shifts[-1].T == pytest.approx(end, abs=1e-12)
    assert samples[-1].phase == "stand" or samples[-1].support == "double"


def test_default_turn_t1_is_the_papers_phase1_time():
    assert GaitParams().turn_phase1_time == GaitParams().phase1_time == 0.24


def _engine(p, req):
    e = WalkEngine(p)
    e.request(req)
    return e


def test_cost_model_counts_each_nature_its_t1():
    """planner.decompose's estimates equal the engine's duration with either T1 changed."""
    for p in (P, GaitParams(phase1_time=0.24, turn_phase1_time=0.12)):
        for req, est in (
            (Rotate(math.radians(100.0)), rotate_time(math.radians(100.0), p)),
            (Translate(0.6), translate_time(0.6, 0.0, p)),
        ):
            samples, _ = run_collect(_engine(p, req))
            walked = samples[-1].t - samples[0].t + p.sample_time
            assert walked == pytest.approx(est, abs=p.sample_time + 1e-9), (p, req)


@pytest.mark.parametrize("bad", [0.0, 0.05, 2.5, math.nan, math.inf, 1e300, -1e-300])
def test_turn_t1_out_of_range_is_refused_by_name(bad):
    with pytest.raises(GaitError, match="turn_phase1_time"):
        GaitParams(turn_phase1_time=bad)
