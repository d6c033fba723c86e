"""Shared checks for the gait tests: run an engine and verify continuity, soles and closed form."""

from __future__ import annotations

import math

from sim.gait import GaitParams, GaitSample, WalkEngine
from sim.gait.footsteps import soles_overlap, zmp_in_sole
from sim.gait.lip import lip_state
from sim.gait.segments import Segment

P = GaitParams()


def foot3(f) -> tuple[float, float, float]:
    return (float(f[0]), float(f[1]), float(f[3]))


def run_collect(engine: WalkEngine, until: float | None = None, max_time: float = 120.0):
    """Step until standing (or engine time ``until``); returns (samples, distinct segments)."""
    samples: list[GaitSample] = []
    segs: list[Segment] = []
    t_end = engine.t + max_time
    while engine.t < t_end:
        if until is None and engine.is_standing:
            break
        if until is not None and engine.t >= until - 1e-9:
            break
        samples.append(engine.step())
        seg = engine.segment
        if seg is not None and (not segs or segs[-1] is not seg):
            segs.append(seg)
    return samples, segs


def check_closed_form(samples: list[GaitSample], segs: list[Segment], tol: float = 1e-9) -> None:
    """Every sample inside a LIP primitive equals eqs (3)-(4) evaluated from the primitive start."""
    by_t = sorted(segs, key=lambda s: s.t0)
    i = 0
    for s in samples:
        if s.phase == "stand":
            continue
        while i + 1 < len(by_t) and s.t > by_t[i].t_end + 1e-9:
            i += 1
        seg = by_t[i]
        if seg.kind != "lip":
            continue
        tau = s.t - seg.t0
        x, vx = lip_state(seg.c0[0], seg.v0[0], seg.zmp[0], tau, P.tc)
        y, vy = lip_state(seg.c0[1], seg.v0[1], seg.zmp[1], tau, P.tc)
        assert abs(s.com[0] - x) < tol and abs(s.com[1] - y) < tol, (s, x, y)
        assert abs(s.com_vel[0] - vx) < tol and abs(s.com_vel[1] - vy) < tol, (s, vx, vy)
        assert abs(s.zmp_lip[0] - seg.zmp[0]) < tol and abs(s.zmp_lip[1] - seg.zmp[1]) < tol


def check_continuity(segs: list[Segment], tol: float = 1e-9) -> None:
    """COM position and velocity continuous across every boundary; no gaps in time."""
    for a, b in zip(segs, segs[1:], strict=False):
        if abs(a.t_end - b.t0) > 1e-12:
            continue  # a standstill lies between the two patterns (checked by the shifts' rest)
        x, y, vx, vy = a.end_state()
        assert abs(x - b.c0[0]) < tol and abs(y - b.c0[1]) < tol, (a.phase, b.phase)
        assert abs(vx - b.v0[0]) < tol and abs(vy - b.v0[1]) < tol, (a.phase, b.phase, vx, vy)
        la, ra = a.feet(a.T)
        lb, rb = b.feet(0.0)
        for fa, fb in ((la, lb), (ra, rb)):
            assert max(abs(u - v) for u, v in zip(fa, fb, strict=True)) < 1e-9, (a.phase, b.phase)


def check_samples(
    samples: list[GaitSample], zmp_in_support: bool = True, max_speed: float = 0.6
) -> None:
    """Feet keep a sole clearance; the LIP ZMP is inside the support sole in single support;
    sample times are evenly spaced by T_s; COM position changes at most ``max_speed``·T_s
    between samples (0.6 m/s: faster than any default-gait walk)."""
    for a, b in zip(samples, samples[1:], strict=False):
        assert abs(b.t - a.t - P.sample_time) < 1e-9
        assert math.dist(a.com[:2], b.com[:2]) < max_speed * P.sample_time + 1e-9
    for s in samples:
        assert not soles_overlap(
            foot3(s.left_foot), foot3(s.right_foot), P.sole_length, P.sole_width, 0.004
        ), s
        assert s.left_foot[2] >= 0.0 and s.right_foot[2] >= 0.0
        if zmp_in_support and s.support in ("left", "right"):
            f = s.left_foot if s.support == "left" else s.right_foot
            assert f[2] == 0.0, s
            assert zmp_in_sole(*s.zmp_lip, foot3(f), P.sole_length, P.sole_width), s


def check_standing(engine: WalkEngine, samples: list[GaitSample]) -> None:
    """At rest with the COM over the feet mid-point and parallel feet 2a apart."""
    last = samples[-1]
    assert engine.is_standing
    assert math.hypot(*last.com_vel[:2]) < 1e-9
    lf, rf = last.left_foot, last.right_foot
    assert abs(((lf[3] - rf[3] + math.pi) % (2 * math.pi)) - math.pi) < 1e-9
    assert abs(math.dist(lf[:2], rf[:2]) - P.foot_spacing) < 1e-6
    mid = (0.5 * (lf[0] + rf[0]), 0.5 * (lf[1] + rf[1]))
    assert math.dist(mid, last.com[:2]) < 1e-9


def check_walk(
    engine: WalkEngine,
    samples: list[GaitSample],
    segs: list[Segment],
    *,
    closed_form: bool = True,
    max_speed: float = 0.6,
) -> None:
    """The checks every engine walk passes: continuity, the closed form (off for a gait whose
    T_C is not the default's), the samples' clearance, ZMP and speed, and the standing end."""
    check_continuity(segs)
    if closed_form:
        check_closed_form(samples, segs)
    check_samples(samples, max_speed=max_speed)
    check_standing(engine, samples)


def ang_err(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def com_off_feet(engine: WalkEngine) -> float:
    """Distance [m] of the engine's LIP COM from the mid-point of its two feet."""
    c, (left, right) = engine.com_state, engine.feet
    return math.hypot(c[0] - 0.5 * (left[0] + right[0]), c[1] - 0.5 * (left[1] + right[1]))


def com_off_feet_to_rest(engine: WalkEngine, worst: float = 0.0, max_ticks: int = 20000) -> float:
    """Step until the engine stands with nothing requested (at most ``max_ticks``); the largest
    :func:`com_off_feet` [m] on the way, or ``worst`` if that was larger."""
    for _ in range(max_ticks):
        engine.step()
        worst = max(worst, com_off_feet(engine))
        if (
            engine.is_standing
            and engine.active_request_id is None
            and engine.pending_request_id is None
        ):
            break
    return worst
