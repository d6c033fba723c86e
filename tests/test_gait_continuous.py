"""Walking without stopping (paper §VIII): arcs, direct connections, re-entrance, chaining.

Math in sim/gait/stepping.py (sections 1-4). Tolerances: 1e-9 for closed-form identities, 1 mm and
0.1° for where a walk ends, the sole rectangle for ZMPs, a 4 mm gap between soles.
"""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.gait import GaitParams, Rotate, Stop, Translate, WalkEngine
from sim.gait.footsteps import EPS
from sim.gait.frames import relative
from sim.gait.requests import end_pose
from tests.gait_helpers import (
    ang_err,
    check_continuity,
    check_samples,
    check_standing,
    check_walk,
    run_collect,
)

P = GaitParams()
DEG = math.pi / 180.0


# ---------------------------------------------------------------------------------------- arcs
@pytest.mark.parametrize(
    "req",
    [
        Translate(1.0, 0.0, turn=60 * DEG),
        Translate(0.8, 0.3, turn=-90 * DEG),
        Translate(-0.4, 0.0, turn=30 * DEG),
    ],
    ids=repr,
)
def test_arc_ends_at_the_requested_pose(req):
    e = WalkEngine(P, pose=(1.0, -2.0, 0.3))
    start = e.pose
    e.request(req)
    samples, segs = run_collect(e)
    check_walk(e, samples, segs)
    goal = end_pose(start, [req])
    x, y, yaw = e.pose
    assert math.dist((x, y), goal[:2]) < 1e-3
    assert ang_err(yaw, goal[2]) < 0.1 * DEG
    # the heading changes only on the steps of the foot that opens in the turn's sense
    opening = "left" if req.turn > 0 else "right"
    steps = [f for f in e.footsteps if f.executed]
    last = {"left": steps[0], "right": steps[1]}
    yaw_steps = []
    for f in steps[2:]:
        other = last["right" if f.side == "left" else "left"]
        rel = (f.yaw - other.yaw + math.pi) % (2 * math.pi) - math.pi
        if f.side == opening:
            assert rel * req.turn >= -1e-9  # opens (or stays parallel)
            assert abs(rel) <= P.arc_turn_max + 1e-9  # the per-step limit
            yaw_steps.append(rel)
        else:
            assert abs(rel) < 1e-9, (f, other)  # the closing foot lands parallel
        last[f.side] = f
    assert abs(sum(yaw_steps) - req.turn) < 1e-9
    assert any(abs(r) > 1e-3 for r in yaw_steps)


def test_arc_limit_is_the_sole_clearance():
    from sim.gait.footsteps import FOOT_CLEARANCE, soles_overlap
    from sim.gait.params import arc_turn_limit

    lim = arc_turn_limit(P.foot_spacing, P.sole_length, P.sole_width)
    assert 11.0 * DEG < lim < 12.0 * DEG
    a = P.half_spacing
    for d, touch in ((lim - 1e-4, False), (lim + 2e-3, True)):
        left, right = (0.0, a, d), (0.0, -a, 0.0)
        got = soles_overlap(left, right, P.sole_length, P.sole_width, FOOT_CLEARANCE)
        assert got is touch


def test_sole_overlap_is_the_separating_axis_test_of_the_sole_corners():
    """``soles_overlap`` writes ``sole_corners`` and the projections out for speed: it must give
    the separating-axis answer over the corners of ``sole_corners`` for every pair, including
    soles that just touch along an edge (where a changed operation order would flip it)."""

    import numpy as np

    from sim.gait.footsteps import sole_corners, soles_overlap

    def reference(f1, f2, length, width, clearance):
        r1 = sole_corners(*f1, length, width, grow=0.5 * clearance)
        r2 = sole_corners(*f2, length, width, grow=0.5 * clearance)
        for yaw in (f1[2], f2[2]):
            for ax, ay in ((math.cos(yaw), math.sin(yaw)), (-math.sin(yaw), math.cos(yaw))):
                p1 = [ax * px + ay * py for px, py in r1]
                p2 = [ax * px + ay * py for px, py in r2]
                if max(p1) < min(p2) or max(p2) < min(p1):
                    return False
        return True

    rng = np.random.default_rng(4)
    L, W = P.sole_length, P.sole_width
    pairs = []
    for _ in range(20000):
        a = (*rng.uniform(-0.3, 0.3, 2), rng.uniform(-math.pi, math.pi))
        b = (*rng.uniform(-0.3, 0.3, 2), rng.uniform(-math.pi, math.pi))
        pairs.append((tuple(map(float, a)), tuple(map(float, b)), float(rng.choice([0.0, 0.005]))))
    for d in (L, L + 0.005, W, W + 0.005):  # edge to edge, with and without the clearance
        for c in (0.0, 0.005):
            pairs += [((0.0, 0.0, 0.0), (d, 0.0, 0.0), c), ((0.0, 0.0, 0.0), (0.0, d, 0.0), c)]
    got = [soles_overlap(a, b, L, W, c) for a, b, c in pairs]
    assert got == [reference(a, b, L, W, c) for a, b, c in pairs]
    assert 0 < sum(got) < len(got)  # both answers occur


def test_speed_fraction_shortens_the_steps():
    lengths = {}
    for speed in (1.0, 0.5):
        e = WalkEngine(P)
        e.request(Translate(1.0, speed=speed, turn=1e-3))
        samples, segs = run_collect(e)
        check_walk(e, samples, segs)
        xs = [f.x for f in e.footsteps if f.executed and f.side == "left"]
        lengths[speed] = max(b - a for a, b in zip(xs, xs[1:], strict=False))
    assert lengths[1.0] <= 2 * P.max_step_x + 2e-3
    assert lengths[0.5] <= P.max_step_x + 2e-3


def test_a_zero_request_in_a_chain_finishes():
    e = WalkEngine(P)
    e.request(Rotate(1.0))
    mid = e.follow(Translate(0.0))
    last = e.follow(Translate(0.0))
    e.run_until_standing(60.0)
    log = e.request_log
    assert log[mid].status == "finished" and log[last].status == "finished"


def test_turn_only_arc_walks():
    e = WalkEngine(P)
    rid = e.request(Translate(0.0, 0.0, turn=0.25))
    samples, segs = run_collect(e)
    check_walk(e, samples, segs)
    assert e.request_log[rid].status == "finished"
    assert ang_err(e.pose[2], 0.25) < 1e-9 and math.hypot(*e.pose[:2]) < 1e-9


def test_short_request_in_a_chain_adds_short_steps_only():
    e = WalkEngine(P)
    e.request(Translate(0.6))
    e.follow(Translate(0.02, 0.0))
    e.follow(Translate(0.5))
    samples, segs = run_collect(e)
    check_walk(e, samples, segs)
    assert sum(1 for s in segs if s.phase == "start-shift") == 1
    assert abs(e.pose[0] - 1.12) < 1e-3 and abs(e.pose[1]) < 1e-3


def test_a_short_fast_start_takes_more_shorter_steps():
    """stepping.py section 2, "Too short for its steps": at T_st 0.17 s, l_x 0.12 m a chained
    Translate(0.24) cannot start in 2 full steps (the first real ZMP would lie 8.35 cm behind
    its ankle); it starts in more, shorter steps, the first at most half of l_x, keeps every ZMP
    in its sole and ends on target."""
    p = GaitParams(step_time=0.17, max_step_x=0.12, phase1_time=0.16)
    e = WalkEngine(p)
    rid = e.request(Translate(0.24))
    nxt = e.follow(Translate(0.0, 0.1))
    samples, segs = run_collect(e)
    check_walk(e, samples, segs)
    assert e.request_log[rid].status == "finished", e.request_log[rid].message
    assert e.request_log[nxt].status == "finished"
    xs = sorted({round(f[0], 6) for s in segs for f in (s.left1, s.right1)})
    assert len(xs) >= 4 and xs[1] <= 0.5 * p.max_step_x + 1e-9  # 2 steps: [0, 0.12, 0.24]
    assert abs(e.pose[0] - 0.24) < 1e-3 and abs(e.pose[1] - 0.1) < 1e-3


def test_a_fast_lone_start_lengthens_its_first_step_to_keep_the_zmp_in_the_sole():
    """translation.py ``first_step_time`` (LIP_MATH §2.4, lengthen T_st^(1)): at z_G 0.30 m,
    T_st 0.17 s, l_x 0.12 m eq (17) would put the first real ZMP 11.5 cm behind the ankle (the
    sole allows 7.5 cm); the first primitive lasts 0.217 s instead, its ZMP lies on the sole's
    limit, the COM no longer lags (largest horizontal COM-ankle distance 0.096 m, 0.1235 m when
    clamped), the legs reach every sample at a 0.24 m walk height and the walk ends on target.
    The paper's gait keeps T_st exactly."""
    from sim.gait.frames import Frame
    from sim.gait.translation import ZMP_MARGIN, TranslationPattern
    from sim.physics.world import World, standing_sample

    fast = GaitParams(step_time=0.17, max_step_x=0.12, phase1_time=0.15, walk_height=0.24)
    pat = TranslationPattern(fast, Frame(0.0, 0.0, 0.0), 4.0, 0.0, 0.17)
    assert pat.T1 == pytest.approx(0.2188, abs=5e-4)
    assert TranslationPattern(P, Frame(0.0, 0.0, 0.0), 4.0, 0.0, P.step_time).T1 == P.step_time
    e = WalkEngine(fast)
    rid = e.request(Translate(4.0))
    samples, segs = run_collect(e)
    first = next(g for g in segs if g.phase == "first-step")
    assert first.T == pytest.approx(pat.T1, abs=1e-12)
    limit = 0.5 * fast.sole_length - ZMP_MARGIN
    assert abs(first.zmp[0] - first.zmp_desired[0]) <= limit + 1e-9
    with World(fast, mode="kinematic") as w:
        w.reset((0.0, 0.0, 0.0), standing_sample((0.0, 0.0, 0.0), fast))
        for s in samples:
            w.tick(s)  # RobotError if a leg cannot reach
    reach = max(math.dist(s.com[:2], f[:2]) for s in samples for f in (s.left_foot, s.right_foot))
    assert reach < 0.1
    # cruise l_x/T_st 0.70 m/s, 0.81 m/s after the start
    check_walk(e, samples, segs, max_speed=0.85)
    assert e.request_log[rid].status == "finished"
    assert abs(e.pose[0] - 4.0) < 1e-3 and abs(e.pose[1]) < 1e-3


def test_a_fast_lone_stop_halves_its_last_step_so_the_com_stops_over_the_feet():
    """translation.py "A stop the ZMP cannot make": at T_st 0.17 s, l_x 0.12 m the cruise
    reaches its closing step with the DCM 7.3 cm ahead of the support ankle (the sole allows
    7.5 cm). With full steps the closing and last primitives clamp their ZMP to the toe, the COM
    comes to rest 3.9 cm past the feet and the end shift pulls it back with a LIP ZMP 44 cm
    ahead of them. Halving the last step keeps every LIP ZMP of the stop inside its support,
    the COM stops over the feet, and the walk takes no longer (6.50 s either way). The paper's
    and the default gait keep their regular footholds (no ramp)."""
    from sim.gait.translation import stop_ramp, walk_steps

    fast = GaitParams(step_time=0.17, max_step_x=0.12, phase1_time=0.15, walk_height=0.24)
    assert stop_ramp(fast, 0.12, 0.17)
    assert not stop_ramp(P, P.max_step_x, P.step_time)
    paper = GaitParams(max_step_x=0.07, step_time=0.24, com_height=0.26)
    assert not stop_ramp(paper, paper.max_step_x, paper.step_time)
    assert walk_steps(P, 4.0, 0.0, P.step_time) == (58, 4.0 / 58, 0.0, False)
    n, lx, _, ramp = walk_steps(fast, 4.0, 0.0, 0.17)
    assert ramp and lx <= fast.max_step_x and (n - 0.5) * lx == pytest.approx(4.0)
    e = WalkEngine(fast)
    rid = e.request(Translate(4.0))
    samples, segs = run_collect(e)
    check_walk(e, samples, segs, max_speed=0.85)
    xs = sorted({round(f[0], 9) for g in segs for f in (g.left1, g.right1)})
    assert xs[-1] - xs[-2] == pytest.approx(0.5 * lx, abs=1e-9)  # the halved last step
    limit = 0.5 * fast.sole_length
    stop = [s for s in samples if s.phase in ("closing-step", "last-step", "end-shift")]
    assert stop and samples[-1].t == pytest.approx(6.50, abs=1e-9)
    for s in stop:
        ahead = s.zmp_lip[0] - max(s.left_foot[0], s.right_foot[0])
        behind = min(s.left_foot[0], s.right_foot[0]) - s.zmp_lip[0]
        assert ahead <= limit and behind <= limit, s
        assert s.com[0] <= 4.0 + 1e-3, s
    assert e.request_log[rid].status == "finished"
    assert abs(e.pose[0] - 4.0) < 1e-3 and abs(e.pose[1]) < 1e-3


def _halt_beyond(preset: str, chain: bool, ramp: bool) -> tuple[float, float, list[str]]:
    """Stops at 0.6, 0.7, ... 2.5 s into a 3 m walk (lone, or 1.5 m + 1.5 m chained) of
    ``preset``: the largest sagittal distance [m] of a LIP ZMP beyond the soles in the halts'
    double support, the largest time [s] from the Stop to standing, and the requests' notes."""
    from app.scenario import load_preset

    p = load_preset(preset)
    half = 0.5 * p.sole_length
    beyond, wait, notes = 0.0, 0.0, []
    for i in range(20):
        t_stop = 0.6 + 0.1 * i
        e = WalkEngine(p, halt_ramp=ramp)
        e.request(Translate(1.5 if chain else 3.0))
        if chain:
            e.follow(Translate(1.5))
        samples, segs = run_collect(e, until=t_stop)
        sid = e.request(Stop())
        rest, segs2 = run_collect(e)
        check_continuity(segs + segs2)
        if ramp:  # the paper's halt drags the COM back faster (below)
            check_samples(samples + rest, max_speed=0.85)
        check_standing(e, rest)
        assert e.request_log[sid].status == "finished"
        wait = max(wait, e.t - t_stop)
        notes.append(e.request_log[sid].message)
        for s in rest:
            if s.support == "double":
                lo = min(s.left_foot[0], s.right_foot[0]) - half
                hi = max(s.left_foot[0], s.right_foot[0]) + half
                beyond = max(beyond, s.zmp_lip[0] - hi, lo - s.zmp_lip[0])
    return beyond, wait, notes


@pytest.mark.parametrize("chain", [False, True], ids=["lone", "chained"])
def test_a_halt_from_a_fast_cruise_goes_half_a_step_on_and_keeps_its_zmp_in_the_soles(chain):
    """translation.py "A halt from a cruise", stepping.py "A halt half a step on": a Stop during
    the shipped ``fast`` preset's cruise (its DCM at the closing step 6.7 cm ahead of the ankle,
    the sole allows 7.5) halts half a step on, so no LIP ZMP of the halt leaves the soles; the
    paper's halt (``halt_ramp=False``) let the COM run past the feet and its end shift asked for
    a LIP ZMP up to 1.04 m (lone) and 1.11 m (chained) beyond them, the chained COM faster than
    0.85 m/s on the way back. The default preset's halts (no ramp) are the paper's either way."""
    beyond, wait, notes = _halt_beyond("fast", chain, ramp=True)
    assert beyond <= 1e-9
    assert wait <= 0.70  # one step more than the paper's halt (0.50 s)
    if chain:
        assert all(n.startswith("halt half a step on") for n in notes), notes
    old, old_wait, _ = _halt_beyond("fast", chain, ramp=False)
    assert old > 0.5 and old_wait < wait
    assert _halt_beyond("default", chain, ramp=True) == _halt_beyond("default", chain, False)


@pytest.mark.parametrize("preset", ["default", "fast"])
def test_a_chained_stop_comes_to_rest_over_the_feet(preset):
    """stepping.py section 1, "A stop over the feet" (S1′): Translate(2) + Translate(2) chained
    (the step pattern) comes to rest over its final feet, every LIP ZMP of the stop lies in its
    support, and the end shift moves the COM sideways only. Before, the fast preset came to rest
    2.4 cm short and its end shift asked for a LIP ZMP 31 cm behind the feet."""
    from app.scenario import load_preset

    p = load_preset(preset)
    e = WalkEngine(p)
    rid = e.request(Translate(2.0))
    nxt = e.follow(Translate(2.0))
    samples, segs = run_collect(e)
    # (the closed-form check assumes the default GaitParams' T_C)
    check_walk(e, samples, segs, closed_form=False, max_speed=0.85)
    assert e.request_log[rid].status == e.request_log[nxt].status == "finished"
    last = [s for s in samples if s.phase == "last-step"]
    shift = [s for s in samples if s.phase == "end-shift"]
    assert last and shift
    mid = 0.5 * (last[-1].left_foot[0] + last[-1].right_foot[0])
    assert abs(last[-1].com[0] - mid) < 1e-3 and abs(last[-1].com_vel[0]) < 0.02
    half = 0.5 * p.sole_length
    for s in [*last, *shift]:
        assert abs(s.zmp_lip[0] - mid) <= half, s
    assert max(abs(s.com[0] - mid) for s in shift) < 1e-3
    assert abs(e.pose[0] - 4.0) < 1e-3 and abs(e.pose[1]) < 1e-3


# ---------------------------------------------------------------------------- re-entrance
CASES = {
    "T->T": (Translate(1.0), (0.9, 2.0), Translate(0.3, 0.1)),
    "T->R": (Translate(1.0), (0.9, 2.0), Rotate(60 * DEG)),
    "R->T": (Rotate(math.pi), (0.9, 2.0), Translate(0.4)),
    "R->R same": (Rotate(math.pi), (0.9, 2.0), Rotate(50 * DEG)),
    "R->R opposite": (Rotate(math.pi), (0.9, 2.0), Rotate(-50 * DEG)),
    "reversal": (Translate(1.5), (0.9, 2.0), Translate(-0.4)),
    "during start": (Translate(1.0), (0.0, 0.55), Translate(0.3, -0.2, turn=20 * DEG)),
    "during halt": (Translate(0.3), (0.75, 1.65), Translate(0.4, 0.0, turn=-30 * DEG)),
    "arc->T": (Translate(1.5, 0.0, turn=80 * DEG), (0.9, 2.5), Translate(0.5)),
}


def running_step_time(e: WalkEngine) -> float:
    seg = e.segment
    return P.turn_step_time if seg is not None and seg.nature == "rotate" else P.step_time


@pytest.mark.parametrize("name", list(CASES))
def test_reentry_delay_at_most_one_step(name):
    first, (t0, t1), second = CASES[name]
    rng = random.Random(name)
    worst = 0.0
    for _ in range(50):
        e = WalkEngine(P)
        e.request(first)
        s1, g1 = run_collect(e, until=rng.uniform(t0, t1))
        limit = running_step_time(e)
        rid = e.request(second)
        s2, g2 = run_collect(e)
        samples, segs = s1 + s2, g1 + [g for g in g2 if not g1 or g is not g1[-1]]
        check_walk(e, samples, segs)
        rec = e.request_log[rid]
        assert rec.status == "finished", rec
        first_own = next(s.t for s in samples if s.request_id == rid)
        delay = rec.t_motion - rec.t_issued
        assert first_own <= rec.t_motion + P.sample_time + 1e-9  # that sample is its own
        assert delay <= limit + 1e-9, (rec, limit)
        worst = max(worst, delay)
        # it ends where it was asked to go from its reference pose
        goal = end_pose(rec.ref_pose, [second])
        assert math.dist(e.pose[:2], goal[:2]) < 1e-3, (rec, goal)
        assert ang_err(e.pose[2], goal[2]) < 0.1 * DEG
    assert worst > 0.0


def test_connection_that_fails_the_check_falls_back_to_the_halt():
    # a 170 degree turn at once from a full-speed walk does not fit 6 x 3 cm soles: the engine
    # says so, halts (here after one on-spot step), and then turns from where it stands
    small = GaitParams(sole_length=0.06, sole_width=0.03, foot_spacing=0.1)
    e = WalkEngine(small)
    e.request(Translate(1.0))
    run_collect(e, until=1.0)
    rid = e.request(Rotate(170 * DEG))
    run_collect(e)
    rec = e.request_log[rid]
    assert rec.via_halt and rec.status == "finished"
    assert "direct connection refused" in rec.message
    assert "falling back to the halt" in rec.message
    assert ang_err(e.pose[2], rec.target_pose[2]) < 0.1 * DEG


# ------------------------------------------------------------------------------- chaining
def test_chain_of_mixed_requests_never_stands_still():
    chain = [
        Translate(0.8, 0.0, turn=40 * DEG),
        Translate(0.5),
        Translate(0.0, -0.25),
        Rotate(-70 * DEG),
        Translate(0.6, 0.1, turn=-30 * DEG),
        Translate(-0.2),
    ]
    e = WalkEngine(P, pose=(-3.0, 1.0, 0.5))
    pose = e.pose
    ids = [e.request(chain[0])] + [e.follow(r) for r in chain[1:]]
    samples, segs = run_collect(e)
    check_walk(e, samples, segs)
    phases = [s.phase for s in samples]
    while phases[-1] == "stand":  # the sample after the final halt
        phases.pop()
    assert phases.count("stand") == 0
    assert sum(1 for s in segs if "start-shift" in s.phase) == 1
    assert sum(1 for s in segs if "end-shift" in s.phase) == 1
    moving = [s for s in samples if s.phase not in ("start-shift", "end-shift")]
    assert min(math.hypot(*s.com_vel[:2]) for s in moving[1:-1]) > 1e-3
    log = e.request_log
    for rid, req in zip(ids, chain, strict=True):
        pose = end_pose(pose, [req])
        rec = log[rid]
        assert rec.status == "finished"
        assert math.dist(rec.target_pose[:2], pose[:2]) < 1e-9
        assert ang_err(rec.target_pose[2], pose[2]) < 1e-9
    assert math.dist(e.pose[:2], pose[:2]) < 1e-3 and ang_err(e.pose[2], pose[2]) < 0.1 * DEG
    # requests run in order, each starting when the previous one ends
    recs = [log[r] for r in ids]
    for a, b in zip(recs, recs[1:], strict=False):
        assert a.t_ended == pytest.approx(b.t_motion)


def test_request_replaces_the_chain_and_stop_ends_it():
    e = WalkEngine(P)
    e.request(Translate(1.0))
    later = e.follow(Translate(1.0))
    run_collect(e, until=1.0)
    new = e.request(Translate(0.2, 0.0, turn=10 * DEG))
    assert e.request_log[later].status == "superseded"
    stop = e.follow(Stop())
    after = e.follow(Translate(0.3))
    samples, segs = run_collect(e)
    check_walk(e, samples, segs)
    log = e.request_log
    assert log[new].status == "finished" and log[stop].status == "finished"
    assert log[after].status == "finished" and log[after].t_motion > log[stop].t_ended - 1e-9


# ------------------------------------------------------------------------ property test
translate = st.builds(
    Translate,
    st.floats(-0.5, 0.5),
    st.floats(-0.25, 0.25),
    turn=st.floats(-1.2, 1.2),
)
rotate = st.builds(Rotate, st.floats(0.05, 2.0).flatmap(lambda a: st.sampled_from([a, -a])))
actions = st.lists(
    st.tuples(
        st.floats(0.0, 1.5),
        st.sampled_from(["request", "follow", "follow"]),
        st.one_of(translate, translate, rotate, st.just(Stop())),
    ),
    min_size=1,
    max_size=5,
)


# derandomized so that CI is reproducible; a 500-example sweep over 8 seeds passes as well
@settings(max_examples=60, deadline=None, derandomize=True)
@given(actions)
def test_random_requests_and_chains(seq):
    e = WalkEngine(P)
    samples, segs = [], []

    def step():
        samples.append(e.step())
        if e.segment is not None and (not segs or segs[-1] is not e.segment):
            segs.append(e.segment)

    for gap, how, req in seq:
        t_goal = e.t + gap
        while e.t < t_goal - 1e-9:
            step()
        (e.request if how == "request" else e.follow)(req)
    while not e.is_standing:
        step()
        assert e.t < 300.0
    check_walk(e, samples, segs, closed_form=False)
    log = e.request_log
    assert all(r.status in ("finished", "superseded", "failed") for r in log.values()), log
    done = [r for r in log.values() if r.status == "finished" and r.t_motion is not None]
    assert done or all(r.status != "finished" for r in log.values())
    if not done:
        return
    last = max(done, key=lambda r: (r.t_motion, r.id))
    if not isinstance(last.request, Stop):
        # the last request walked to its own target, and its target is its reference + request
        # the engine stands still for a translation within its ε = 1 mm (LIP_MATH §3.3)
        assert math.dist(e.pose[:2], last.target_pose[:2]) <= EPS + 1e-9, (last, e.pose)
        assert ang_err(e.pose[2], last.target_pose[2]) < 0.1 * DEG
        if isinstance(last.request, Translate) and last.ref_pose is not None:
            goal = end_pose(last.ref_pose, [last.request])
            rel = relative(goal, last.target_pose)
            # a turn within 1e-9 rad is no turn (Translate.is_arc)
            assert math.hypot(rel[0], rel[1]) < 1e-9 and abs(rel[2]) <= 2e-9
