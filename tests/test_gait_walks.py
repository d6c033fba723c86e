"""Whole walks from standstill: translations and turns end where requested (LIP_MATH §3, §4)."""

from __future__ import annotations

import math

import pytest

from sim.gait import GaitError, GaitParams, Rotate, Translate, WalkEngine
from sim.gait.errors import InfeasibleStep
from sim.gait.lip import lip_state
from sim.gait.rotation import MAX_TURN_STEPS, plan_turn, reflect_bisector, rest_zmps
from tests.gait_helpers import (
    ang_err,
    check_continuity,
    check_walk,
    run_collect,
)

P = GaitParams()


def walk(req, pose=(0.0, 0.0, 0.0)):
    e = WalkEngine(P, pose)
    rid = e.request(req)
    samples, segs = run_collect(e)
    check_walk(e, samples, segs)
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


def turn_steps(e):
    """Executed swings of a turn: (side, yaw change [rad]) per landing, closing step included."""
    steps = e.footsteps
    last = {f.side: f for f in steps[:2]}
    out = []
    for f in steps[2:]:
        out.append((f.side, f.yaw - last[f.side].yaw, f))
        last[f.side] = f
    return out


@pytest.mark.parametrize(
    "deg,n", [(40.0, 1), (-40.0, 1), (90.0, 3), (180.0, 5), (-180.0, 5), (20.0, 1)]
)
def test_turns_in_place(deg, n):
    """The issue's turns with the real soles: ±40° in ONE step (leader + follower), 90° in 3 steps
    of 30°, 180° in 5 of 36°; the stance opens to ±w and closes back to ±a (LIP_MATH §4.1)."""
    pose = (0.5, 0.5, math.radians(-20.0))
    e, samples, _ = walk(Rotate(math.radians(deg)), pose)
    x, y, yaw = e.pose
    assert math.hypot(x - 0.5, y - 0.5) < 1e-3
    assert ang_err(yaw, pose[2] + math.radians(deg)) < math.radians(0.1)
    lead = next(s for s in samples if s.phase == "turn-step")
    assert lead.support == ("right" if deg > 0 else "left")  # anticlockwise: the left foot leads
    steps = turn_steps(e)
    leader = "left" if deg > 0 else "right"
    # n leader/follower pairs that turn by deg/n each, then the leader's sideways closing step
    assert len(steps) == 2 * n + 1
    for i, (side, dyaw, _) in enumerate(steps[:-1]):
        assert side == (leader if i % 2 == 0 else ("right" if leader == "left" else "left"))
        assert dyaw == pytest.approx(math.radians(deg) / n, abs=1e-12)
    side, dyaw, close = steps[-1]
    assert side == leader and abs(dyaw) < 1e-12
    # the stance was wide (2w ≤ turn_foot_spacing, the plan's narrowest that fits) while turning
    plan = plan_turn(math.radians(deg), 0.0, P.turn_step_time, P)
    assert plan.wide and P.foot_spacing < 2 * plan.half_width <= P.turn_foot_spacing + 1e-12
    lead_step, follow_step = steps[0][2], steps[1][2]
    c, s = math.cos(lead_step.yaw), math.sin(lead_step.yaw)
    if n > 1:
        gap = -s * (lead_step.x - follow_step.x) + c * (lead_step.y - follow_step.y)
        assert abs(gap) == pytest.approx(2 * plan.half_width, abs=1e-9)


def test_turn_splitting_falls_back_to_the_paper_stance():
    """At the paper's stance 2a = 0.10 m, 40° in one step makes the 0.16 × 0.08 m soles collide,
    so the engine splits it; the wide stance turns 40° in one step; with small soles the paper's
    one-step 40° turn is feasible at 2a and reproduces the LIP_MATH §4.5 check values."""
    narrow = GaitParams(turn_foot_spacing=P.foot_spacing)
    plan = plan_turn(math.radians(40.0), 0.0, P.turn_step_time, narrow)
    assert plan.n > 1 and not plan.wide
    assert plan.n * plan.theta == pytest.approx(math.radians(40.0))
    wide = plan_turn(math.radians(40.0), 0.0, P.turn_step_time, P)
    assert wide.n == 1 and wide.wide and wide.half_width == P.turn_half_spacing
    # a turn that fits the paper's stance keeps it (no closing step)
    small_turn = plan_turn(math.radians(5.0), 0.0, P.turn_step_time, P)
    assert small_turn.n == 1 and not small_turn.wide
    loose = GaitParams(sole_length=0.08, sole_width=0.04)
    one = plan_turn(math.radians(40.0), 0.0, P.turn_step_time, loose)
    assert one.n == 1 and not one.wide
    # LIP_MATH §4.5 check values: ẏ = −0.1395 m/s, T(0) = 0.0932 s, P*−P = (6.4, 0.8) mm
    assert one.ydot == pytest.approx(-0.1395, abs=2e-4)
    assert one.T0 == pytest.approx(0.0932, abs=2e-4)
    assert one.zmp1[0] == pytest.approx(0.0064, abs=2e-4)
    assert one.zmp1[1] - (-P.half_spacing) == pytest.approx(0.0008, abs=2e-4)


def test_turn_foot_spacing_is_validated():
    for bad in (math.nan, math.inf, 0.0, -0.2, 0.09):
        with pytest.raises(GaitError, match="turn_foot_spacing"):
            GaitParams(turn_foot_spacing=bad)
    assert GaitParams(turn_foot_spacing=0.10).turn_half_spacing == pytest.approx(0.05)


def test_one_step_40deg_turn_with_small_soles():
    p = GaitParams(sole_length=0.08, sole_width=0.04, turn_foot_spacing=0.10)
    e = WalkEngine(p)
    e.request(Rotate(math.radians(40.0)))
    samples, segs = run_collect(e)
    check_continuity(segs)
    assert sum(1 for s in segs if s.phase == "turn-step") == 2
    assert not any(s.phase == "turn-close-step" for s in segs)
    assert ang_err(e.pose[2], math.radians(40.0)) < math.radians(0.1)
    assert math.hypot(*e.pose[:2]) < 1e-3


def test_narrow_stance_turns_still_end_where_requested():
    p = GaitParams(turn_foot_spacing=0.10)
    e = WalkEngine(p)
    rid = e.request(Rotate(math.radians(-40.0)))
    samples, segs = run_collect(e)
    check_walk(e, samples, segs)
    assert e.request_log[rid].status == "finished"
    assert ang_err(e.pose[2], math.radians(-40.0)) < math.radians(0.1)
    assert math.hypot(*e.pose[:2]) < 1e-3


@pytest.mark.parametrize(
    "deg,xc", [(15.0, -0.15), (-15.0, -0.15), (10.0, 0.1), (30.0, -0.15), (40.0, 0.1), (60, -0.1)]
)
def test_turn_about_center(deg, xc):
    e, _, _ = walk(Rotate(math.radians(deg), center_x=xc))
    th = math.radians(deg)
    gx, gy = xc - math.cos(th) * xc, -math.sin(th) * xc
    x, y, yaw = e.pose
    assert math.hypot(x - gx, y - gy) < 1e-3
    assert ang_err(yaw, th) < math.radians(0.1)


@pytest.mark.parametrize("xc", [-0.755, -0.3, 0.3, 1.0])
@pytest.mark.parametrize("lx", [0.04, 0.12])
def test_a_turn_about_a_centre_steps_no_longer_than_a_translation(xc, lx):
    """rotation.py "Step length of a turn about a centre": the origin advances at most ℓx per
    primitive, so every swing travels about 2ℓx at most (its foot's radius |x_C| + w exceeds
    |x_C| by the stance half width w). Before: Rotate(−4.49 rad) about −0.755 m at θmax 52.8°
    (UI slider values) swung 0.656 m in 5 steps; a NAO leg is 0.20 m long."""
    p = GaitParams(com_height=0.15, turn_step_time=0.6, max_step_x=lx, max_step_turn=0.921)
    angle = -4.486 if xc < 0 else 2.0
    try:
        plan = plan_turn(angle, xc, p.turn_step_time, p)
    except InfeasibleStep as err:  # a long arc at short steps: more than MAX_TURN_STEPS
        assert "more than" in str(err) and "steps" in str(err)
        assert abs(angle) / (2 * math.asin(lx / abs(xc))) > MAX_TURN_STEPS
        return
    P_ = plan.footholds
    travel = max(math.dist(P_[k - 1], P_[k + 1]) for k in range(1, len(P_) - 1))
    r = abs(xc) + plan.half_width
    assert travel <= 2.0 * lx * r / abs(xc) + 1e-9, (plan.n, travel)
    assert abs(xc) * math.sin(0.5 * plan.theta) <= lx + 1e-9


def test_a_turn_in_place_keeps_the_papers_step_count():
    """The ℓx bound does not apply at x_C = 0: 90° at θmax 40° stays 3 steps even at ℓx 1 cm."""
    for lx in (0.01, 0.07):
        p = GaitParams(max_step_x=lx)
        assert plan_turn(math.pi / 2, 0.0, p.turn_step_time, p).n == 3


def check_eq_20_21(seg, nxt, xc):
    """Primitive ``seg`` ends moving parallel to [support, nxt], forward, with the COM on the
    line through C = (xc, 0) perpendicular to it (LIP_MATH §4.2)."""
    x, y, vx, vy = seg.end_state()
    sup = seg.zmp_desired
    dx, dy = nxt[0] - sup[0], nxt[1] - sup[1]
    assert abs(vx * dy - vy * dx) < 1e-9  # (20)
    assert vx * dx + vy * dy > 0.0
    assert abs((x - xc) * dx + y * dy) < 1e-9  # (21)


@pytest.mark.parametrize("wide", [False, True])
def test_turn_primitives_satisfy_eq_20_21(wide):
    """Every cruise primitive ends moving parallel to the next foot segment, forward, with the
    COM on the bisector through C (LIP_MATH §4.2, induction of §4.5); in the wide stance the
    opening primitive ends in that cruise exactly (the segment from the virtual R0 = (0, −w))."""
    p = P if wide else GaitParams(turn_foot_spacing=P.foot_spacing)
    xc, deg = -0.1, 120.0 if wide else 60.0
    e = WalkEngine(p)
    e.request(Rotate(math.radians(deg), center_x=xc))
    _, segs = run_collect(e)
    turns = [s for s in segs if s.phase == "turn-step"]
    assert all(s.phase != "turn-close-step" for s in segs) != wide
    cruise = turns[1:] if wide else turns
    for a in cruise:
        check_eq_20_21(a, a.left1 if a.swing == "left" else a.right1, xc)
    if wide:
        plan = plan_turn(math.radians(deg), xc, p.turn_step_time, p)
        first = turns[0]
        x, y, vx, vy = first.end_state()
        (ex, ey), (evx, evy) = plan.end1
        assert max(abs(x - ex), abs(y - ey), abs(vx - evx), abs(vy - evy)) < 1e-9
    # corrected cruise rule P*(k+1) = σ_k(P*(k)) and |P*(k) − P(k)| constant (§4.5)
    off = [math.dist(a.zmp, a.zmp_desired) for a in cruise]
    assert max(off) - min(off) < 1e-9
    for a, b in zip(cruise, cruise[1:], strict=False):
        assert math.dist(b.zmp, reflect_bisector(a.zmp, a.zmp_desired, b.zmp_desired)) < 1e-9


def test_rest_zmps_bring_the_com_to_rest_and_are_consistent():
    """rest_zmps: zero end velocity (eqs 3-4, 1e-9), and re-solving the tail from the state it
    produced returns the same ZMPs (the halt re-solves at every boundary)."""
    tc, T = P.tc, P.turn_step_time
    sup = [(-0.05, 0.06), (0.03, -0.04), (-0.03, 0.04)]
    durs = [T, T, 0.09]
    c, v = (-0.005, -0.002), (-0.07, 0.18)
    zs = rest_zmps(c, v, sup, durs, tc)
    state = [(c[0], v[0]), (c[1], v[1])]
    for i, (z, d) in enumerate(zip(zs, durs, strict=True)):
        tail = rest_zmps((state[0][0], state[1][0]), (state[0][1], state[1][1]), sup[i:],
                         durs[i:], tc)  # fmt: skip
        assert math.dist(tail[0], z) < 1e-9
        state = [lip_state(*state[ax], z[ax], d, tc) for ax in range(2)]
    assert abs(state[0][1]) < 1e-9 and abs(state[1][1]) < 1e-9
    assert max(math.dist(z, q) for z, q in zip(zs, sup, strict=True)) < 0.02


def test_sample_time_not_dividing_durations_keeps_continuity():
    p = GaitParams(sample_time=0.013, step_time=0.25, phase1_time=0.2)
    e = WalkEngine(p)
    e.request(Translate(0.3, -0.1))
    samples, segs = run_collect(e)
    check_continuity(segs)
    assert any(abs((s.T / p.sample_time) - round(s.T / p.sample_time)) > 1e-3 for s in segs)
    assert math.dist(e.pose[:2], (0.3, -0.1)) < 1e-3
