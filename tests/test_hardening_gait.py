"""Extreme-but-finite gait inputs are refused by name, with their range, and change nothing."""

from __future__ import annotations

import math

import pytest

from sim.gait import GaitError, GaitParams, Rotate, Translate, WalkEngine
from sim.gait.params import MAX_STEP_TIME_CONSTANTS, PARAM_RANGES
from sim.gait.requestlog import RequestStatus
from tests.gait_helpers import com_off_feet_to_rest

P0 = GaitParams()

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
    assert shift_segment(Frame(0, 0, 0), "end-shift", 0.0, 0.1, **ok, nature="rotate").nature is (
        Nature.ROTATE
    )
    with pytest.raises(
        GaitError,
        match="segment end-shift: nature must be one of 'translate', 'rotate', 'step', got 'hop'",
    ):
        shift_segment(Frame(0, 0, 0), "end-shift", 0.0, 0.1, **ok, nature="hop")


def test_a_replan_between_stepping_boundaries_is_refused_by_name_and_changes_nothing():
    from sim.gait.errors import NotAtBoundary
    from sim.gait.frames import Frame
    from sim.gait.translation import TranslationPattern

    pat = TranslationPattern(P0, Frame(0.0, 0.0, 0.0), 2.0, 0.0, P0.step_time)
    assert not pat.can_replan()  # still in its start shift
    before = (pat.stage, pat.k, list(pat.P))
    with pytest.raises(NotAtBoundary, match="replan outside a stepping boundary"):
        pat.replan((1.0, 0.0))
    assert (pat.stage, pat.k, list(pat.P)) == before
    assert issubclass(NotAtBoundary, GaitError)


def test_sides_supports_and_phases_are_enums_and_a_wrong_one_is_refused_by_name():
    import numpy as np

    from sim.gait.frames import Frame
    from sim.gait.segments import Segment, lip_segment
    from sim.gait.types import Footstep, GaitSample, Phase
    from sim.sides import SIDES, Side, Support

    assert [(s.other, s.sign, s.index, s.letter) for s in SIDES] == [
        (Side.RIGHT, 1, 0, "L"),
        (Side.LEFT, -1, 1, "R"),
    ]
    assert [Support(s).side for s in ("left", "right", "double")] == [Side.LEFT, Side.RIGHT, None]
    # a member is its string: CSV columns, JSON and dict keys read as before the enum
    assert f"{Side.LEFT}" == "left" and {"left": 1}[Side.LEFT] == 1
    assert Frame(0, 0, 0, -1).side(Side.LEFT) is Side.RIGHT
    # plain strings are taken as members; anything else is refused by name, with the choices
    assert Footstep("right", 0.0, 0.0, 0.0, 0.0).side is Side.RIGHT
    with pytest.raises(GaitError, match="Footstep side must be one of 'left', 'right', got 'up'"):
        Footstep("up", 0.0, 0.0, 0.0, 0.0)
    z = np.zeros(2)
    args = (np.zeros(3), np.zeros(3), z, z, np.zeros(4), np.zeros(4), None)
    assert GaitSample(0.0, "step", "double", *args).support is Support.DOUBLE
    with pytest.raises(GaitError, match="support must be one of 'left', 'right', 'double'"):
        GaitSample(0.0, "step", "both", *args)
    with pytest.raises(GaitError, match="GaitSample phase must be one of 'start-shift', "):
        GaitSample(0.0, "walk", "double", *args)
    assert GaitSample(0.0, "turn-step", "left", *args).phase is Phase.TURN_STEP
    feet = ((0.0, 0.05, 0.0), (0.0, -0.05, 0.0))
    ok = dict(zmp_desired=(0, 0.05), c0=(0, 0), v0=(0, 0), zmp=(0, 0.05), feet0=feet, feet1=feet)
    seg = lip_segment(Frame(0, 0, 0, -1), "step", 0.0, 0.2, support=Side.LEFT, **ok, tc=0.17)
    assert seg.support is Support.RIGHT and seg.swing is None  # mirrored frame: sides swap
    with pytest.raises(GaitError, match="segment phase must be one of"):
        lip_segment(Frame(0, 0, 0), "hop", 0.0, 0.2, support=Side.LEFT, **ok, tc=0.17)
    with pytest.raises(GaitError, match="segment step: kind must be one of 'lip', 'shift', got"):
        Segment("step", "x", 0.0, 0.2, support="left", swing=None, height=0.0, tc=0.17,
                **{k: (0.0, 0.0) for k in ("zmp_desired", "c0", "v0", "zmp", "c1")},
                **{k: (0.0, 0.0, 0.0) for k in ("left0", "left1", "right0", "right1")})  # fmt: skip
    with pytest.raises(GaitError, match="segment step: swing must be one of 'left', 'right'"):
        lip_segment(Frame(0, 0, 0), "step", 0.0, 0.2, support=Side.LEFT, swing="mid", **ok, tc=0.17)


# a low pendulum under strong gravity: T_C = sqrt(0.1 / 30) = 0.0577 s, so 13 T_C = 0.751 s
LOW = {"com_height": 0.1, "gravity": 30.0}


@pytest.mark.parametrize("name", ["step_time", "turn_step_time"])
def test_a_step_of_too_many_pendulum_time_constants_is_refused(name):
    """Each field lies in its range, but the step lasts more than MAX_STEP_TIME_CONSTANTS T_C:
    refused naming the field, T_C and the bound (before: accepted, and some walks' COM went
    to 1e163 m, section "MAX_STEP_TIME_CONSTANTS" of sim/gait/params.py)."""
    tc = math.sqrt(LOW["com_height"] / LOW["gravity"])
    GaitParams(**LOW, **{name: MAX_STEP_TIME_CONSTANTS * tc})  # the bound itself is a gait
    with pytest.raises(GaitError, match=f"GaitParams.{name}.*time constants") as info:
        GaitParams(**LOW, **{name: 1.0})
    assert "T_C" in str(info.value) and f"{MAX_STEP_TIME_CONSTANTS:g}" in str(info.value)


@pytest.mark.parametrize(
    "req", [Translate(0.5, step_time=1.0), Rotate(1.0, step_time=1.0)], ids=["translate", "rotate"]
)
def test_a_request_step_time_of_too_many_time_constants_is_refused_and_changes_nothing(req):
    e = WalkEngine(GaitParams(**LOW))
    e.request(Translate(0.2))
    for _ in range(10):
        e.step()
    before = (e.t, e.pose, e.active_request_id, e.pending_request_id)
    for call in (e.request, e.follow):
        with pytest.raises(GaitError, match=f"{type(req).__name__}.step_time.*time constants"):
            call(req)
    assert (e.t, e.pose, e.active_request_id, e.pending_request_id) == before


@pytest.mark.parametrize(
    "req",
    [Translate(0.5, turn=-2.5), Translate(-2.74, 0.97, speed=0.65), Rotate(-3.0, 0.3)],
    ids=["arc", "diagonal", "turn-about-a-centre"],
)
@pytest.mark.parametrize("direct", [True, False])
def test_walks_at_the_step_time_bound_keep_the_com_over_the_feet(req, direct):
    """At 13 T_C per step (the bound) the COM stays within 15 cm of the feet's mid-point all
    along (these walks keep 8-12 cm at 10-14 T_C; from 14.5 T_C the arc's and the diagonal's COM
    left for 1e163 m). A walk the engine refuses must say why."""
    tc = math.sqrt(LOW["com_height"] / LOW["gravity"])
    T = MAX_STEP_TIME_CONSTANTS * tc
    e = WalkEngine(GaitParams(**LOW, step_time=T, turn_step_time=T), direct=direct)
    rid = e.request(req)
    worst = com_off_feet_to_rest(e)
    record = e.record(rid)
    assert worst < 0.15
    assert record.status in (RequestStatus.FINISHED, RequestStatus.FAILED), record
    if record.status is RequestStatus.FAILED:
        assert record.message
    else:
        assert math.dist(e.pose[:2], record.target_pose[:2]) < 0.01
