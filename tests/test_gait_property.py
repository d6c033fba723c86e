"""Property test: random Translate/Rotate/Stop sequences issued at random times (LIP_MATH §5).

"Where the integrated requests say" is defined request by request, without trusting the engine's
own target bookkeeping:

* Each request is relative to a reference pose. A ``Translate`` issued while a translation is
  walking is relative to the robot at the issue time t_i: x_G(t_i) along the walk axis and the
  mid-line of the feet landed at t_i across it (so the remaining distance at the next boundary is
  d − progress, LIP_MATH §5). Any other request is relative to the standing pose at the moment
  its own pattern starts (after the halt it forced, if any).
* The test recomputes that reference from the samples and the executed footsteps, checks the
  engine used the same one, and checks the final pose equals reference ⊕ request of the last
  request that ran to completion (a final ``Stop`` must halt within about a stride).
"""

from __future__ import annotations

import math

from hypothesis import example, given, settings
from hypothesis import strategies as st

from sim.gait import GaitError, GaitParams, Rotate, Stop, Translate, WalkEngine
from tests.gait_helpers import (
    ang_err,
    check_walk,
    com_off_feet,
)

P = GaitParams()

translate = st.builds(
    Translate,
    st.floats(-0.5, 0.5, allow_nan=False),
    st.floats(-0.25, 0.25, allow_nan=False),
)
rotate = st.builds(
    Rotate,
    st.floats(0.05, 2.0).flatmap(lambda a: st.sampled_from([a, -a])),
)
requests = st.lists(
    st.tuples(st.floats(0.0, 1.5), st.one_of(translate, translate, rotate, st.just(Stop()))),
    min_size=1,
    max_size=4,
)


def compose(ref, req):
    c, s = math.cos(ref[2]), math.sin(ref[2])
    if isinstance(req, Translate):
        return (ref[0] + c * req.forward - s * req.sideways,
                ref[1] + s * req.forward + c * req.sideways, ref[2])  # fmt: skip
    xc = req.center_x
    mx, my = xc - math.cos(req.angle) * xc, -math.sin(req.angle) * xc
    return (ref[0] + c * mx - s * my, ref[1] + s * mx + c * my, ref[2] + req.angle)


def along(p, yaw):
    return math.cos(yaw) * p[0] + math.sin(yaw) * p[1]


def across(p, yaw):
    return -math.sin(yaw) * p[0] + math.cos(yaw) * p[1]


@settings(max_examples=40, deadline=None)
@given(requests)
# the same walk issued again while it is pending keeps its record (RequestLog.open_twin)
@example([(0.0, Rotate(0.5)), (0.5, Translate(0.5, 0.0)), (0.75, Translate(0.5, 0.0))])
def test_random_requests_end_where_integrated(seq):
    e = WalkEngine(P, direct=False)  # the paper's re-entrance rules (LIP_MATH §5)
    samples, segs = [], []
    issued = []  # (id, sample just before issue)

    def step():
        samples.append(e.step())
        if e.segment is not None and (not segs or segs[-1] is not e.segment):
            segs.append(e.segment)

    for gap, req in seq:
        t_goal = e.t + gap
        while e.t < t_goal - 1e-9:
            step()
        rid = e.request(req)
        if any(rid == i for i, _ in issued):
            # the walk about to run, issued again from the same pose: the engine keeps it and
            # its record (reference pose and issue time of the first issue)
            assert e.request_log[rid].request == req
        else:
            issued.append((rid, samples[-1] if samples else None))
    while not e.is_standing:
        step()
        assert e.t < 300.0

    check_walk(e, samples, segs, closed_form=False)
    log = e.request_log
    assert all(r.status in ("finished", "superseded") for r in log.values()), log
    steps = e.footsteps

    for rid, before in issued:
        rec = log[rid]
        if rec.status != "finished" or isinstance(rec.request, Stop):
            continue
        walking_translation = (
            before is not None and before.phase != "stand" and not before.phase.startswith("turn")
        )
        if isinstance(rec.request, Translate) and walking_translation:
            ti = rec.t_issued
            yaw = rec.ref_pose[2]
            assert abs(along(rec.ref_pose, yaw) - along(before.com, yaw)) < 1e-9
            feet = []
            for side in ("left", "right"):
                landed = [f for f in steps if f.side == side and f.executed and f.t_land <= ti]
                feet.append(landed[-1])
            mid = 0.5 * sum(across((f.x, f.y), yaw) for f in feet)
            assert abs(across(rec.ref_pose, yaw) - mid) < 1e-9
        else:
            standing = [s for s in samples if s.t <= rec.t_motion + 1e-9]
            lf, rf = (standing[-1].left_foot, standing[-1].right_foot) if standing else (
                (0.0, P.half_spacing, 0.0, 0.0), (0.0, -P.half_spacing, 0.0, 0.0))  # fmt: skip
            ref = (0.5 * (lf[0] + rf[0]), 0.5 * (lf[1] + rf[1]), lf[3])
            assert math.dist(ref[:2], rec.ref_pose[:2]) < 1e-9
            assert ang_err(ref[2], rec.ref_pose[2]) < 1e-9

    last = max(log.values(), key=lambda r: (r.t_motion if r.t_motion is not None else -1, r.id))
    x, y, yaw = e.pose
    if isinstance(last.request, Stop):
        before = next(b for rid, b in issued if rid == last.id)
        if before is not None:
            assert math.dist((x, y), before.com[:2]) < 2 * P.max_step_x + 0.05
        return
    goal = compose(last.ref_pose, last.request)
    assert math.dist((x, y), goal[:2]) <= 1e-3 + 1e-9, (last, goal, e.pose)
    assert ang_err(yaw, goal[2]) < math.radians(0.1)


# ------------------------------------------------------------- the UI's gaits, any sequence


@st.composite
def slider_gaits(draw):
    """A gait the UI's sliders can make: each slider's field at its default or within its range."""
    from app.ui.handlers import GAIT_SLIDERS

    values = {}
    for name, lo, hi, _step, scale in GAIT_SLIDERS.values():
        if draw(st.booleans()):
            values[name] = draw(st.floats(lo, hi)) * scale
    return GaitParams(**values)


any_translate = st.builds(
    Translate,
    st.floats(-3.0, 3.0),
    st.one_of(st.just(0.0), st.floats(-1.0, 1.0)),
    turn=st.one_of(st.just(0.0), st.floats(-3.2, 3.2)),
    speed=st.floats(0.05, 1.0),
)
any_rotate = st.builds(Rotate, st.floats(-7.0, 7.0), st.one_of(st.just(0.0), st.floats(-1.0, 1.0)))
calls = st.lists(
    st.tuples(
        st.sampled_from(["request", "follow"]),
        st.one_of(any_translate, any_translate, any_rotate, st.just(Stop())),
        st.integers(0, 300),  # ticks walked after the call
        st.one_of(st.none(), slider_gaits()),  # a gait set after them
    ),
    min_size=1,
    max_size=5,
)


def test_any_ui_gait_and_request_sequence_keeps_the_com_over_the_feet():
    """Gaits within the UI's slider ranges, requests and chains at random ticks, gaits changed
    mid-walk: a call either is accepted or raises ``GaitError`` (a message), and at every tick
    the LIP COM stays within 0.2 m (a NAO leg) of the feet's mid-point. A random search over
    1600 such sequences (2026-12-25) found 0.10-0.14 m at worst; before that day's fixes it found
    0.21-0.34 m in 4 of 800 and a COM leaving for 1e17 m, which their own tests reproduce
    (tests/test_gait_reentry.py, tests/test_gait_walks.py): these examples are a wider net.
    Most calls are accepted and the examples walk (counted over all of them: an engine that
    refused everything would keep its COM over its feet too)."""
    tally = {"calls": 0, "accepted": 0, "walked": 0.0}

    @settings(max_examples=60, deadline=None)
    @given(slider_gaits(), calls)
    def one(params, seq):
        e = WalkEngine(params)
        for how, req, ticks, gait in seq:
            tally["calls"] += 1
            try:
                getattr(e, how)(req)
                tally["accepted"] += 1
            except GaitError as err:
                assert str(err), "a refusal says why"
            before = e.com_state[:2]
            for _ in range(ticks):
                e.step()
                assert com_off_feet(e) < 0.2, (e.t, e.com_state, e.feet)
            tally["walked"] += math.dist(before, e.com_state[:2])
            if gait is not None:
                try:
                    e.set_params(gait)
                except GaitError as err:
                    assert str(err), "a refusal says why"

    one()
    assert tally["accepted"] >= tally["calls"] // 2, tally
    assert tally["walked"] > 5.0, tally
