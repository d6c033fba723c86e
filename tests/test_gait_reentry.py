"""Re-entrance (LIP_MATH §5) and input validation of the walking engine."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from sim.gait import GaitError, GaitParams, Rotate, Stop, Translate, WalkEngine
from sim.gait.frames import relative
from sim.gait.requestlog import RequestStatus
from tests.gait_helpers import (
    ang_err,
    check_continuity,
    check_samples,
    check_standing,
    check_walk,
    com_off_feet,
    com_off_feet_to_rest,
    run_collect,
)

P = GaitParams()


def issue_mid_walk(first, t_issue, second, direct=True):
    e = WalkEngine(P, direct=direct)
    e.request(first)
    s1, g1 = run_collect(e, until=t_issue)
    com_x = s1[-1].com[0]
    rid = e.request(second)
    s2, g2 = run_collect(e)
    samples, segs = s1 + s2, g1 + [g for g in g2 if g is not g1[-1]]
    check_walk(e, samples, segs, closed_form=False)
    return e, e.request_log[rid], com_x, segs


def boundaries(segs):
    return [s.t0 for s in segs]


@pytest.mark.parametrize("d", [0.25, 0.6, 0.05])
def test_translation_to_translation_same_sense(d):
    e, rec, com_x, segs = issue_mid_walk(Translate(1.0), 1.01, Translate(d))
    assert rec.status == "finished" and not rec.via_halt
    assert 0.0 < rec.delay <= P.step_time + 1e-9
    assert rec.t_started in boundaries(segs)  # took effect at a primitive boundary
    # remaining = d − progress since the request: ends at x_G(t_req) + d (LIP_MATH §5 "Verified")
    assert abs(e.pose[0] - (com_x + d)) < 1e-3 and abs(e.pose[1]) < 1e-3


def test_forward_to_backward_reversal():
    e, rec, com_x, segs = issue_mid_walk(Translate(1.0), 1.23, Translate(-0.3))
    assert rec.delay <= P.step_time + 1e-9 and not rec.via_halt
    assert abs(e.pose[0] - (com_x - 0.3)) < 1e-3 and abs(e.pose[1]) < 1e-3
    after = [s for s in segs if s.t0 >= rec.t_started]
    # reversal on the spot: the first primitive after the request closes the rear foot (no
    # longitudinal progress of the swing foot past the support foot), then the walk goes back
    first = after[0]
    sw0 = first.left0 if first.swing == "left" else first.right0
    sw1 = first.left1 if first.swing == "left" else first.right1
    sup = first.zmp_desired
    assert sw0[0] < sup[0] - 1e-3 and abs(sw1[0] - sup[0]) < 1e-9
    assert any(s.v0[0] < -0.05 for s in after)


def test_sideways_reversal_steps_on_the_spot():
    e, rec, _, _ = issue_mid_walk(Translate(0.0, 0.3), 1.01, Translate(0.0, -0.2))
    assert rec.delay <= P.step_time + 1e-9
    assert abs(e.pose[1] - (rec.ref_pose[1] - 0.2)) < 1e-3 and abs(e.pose[0]) < 1e-3


def test_translation_to_rotation_goes_through_halt():
    # the paper's rule (direct connections off): T -> R halts first
    e, rec, _, segs = issue_mid_walk(Translate(1.0), 1.01, Rotate(math.radians(40.0)), direct=False)
    assert rec.via_halt and rec.status == "finished"
    assert rec.delay <= P.step_time + 1e-9  # the halt starts at the next boundary
    stands = [s for s in segs if s.phase == "end-shift"]
    turn = [s for s in segs if s.phase.startswith("turn")]
    assert stands and turn and stands[0].t_end <= turn[0].t0 + 1e-12
    assert rec.t_motion == pytest.approx(stands[0].t_end)
    # the turn is relative to the pose where the halt left the robot standing
    x, y, yaw = e.pose
    assert math.hypot(x - rec.ref_pose[0], y - rec.ref_pose[1]) < 1e-3
    assert ang_err(yaw, math.radians(40.0)) < math.radians(0.1)


def test_rotation_to_translation_halts_at_parallel_feet():
    e, rec, _, segs = issue_mid_walk(Rotate(math.pi), 1.51, Translate(0.3), direct=False)
    assert rec.via_halt
    assert rec.delay <= 2 * P.turn_step_time + 1e-9  # finish the follower primitive first
    ref = rec.ref_pose
    gx, gy = ref[0] + 0.3 * math.cos(ref[2]), ref[1] + 0.3 * math.sin(ref[2])
    assert math.hypot(e.pose[0] - gx, e.pose[1] - gy) < 1e-3


def test_stop_and_newest_wins():
    e = WalkEngine(P)
    e.request(Translate(2.0))
    run_collect(e, until=1.0)
    r1 = e.request(Translate(0.5, 0.2))
    r2 = e.request(Stop())
    samples, _ = run_collect(e)
    log = e.request_log
    assert log[r1].status == "superseded" and log[r1].t_started is None
    assert log[r2].status == "finished" and log[r2].delay <= P.step_time + 1e-9
    assert e.is_standing and e.pose[0] < 1.0 + 0.2  # halts within about a stride
    check_standing(e, samples)


def test_the_same_walk_issued_again_during_its_start_goes_on():
    """RequestLog.open_twin: Translate(-0.3, -0.05) issued again every 0.32 s from the next
    boundary's pose, as a caller re-deciding on a timer does, is the same walk: it keeps its id
    and the robot walks it to its end (checked: replacing it cut the pre-step each time and the
    start began again, no foot landed in 12 re-issues, 3.84 s). A walk that differs still
    replaces it (newest wins)."""
    e = WalkEngine(P)
    target = (-0.3, -0.05, 0.0)
    first = e.request(Translate(-0.3, -0.05))
    samples, _ = run_collect(e, until=0.32)
    ref = e.next_boundary_pose()
    assert samples[-1].phase == "pre-step" and ref == pytest.approx((0.0, 0.0, 0.0))
    assert e.request(Translate(-0.3, -0.05), ref=ref) == first  # still starting: the same walk
    for k in range(12):
        more, _ = run_collect(e, until=0.32 * (k + 2))
        samples += more
        if e.is_standing:
            break
        ref = e.next_boundary_pose()
        dx, dy, _ = relative(ref, target)
        e.request(Translate(dx, dy), ref=ref)
    rest, _ = run_collect(e)
    check_standing(e, samples + rest)
    assert math.hypot(e.pose[0] - target[0], e.pose[1] - target[1]) < 1e-3
    other = e.request(Translate(0.2))
    again = e.request(Translate(0.25))
    assert again != other and e.request_log[other].status == "superseded"


def test_request_ids_in_samples():
    e = WalkEngine(P)
    r = e.request(Translate(0.2))
    s = e.step()
    assert s.request_id == r and e.active_request_id == r
    e.run_until_standing()
    assert e.active_request_id is None and e.step().request_id is None


BAD = [
    lambda: Translate(math.nan),
    lambda: Translate(0.1, math.inf),
    lambda: Translate(1e6),
    lambda: Translate(0.1, step_time=-0.2),
    lambda: Rotate(math.nan),
    lambda: Rotate(100.0),
    lambda: Rotate(0.5, center_x=5.0),
    lambda: Rotate(0.5, step_time=math.inf),
    lambda: GaitParams(step_time=-0.1),
    lambda: GaitParams(com_height=math.nan),
    lambda: GaitParams(sample_time=0.5),
]


@pytest.mark.parametrize("make", BAD)
def test_bad_values_raise(make):
    with pytest.raises(GaitError):
        make()


def snapshot(e: WalkEngine):
    return (e.t, e.is_standing, e.pose, e.footsteps, e.request_log, e.active_request_id,
            e.pending_request_id, copy.copy(e.segment))  # fmt: skip


def forged(cls, **kw):
    obj = cls(*([0.1] if cls is not Stop else []))
    for k, v in kw.items():
        object.__setattr__(obj, k, v)
    return obj


@pytest.mark.parametrize(
    "bad",
    [forged(Translate, forward=math.nan), forged(Translate, sideways=-math.inf),
     forged(Translate, forward=1e9), forged(Translate, step_time=-1.0),
     forged(Rotate, angle=math.inf), forged(Rotate, center_x=math.nan), "forward", None,
     Rotate(1e-9), Rotate(6.0, center_x=1.0)],
)  # fmt: skip
def test_bad_requests_leave_engine_unchanged(bad):
    e = WalkEngine(P)
    e.request(Translate(0.5))
    for _ in range(40):
        e.step()
    before = snapshot(e)
    seg_before = e.segment
    with pytest.raises(GaitError) as info:
        e.request(bad)
    assert str(info.value)
    after = snapshot(e)
    assert before[:7] == after[:7] and e.segment is seg_before
    e.run_until_standing()
    assert math.hypot(e.pose[0] - 0.5, e.pose[1]) < 1e-3


@pytest.mark.parametrize("ref", [(math.nan, 0.0, 0.0), (1e300, 0.0, 0.0), (0.0, 0.0), "here"])
def test_a_bad_reference_pose_leaves_the_ids_unchanged(ref):
    e = WalkEngine(P)
    first = e.request(Translate(0.5))
    with pytest.raises(GaitError) as info:
        e.request(Translate(0.3), ref=ref)  # type: ignore[arg-type]
    assert "pose" in str(info.value)
    assert e.follow(Translate(0.2)) == first + 1 and set(e.request_log) == {first, first + 1}


def test_bad_engine_construction_and_params():
    with pytest.raises(GaitError, match="pose"):
        WalkEngine(P, pose=(0.0, math.nan, 0.0))
    with pytest.raises(GaitError, match="pose"):
        WalkEngine(P, pose=(0.0, 0.0))
    with pytest.raises(GaitError, match="GaitParams"):
        WalkEngine({"step_time": 0.2})  # type: ignore[arg-type]
    e = WalkEngine(P)
    with pytest.raises(GaitError, match="GaitParams"):
        e.set_params("fast")  # type: ignore[arg-type]
    with pytest.raises(GaitError, match="max_time"):
        e.run_until_standing(max_time=math.nan)


def test_set_params_takes_effect_at_next_walk_start():
    e = WalkEngine(P)
    e.request(Translate(0.3))
    run_collect(e, until=0.7)
    msg = e.set_params(GaitParams(step_time=0.30))
    assert "next walk start" in msg
    _, segs = run_collect(e)
    assert all(abs(s.T - 0.24) < 1e-12 for s in segs if s.phase == "step")
    e.request(Translate(0.3))
    _, segs = run_collect(e)
    assert all(abs(s.T - 0.30) < 1e-12 for s in segs if s.phase == "step")
    assert math.hypot(e.pose[0] - 0.6, e.pose[1]) < 1e-3


@pytest.mark.parametrize("walking", [False, True])
def test_set_params_refuses_another_foot_spacing_and_changes_nothing(walking):
    """The feet stand where the old gait put them, so a start planned for another stance
    would be wrong (a fuzzed 0.142 → 0.10 m change sent the COM 6e5 m away): refused by name."""
    e = WalkEngine(P)
    if walking:
        e.request(Translate(0.3))
        run_collect(e, until=0.7)
    before = (e.t, e.pose, e.feet, e.params, e.com_state)
    with pytest.raises(GaitError, match="foot_spacing cannot change"):
        e.set_params(GaitParams(foot_spacing=0.12, turn_foot_spacing=0.18))
    assert (e.t, e.pose, e.feet, e.params, e.com_state) == before
    e.request(Rotate(0.6))
    run_collect(e)
    assert e.params == P and ang_err(e.pose[2], 0.6) < 1e-6


@pytest.mark.parametrize(
    ("requests", "kind"),
    [
        ([Translate(0.5)], "TranslationPattern"),
        ([Rotate(1.0)], "RotationPattern"),
        ([Translate(0.4, 0.0, turn=0.5)], "StepPattern"),
    ],
    ids=["translation", "turn", "arc"],
)
def test_every_pattern_the_engine_runs_is_a_walk_pattern(requests, kind):
    """sim/gait/pattern.py: the engine drives its three patterns through one interface."""
    from sim.gait.pattern import WalkPattern

    e = WalkEngine(P)
    for r in requests:
        e.request(r)
    seen = set()
    while True:
        e.step()
        pat = e._pattern
        if pat is not None:
            assert isinstance(pat, WalkPattern), type(pat).__name__
            assert pat.nature in ("translate", "rotate", "step")
            seen.add(type(pat).__name__)
        if e.is_standing and e.t > 0.5:
            break
    assert seen == {kind}


def test_the_torso_turns_at_a_constant_rate_in_each_swing_of_a_turn():
    """sim/gait/segments.py "Torso yaw", eq (T1): mean feet yaw + torso_yaw_offset is linear in
    time within every swing (second differences ~0), equals the feet's mean at each boundary,
    and the offset stays within 0.1467·½|Δψ|; straight walking has no offset at all."""
    from sim.robot.posture import mean_yaw

    e = WalkEngine(P)
    e.request(Rotate(math.radians(120.0)))
    rows = []  # (segment, torso yaw, offset)
    while True:
        s = e.step()
        if e.segment is not None:
            m = mean_yaw(float(s.left_foot[3]), float(s.right_foot[3]))
            rows.append((e.segment, m + s.torso_yaw_offset, s.torso_yaw_offset))
        if e.is_standing and e.t > 0.5:
            break
    swings = 0
    for seg in {id(r[0]): r[0] for r in rows}.values():
        ys = np.array([y for g, y, _ in rows if g is seg])
        if seg.swing is None or len(ys) < 4:
            continue
        swings += 1
        dyaw = abs(seg._dyaw)
        assert np.abs(np.diff(ys, 2)).max() <= 1e-9, seg.phase
        offs = np.array([o for g, _, o in rows if g is seg])
        assert np.abs(offs).max() <= 0.14671 * 0.5 * dyaw + 1e-12
        assert abs(offs[-1]) <= 1e-12  # lands on the feet's mean
    assert swings >= 4
    e = WalkEngine(P)
    e.request(Translate(0.5))
    offsets = [e.step().torso_yaw_offset for _ in range(200)]
    assert offsets == [0.0] * 200


def test_the_posture_turns_the_torso_by_the_samples_offset():
    from sim.robot.errors import RobotError
    from sim.robot.posture import solve_posture

    com = np.array([0.0, 0.0, 0.26])
    lf, rf = np.array([0.0, 0.05, 0.0, 0.2]), np.array([0.0, -0.05, 0.0, 0.0])
    base = solve_posture(com, lf, rf)
    turned = solve_posture(com, lf, rf, yaw_offset=0.03)
    assert base.base_yaw == pytest.approx(0.1) and turned.base_yaw == pytest.approx(0.13)
    assert np.linalg.norm(turned.com - com) <= 1e-5  # the COM is still where the plan says
    with pytest.raises(RobotError, match="yaw_offset must be finite"):
        solve_posture(com, lf, rf, yaw_offset=math.inf)


def _cut_start_quintic(p: GaitParams) -> tuple[float, float]:
    """Translate(0.3), then Translate(0.2) at 1.84 s (its last primitive, the COM still moving
    sideways): (duration [s] of the cut's start quintic, least signed distance [m] of its LIP
    ZMP inside the double support, both soles ``ZMP_MARGIN`` inside)."""
    from sim.gait.footsteps import hull_points, signed_distance_inside, sole_corners
    from sim.gait.translation import ZMP_MARGIN

    e = WalkEngine(p)
    e.request(Translate(0.3))
    s1, g1 = run_collect(e, until=1.84)
    assert e.segment.phase == "last-step" and abs(e.segment.v0[1]) > 0.05
    rid = e.request(Translate(0.2))
    s2, g2 = run_collect(e)
    check_continuity(g1 + [g for g in g2 if g is not g1[-1]])
    check_samples(s1 + s2)
    check_standing(e, s1 + s2)
    ref = e.request_log[rid].ref_pose
    assert math.dist(e.pose[:2], (ref[0] + 0.2, ref[1])) < 1e-3
    (cut,) = [g for g in g2 if g.phase == "start-shift"]
    least = math.inf
    for s in s2:
        if cut.t0 < s.t <= cut.t0 + cut.T:
            soles = (s.left_foot.tolist(), s.right_foot.tolist())
            L, W = p.sole_length, p.sole_width
            pts = [q for f in soles for q in sole_corners(f[0], f[1], f[3], L, W, grow=-ZMP_MARGIN)]
            least = min(least, signed_distance_inside(hull_points(pts), tuple(s.zmp_lip)))
    return cut.T, least


def test_a_cut_from_a_moving_com_lengthens_its_start_quintic_to_keep_the_zmp_in_the_soles(
    monkeypatch,
):
    """stepping.py section 4, "A cut from a moving COM": with the gait's T1 = 0.24 s the cut's
    start quintic (the COM moving sideways at 0.10 m/s) asks for a LIP ZMP 25 mm outside the
    double support; the engine takes 1.25·T1 = 0.30 s instead and keeps it inside."""
    import sim.gait.reentry
    from app.scenario import load_preset

    p = load_preset("default")
    T, least = _cut_start_quintic(p)
    assert T == pytest.approx(1.25 * p.phase1_time) and least >= -1e-9, (T, least)
    monkeypatch.setattr(sim.gait.reentry, "fit_start_shift", lambda pat, state: None)
    T, least = _cut_start_quintic(p)
    assert T == pytest.approx(p.phase1_time) and least < -0.02, (T, least)


# ---------------------------------------------------------------- long walks (ROW_LIMIT)


def test_rest_zmps_of_a_long_walk_match_its_horizon():
    """The ZMPs that bring the COM to rest at the end of 400 steps start as those of the first
    24 (the tail of the optimum decays like e^{−ΣT/T_C}). Before ``ROW_LIMIT`` |g|² overflowed
    past ~250 steps and the solution returned the supports themselves (0.05 m here, 1.9 cm off)."""
    from sim.gait.rotation import rest_zmps

    sup = [(0.0, 0.05 * (-1) ** i) for i in range(400)]
    first = rest_zmps((0.0, 0.01), (0.0, 0.2), sup[:24], [0.24] * 24, P.tc)[0]
    for n in (100, 250, 300, 400):
        z = rest_zmps((0.0, 0.01), (0.0, 0.2), sup[:n], [0.24] * n, P.tc)[0]
        assert math.dist(z, first) < 1e-12, (n, z, first)
    assert abs(first[1] - 0.05) > 0.01  # the state asks for a ZMP off the support's centre


def test_a_long_chained_walk_walks_every_leg():
    """10 m, a 57° turn and 15 m chained at ℓx 4 cm: 625 steps in one queue. Before ROW_LIMIT
    the first leg failed at its start ('real ZMP 1 leaves its sole', the robot ended 10 m short)."""
    e = WalkEngine(GaitParams(max_step_x=0.04))
    ids = [e.request(Translate(10.0)), e.follow(Rotate(1.0)), e.follow(Translate(15.0))]
    e.run_until_standing(600.0)
    assert [e.record(i).status for i in ids] == [RequestStatus.FINISHED] * 3
    goal = (10.0 + 15.0 * math.cos(1.0), 15.0 * math.sin(1.0))
    assert math.dist(e.pose[:2], goal) < 1e-3 and ang_err(e.pose[2], 1.0) < 1e-6


def test_a_translation_asked_mid_turn_keeps_the_com_over_the_feet():
    """A turn about a centre 0.23 m behind, then a 0.9 m translation at speed 0.05 (3.5 mm
    steps, 260 of them) asked at 1.94 s. Before ROW_LIMIT the direct connection's check passed
    on the overflowed ZMPs, the executed first ZMP was clamped into the sole and the COM left the
    feet (1.6 m after 1 s, 1e5 m after 3 s, 4e17 m after 8 s); now the connection is refused and
    the walk goes through the halt."""
    e = WalkEngine(GaitParams(swing_height=0.06, walk_height=0.21))
    e.follow(Rotate(4.294387017025233, center_x=-0.22564773893219825))
    worst = 0.0
    for _ in range(97):
        e.step()
        worst = max(worst, com_off_feet(e))
    rid = e.request(Translate(0.9086170912967049, 0.0, speed=0.05))
    worst = com_off_feet_to_rest(e, worst)
    rec = e.record(rid)
    assert worst < 0.05  # the LIP COM swings 2.6 cm from the feet's mid-point at most
    assert rec.status is RequestStatus.FINISHED and "falling back to the halt" in rec.message
    assert math.dist(e.pose[:2], rec.target_pose[:2]) < 1e-3
