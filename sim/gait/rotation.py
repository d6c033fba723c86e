"""Turning pattern about a centre C = (x_C, 0) on the longitudinal axis (LIP_MATH §4).

Planned in a canonical frame where the turn is anticlockwise and the left foot leads; a clockwise
turn uses the mirrored frame (y → −y, LIP_MATH §4.1 "clockwise turns swap L and R"). Primitive 1
takes its real ZMP from eq (24) with ẏ from eq (26); every later primitive reflects the previous
real ZMP across the perpendicular bisector of the last foot segment (corrected cruise rule §4.5).

Step length of a turn about a centre   [ADD]
---------------------------------------------
The paper splits a turn by θmax alone (n = ⌈|Θ|/θmax⌉). About a centre C = (x_C, 0) the robot's
origin then advances a chord 2|x_C| sin(θ/2) [m] per step pair (θ the step angle), that is
|x_C| sin(θ/2) per primitive, where a translation advances at most ℓx (``max_step_x``). So
``plan_turn`` also takes n ≥ ⌈|Θ|/θ_x⌉ with θ_x = 2 asin(min(1, ℓx/|x_C|)), and each swing
then travels about 2ℓx, as in a translation (no limit at x_C = 0: a turn in place keeps the
paper's n). Checked: Rotate(−4.49 rad) about x_C = −0.755 m at θmax 52.8°, ℓx 0.12 m, z_G 0.15 m,
turn T_st 0.6 s (UI slider values) was planned in 5 steps of 51.4° with swings of 0.656 m (a
NAO leg is 0.20 m long); now in 15 steps of 17.1°, swings at most 0.225 m (2ℓx = 0.24 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sim.gait.errors import InfeasibleStep
from sim.gait.footsteps import FOOT_CLEARANCE, soles_overlap, zmp_in_sole
from sim.gait.frames import Frame, Point
from sim.gait.lip import lip_state, optimal_zmp
from sim.gait.params import GaitParams
from sim.gait.pattern import Stage, framed_footsteps
from sim.gait.segments import Nature, Segment, lip_segment, shift_segment, swing_pose
from sim.gait.translation import T_MAX, T_MIN, ZMP_MARGIN
from sim.gait.types import Footstep, Phase
from sim.sides import SIDES, Side

#: Largest number of steps a turn may be split into before it is declared infeasible.
MAX_TURN_STEPS = 64
#: Samples per swing in the plan's sole-clearance check.
SWING_CHECKS = 24
#: Grid [m] of the half widths w a wide-stance turn tries, narrowest first (LIP_MATH §4.1).
WIDTH_STEP = 0.005


def _rot(p: Point, c: Point, ang: float) -> Point:
    cs, sn = math.cos(ang), math.sin(ang)
    dx, dy = p[0] - c[0], p[1] - c[1]
    return (c[0] + cs * dx - sn * dy, c[1] + sn * dx + cs * dy)


def reflect_bisector(z: Point, p: Point, q: Point) -> Point:
    """σ(z): reflection of z across the perpendicular bisector of [p q] (LIP_MATH §4.5)."""
    ux, uy = q[0] - p[0], q[1] - p[1]
    n = math.hypot(ux, uy)
    ux, uy = ux / n, uy / n
    mx, my = 0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])
    d = (z[0] - mx) * ux + (z[1] - my) * uy
    return (z[0] - 2.0 * d * ux, z[1] - 2.0 * d * uy)


def first_turn_zmp(
    p1: Point, p2: Point, ydot: float, *, xc: float, T: float, tc: float, xg0: float = 0.0
) -> Point:
    """Real ZMP P*(1) = (u ẏ + v, r ẏ + s) [m] of the first turning primitive (eqs 22-24, fixed).

    Uses the corrected coefficient a = −y21 S/T_C and r = (−ag + ec)/Δ (LIP_MATH §4.3); y_C = 0.
    """
    C, S = math.cosh(T / tc), math.sinh(T / tc)
    x21, y21 = p2[0] - p1[0], p2[1] - p1[1]
    a = -y21 * S / tc
    b = x21 * S / tc
    c = -C * x21
    d = y21 * S * xg0 / tc
    e = (1.0 - C) * x21
    f = (1.0 - C) * y21
    g = tc * S * y21
    h = C * xg0 * x21 - xc * x21
    delta = a * f - b * e
    u = (-c * f + b * g) / delta
    v = (-d * f + b * h) / delta
    r = (-a * g + e * c) / delta
    s = (-a * h + d * e) / delta
    return (u * ydot + v, r * ydot + s)


def _uvrs(p1: Point, p2: Point, xc: float, T: float, tc: float) -> tuple[float, ...]:
    z0 = first_turn_zmp(p1, p2, 0.0, xc=xc, T=T, tc=tc)
    z1 = first_turn_zmp(p1, p2, 1.0, xc=xc, T=T, tc=tc)
    return z1[0] - z0[0], z0[0], z1[1] - z0[1], z0[1]


@dataclass(frozen=True)
class TurnPlan:
    """A feasible turn (canonical frame: anticlockwise, the left foot leads), all SI units.

    ``n`` steps of ``theta`` [rad] (> 0) in a stance of half width ``half_width`` w [m] (w = a:
    the paper's stance; w > a: the wide stance of LIP_MATH §4.1 with L0 = (0, w), R0 = (0, −w)).
    Start: a quintic to (``x_i0``, ``y_i0``) [m], a pre-step of ``T0`` [s] on L0, then primitive 1
    from the COM at (x_i0 + …, …) moving at ``ydot`` [m/s] with real ZMP ``zmp1``. ``end1`` is the
    ideal COM state (position, velocity) at the end of primitive 1, from which the cruise repeats
    rotated by θ every two primitives (§4.5 consequence 2); ``cruise_ydot`` is the lateral speed of
    that cruise at a parallel-feet boundary. ``close_from`` is the first closing primitive (wide
    stance only: the follower lands at −a, then the leader closes to +a); the last primitive lasts
    ``T_last`` [s]. ``footholds`` P(0..M) and ``yaws`` [rad] include the closing footholds.
    """

    n: int
    theta: float
    ydot: float
    T0: float
    y_i0: float
    zmp1: Point
    footholds: tuple[Point, ...]
    yaws: tuple[float, ...]
    half_width: float
    x_i0: float
    end1: tuple[Point, Point]
    cruise_ydot: float
    T_last: float
    close_from: int | None

    @property
    def wide(self) -> bool:
        """True if the turn opens its stance to ±w > ±a (and closes it at the end)."""
        return self.close_from is not None

    def duration(self, T: float, phase1_time: float) -> float:
        """Total time [s] from standstill to standstill: T1 + T(0) + (M−1)·T + T_last + T1."""
        return 2.0 * phase1_time + self.T0 + (len(self.footholds) - 2) * T + self.T_last


def turn_footholds(n: int, theta: float, xc: float, a: float) -> tuple[list[Point], list[float]]:
    """P(0) = L0, P(1) = R0, P(2j) = C + R(jθ)(L0 − C), P(2j+1) = C + R(jθ)(R0 − C) (§4.1)."""
    c = (xc, 0.0)
    P: list[Point] = [(0.0, a), (0.0, -a)]
    yaws = [0.0, 0.0]
    for j in range(1, n + 1):
        P += [_rot((0.0, a), c, j * theta), _rot((0.0, -a), c, j * theta)]
        yaws += [j * theta, j * theta]
    return P, yaws


def wide_turn_footholds(
    n: int, theta: float, xc: float, a: float, w: float
) -> tuple[list[Point], list[float]]:
    """Footholds of a wide-stance turn (§4.1 with L0 = (0, w), R0 = (0, −w) about C).

    P(0) = (0, a), P(1) = (0, −a) (the standing feet); P(2j) = C + R(jθ)((0, w) − C) for
    j = 1..n (the first leader step opens the stance); P(2j+1) = C + R(jθ)((0, −w) − C) for
    j < n; the last follower lands at P(2n+1) = C + R(nθ)((0, −a) − C) and the leader closes
    sideways to P(2n+2) = C + R(nθ)((0, a) − C), so the robot stands at ±a again.
    """
    c = (xc, 0.0)
    P: list[Point] = [(0.0, a), (0.0, -a)]
    yaws = [0.0, 0.0]
    for j in range(1, n + 1):
        P.append(_rot((0.0, w), c, j * theta))
        P.append(_rot((0.0, -(w if j < n else a)), c, j * theta))
        yaws += [j * theta, j * theta]
    P.append(_rot((0.0, a), c, n * theta))
    yaws.append(n * theta)
    return P, yaws


def swing_center(p: tuple[float, float, float], q: tuple[float, float, float], c: Point):
    """Arc centre of a swing from pose p to q: the turn centre if the yaw changes, else None
    (a closing step moves straight sideways)."""
    return c if abs(q[2] - p[2]) > 1e-12 else None


def _swings_clear(P: list[Point], yaws: list[float], xc: float, params: GaitParams) -> bool:
    """Every swing P(k−1) → P(k+1), sampled along the engine's own path (segments.swing_pose),
    keeps ``FOOT_CLEARANCE`` from the support sole P(k); the landed stances too."""
    L, W = params.sole_length, params.sole_width
    c = (xc, 0.0)
    for k in range(1, len(P) - 1):
        sup = (*P[k], yaws[k])
        a, b = (*P[k - 1], yaws[k - 1]), (*P[k + 1], yaws[k + 1])
        cen = swing_center(a, b, c)
        for i in range(SWING_CHECKS + 1):
            f = swing_pose(a, b, i / SWING_CHECKS, cen)
            if soles_overlap(sup, f, L, W, FOOT_CLEARANCE):
                return False
    return True


def _in_sole(z: Point, q: Point, yaw: float, params: GaitParams) -> bool:
    return zmp_in_sole(*z, (*q, yaw), params.sole_length, params.sole_width, margin=ZMP_MARGIN)


@lru_cache(maxsize=256)
def _transfer(T: float, tc: float) -> tuple[float, float, float, float, float, float]:
    """One axis of a LIP primitive of duration T as (x', v') = A (x, v) + b p (eqs 3-4)."""
    C, S = math.cosh(T / tc), math.sinh(T / tc)
    return C, tc * S, S / tc, C, 1.0 - C, -S / tc


#: ``_end_rows`` divides its row by this once the row grows past it (see there).
ROW_LIMIT = 1e100


def _end_rows(mats: list, row: tuple[float, float]) -> tuple[list[float], float, float, float]:
    """Back-propagate one row of the end state (position (1, 0) or velocity (0, 1)): its
    coefficients g_i on the ZMPs, g_i = row(A_m…A_{i+1}) b_i, row(A_m…A_1) on (x, v), and the
    common scale σ of the three.

    The row grows like e^{(t_end − t_i)/T_C}: over a long walk (past ~240 of the paper's steps,
    ΣT/T_C > 355) |g|² overflowed, and the minimum-norm rule then returned the supports
    themselves, so a 351-step walk's check passed a start whose executed ZMP (the ``HORIZON``
    solution, 6.8 cm off the sole centre) had to be clamped and the COM left for 1e17 m. So
    whenever the row passes ``ROW_LIMIT`` it is divided by it, and so are, in one pass at the
    end, the coefficients found before (σ ← σ / ROW_LIMIT; 1 when nothing was divided; those
    of the walk's last primitives then underflow to 0, their weight e^{−230}). A constraint
    row·(x, v)_end = k becomes, in this scale, ḡ·p = σk − r̄·(x, v): the minimum-norm solution
    does not change, nor anything under the limit (bit for bit)."""
    rx, rv = row
    m = len(mats)
    g = [0.0] * m
    level = [0] * m  # rescales done when g[i] was found; all are brought to the last at the end
    k = 0
    for i in range(m - 1, -1, -1):
        a11, a12, a21, a22, b1, b2 = mats[i]
        g[i] = rx * b1 + rv * b2
        level[i] = k
        rx, rv = rx * a11 + rv * a21, rx * a12 + rv * a22
        if abs(rx) > ROW_LIMIT or abs(rv) > ROW_LIMIT:
            rx, rv, k = rx / ROW_LIMIT, rv / ROW_LIMIT, k + 1
    if k:  # one pass (dividing the found ones at every rescale was O(m²): 4 s for 60k steps)
        for i in range(m):
            d = k - level[i]
            if d:
                g[i] = g[i] / ROW_LIMIT**d if d < 4 else 0.0  # 1e-400 underflows anyway
    return g, rx, rv, 1.0 / ROW_LIMIT**k if k < 4 else 0.0


def rest_zmps(
    c: Point,
    v: Point,
    supports: list[Point],
    durations: list[float],
    tc: float,
    *,
    at: tuple[Point, Point] | None = None,
) -> list[Point]:
    """Real ZMPs [m] of consecutive primitives that bring the COM from (c, v) to rest.

    Minimises Σ|P*(i) − P(i)|² subject to zero velocity at the end of the last primitive (one
    linear constraint g·p = h per axis, eqs 3-4), i.e. p = P + g (h − g·P)/|g|². The tail of
    the optimum is optimal for the remaining primitives, so re-solving at every boundary from
    the actual state gives the same ZMPs and cancels rounding. With one primitive of duration
    T(0) this is the rotation halt of §4.5 item 4 (ZMP c + T_C v/tanh(T(0)/T_C)).
    ``at`` = (point m, unit direction u) adds a third constraint, u·x_end = u·m: the COM comes
    to rest on the line through m normal to u (sim/gait/stepping.py section 1, "A stop over the
    feet"); the three constraints A p = h are met by p = P + Aᵀ(AAᵀ)⁻¹(h − A P). It needs two
    primitives or more.
    """
    mats = [_transfer(T, tc) for T in durations]
    gv, rvx, rvv, _ = _end_rows(mats, (0.0, 1.0))  # rest: the velocity row's k is 0
    end = (
        _rest_at(c, v, supports, mats=mats, gv=gv, rv=(rvx, rvv), at=at) if at is not None else None
    )
    if end is not None:
        return end
    out = []
    for ax in range(2):
        h = -(rvx * c[ax] + rvv * v[ax])
        pp = [q[ax] for q in supports]
        gg = sum(gi * gi for gi in gv)
        lam = (h - sum(gi * pi for gi, pi in zip(gv, pp, strict=True))) / gg
        out.append([pi + gi * lam for gi, pi in zip(gv, pp, strict=True)])
    return list(zip(out[0], out[1], strict=True))


def _rest_at(
    c: Point,
    v: Point,
    supports: list[Point],
    *,
    mats: list,
    gv: list[float],
    rv: tuple[float, float],
    at: tuple[Point, Point],
) -> list[Point] | None:
    """``rest_zmps`` with its ``at`` constraint; None where the three constraints are not
    independent (fewer than two primitives of non-zero duration)."""
    rvx, rvv = rv
    (mx, my), (ux, uy) = at
    gx, rxx, rxv, sx = _end_rows(mats, (1.0, 0.0))
    m = len(mats)
    zero = np.zeros(m)
    # the rows stay below ROW_LIMIT·e^{T/T_C} (_end_rows); were one to overflow to inf
    # (inf·0 = nan), the check below refuses it, without numpy's RuntimeWarning in the log
    with np.errstate(over="ignore", invalid="ignore"):
        A = np.array(
            [
                np.r_[gv, zero],
                np.r_[zero, gv],
                np.r_[ux * np.array(gx), uy * np.array(gx)],
            ]
        )
        h = np.array(
            [
                -(rvx * c[0] + rvv * v[0]),
                -(rvx * c[1] + rvv * v[1]),
                ux * (sx * mx - rxx * c[0] - rxv * v[0]) + uy * (sx * my - rxx * c[1] - rxv * v[1]),
            ]
        )
        scale = np.abs(A).max(axis=1)  # g_i grows like e^((t_end − t_i)/T_C): rows scaled to 1
    q = np.r_[[s[0] for s in supports], [s[1] for s in supports]]
    if not (np.all(np.isfinite(scale)) and np.all(scale > 0.0) and np.all(np.isfinite(h))):
        return None
    A, h = A / scale[:, None], h / scale
    M = A @ A.T
    if np.linalg.cond(M) > 1e12:
        return None
    p = q + A.T @ np.linalg.solve(M, h - A @ q)
    return [(float(p[i]), float(p[m + i])) for i in range(m)]


def _cruise(theta: float, xc: float, T: float, w: float, tc: float, *, clamp: bool):
    """Cruise of stance ±w: eq (26) ẏ, Th0 of eq (9) backwards (clamped to the §2.4 range if
    ``clamp``), eq (24) P*(1) and the end state of primitive 1 (§4.3-4.4). Returns
    (ẏ, T(0), P*(1), end state) or a reason string."""
    P1, P2 = (0.0, -w), _rot((0.0, w), (xc, 0.0), theta)
    u, v, r, s = _uvrs(P1, P2, xc, T, tc)
    ydot = -(u * (v - P1[0]) + r * (s - P1[1])) / (u * u + r * r)  # eq (26)
    th0 = -tc * ydot / w  # eq (9) backwards
    lo, hi = math.tanh(T_MIN / tc), math.tanh(T_MAX / tc)
    if not lo <= th0 <= hi:
        if not clamp:
            return "pre-step time T(0) outside its range"
        th0 = min(max(th0, lo), hi)
        ydot = -th0 * w / tc
    z = first_turn_zmp(P1, P2, ydot, xc=xc, T=T, tc=tc)
    x1, vx1 = lip_state(0.0, 0.0, z[0], T, tc)
    y1, vy1 = lip_state(0.0, ydot, z[1], T, tc)
    if vx1 * (P2[0] - P1[0]) + vy1 * (P2[1] - P1[1]) <= 0.0:
        return "end velocity points backward"
    return ydot, tc * math.atanh(th0), z, ((x1, y1), (vx1, vy1))


def _opening(end1: tuple[Point, Point], a: float, T: float, tc: float, hw: float):
    """Primitive 1 of a wide turn: support R0 = (0, −a), it must end in the cruise state
    ``end1`` exactly. Per axis x(T), v(T) of eqs (3)-(4) are linear in the start (x, ẋ) and the
    ZMP; in x the start velocity is 0 (the pre-step keeps x at rest), so x_i0 and x_P* follow; in
    y the ZMP is the ankle −a if the pre-step time T(0) = T_C artanh(T_C ẏ/(y − a)) of eq (9)
    lies in its range, else the nearest y_P* (within ``hw``) where it does. Returns
    (x_i0, start y, ẏ, P*(1), T(0)) or a reason string."""
    (xe, ye), (vxe, vye) = end1
    C, S = math.cosh(T / tc), math.sinh(T / tc)
    d = vxe * tc / S
    zx = xe - d * C
    x0 = zx + d
    # ẏ1 = A1 + B1 zy, y1 − a = A2 + B2 zy (inverse of the primitive, det = C² − S² = 1)
    A1, B1 = C * vye - (S / tc) * ye, S / tc
    A2, B2 = ye * C - tc * S * vye - a, 1.0 - C
    lo, hi = math.tanh(T_MIN / tc), math.tanh(T_MAX / tc)
    cands = [-a]
    for t in (lo, hi):
        den = tc * B1 - t * B2
        if abs(den) > 1e-15:
            cands.append((t * A2 - tc * A1) / den)
    best = None
    for zy in cands:
        if abs(zy + a) > hw + 1e-12:
            continue
        yd1, dy = A1 + B1 * zy, A2 + B2 * zy
        if dy >= 0.0:
            continue
        th0 = tc * yd1 / dy
        if not lo - 1e-12 <= th0 <= hi + 1e-12:
            continue
        if best is None or abs(zy + a) < abs(best[3][1] + a):
            best = (x0, dy + a, yd1, (zx, zy), tc * math.atanh(min(max(th0, lo), hi)))
    return best if best is not None else "opening primitive needs a pre-step out of range"


def _narrow_plan(n: int, theta: float, xc: float, *, T: float, params: GaitParams, clamp: bool):
    """The paper's turn (stance ±a, §4.1-4.5) in n steps, or a reason string."""
    a, tc = params.half_spacing, params.tc
    cr = _cruise(theta, xc, T, a, tc, clamp=clamp)
    if isinstance(cr, str):
        return cr
    ydot, T0, z, end1 = cr
    P, yaws = turn_footholds(min(n, 2), theta, xc, a)
    if not _in_sole(z, P[1], 0.0, params):
        return "real ZMP outside the sole"
    if not _swings_clear(P, yaws, xc, params):  # last: sampled swings, the costly check
        return "soles collide"
    C0 = math.cosh(T0 / tc)
    P, yaws = turn_footholds(n, theta, xc, a)
    return TurnPlan(
        n, theta, ydot, T0, (C0 - 1.0) / C0 * a, z, tuple(P), tuple(yaws), a, 0.0, end1, ydot,
        T0, None,
    )  # fmt: skip


def _wide_plan(n: int, theta: float, xc: float, *, T: float, params: GaitParams, clamp: bool):
    """The narrowest wide-stance turn in n steps: w from a + ``WIDTH_STEP`` up to
    ``turn_half_spacing`` (inclusive) in steps of ``WIDTH_STEP``; else the last reason string."""
    a, wmax = params.half_spacing, params.turn_half_spacing
    k = 1
    reason = "no width"
    while True:
        w = min(a + k * WIDTH_STEP, wmax)
        plan = _wide_plan_w(n, theta, xc, T=T, params=params, clamp=clamp, w=w)
        if isinstance(plan, TurnPlan) or w >= wmax:
            return plan
        reason = plan
        k += 1
    return reason


def _wide_plan_w(
    n: int, theta: float, xc: float, *, T: float, params: GaitParams, clamp: bool, w: float
):
    """A wide-stance turn (±w, :func:`wide_turn_footholds`) in n steps, or a reason string.

    Cruise: eqs (24)-(26) for the stance ±w. Opening: :func:`_opening` reaches the cruise state
    exactly, so from primitive 2 on the pattern is the ±w cruise of §4.5. Closing: the follower
    lands at −a and the leader steps to +a, with ZMPs from :func:`rest_zmps`; the last
    primitive lasts the cruise's T(0), as in the rotation halt (§4.5 item 4).
    """
    a, tc = params.half_spacing, params.tc
    cr = _cruise(theta, xc, T, w, tc, clamp=clamp)
    if isinstance(cr, str):
        return cr + " (wide stance)"
    ydot_w, T0w, zw, end1 = cr
    if not _in_sole(zw, (0.0, -w), 0.0, params):
        return "real ZMP outside the sole (wide stance)"
    op = _opening(end1, a, T, tc, 0.5 * params.sole_width - ZMP_MARGIN)
    if isinstance(op, str):
        return op
    x0, y1, yd1, z1, T0 = op
    if not (_in_sole(z1, (0.0, -a), 0.0, params) and abs(x0) < 0.5 * params.sole_length):
        return "opening ZMP outside the sole"
    if not _in_sole((x0, a), (0.0, a), 0.0, params):
        return "pre-step ZMP outside the sole"
    # closing from the state after the first leader step (every later one is a rotated copy)
    P1, yaws1 = wide_turn_footholds(1, theta, xc, a, w)
    zs = rest_zmps(*end1, P1[2:], [T, T, T0w], tc)
    if not all(_in_sole(z, q, yw, params) for z, q, yw in zip(zs, P1[2:], yaws1[2:], strict=True)):
        return "closing ZMP outside the sole"
    # last: the sampled swings cost ~100 times the closed-form checks above
    for m in sorted({1, min(n, 3)}):
        if not _swings_clear(*wide_turn_footholds(m, theta, xc, a, w), xc, params):
            return "soles collide (wide stance)"
    C0 = math.cosh(T0 / tc)
    P, yaws = wide_turn_footholds(n, theta, xc, a, w)
    return TurnPlan(
        n, theta, yd1, T0, a + (y1 - a) / C0, z1, tuple(P), tuple(yaws), w, x0, end1, ydot_w,
        T0w, 2 * n,
    )  # fmt: skip


@lru_cache(maxsize=512)
def plan_turn(angle: float, xc: float, T: float, params: GaitParams) -> TurnPlan:
    """Split a turn of ``angle`` [rad] about (xc, 0) into the fewest feasible steps (§4.4).

    For each step count n from max(⌈|angle|/θmax⌉, ⌈|angle|/θ_x⌉) up (θ_x the step angle whose
    advance about the centre is ℓx, module docstring), the paper's stance ±a is tried first (it
    has no closing step), then the wide stance ±w of ``turn_foot_spacing`` (:func:`_wide_plan`).
    A plan is feasible when 0 < Th0 < 1 (or, in a second pass, the clamped ẏ of §4.4 still
    works), the end velocity of primitive 1 points forward along the segment (§4.2), every real
    ZMP lies in its support sole (``ZMP_MARGIN`` inside), the pre-step time lies in its range
    and every swing keeps ``FOOT_CLEARANCE`` from the support sole. Raises ``InfeasibleStep`` if
    no count up to ``MAX_TURN_STEPS`` works. Pure, so cached: the engine checks a turn when it
    is requested and plans it again when it starts.
    """
    th_abs = abs(angle)
    if th_abs < 1e-9:
        raise InfeasibleStep("turn angle is zero")
    # 1e-6: an angle rounded to 1e-6 rad (the planner's estimate cache) keeps its step count
    n0 = max(1, math.ceil(th_abs / params.max_step_turn - 1e-6))
    if abs(xc) > params.max_step_x:  # the origin's advance per primitive ≤ ℓx (module docstring)
        n0 = max(n0, math.ceil(th_abs / (2.0 * math.asin(params.max_step_x / abs(xc))) - 1e-6))
    if n0 > MAX_TURN_STEPS:
        raise InfeasibleStep(
            f"turn of {math.degrees(angle):.1f} deg about x_C={xc:+.3f} m needs {n0} steps "
            f"(θmax {math.degrees(params.max_step_turn):.1f} deg, ℓx {params.max_step_x:g} m "
            f"about the centre), more than {MAX_TURN_STEPS}"
        )
    wide = params.turn_foot_spacing > params.foot_spacing
    reasons = []
    for clamp in (False, True):
        for n in range(n0, MAX_TURN_STEPS + 1):
            for planner in (_narrow_plan, _wide_plan) if wide else (_narrow_plan,):
                plan = planner(n, th_abs / n, xc, T=T, params=params, clamp=clamp)
                if isinstance(plan, TurnPlan):
                    return plan
                reasons.append(f"{n} steps: {plan}")
    raise InfeasibleStep(
        f"turn of {math.degrees(angle):.1f} deg about x_C={xc:+.3f} m is infeasible: "
        + "; ".join(reasons[-3:])
    )


def _sides(m: int) -> list[Side]:
    """Canonical side of footholds P(0..m−1): even = left (leader), odd = right (§4.1)."""
    return [SIDES[i % 2] for i in range(m)]


class RotationPattern:
    """Re-entrant turn (LIP_MATH §4, §5): start-shift → pre-step → primitives → last → end-shift.

    Paper stance (``plan.wide`` False): 2n primitives, then the last primitive with its ZMP on the
    follower ankle for exactly T(0) (§4.5 item 4). Wide stance: primitive 1 opens the stance to
    ±w (:func:`_opening`), the cruise is the ±w pattern of §4.5, and the closing primitives (the
    follower lands at −a, the leader steps to +a) and the last one, on the leader, take their
    ZMPs from :func:`rest_zmps`, re-solved at each boundary from the actual state.
    """

    nature = Nature.ROTATE

    def __init__(self, params: GaitParams, frame: Frame, plan: TurnPlan, T: float, xc: float):
        self.p, self.frame, self.plan, self.T, self.tc = params, frame, plan, T, params.tc
        self.center = (xc, 0.0)
        self.P = list(plan.footholds)
        self.yaws = list(plan.yaws)
        self.sides = _sides(len(self.P))
        self.stage = Stage.START_SHIFT
        self.k = 1
        self.zmp = plan.zmp1
        self.M = len(self.P) - 1
        self.close_from = plan.close_from if plan.close_from is not None else self.M

    def _pose(self, i: int) -> tuple[float, float, float]:
        return (self.P[i][0], self.P[i][1], self.yaws[i])

    def _feet(self, k: int, swing_to: int | None = None) -> tuple[tuple, tuple]:
        d = {self.sides[k]: self._pose(k), self.sides[k - 1]: self._pose(k - 1)}
        if swing_to is not None:
            d[self.sides[swing_to]] = self._pose(swing_to)
        return d[Side.LEFT], d[Side.RIGHT]

    def _swing_segment(self, phase: Phase, t0: float, c: Point, v: Point, z: Point) -> Segment:
        """Primitive k: support P(k), the other foot swings P(k−1) → P(k+1)."""
        k, p = self.k, self.p
        cen = swing_center(self._pose(k - 1), self._pose(k + 1), self.center)
        return lip_segment(
            self.frame, phase, t0, self.T, support=self.sides[k], zmp_desired=self.P[k], c0=c,
            v0=v, zmp=z, feet0=self._feet(k), feet1=self._feet(k, k + 1),
            swing=self.sides[k - 1], height=p.swing_height, tc=self.tc, arc_center=cen,
            nature=Nature.ROTATE,
        )  # fmt: skip

    def _advance(self) -> None:
        self.k += 1
        if self.k == self.M:
            self.stage = Stage.LAST
        elif self.k >= self.close_from:
            self.stage = Stage.CLOSE

    def next_segment(self, state: tuple[float, float, float, float], t0: float) -> Segment | None:
        f, p, tc, plan = self.frame, self.p, self.tc, self.plan
        c = f.to_local((state[0], state[1]))
        v = f.vec_to_local((state[2], state[3]))
        match self.stage:
            case Stage.START_SHIFT:
                self.stage = Stage.PRE_STEP
                return shift_segment(
                    f, Phase.TURN_START_SHIFT, t0, p.turn_phase1_time, c0=c,
                    c1=(plan.x_i0, plan.y_i0), feet=self._feet(1), tc=tc, nature=Nature.ROTATE,
                )  # fmt: skip
            case Stage.PRE_STEP:
                self.stage = Stage.STEP
                L0 = self.P[0]
                feet = self._feet(1)
                return lip_segment(
                    f, Phase.TURN_PRE_STEP, t0, plan.T0, support=Side.LEFT, zmp_desired=L0, c0=c,
                    v0=v, zmp=(c[0], L0[1]), feet0=feet, feet1=feet, tc=tc, nature=Nature.ROTATE,
                )  # fmt: skip
            case Stage.STEP:
                if self.k >= 2:
                    self.zmp = self._feedback_zmp(self.k, c, v)
                seg = self._swing_segment(Phase.TURN_STEP, t0, c, v, self.zmp)
                self._advance()
                return seg
            case Stage.CLOSE:
                ks = range(self.k, self.M + 1)
                durs = [self.T] * (self.M - self.k) + [plan.T_last]
                self.zmp = rest_zmps(c, v, [self.P[i] for i in ks], durs, tc)[0]
                seg = self._swing_segment(Phase.TURN_CLOSE_STEP, t0, c, v, self.zmp)
                self._advance()
                return seg
            case Stage.LAST:
                self.stage = Stage.END_SHIFT
                k = self.k
                q = self.P[k]
                feet = self._feet(k)
                # = the follower ankle in exact arithmetic (§4.5 item 4); solving v(T_last) = 0
                # per axis removes the rounding accumulated over the primitives (rest_zmps, one
                # primitive)
                z = rest_zmps(c, v, [q], [plan.T_last], tc)[0]
                return lip_segment(
                    f, Phase.TURN_LAST_STEP, t0, plan.T_last, support=self.sides[k], zmp_desired=q,
                    c0=c, v0=v, zmp=z, feet0=feet, feet1=feet, tc=tc, nature=Nature.ROTATE,
                )  # fmt: skip
            case Stage.END_SHIFT:
                self.stage = Stage.DONE
                k = self.k
                mid = (
                    0.5 * (self.P[k][0] + self.P[k - 1][0]),
                    0.5 * (self.P[k][1] + self.P[k - 1][1]),
                )
                return shift_segment(
                    f, Phase.TURN_END_SHIFT, t0, p.turn_phase1_time, c0=c, c1=mid,
                    feet=self._feet(k), tc=tc, nature=Nature.ROTATE, v0=v,
                )  # fmt: skip
            case _:
                return None

    def _nominal_end(self, k: int) -> tuple[Point, Point]:
        """Ideal COM state at the end of primitive k of the cruise (stance ±w): the start (k even)
        or end (k odd) of its primitive 1 rotated by ⌊k/2⌋θ about C (LIP_MATH §4.5, consequence
        2). The cruise's primitive 1 starts at the origin moving at ``cruise_ydot``."""
        j = k // 2
        pos, vel = ((0.0, 0.0), (0.0, self.plan.cruise_ydot)) if k % 2 == 0 else self.plan.end1
        ang = j * self.plan.theta
        cs, sn = math.cos(ang), math.sin(ang)
        return _rot(pos, self.center, ang), (cs * vel[0] - sn * vel[1], sn * vel[0] + cs * vel[1])

    def _feedback_zmp(self, k: int, c: Point, v: Point) -> Point:
        """Real ZMP of primitive k ≥ 2: eq (17) per axis towards the ideal end state.

        From the ideal start state this is exactly σ_{k−1}(P*(k−1)), the corrected mirror rule
        (§4.5); from the actual state it also cancels the rounding errors that the unstable
        pendulum would otherwise amplify by e^{T/T_C} per primitive.
        """
        pos, vel = self._nominal_end(k)
        p, T, tc = self.p, self.T, self.tc
        return (
            optimal_zmp(c[0], v[0], pos[0], vel[0], T=T, tc=tc, alpha=p.alpha, beta=p.beta),
            optimal_zmp(c[1], v[1], pos[1], vel[1], T=T, tc=tc, alpha=p.alpha, beta=p.beta),
        )

    def can_halt(self) -> bool:
        """True at a boundary where the turn can start its halt (§5 table).

        Paper stance: when the follower just landed (parallel feet, k odd ≥ 3). Wide stance: when
        the leader just landed (k even ≥ 2), so that the follower's next step closes the stance.
        """
        if self.stage is not Stage.STEP or self.k >= self.close_from:
            return False
        if self.plan.wide:
            return self.k >= 2 and self.k % 2 == 0
        return self.k >= 3 and self.k % 2 == 1

    def halt(self) -> None:
        """Stop with parallel feet at the normal spacing, at the angle reached so far.

        Paper stance: the last primitive on the follower (§4.5 item 4). Wide stance: the follower
        lands at −a and the leader closes to +a at the current step's angle, then the last
        primitive on the leader.
        """
        if not self.can_halt():
            return
        k = self.k
        if self.plan.wide:
            a, j = self.p.half_spacing, k // 2
            ang = j * self.plan.theta
            self.P = self.P[: k + 1] + [
                _rot((0.0, -a), self.center, ang),
                _rot((0.0, a), self.center, ang),
            ]
            self.yaws = self.yaws[: k + 1] + [ang, ang]
            self.M = k + 2
            self.close_from = k
            self.stage = Stage.CLOSE
        else:
            self.P = self.P[: k + 1]
            self.yaws = self.yaws[: k + 1]
            self.M = k
            self.close_from = k
            self.stage = Stage.LAST
        self.sides = _sides(len(self.P))

    @property
    def halting(self) -> bool:
        return self.stage in (Stage.CLOSE, Stage.LAST, Stage.END_SHIFT, Stage.DONE)

    def can_replan(self) -> bool:
        return False

    def planned_footsteps(self, t_boundary: float) -> list[Footstep]:
        """Future footholds, with estimated landing times (``WalkPattern``)."""
        out: list[tuple[Side, Point, float, float]] = []
        if self.stage in (Stage.START_SHIFT, Stage.PRE_STEP):
            t = t_boundary + (self.p.turn_phase1_time if self.stage is Stage.START_SHIFT else 0.0)
            t += self.plan.T0
            first = 2
        elif self.stage in (Stage.STEP, Stage.CLOSE):
            t, first = t_boundary, self.k + 1
        else:
            return out
        for i in range(first, len(self.P)):
            t += self.T
            out.append((self.sides[i], self.P[i], self.yaws[i], t))
        return framed_footsteps(self.frame, out)
