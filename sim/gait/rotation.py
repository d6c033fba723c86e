"""Turning pattern about a centre C = (x_C, 0) on the longitudinal axis (LIP_MATH §4).

Planned in a canonical frame where the turn is anticlockwise and the left foot leads; a clockwise
turn uses the mirrored frame (y → −y, LIP_MATH §4.1 "clockwise turns swap L and R"). Primitive 1
takes its real ZMP from eq (24) with ẏ from eq (26); every later primitive reflects the previous
real ZMP across the perpendicular bisector of the last foot segment (corrected cruise rule §4.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.gait.errors import InfeasibleStep
from sim.gait.footsteps import FOOT_CLEARANCE, soles_overlap
from sim.gait.frames import Frame
from sim.gait.lip import lip_state, optimal_zmp
from sim.gait.params import GaitParams
from sim.gait.segments import Segment, lip_segment, shift_segment
from sim.gait.translation import T_MAX, T_MIN, ZMP_MARGIN

Point = tuple[float, float]
#: Largest number of steps a turn may be split into before it is declared infeasible.
MAX_TURN_STEPS = 64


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
    p1: Point, p2: Point, ydot: float, xc: float, T: float, tc: float, xg0: float = 0.0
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
    z0 = first_turn_zmp(p1, p2, 0.0, xc, T, tc)
    z1 = first_turn_zmp(p1, p2, 1.0, xc, T, tc)
    return z1[0] - z0[0], z0[0], z1[1] - z0[1], z0[1]


@dataclass(frozen=True)
class TurnPlan:
    """A feasible turn: ``n`` steps of ``theta`` [rad] (canonical, > 0), lateral speed ``ydot``
    [m/s] at the start of primitive 1, pre-step time ``T0`` [s], phase-1 COM offset ``y_i0`` [m],
    first real ZMP ``zmp1`` and footholds P(0..2n+1) (canonical frame)."""

    n: int
    theta: float
    ydot: float
    T0: float
    y_i0: float
    zmp1: Point
    footholds: tuple[Point, ...]
    yaws: tuple[float, ...]


def turn_footholds(n: int, theta: float, xc: float, a: float) -> tuple[list[Point], list[float]]:
    """P(0) = L0, P(1) = R0, P(2j) = C + R(jθ)(L0 − C), P(2j+1) = C + R(jθ)(R0 − C) (§4.1)."""
    c = (xc, 0.0)
    P: list[Point] = [(0.0, a), (0.0, -a)]
    yaws = [0.0, 0.0]
    for j in range(1, n + 1):
        P += [_rot((0.0, a), c, j * theta), _rot((0.0, -a), c, j * theta)]
        yaws += [j * theta, j * theta]
    return P, yaws


def _collision_free(P: list[Point], yaws: list[float], params: GaitParams) -> bool:
    """Soles of consecutive footholds (and the swing arc of the first two swings) keep clearance."""
    L, W = params.sole_length, params.sole_width
    checks = [(0, 1), (1, 2), (2, 3)]
    for i, j in checks:
        if soles_overlap((*P[i], yaws[i]), (*P[j], yaws[j]), L, W, FOOT_CLEARANCE):
            return False
    return True


def plan_turn(angle: float, xc: float, T: float, params: GaitParams) -> TurnPlan:
    """Split a turn of ``angle`` [rad] about (xc, 0) into the fewest feasible steps (§4.4).

    A step count is feasible when 0 < Th0 < 1 (or the clamped ẏ of §2.4 still works), the end
    velocity of primitive 1 points forward along P(1)P(2) (§4.2), the real ZMP lies inside the
    support sole, and the soles keep ``FOOT_CLEARANCE``. Raises ``InfeasibleStep`` if no count
    up to ``MAX_TURN_STEPS`` works.
    """
    th_abs = abs(angle)
    if th_abs < 1e-9:
        raise InfeasibleStep("turn angle is zero")
    tc = params.tc
    a = params.half_spacing
    C, S = math.cosh(T / tc), math.sinh(T / tc)
    hl = 0.5 * params.sole_length - ZMP_MARGIN
    hw = 0.5 * params.sole_width - ZMP_MARGIN
    n0 = max(1, math.ceil(th_abs / params.max_step_turn - 1e-9))
    reasons = []
    # first pass: Th0 inside its domain (eq 26 optimum); second pass: clamped ẏ (§4.4)
    for allow_clamp, n in [(c, n) for c in (False, True) for n in range(n0, MAX_TURN_STEPS + 1)]:
        theta = th_abs / n
        P, yaws = turn_footholds(n, theta, xc, a)
        if not _collision_free(P, yaws, params):
            reasons.append(f"{n} steps: soles collide")
            continue
        u, v, r, s = _uvrs(P[1], P[2], xc, T, tc)
        ydot = -(u * (v - P[1][0]) + r * (s - P[1][1])) / (u * u + r * r)  # eq (26)
        th0 = -tc * ydot / a  # eq (9) backwards
        lo, hi = math.tanh(T_MIN / tc), math.tanh(T_MAX / tc)
        if not lo <= th0 <= hi:
            if not allow_clamp:
                continue
            th0 = min(max(th0, lo), hi)
            ydot = -th0 * a / tc
        T0 = tc * math.atanh(th0)
        z = first_turn_zmp(P[1], P[2], ydot, xc, T, tc)
        vxf = (S / tc) * (0.0 - z[0])
        vyf = C * ydot - (S / tc) * z[1]
        fwd = vxf * (P[2][0] - P[1][0]) + vyf * (P[2][1] - P[1][1])
        if fwd <= 0.0:
            reasons.append(f"{n} steps: end velocity points backward")
            continue
        if abs(z[0] - P[1][0]) > hl or abs(z[1] - P[1][1]) > hw:
            reasons.append(f"{n} steps: real ZMP outside the sole")
            continue
        C0 = math.cosh(T0 / tc)
        y_i0 = (C0 - 1.0) / C0 * a  # eq (8)
        return TurnPlan(n, theta, ydot, T0, y_i0, z, tuple(P), tuple(yaws))
    raise InfeasibleStep(
        f"turn of {math.degrees(angle):.1f} deg about x_C={xc:+.3f} m is infeasible: "
        + "; ".join(reasons[-3:])
    )


class RotationPattern:
    """Re-entrant turn (LIP_MATH §4, §5): start-shift → pre-step → 2n primitives → last → end-shift.

    The last primitive has its ZMP on the follower ankle and lasts exactly T(0) (§4.5 item 4).
    """

    nature = "rotate"

    def __init__(self, params: GaitParams, frame: Frame, plan: TurnPlan, T: float, xc: float):
        self.p, self.frame, self.plan, self.T, self.tc = params, frame, plan, T, params.tc
        self.center = (xc, 0.0)
        self.P = list(plan.footholds)
        self.yaws = list(plan.yaws)
        self.sides = ["left" if i % 2 == 0 else "right" for i in range(len(self.P))]
        self.stage = "start-shift"
        self.k = 1
        self.zmp = plan.zmp1
        self.M = len(self.P) - 1
        z = plan.zmp1
        x1, vx1 = lip_state(0.0, 0.0, z[0], T, self.tc)
        y1, vy1 = lip_state(0.0, plan.ydot, z[1], T, self.tc)
        self._end1 = ((x1, y1), (vx1, vy1))

    def _pose(self, i: int) -> tuple[float, float, float]:
        return (self.P[i][0], self.P[i][1], self.yaws[i])

    def _feet(self, k: int, swing_to: int | None = None) -> tuple[tuple, tuple]:
        d = {self.sides[k]: self._pose(k), self.sides[k - 1]: self._pose(k - 1)}
        if swing_to is not None:
            d[self.sides[swing_to]] = self._pose(swing_to)
        return d["left"], d["right"]

    def next_segment(self, state: tuple[float, float, float, float], t0: float) -> Segment | None:
        f, p, tc, plan = self.frame, self.p, self.tc, self.plan
        c = f.to_local((state[0], state[1]))
        v = f.vec_to_local((state[2], state[3]))
        if self.stage == "start-shift":
            self.stage = "pre-step"
            return shift_segment(
                f, "turn-start-shift", t0, p.phase1_time, c, (c[0], plan.y_i0), self._feet(1), tc,
                "rotate",
            )  # fmt: skip
        if self.stage == "pre-step":
            self.stage = "step"
            L0 = self.P[0]
            feet = self._feet(1)
            return lip_segment(
                f, "turn-pre-step", t0, plan.T0, "left", L0, c, v, (c[0], L0[1]), feet, feet, None,
                0.0, tc, None, "rotate",
            )  # fmt: skip
        if self.stage == "step":
            k = self.k
            if k >= 2:
                self.zmp = self._feedback_zmp(k, c, v)
            seg = lip_segment(
                f, "turn-step", t0, self.T, self.sides[k], self.P[k], c, v, self.zmp,
                self._feet(k), self._feet(k, k + 1), self.sides[k - 1], p.swing_height, tc,
                self.center, "rotate",
            )  # fmt: skip
            self.k += 1
            if self.k == self.M:
                self.stage = "last"
            return seg
        if self.stage == "last":
            self.stage = "end-shift"
            k = self.k
            q = self.P[k]
            feet = self._feet(k)
            # = the follower ankle in exact arithmetic (§4.5 item 4); solving v(T0) = 0 per axis
            # removes the rounding accumulated by the mirror rule over many primitives
            g = tc / math.tanh(plan.T0 / tc)
            z = (c[0] + g * v[0], c[1] + g * v[1])
            return lip_segment(
                f, "turn-last-step", t0, plan.T0, self.sides[k], q, c, v, z, feet, feet, None, 0.0,
                tc, None, "rotate",
            )  # fmt: skip
        if self.stage == "end-shift":
            self.stage = "done"
            k = self.k
            mid = (0.5 * (self.P[k][0] + self.P[k - 1][0]), 0.5 * (self.P[k][1] + self.P[k - 1][1]))
            return shift_segment(
                f, "turn-end-shift", t0, p.phase1_time, c, mid, self._feet(k), tc, "rotate", v
            )
        return None

    def _nominal_end(self, k: int) -> tuple[Point, Point]:
        """Ideal COM state at the end of primitive k: the start (k even) or end (k odd) of
        primitive 1 rotated by ⌊k/2⌋θ about C (LIP_MATH §4.5, consequence 2)."""
        j = k // 2
        pos, vel = ((0.0, 0.0), (0.0, self.plan.ydot)) if k % 2 == 0 else self._end1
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
            optimal_zmp(c[0], v[0], pos[0], vel[0], T, tc, p.alpha, p.beta),
            optimal_zmp(c[1], v[1], pos[1], vel[1], T, tc, p.alpha, p.beta),
        )

    def can_halt(self) -> bool:
        """At a parallel-feet boundary (the follower just landed) the turn can stop (§5 table)."""
        return self.stage == "step" and self.k >= 3 and self.k % 2 == 1

    def halt(self) -> None:
        """Stop after the feet became parallel: last primitive on the follower (§4.5 item 4)."""
        if self.can_halt():
            self.P = self.P[: self.k + 1]
            self.yaws = self.yaws[: self.k + 1]
            self.sides = self.sides[: self.k + 1]
            self.M = self.k
            self.stage = "last"

    @property
    def halting(self) -> bool:
        return self.stage in ("last", "end-shift", "done")

    def can_replan(self) -> bool:
        return False

    def planned(self, t_boundary: float) -> list[tuple[str, Point, float, float]]:
        """Future footholds: (local side, local point, local yaw, estimated landing time)."""
        out = []
        if self.stage in ("start-shift", "pre-step"):
            t = t_boundary + (self.p.phase1_time if self.stage == "start-shift" else 0.0)
            t += self.plan.T0
            first = 2
        elif self.stage == "step":
            t, first = t_boundary, self.k + 1
        else:
            return out
        for i in range(first, len(self.P)):
            t += self.T
            out.append((self.sides[i], self.P[i], self.yaws[i], t))
        return out
