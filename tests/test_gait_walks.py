"""Whole walks from standstill: translations and turns end where requested (LIP_MATH §3, §4)."""

from __future__ import annotations

import math

import pytest

from sim.gait import GaitParams, Rotate, Translate, WalkEngine
from sim.gait.rotation import plan_turn, reflect_bisector
from tests.gait_helpers import (
    ang_err,
    check_closed_form,
    check_continuity,
    check_samples,
    check_standing,
    run_collect,
)

P = GaitParams()


def walk(req, pose=(0.0, 0.0, 0.0)):
    e = WalkEngine(P, pose)
    rid = e.request(req)
    samples, segs = run_collect(e)
    check_continuity(segs)
    check_closed_form(samples, segs)
    check_samples(samples)
    check_standing(e, samples)
    assert e.request_log[rid].status == "finished"
    return e, samples, segs


def test_forward_04_six_steps_of_paper():
    e, samples, segs = walk(Translate(0.4, 0.0))
    steps = [f for f in e.footsteps[2:]]
    assert len(steps) == 7  # 6 steps + the closing half step (LIP_MATH §3.3)
    xs = [f.x for f in steps]
    assert xs[:6] == pytest.approx([k * 0.4 / 6 for k in range(1, 7)], abs=1e-12)
    strides = [b - a for a, b in zip([0.0, 0.0, *xs], xs, strict=False)]
    assert strides[0] == pytest.approx(0.0667, abs=1e-4)  # first swing moves l_x
    assert max(strides[1:6]) == pytest.approx(2 * 0.4 / 6, abs=1e-12)  # then 2 l_x per swing
    assert all(f.executed for f in steps)
    x, y, yaw = e.pose
    assert math.hypot(x - 0.4, y) < 1e-3 and abs(yaw) < math.radians(0.1)
    assert math.hypot(samples[-1].com[0] - 0.4, samples[-1].com[1]) < 1e-3
    phases = {s.phase for s in samples}
    assert {"start-shift", "pre-step", "first-step", "step", "closing-step"} <= phases
    assert {"last-step", "end-shift"} <= phases


@pytest.mark.parametrize(
    "fwd,sdw",
    [(-0.3, 0.0), (0.0, 0.14), (0.0, -0.2), (0.3, 0.1), (-0.2, -0.05), (0.25, -0.12), (0.07, 0.0)],
)
def test_translations_end_where_requested(fwd, sdw):
    pose = (1.0, -2.0, math.radians(30.0))
    e, samples, _ = walk(Translate(fwd, sdw), pose)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    gx, gy = pose[0] + c * fwd - s * sdw, pose[1] + s * fwd + c * sdw
    x, y, yaw = e.pose
    assert math.hypot(x - gx, y - gy) < 1e-3
    assert ang_err(yaw, pose[2]) < math.radians(0.1)
    # leading foot by direction of motion (LIP_MATH §5 table)
    first_swing = next(s for s in samples if s.phase == "first-step")
    assert first_swing.support == ("left" if sdw < -0.001 else "right")


@pytest.mark.parametrize("deg", [40.0, -40.0, 90.0, 180.0, -180.0])
def test_turns_in_place(deg):
    pose = (0.5, 0.5, math.radians(-20.0))
    e, samples, _ = walk(Rotate(math.radians(deg)), pose)
    x, y, yaw = e.pose
    assert math.hypot(x - 0.5, y - 0.5) < 1e-3
    assert ang_err(yaw, pose[2] + math.radians(deg)) < math.radians(0.1)
    lead = next(s for s in samples if s.phase == "turn-step")
    assert lead.support == ("right" if deg > 0 else "left")  # anticlockwise: the left foot leads


def test_turn_splitting_keeps_soles_apart():
    """40° in one step about the mid-point would make the soles overlap (0.16 × 0.08 m at 0.10 m
    spacing), so the engine splits it; the largest step it accepts is collision-free."""
    plan = plan_turn(math.radians(40.0), 0.0, P.turn_step_time, P)
    assert plan.n > 1 and plan.n * plan.theta == pytest.approx(math.radians(40.0))
    loose = GaitParams(sole_length=0.08, sole_width=0.04)
    one = plan_turn(math.radians(40.0), 0.0, P.turn_step_time, loose)
    assert one.n == 1  # with small soles the paper's one-step 40° turn is feasible
    # LIP_MATH §4.5 check values: ẏ = −0.1395 m/s, T(0) = 0.0932 s, P*−P = (6.4, 0.8) mm
    assert one.ydot == pytest.approx(-0.1395, abs=2e-4)
    assert one.T0 == pytest.approx(0.0932, abs=2e-4)
    assert one.zmp1[0] == pytest.approx(0.0064, abs=2e-4)
    assert one.zmp1[1] - (-P.half_spacing) == pytest.approx(0.0008, abs=2e-4)


def test_one_step_40deg_turn_with_small_soles():
    p = GaitParams(sole_length=0.08, sole_width=0.04)
    e = WalkEngine(p)
    e.request(Rotate(math.radians(40.0)))
    samples, segs = run_collect(e)
    check_continuity(segs)
    assert sum(1 for s in segs if s.phase == "turn-step") == 2
    assert ang_err(e.pose[2], math.radians(40.0)) < math.radians(0.1)
    assert math.hypot(*e.pose[:2]) < 1e-3


@pytest.mark.parametrize("deg,xc", [(15.0, -0.15), (-15.0, -0.15), (10.0, 0.1), (30.0, -0.15)])
def test_turn_about_center(deg, xc):
    e, _, _ = walk(Rotate(math.radians(deg), center_x=xc))
    th = math.radians(deg)
    gx, gy = xc - math.cos(th) * xc, -math.sin(th) * xc
    x, y, yaw = e.pose
    assert math.hypot(x - gx, y - gy) < 1e-3
    assert ang_err(yaw, th) < math.radians(0.1)


def test_turn_primitives_satisfy_eq_20_21():
    """Every turning primitive ends moving parallel to the next foot segment, forward, with the
    COM on the bisector through C (LIP_MATH §4.2, induction of §4.5)."""
    e = WalkEngine(P)
    e.request(Rotate(math.radians(60.0), center_x=-0.1))
    _, segs = run_collect(e)
    turns = [s for s in segs if s.phase == "turn-step"]
    for a in turns:
        x, y, vx, vy = a.end_state()
        sup = a.zmp_desired
        nxt = a.left1 if a.swing == "left" else a.right1
        dx, dy = nxt[0] - sup[0], nxt[1] - sup[1]
        assert abs(vx * dy - vy * dx) < 1e-9  # (20)
        assert vx * dx + vy * dy > 0.0
        assert abs((x - (-0.1)) * dx + y * dy) < 1e-9  # (21), C = (−0.1, 0)
    # corrected cruise rule P*(k+1) = σ_k(P*(k)) and |P*(k) − P(k)| constant (§4.5)
    off = [math.dist(a.zmp, a.zmp_desired) for a in turns]
    assert max(off) - min(off) < 1e-9
    for a, b in zip(turns, turns[1:], strict=False):
        assert math.dist(b.zmp, reflect_bisector(a.zmp, a.zmp_desired, b.zmp_desired)) < 1e-9


def test_sample_time_not_dividing_durations_keeps_continuity():
    p = GaitParams(sample_time=0.013, step_time=0.25, phase1_time=0.2)
    e = WalkEngine(p)
    e.request(Translate(0.3, -0.1))
    samples, segs = run_collect(e)
    check_continuity(segs)
    assert any(abs((s.T / p.sample_time) - round(s.T / p.sample_time)) > 1e-3 for s in segs)
    assert math.dist(e.pose[:2], (0.3, -0.1)) < 1e-3
