"""Translation walking pattern: start, cruise, halt, same-nature re-planning (LIP_MATH §2-3, §5).

The pattern is planned in the standing-feet frame of the walk start (x forward, y left; the feet
yaw stays constant during a translation). Primitive n has its support foot on foothold P(n) and
swings the other foot from P(n−1) to P(n+1). Each primitive is fixed at its start from the actual
COM state, so position and velocity are continuous at every boundary by construction.

A start faster than the sole allows   [ADD: LIP_MATH §2.4 fallback, "lengthen T_st^(1)"]
------------------------------------------------------------------------------------------
The first primitive (LIP_MATH §2.4, "x during phase 3") leaves rest above x_P(1) = 0 towards
(x_P(1) + x_P(2))/2 at the cruise speed; eq (17) then puts its real ZMP at
x_P*(1) = −ℓx/(2(C − 1)), C = cosh(T_st/T_C), behind the ankle, where the sole allows 7.5 cm
(L/2 − ``ZMP_MARGIN``). 4 m walks, eq (17) with α, β: the paper's gait −3.1 cm, the
``default`` preset −3.4 cm; z_G 0.30 m (T_C 0.175 s): T_st 0.18 s, ℓx 0.11 m −9.35 cm;
T_st 0.17 s, ℓx 0.12 m −11.5 cm. Clamped to the heel, that ZMP starts the COM late: it lagged
the feet by about half a step over the next steps (largest horizontal COM–ankle distance
0.1235 m at T_st 0.17 s, ℓx 0.12 m, against 0.088 m cruising), beyond the legs' reach at a
0.24 m walk height. ``first_step_time`` lengthens the first primitive instead until its ZMP
fits (T1 0.204 s for T_st 0.18 s, ℓx 0.108 m; 0.217 s for 0.17 s, 0.1176 m); T(0) and the
first lateral ZMP are solved for T1 (eqs 13-15: T(0) = T1/2 for ℓy = 0), so the walk takes
(T1 − T_st)·1.5 longer, 0.07 s at T_st 0.17 s. Checked
(tests/test_gait_continuous.py): the ZMP lies on the sole's limit, the largest COM–ankle
distance of that 4 m walk is 0.096 m, every leg pose is reachable at 0.24 m, and the paper's
gait keeps T1 = T_st exactly. Walking such starts with the stepping pattern's halved first
step (sim/gait/stepping.py) was tried too: it reaches (0.106 m) but slows fast walks by about
one step.

A stop the ZMP cannot make   [ADD: variable step length, paper §VIII; LIP_MATH §2.4 by symmetry]
------------------------------------------------------------------------------------------
The stop mirrors the start. The closing step (support P(M−1), the other foot closing beside it)
begins in cruise with the COM half a step behind its ankle at the mid-point speed v_ss(ℓx)
(LIP_MATH §3.2); its divergent component of motion ξ = x + T_C·ẋ then lies

    ξ − x_P = −ℓx/2 + T_C·v_ss(ℓx)                                                     (S1)

ahead of the ankle. A LIP stops only with its ZMP at or beyond ξ, so (S1) must stay inside the
sole, with a margin for the tracking error of a real robot. The paper's gait gives 2.4 cm, the
default preset 2.5 cm; z_G 0.30 m (T_C 0.175 s): T_st 0.183 s, ℓx 0.110 m (the first ``fast``
preset) 6.0 cm, T_st 0.172 s, ℓx 0.112 m (the shipped one) 6.7 cm; T_st 0.17 s, ℓx 0.12 m 7.3 cm,
where the sole allows 7.5 cm. There the closing and last primitives clamped their ZMP to the toe,
the COM came to rest 3.9 cm past the feet and the end shift pulled it back with a LIP ZMP 44 cm
ahead of them: in physics the robot overshot or fell forward at the stop (lone 4 m and 3 m walks
fell at that gait, stabiliser on). ``stop_ramp`` therefore halves the last forward step when (S1)
exceeds ``STOP_DCM_SHARE`` = ½ of the usable half sole (3.75 cm): the last foothold and the closing
one move back by ℓx/2, N is counted for d + ℓx,max/2 and ℓx = d/(N − ½) (``walk_steps``; re-plans
use the same rule). Checked (tests/test_gait_continuous.py): at T_st 0.17 s, ℓx 0.12 m the stop's
LIP ZMPs stay in the support, the COM stops over the feet, the 4 m walk still takes 6.50 s; the
paper's and the default gait keep their regular footholds. In physics (stabiliser on) the lone 4 m
and 3 m walks at that gait no longer fall (5.5 cm and 3.5 cm off), and the first ``fast`` preset's
lone stops no longer raise the loss-of-balance flag.

A halt from a cruise   [ADD: the same rule for ``replan(None)``]
------------------------------------------------------------------------------------------
A halt (a ``Stop``, or a request of another nature that cannot connect) re-plans at a cruise
boundary k: support S = P(k), the swing foot leaving W = P(k − 1), last step ℓ = x_S − x_W. The
paper's halt lands the swing foot beside S, so the closing step starts from the cruise state with
the DCM (S1) ahead of S; where ``stop_ramp(ℓ)`` holds, that is beyond the sole's usable half (the
shipped ``fast`` preset: 6.7 cm of 7.5). The last primitive then clamps its ZMP to the toe and
the COM comes to rest past the feet: the end shift, a quintic from there to the feet mid-point
in ``phase1_time``, asked for a LIP ZMP up to 1.12 m ahead of the feet (100 Stops from 0.6 to
2.6 s into a ``fast`` 3 m walk). Where ``stop_ramp(ℓ)`` holds the halt therefore walks the
walk's own ramped stop from k: the swing foot lands half a step on, P(k + 1) = (x_S + ℓ/2,
y_S ∓ 2a), and S closes beside it, P(k + 2) = (x_S + ℓ/2, y_S); it takes one step more
(standing 0.50-0.66 s after the request instead of 0.34-0.50 s). ``ramp=False``
(``WalkEngine(halt_ramp=False)``) keeps the paper's halt. Checked: the same 100 Stops keep every
LIP ZMP of the halt in the soles, the end shift's within 2 mm of the feet mid-point (20 of them
in tests/test_gait_continuous.py, where the paper's halt puts one 1.04 m beyond the soles); in
physics (stabiliser on, 11 Stops at 1.0-2.0 s) the torso pitched at most 4.5° instead of 17.3°
and the COM came to rest within 0.1 cm of the feet mid-point instead of 15.3 cm
(tests/test_balance_physics.py, one of them); the required ZMP of the last forward step still
passes the toe by 1.7-2.4 cm, so the loss-of-balance flag rose at 8 of 11 halts instead of 11,
as it does at the preset's own planned stops (lone 1, 2 and 3 m walks: 2.0, 1.7, 2.3 cm).
"""

from __future__ import annotations

import math

from sim.gait.errors import InfeasibleStep, NotAtBoundary
from sim.gait.footsteps import EPS, nb_steps, translation_footholds
from sim.gait.frames import Frame, Point
from sim.gait.lip import end_speed, optimal_zmp, steady_speed
from sim.gait.params import GaitParams
from sim.gait.pattern import Stage, framed_footsteps
from sim.gait.segments import Nature, Segment, lip_segment, shift_segment
from sim.gait.types import Footstep, Phase
from sim.sides import Side

#: Admissible duration range of the pre-step and last primitives [s] (LIP_MATH §2.4 fallback).
T_MIN, T_MAX = 0.02, 0.30
#: The real ZMP is kept this far inside the sole edges [m].
ZMP_MARGIN = 0.005
#: A stop is ramped when the cruise's DCM at the closing step passes this share of the sole's
#: usable half length (``stop_ramp``).
STOP_DCM_SHARE = 0.5
#: Longest first primitive [s] ``first_step_time`` lengthens T_st^(1) to (LIP_MATH §2.4).
T1_MAX = 0.40


def stop_ramp(params: GaitParams, lx: float, T: float) -> bool:
    """True when a cruise of step ``lx`` [m] at T [s] reaches its closing step with the DCM
    beyond ``STOP_DCM_SHARE`` of the sole's usable half length ahead of the support ankle
    (module docstring, "A stop the ZMP cannot make"): ξ − x_P = −|ℓx|/2 + T_C·v_ss(|ℓx|)."""
    tc = params.tc
    xi = -0.5 * abs(lx) + tc * steady_speed(abs(lx), T, tc)
    return xi > STOP_DCM_SHARE * (0.5 * params.sole_length - ZMP_MARGIN)


def walk_steps(
    params: GaitParams, d_fwd: float, d_sdw: float, T: float, n: int | None = None
) -> tuple[int, float, float, bool]:
    """(N, ℓx, ℓy, end_ramp) of the translation (d_fwd, d_sdw) [m] at step time T [s]: the
    paper's N (LIP_MATH §3.3; ``n`` instead if given, from the start's search), and with a stop
    ramp (``stop_ramp``) N counted for d_fwd + ℓx,max/2 and ℓx = d_fwd/(N − ½)."""
    mx, my = params.max_step_x, params.max_step_y
    n0 = nb_steps(d_fwd, d_sdw, mx, my)
    ramp = n0 >= 2 and stop_ramp(params, d_fwd / n0, T)
    if ramp and n is None:
        n0 = nb_steps(d_fwd + math.copysign(0.5 * mx, d_fwd), d_sdw, mx, my)
    n = n0 if n is None else n
    return n, d_fwd / (n - 0.5 if ramp else n), 2.0 * d_sdw / n, ramp


def prestep_time(y0: float, y1: float, y2: float, T: float, tc: float) -> tuple[float, float]:
    """Pre-step duration T(0) [s] and phase-3 lateral real ZMP [m] (eqs 13-15, fallback §2.4).

    ``y0``, ``y1``, ``y2`` are the lateral footholds P(0), P(1), P(2) measured from the mid-line of
    the standing feet. Returns (T0, y_P*(1)); y_P*(1) = y1 exactly when 0 < Th0 < 1, else T(0) is
    clamped to [T_MIN, T_MAX] and eq (10) is re-solved for the real ZMP.
    """
    C, S = math.cosh(T / tc), math.sinh(T / tc)
    th0 = -(0.5 * (y1 + y2) + (C - 1.0) * y1) / (S * y0)
    if 0.0 < th0 < 1.0:
        T0 = tc * math.atanh(th0)
        if T_MIN <= T0 <= T_MAX:
            return T0, y1
    T0 = T_MIN if th0 <= math.tanh(T_MIN / tc) else T_MAX
    yd = -(math.tanh(T0 / tc) / tc) * y0
    return T0, (0.5 * (y1 + y2) - tc * S * yd) / (1.0 - C)


def first_step_time(params: GaitParams, P: list[Point], T: float) -> float:
    """Duration [s] of the first primitive: T, lengthened where its real ZMP would leave the sole.

    LIP_MATH §2.4, "x during phase 3": the COM leaves rest above x_P(1) and must reach
    (x_P(1) + x_P(2))/2 at the cruise speed v_ss(ℓx) (of T); eq (17) puts the real ZMP at
    x_P*(1) = −ℓx/(2(C − 1)) behind the ankle (α ≫ β), C = cosh(T1/T_C). The sole allows
    L/2 − ``ZMP_MARGIN``; beyond it the paper's remedy is to lengthen T_st^(1) (§2.4 fallback).
    The smallest T1 ∈ [T, ``T1_MAX``] whose eq-(17) ZMP fits is found by bisection (|x_P*| falls
    as T1 grows); T when T already fits, ``T1_MAX`` when nothing does (the ZMP is then clamped).
    """
    tc = params.tc
    hl = 0.5 * params.sole_length - ZMP_MARGIN
    sup, nxt = P[1], P[2]
    xd = 0.5 * (sup[0] + nxt[0])
    vxd = steady_speed(nxt[0] - sup[0], T, tc)

    def behind(T1: float) -> float:
        return abs(
            optimal_zmp(sup[0], 0.0, xd, vxd, T=T1, tc=tc, alpha=params.alpha, beta=params.beta)
            - sup[0]
        )

    if behind(T) <= hl:
        return T
    hi = max(T1_MAX, T)
    if behind(hi) > hl:
        return hi
    lo = T
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if behind(mid) > hl else (lo, mid)
    return hi


class TranslationPattern:
    """Re-entrant translation walk (d_fwd, d_sdw) [m] from standstill (LIP_MATH §3.5, §5).

    Stages: 'start-shift' (phase 1) → 'pre-step' (phase 2) → 'step' primitives 1..M−1 (phase 3,
    cruise, next-to-last) → 'last' → 'end-shift' → 'done'.
    """

    nature = Nature.TRANSLATE

    def __init__(
        self, params: GaitParams, frame: Frame, d_fwd: float, d_sdw: float, step_time: float
    ) -> None:
        self.p = params
        self.frame = frame
        self.T = step_time
        self.tc = params.tc
        a = params.half_spacing
        s = -1 if d_sdw < -EPS else 1
        n0 = walk_steps(params, d_fwd, d_sdw, step_time)[0]
        for n in range(n0, n0 + 40, 2):
            n, lx, ly, ramp = walk_steps(params, d_fwd, d_sdw, step_time, n)
            tail = translation_footholds((0.0, 0.0), s, n, lx=lx, ly=ly, a=a, end_ramp=ramp)
            P = [(0.0, s * a), (0.0, -s * a), *tail]
            T1 = first_step_time(params, P, step_time)
            T0, ys1 = prestep_time(P[0][1], P[1][1], P[2][1], T1, self.tc)
            if abs(ys1 - P[1][1]) <= 0.5 * params.sole_width - ZMP_MARGIN:
                break
        else:
            raise InfeasibleStep(f"no feasible walk start for Translate({d_fwd}, {d_sdw})")
        self.n_steps = n
        self.P: list[Point] = P
        self.sides = [(Side.LEFT if (s > 0) == (i % 2 == 0) else Side.RIGHT) for i in range(len(P))]
        self.T0, self.ys1 = T0, ys1
        #: duration [s] of the first primitive (``first_step_time``; T_st unless lengthened)
        self.T1 = T1
        C0 = math.cosh(T0 / self.tc)
        self.y_i0 = (C0 - 1.0) / C0 * P[0][1]  # eq (8)
        self.stage = Stage.START_SHIFT
        self.k = 1
        self.target = (d_fwd, d_sdw)  # final feet mid-point, walk frame
        self.step_x = lx

    # ------------------------------------------------------------------ geometry helpers
    @property
    def M(self) -> int:
        return len(self.P) - 1

    def _feet(self, left: Point, right: Point) -> tuple[tuple, tuple]:
        return (left[0], left[1], 0.0), (right[0], right[1], 0.0)

    def _landed(self, k: int) -> dict[str, Point]:
        """Positions of both feet when the support of primitive k has landed."""
        return {self.sides[k]: self.P[k], self.sides[k - 1]: self.P[k - 1]}

    def _clamp(self, z: Point, foot: Point) -> Point:
        hl = 0.5 * self.p.sole_length - ZMP_MARGIN
        hw = 0.5 * self.p.sole_width - ZMP_MARGIN
        return (
            min(max(z[0], foot[0] - hl), foot[0] + hl),
            min(max(z[1], foot[1] - hw), foot[1] + hw),
        )

    # ------------------------------------------------------------------ segment generation
    def next_segment(self, state: tuple[float, float, float, float], t0: float) -> Segment | None:
        """The segment starting at boundary time t0 [s] from the COM ``state`` (field frame)."""
        f, p, tc = self.frame, self.p, self.tc
        c = f.to_local((state[0], state[1]))
        v = f.vec_to_local((state[2], state[3]))
        match self.stage:
            case Stage.START_SHIFT:
                self.stage = Stage.PRE_STEP
                feet = self._feet(*self._lr(self._landed(1)))
                c1 = (c[0], self.y_i0)
                return shift_segment(
                    f, Phase.START_SHIFT, t0, p.phase1_time, c0=c, c1=c1, feet=feet, tc=tc
                )
            case Stage.PRE_STEP:
                self.stage = Stage.STEP
                feet = self._feet(*self._lr(self._landed(1)))
                lead = self.P[0]
                return lip_segment(
                    f, Phase.PRE_STEP, t0, self.T0, support=self.sides[0], zmp_desired=lead,
                    c0=c, v0=v, zmp=(c[0], lead[1]), feet0=feet, feet1=feet, tc=tc,
                )  # fmt: skip
            case Stage.STEP:
                return self._step(c, v, t0)
            case Stage.LAST:
                return self._last(c, v, t0)
            case Stage.END_SHIFT:
                self.stage = Stage.DONE
                M = self.M
                feet = self._feet(*self._lr(self._landed(M)))
                mid = (
                    0.5 * (self.P[M][0] + self.P[M - 1][0]),
                    0.5 * (self.P[M][1] + self.P[M - 1][1]),
                )
                return shift_segment(
                    f, Phase.END_SHIFT, t0, p.phase1_time, c0=c, c1=mid, feet=feet, tc=tc, v0=v
                )
            case _:
                return None

    def _lr(self, d: dict[Side, Point]) -> tuple[Point, Point]:
        return d[Side.LEFT], d[Side.RIGHT]

    def _step(self, c: Point, v: Point, t0: float) -> Segment:
        k, P, T, tc, p = self.k, self.P, self.T, self.tc, self.p
        if k == 1:
            T = self.T1
        sup, prev, nxt = P[k], P[k - 1], P[k + 1]
        xd = 0.5 * (sup[0] + nxt[0])
        vxd = steady_speed(nxt[0] - sup[0], T, tc)
        zx = optimal_zmp(c[0], v[0], xd, vxd, T=T, tc=tc, alpha=p.alpha, beta=p.beta)
        if k == 1:
            zy = self.ys1
        else:
            yd = 0.5 * (sup[1] + nxt[1])
            vyd = end_speed(nxt[1] - sup[1], sup[1] - prev[1], T, tc)
            zy = optimal_zmp(c[1], v[1], yd, vyd, T=T, tc=tc, alpha=p.alpha, beta=p.beta)
        z = self._clamp((zx, zy), sup)
        before = self._landed(k)
        after = dict(before)
        after[self.sides[k - 1]] = nxt
        last = Phase.CLOSING_STEP if k + 1 == self.M else Phase.STEP
        phase = Phase.FIRST_STEP if k == 1 else last
        seg = lip_segment(
            self.frame, phase, t0, T, support=self.sides[k], zmp_desired=sup, c0=c, v0=v, zmp=z,
            feet0=self._feet(*self._lr(before)), feet1=self._feet(*self._lr(after)),
            swing=self.sides[k - 1], height=p.swing_height, tc=tc,
        )  # fmt: skip
        self.k += 1
        if self.k == self.M:
            self.stage = Stage.LAST
        return seg

    def _last(self, c: Point, v: Point, t0: float) -> Segment:
        """Last primitive (LIP_MATH §3.4 item 2): single support on the closing foot; COM stops."""
        M, tc = self.M, self.tc
        q = self.P[M]
        dy = q[1] - c[1]
        th = tc * v[1] / dy if abs(dy) > 1e-9 else 2.0
        if 0.0 < th < 1.0 and T_MIN <= tc * math.atanh(th) <= T_MAX:
            TL = tc * math.atanh(th)
            yq = q[1]
        else:  # out of the domain: fixed duration, ZMP that stops the lateral motion
            TL = min(max(0.5 * self.T, T_MIN), T_MAX)
            yq = c[1] + tc * v[1] / math.tanh(TL / tc)
        xq = c[0] + tc * v[0] / math.tanh(TL / tc)
        z = self._clamp((xq, yq), q)
        feet = self._feet(*self._lr(self._landed(M)))
        self.stage = Stage.END_SHIFT
        return lip_segment(
            self.frame,
            Phase.LAST_STEP,
            t0,
            TL,
            support=self.sides[M],
            zmp_desired=q,
            c0=c,
            v0=v,
            zmp=z,
            feet0=feet,
            feet1=feet,
            tc=tc,
        )

    # ------------------------------------------------------------------ re-entrance (§5)
    def can_replan(self) -> bool:
        """True at boundaries where a new plan may start (before a cruise/next-to-last step)."""
        return self.stage is Stage.STEP and self.k >= 2

    def replan(
        self, target: Point | None, step_time: float | None = None, *, ramp: bool = True
    ) -> None:
        """Re-plan from this boundary towards the final feet mid-point ``target`` (walk frame).

        ``None`` halts: the swing foot closes parallel to the support foot (LIP_MATH §3.4); from
        a cruise the walk's own stop would ramp (``stop_ramp``) it lands half a step on and the
        support foot closes beside it, if ``ramp`` (module docstring, "A halt from a cruise").
        A reversal of the longitudinal direction, or a lateral target on the side of the support
        foot, first closes the feet on the spot; the other foot then leads (LIP_MATH §5 table).
        """
        if not self.can_replan():
            raise NotAtBoundary("replan outside a stepping boundary")
        a = self.p.half_spacing
        k = self.k
        S, W = self.P[k], self.P[k - 1]
        sig = self.sides[k].sign
        O = (S[0], S[1] - sig * a)
        if step_time is not None:
            self.T = step_time
        head = self.P[: k + 1]
        sides = self.sides[: k + 1]
        other = self.sides[k - 1]
        if target is None:
            D = (0.0, 0.0)
        else:
            D = (target[0] - O[0], target[1] - O[1])
        if math.hypot(D[0], D[1]) <= EPS:
            last_dx = S[0] - W[0]
            if ramp and stop_ramp(self.p, last_dx, self.T):
                # "A stop the ZMP cannot make", for a halt: the step being taken is halved and
                # the support foot closes beside it, as the walk's own stop would
                h = (S[0] + 0.5 * last_dx, S[1] - 2.0 * sig * a)
                self.P = [*head, h, (h[0], S[1])]
                self.sides = [*sides, other, self.sides[k]]
                self.target = (h[0], O[1])
                return
            self.P = [*head, (O[0], O[1] - sig * a)]
            self.sides = [*sides, other]
            self.target = O
            return
        s = -sig
        last_dx = S[0] - W[0]
        onspot = (abs(D[1]) > EPS and D[1] * s < 0.0) or (
            abs(last_dx) > EPS and last_dx * D[0] < 0.0
        )
        if onspot:
            head = [*head, (O[0], O[1] + s * a)]
            sides = [*sides, other]
            s = sig
            if abs(D[1]) > EPS and D[1] * s < 0.0:
                # reversal with a lateral target on the new leader's inner side: the support foot
                # also steps on the spot, so the lateral leader is the outer foot again
                head = [*head, S]
                sides = [*sides, self.sides[k]]
                s = -sig
        n, lx, ly, ramp = walk_steps(self.p, D[0], D[1], self.T)
        tail = translation_footholds(O, s, n, lx=lx, ly=ly, a=a, end_ramp=ramp)
        lead = Side.LEFT if s > 0 else Side.RIGHT
        trail = lead.other
        tail_sides = [lead if (i % 2 == 0) else trail for i in range(len(tail))]
        self.P = [*head, *tail]
        self.sides = [*sides, *tail_sides]
        self.target = (O[0] + (n - 0.5 if ramp else n) * lx, O[1] + 0.5 * n * ly)
        self.n_steps = n
        self.step_x = lx

    # ------------------------------------------------------------------ bookkeeping
    def planned_footsteps(self, t_boundary: float) -> list[Footstep]:
        """Future footholds not yet landed, with estimated landing times (``WalkPattern``)."""
        out: list[tuple[Side, Point, float, float]] = []
        if self.stage in (Stage.START_SHIFT, Stage.PRE_STEP):
            shift = self.p.phase1_time if self.stage is Stage.START_SHIFT else 0.0
            t = t_boundary + shift + self.T0
            first = 2
        elif self.stage is Stage.STEP:
            t, first = t_boundary, self.k + 1
        else:
            return out
        for i in range(first, len(self.P)):
            t += self.T1 if i == 2 else self.T
            out.append((self.sides[i], self.P[i], 0.0, t))
        return framed_footsteps(self.frame, out)

    def landed_foot(self, seg: Segment) -> None:
        """Hook called by the engine when a swing segment ends (nothing to do: plan is static)."""

    @property
    def halting(self) -> bool:
        """True once the closing foot lands next or later (requests then wait for STAND)."""
        return self.stage in (Stage.LAST, Stage.END_SHIFT, Stage.DONE) or (
            self.stage is Stage.STEP and self.k + 1 >= self.M
        )
