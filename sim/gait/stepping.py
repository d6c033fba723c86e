"""Continuous stepping: arcs, chained requests and direct connections (paper §VIII).

The paper's patterns (translation.py, rotation.py) each run from standstill to standstill. This
pattern walks a *queue of footholds* instead, generated from one or more requests (a chain), and
can take over from any running pattern at a primitive boundary. It is used for arcs
(``Translate.turn`` ≠ 0), for chains (``WalkEngine.follow``) and for every direct connection
between natures; single straight translations and turns from standstill keep the paper's patterns.

Definitions (field frame, x forward, y left; m, s, rad; LIP_MATH §0 notation)
---------------------------------------------------------------------------
* Footholds q_1..q_n: ankle pose (x, y, yaw) where the swing foot of primitive i lands. Primitive
  1 is supported by the foot that is down now, S; primitive i ≥ 2 by q_{i−1}; the walk ends with a
  last primitive of duration T_L on q_n (LIP_MATH §3.4 item 2) and the double-support quintic to
  the mid-point of the feet (§2.2). Durations T_i are the step times of the requests (T_st for
  translations, the turn T_st for rotations); T_L = T_n/2, the pre-step time of a straight start
  (§2.4: T(0) = T_st/2 for ℓy = 0).
* Robot reference poses Q_j: the pose the robot has reached once step j has landed; the feet of a
  stance at Q are Q ∘ (0, ±a) (a = HipOffsetY).

1. Real ZMPs: minimum-norm deviation with a rest constraint   [generalises LIP_MATH §3.4, §4.5]
---------------------------------------------------------------------------------------------
Per axis, eqs (3)-(4) make the COM velocity at the end of the horizon linear in the real ZMPs:
v_end = g·p − h, with g_i the velocity row of A_m…A_{i+1} times b_i and h from the current state
(rotation.rest_zmps). The pattern takes, at every primitive boundary, the first element of

    p* = argmin Σ_i |p_i − q_i|²  subject to  v_end(p) = 0,   i.e.  p* = q + g (h − g·q)/|g|²   (S1)

over the whole remaining horizon (supports S, q_1..q_n; durations T_1..T_n, T_L). Properties used:
(i) the tail of the optimum is optimal for the tail, so re-solving at each boundary reproduces the
plan and cancels rounding (checked: re-solved ZMPs equal the predicted ones to 1e-12 m);
(ii) g_i grows like e^{(t_end − t_i)/T_C} backwards, so a mismatch of the divergent component
(a direct connection from another pattern, a replan) is corrected on the *next* primitives and
the far future costs nothing: deviations decay by ≈ e^{−T/T_C} (3.9× at T_st 0.24 s) per primitive;
(iii) with footholds 2-periodic and the COM on the periodic orbit, p* = q (LIP_MATH §3.2), and for a
straight walk the deceleration of the halt is spread over the last steps instead of the paper's
next-to-last primitive (max |p* − q| 21 mm instead of 32 mm for 0.4 m; both inside the sole).
A stop over the feet (S1′). (S1) brings the COM to rest but leaves *where* free; a fast stop rests
short of the feet and the end shift (phase 1 in reverse, ``phase1_time``) has to pull it over them:
at T_st 0.183 s, ℓx 0.11 m (the first ``fast`` preset) Translate(2) + Translate(2) came to rest 2.4
cm short and the shift asked for a LIP ZMP 31 cm behind the feet (the default preset: 0.8 cm, 3.4
cm), far outside the soles; in physics the loss-of-balance flag rose at every such stop. When the
horizon reaches the stop, a third constraint puts the COM at rest on the line through the final
feet mid-point m normal to the final heading u: u·x_end(p) = u·m, x_end linear in p like v_end (eqs
3-4; ``rotation.rest_zmps(..., at=(m, u))``), solved by the same minimum-norm rule with the three
constraints, p* = q + Aᵀ(AAᵀ)⁻¹(h − A q) (rows scaled to 1). It is taken only where all of p* lies
in the soles (else (S1)); re-solving at each boundary keeps property (i). Checked
(tests/test_gait_continuous.py): both presets' chained stops come to rest over the feet (< 1 mm)
with every LIP ZMP in its support, and the end shift is lateral only. In physics the first ``fast``
preset's eight forward test walks (3-5 m, lone and chained) no longer raise the flag at the stop
(the chained ones all did), and end 2.7-8.2 cm off (2.7-8.1 cm before).
A halt half a step on. ``halt`` closes the swing foot beside the support foot where that plan
passes ``check`` (every real ZMP in its sole, (S1′) or (S1)); from a fast cruise it does not (the
DCM is past the toe, translation.py "A halt from a cruise") and the paper's fall-backs, on-spot
steps, cannot help a forward DCM, so the queue was cut to the closing foothold with its ZMP
clamped: the COM ran past the feet and the end shift asked for a LIP ZMP up to 1.11 m beyond the
soles (the shipped ``fast`` preset, Translate(1.5) + Translate(1.5), Stops at 0.6-2.5 s). The
next candidate is now the walk's own ramped stop: with ℓ the sagittal offset of the support from
the leaving swing foot (support frame), the swing foot lands at (ℓ/2, ∓a) and the support foot
closes beside it at (ℓ/2, ±a) (the request's note: "halt half a step on"), tried before the
on-spot steps; ``ramp=False`` skips it. Checked: those Stops keep every LIP ZMP of the halt in
its support (tests/test_gait_continuous.py); in physics (11 Stops at 1.0-2.0 s, stabiliser on)
the torso pitched at most 5.1° instead of 17.7° and the COM came to rest within 1.0 cm of the
feet mid-point instead of 17.0 cm.
Before a connection is taken the whole p* is computed and every p*_i must lie in its sole, 5 mm
inside the edges (``ZMP_MARGIN``), and every swing must keep ``FOOT_CLEARANCE`` from the support
sole (sampled along the engine's own swing path); otherwise the connection is refused with the
reason and the engine falls back to the paper's halt.

2. Start from standstill   [generalises eqs (8), (9), (13)-(15)]
---------------------------------------------------------------
The first swing foot L (lateral coordinate +a in the standing frame, mirrored for the right foot)
takes the pre-step ZMP; the start quintic moves the COM to y_i0 = a(C0 − 1)/C0 (eq 8) and the
pre-step ends at y = 0 with ẏ = −a·Th0/T_C (eq 9), Th0 = tanh(T(0)/T_C). Instead of eq (14),
which assumes the paper's footholds, Th0 is chosen to make the first primitive's deviation
|p*_1 − S| of (S1) smallest: p*_1 is affine in Th0, so Th0 = −d0·d1/|d1|² clamped to the T(0)
range of §2.4. For a straight forward start this gives T(0) = T_st/2 as eq (14) does (checked).

*A start the ZMP cannot make* [ADD: paper §VIII item 1, variable step length]. The COM leaves
rest over the first support; the faster the walk it must reach in the first step, the further
behind that ankle the first real ZMP p*_1 lies. A first translation of fewer than three steps
has no shortened first step at all (section 3: w_1 = ½ needs n ≥ 3). When no leader gives a
feasible start, the start is re-planned with a ramp of r = 1, 2, 3 (``MAX_START_RAMP``)
shortened steps, w_j = j/(r + 1) for j ≤ r (so ¼, ½, ¾ for r = 3), the step count raised as
needed (n ≥ r + 2). Checked (T_st 0.17 s, ℓx 0.12 m, z_G 0.30 m, T1 0.16 s, a = 0.05 m):
Translate(0.24) in 2 steps puts p*_1 8.35 cm behind its ankle (the sole allows 7.5 cm); with
r = 1, 3 steps (6, 12, 6 cm), 5.88 cm, and the walk ends at its target. Walks that start
feasibly are planned as before (a ramp is tried only after a refusal).

3. Arcs   [ADD: paper §VIII item 2]
------------------------------------
A translation (d_x, d_y, Δψ) is walked along the constant-twist arc Q(u) = Q_0 ∘ exp(u ξ),
ξ = log(d_x, d_y, Δψ) (frames.se2_log: body velocity (v_x, v_y) and ω = Δψ, arc length |v|).
Steps: n from the paper's rule (eqs 18-19) on (v_x, v_y) with ℓx, ℓy scaled by the request's
speed fraction, raised until (a) at least ⌈|Δψ|/Δ_max⌉ steps are made by the *opening* foot (the
left foot for Δψ > 0) and (b) no weighted increment exceeds the step limits. Q_j = Q(s_j) with
s_j = Σ_{i≤j} w_i / Σ w; w_i = 1 except w_1 = w_n = ½ for a walk that starts or ends at rest
(shorter first and last steps, §VIII item 1: the first COM acceleration and the last deceleration
are halved). Foot yaw: ψ_j = ψ_0 + Δψ·(number of opening-foot steps among 1..j)/n_open, so the yaw
is introduced only when the opening foot lands and the closing foot comes parallel. Footholds:
q_j = Q_j.p + R(ψ_j)(0, σ_j a + o_j) with σ_j = ±1 for the left/right foot and o_j the lateral
increment of step j+1 on the side the walk moves to (the leader's opening of eqs 18-19), 0 else.
Per-step yaw limit: two side-by-side soles of length l and width w whose yaws differ by Δ keep a
gap c iff 2a − (w/2)(1 + cos Δ) − (l/2) sin Δ ≥ c (the opened sole's inner heel corner is the
closest point). For a = 0.05, l = 0.16, w = 0.08, c = 0.005 m this gives Δ ≤ 11.38°, and
11.03° with the engine's own test of rectangles grown by c/2 (params.arc_turn_limit). Larger
steps (up to ``GaitParams.max_step_arc_turn``, default 20°, and θmax) widen the stance of the leg
to the half width a' = params.stance_for_yaw(Δ) + 3 mm; each foot of the leg is placed
2(a' − a(1 + cos Δ)/2) further out (the offsets turn with each foot's yaw, and the first and last
steps of a leg stand next to a foot still at ±a; Δ = 20°: 0.0678 m from the mid-line), never beyond
``turn_foot_spacing``/2 (0.09 m), as the wide turn in place does (LIP_MATH §4.1 with L0 = (0, w));
the last two steps of a leg are straight and back at ±a, so every leg ends in the paper's stance.
The ZMP condition is then checked on the plan itself (section 1). Checked numerically
(tests/test_gait_continuous.py): (1.0, 0, +60°), (0.8, 0.3, −90°) and (−0.4, 0, +30°) end within
1e-9 m / 1e-9 rad of the request, LIP ZMP in the support sole in every single-support sample,
soles apart in every sample.

4. Direct connections and chaining   [ADD: paper §VIII item 3]
--------------------------------------------------------------
At a boundary where a foot has just landed, the foot that is down becomes S and the queue is
rebuilt from the stance origin O = S ∘ (0, ∓a): the remaining motion O⁻¹ ∘ target of the running
request (LIP_MATH §5 "remaining = d − progress"), then each chained request from the previous
target. A turn (``Rotate``) contributes the footholds of rotation.plan_turn mapped to its start
pose; if the next swing foot is not its leader, the follower first comes parallel (the on-spot
step of LIP_MATH §5); a wide turn that is followed by another request leaves out its final
stance-closing step. A translation reversal first tries the direct connection and then up to two
on-spot steps (decelerating, LIP_MATH §5 "decelerate first") before giving up. Requests that
arrive during a double-support phase (start quintic, pre-step, last primitive, end quintic) cut
it at the next sample: the new start quintic leaves from the current COM position and velocity
(C¹, shift_segment's v0 term).

*A cut from a moving COM* [ADD]. That quintic brings the COM's velocity v0 to rest within T1,
so its LIP ZMP p = c − T_C²c̈ gets, beside the rest-to-rest part, the offset T_C²·v0·h''(u)/T1
(h the v0 term of ``Segment.com``; max|h''| = 3.94 at u = 0.243, computed), and nothing
checked it. Definitions (field frame, m, s): the double support's polygon is the convex hull
of both soles, each shrunk by ``ZMP_MARGIN``; m(T) is the least signed distance of p inside it
over ``SHIFT_SAMPLES`` intervals of a quintic of duration T (``start_shift_margin``). A cut takes
T1 when m(T1) is at least min(0, m_rest), m_rest the same quintic's from rest; otherwise the
shortest k·T1, k ∈ ``SHIFT_STRETCH`` (1.25, 1.5, 2), with m(k·T1) ≥ min(0, m_rest); otherwise T1
(``fit_start_shift``: a longer double support whose ZMP still leaves the soles only delays the
first step). The v0 term scales as 1/T: twice T1 halves it.
Measured (the physics ``soccer_crossing`` at the ``default`` preset, robot 3 at 22.70 s: a
side step re-planned during the ``last-step`` of the one before, the COM moving 0.09 m/s
towards the right sole): T1 = 0.24 s put the ZMP at x = 0.105 m, 3.1 cm outside the right
sole's edge at 0.136 m; the measured COP stayed on that edge and the loss-of-balance flag rose
(the ZMP the plan asks for is out of reach). The cuts of that match (all four robots, 40 s)
had m(T1) from −12 mm (+9 mm at 1.25·T1) to +75 mm; the four of the ``fast`` preset's crossing
at 1.24 s, in its infeasible halt from 0.73 m/s, −157 mm (−62 mm at 2·T1: T1 kept).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.gait.errors import InfeasibleStep
from sim.gait.footsteps import (
    CEIL_TOL,
    EPS,
    FOOT_CLEARANCE,
    hull_points,
    nb_steps,
    signed_distance_inside,
    sole_corners,
    soles_overlap,
    zmp_in_sole,
)
from sim.gait.frames import (
    Frame,
    Point,
    Pose,
    compose,
    relative,
    se2_exp,
    se2_log,
    wrap_angle,
)
from sim.gait.params import GaitParams, stance_for_yaw
from sim.gait.pattern import Stage
from sim.gait.requests import Rotate, Stop, Translate, end_pose
from sim.gait.rotation import plan_turn, rest_zmps
from sim.gait.segments import Nature, Segment, lip_segment, shift_segment, swing_pose
from sim.gait.translation import T_MAX, T_MIN, ZMP_MARGIN
from sim.gait.types import Footstep, Phase
from sim.sides import SIDES, Side

IDENTITY = Frame(0.0, 0.0, 0.0)
#: Intervals at which a start quintic's ZMP is checked (section 4, "A cut from a moving COM").
SHIFT_SAMPLES = 24
#: Factors of T1 the start quintic of such a cut may be lengthened by (the same section).
SHIFT_STRETCH = (1.25, 1.5, 2.0)
#: Samples per swing in the connection check of sole clearance.
SWING_CHECKS = 8
#: On-spot steps a direct connection may insert before it gives up (reversals).
MAX_ONSPOT = 2
#: Longest start ramp (shortened first steps) a start from standstill tries before it gives up
#: (section 2, "A start the ZMP cannot make").
MAX_START_RAMP = 3
#: Primitives of the horizon the running ZMP (S1) is solved over: the rest constraint's pull
#: on the current ZMP decays like e^{−H·T/T_C} (< 1e-14 m at H = 24, T_st 0.24 s, z_G 0.30 m).
HORIZON = 24
#: Swings sampled for sole clearance at each end of every leg; a leg's inner swings are
#: rotated copies of these (constant twist, section 3), so checking them again adds nothing.
CHECKED_SWINGS = 4


@dataclass(frozen=True)
class Foothold:
    """Where the swing foot ``side`` lands: ankle ``pose`` (x, y, yaw) field frame, landed by a
    primitive of ``T`` [s] that belongs to request ``request_id``; ``center`` is the turn centre
    the swing follows (rotations) or None (straight swing)."""

    side: Side
    pose: Pose
    T: float
    request_id: int | None
    nature: Nature = Nature.TRANSLATE
    center: Point | None = None

    def __repr__(self) -> str:
        x, y, yaw = self.pose
        return (
            f"Foothold({self.side[0].upper()} x={x:+.4f} y={y:+.4f} "
            f"yaw={math.degrees(yaw):+.1f}deg T={self.T:.3f}s req={self.request_id})"
        )


@dataclass(frozen=True)
class Leg:
    """One request of a chain: ``request`` (id ``request_id``) walked to ``target`` (field pose;
    None: the request applied to ``origin``). ``origin`` is filled in when the footholds are
    built: the stance the leg starts from (its reference pose unless the request carries one)."""

    request_id: int
    request: Translate | Rotate
    target: Pose | None = None
    origin: Pose | None = None
    halt: bool = False  # the on-spot steps of a halt, not the request's own motion


def translate_footholds(
    origin: Pose,
    target: Pose,
    first_swing: Side,
    params: GaitParams,
    *,
    step_time: float,
    speed: float = 1.0,
    ramp_start: bool = False,
    ramp_end: bool = False,
    request_id: int | None = None,
    ramp: int = 0,
) -> list[Foothold]:
    """Footholds of the arc from ``origin`` to ``target`` (module docstring, section 3);
    ``ramp`` > 0 starts with that many shortened steps, w_j = j/(ramp + 1), raising the step
    count as needed (section 2: a start the ZMP cannot make with one half step)."""
    dx, dy, dth = relative(origin, target)
    if math.hypot(dx, dy) <= 1e-9 and abs(dth) <= 1e-9:
        return []
    vx, vy, _ = se2_log(dx, dy, dth)
    lx, ly = params.max_step_x * speed, params.max_step_y * speed
    turn_max = params.arc_turn_max
    opening = Side.LEFT if dth > 0 else Side.RIGHT
    n_open_min = math.ceil(abs(dth) / turn_max - CEIL_TOL) if abs(dth) > 1e-9 else 0
    lead = 1 if vy > EPS else (-1 if vy < -EPS else 0)
    a = params.half_spacing
    n = nb_steps(vx, vy, lx, ly)
    n0 = max(n, 1)
    for n in range(n0, n0 + 400):  # noqa: B020 - the loop variable is the result
        if ramp and n < ramp + 2:
            continue  # the ramp's steps, one full step and the last
        w = [1.0] * n
        if ramp:
            w[:ramp] = [(j + 1) / (ramp + 1) for j in range(ramp)]
        elif n >= 3 and ramp_start:
            w[0] = 0.5
        if ramp_end and (ramp or n >= 3):
            w[-1] = 0.5
        sw = sum(w)
        sides = [first_swing if j % 2 == 0 else first_swing.other for j in range(n)]
        if lead != 0 and sides[-1].sign != lead:
            continue  # a sideways walk ends with its leader's step (eqs 18-19: even counts)
        turning = range(n - 2) if n >= 3 else range(n)  # the last two steps are straight
        n_open = sum(1 for j in turning if sides[j] == opening)
        if n_open < n_open_min:
            continue
        widen = 0.0
        if n_open:
            # each foot's offset turns with its own yaw, so two feet Δ apart stand a(1 + cos Δ)
            # apart across the support foot; the foot next to it may still stand at ±a (the
            # first and last steps of the leg), so each foot takes the whole widening
            d = abs(dth) / n_open
            need = stance_for_yaw(d, params.sole_length, params.sole_width) + 0.003
            widen = max(0.0, 2.0 * (need - 0.5 * a * (1.0 + math.cos(d))))
            if widen > 0.0 and n < 3:
                continue  # a widened step needs the two straight steps that close the stance
        if a + widen + abs(vy) / sw > params.turn_half_spacing:
            continue  # the stance may not open beyond a wide turn's (leg reach)
        if abs(vx) / sw > lx + EPS or abs(vy) / sw > 0.5 * ly + EPS:
            continue
        break
    else:
        raise InfeasibleStep(f"no step count fits {dx:+.3f}, {dy:+.3f}, {math.degrees(dth):+.1f}°")
    twist = (vx, vy, dth)
    out: list[Foothold] = []
    acc, opened = 0.0, 0
    for j in range(n):
        acc += w[j]
        q = compose(origin, *se2_exp(twist, acc / sw))
        if j == n - 1:
            q = target
        if sides[j] == opening and j in turning and n_open:
            opened += 1
        yaw = origin[2] + (dth * opened / n_open if n_open else 0.0)
        if j == n - 1:
            yaw = target[2]
        sig = sides[j].sign
        # the lateral leader lands on Q_j, the other foot one lateral increment behind, so the
        # stance is 2a + increment after a leader step and 2a after the other (eqs 18-19)
        base = q
        if lead != 0 and sig != lead:
            base = compose(q, 0.0, -vy * w[j] / sw, 0.0)  # lags in y only, like eqs 18-19
        off = sig * (a + (widen if j < n - 2 else 0.0))
        pose = compose((base[0], base[1], yaw), 0.0, off, 0.0)
        out.append(Foothold(sides[j], pose, step_time, request_id, Nature.TRANSLATE))
    return out


def turn_footholds(
    origin: Pose,
    req: Rotate,
    first_swing: Side,
    params: GaitParams,
    *,
    step_time: float,
    last: bool,
    request_id: int | None = None,
) -> list[Foothold]:
    """Footholds of a turn (rotation.plan_turn, LIP_MATH §4.1) mapped to the stance ``origin``.

    If ``first_swing`` is the turn's follower, it first comes parallel at (0, −a) (on-spot step);
    a wide turn that is not ``last`` leaves out its final stance-closing step (section 4).
    """
    plan = plan_turn(req.angle, req.center_x, step_time, params)
    m = 1 if req.angle > 0 else -1
    f = Frame(origin[0], origin[1], origin[2], m)
    leader = f.side(Side.LEFT)
    centre = f.point((req.center_x, 0.0))
    P, yaws = plan.footholds, plan.yaws
    out: list[Foothold] = []
    if first_swing != leader:
        out.append(Foothold(leader.other, f.pose((*P[1], yaws[1])), step_time, request_id))
    for i in range(2, len(P)):
        side = f.side(SIDES[i % 2])
        out.append(
            Foothold(side, f.pose((*P[i], yaws[i])), step_time, request_id, Nature.ROTATE, centre)
        )
    if plan.wide and not last:
        out.pop()
    return out


def corner_cut(turn: float, params: GaitParams) -> float:
    """Distance d [m] before and after a corner of heading change ``turn`` [rad] where a forward
    arc replaces it (section 3): the arc from A (d before) to B (d after) has chord 2d·cos(Δ/2),
    radius R = d·cos(Δ/2)/sin(Δ/2), and needs ⌈|Δ|/Δ_arc⌉ opening steps plus two straight ones
    of ℓx (the ceiling with ``CEIL_TOL``, as the arc's own opening steps); it passes d·tan(|Δ|/4)
    inside the corner point."""
    a = abs(turn)
    steps = 2 * math.ceil(a / params.arc_turn_max - CEIL_TOL) + 2
    arc = steps * params.max_step_x
    radius = arc / a
    return radius * math.sin(a / 2) / math.cos(a / 2)


def chain_duration(
    requests: list[Translate | Rotate], params: GaitParams, pose: Pose = (0.0, 0.0, 0.0)
) -> float:
    """Time [s] the engine takes to walk ``requests`` chained from standstill at ``pose``: the
    step pattern's own footholds and start (no LIP simulation; ``WalkEngine.follow``)."""
    a = params.half_spacing
    left, right = compose(pose, 0.0, a, 0.0), compose(pose, 0.0, -a, 0.0)
    legs = [Leg(i, r) for i, r in enumerate(requests) if not isinstance(r, Stop)]
    if not legs:
        return 0.0
    pat = StepPattern.from_stand(params, left, right, (pose[0], pose[1], 0.0, 0.0), legs)
    return pat.duration()


def _clamp_in_sole(z: Point, foot: Pose, params: GaitParams) -> Point:
    """The point of the sole of ``foot`` (``ZMP_MARGIN`` inside) nearest to ``z``, sole frame."""
    c, s = math.cos(foot[2]), math.sin(foot[2])
    dx, dy = z[0] - foot[0], z[1] - foot[1]
    u, v = c * dx + s * dy, -s * dx + c * dy
    hl, hw = 0.5 * params.sole_length - ZMP_MARGIN, 0.5 * params.sole_width - ZMP_MARGIN
    u, v = min(max(u, -hl), hl), min(max(v, -hw), hw)
    return (foot[0] + c * u - s * v, foot[1] + s * u + c * v)


def _swing_center(a: Pose, b: Pose, f: Foothold) -> Point | None:
    return f.center if f.center is not None and abs(b[2] - a[2]) > 1e-12 else None


def leg_step_time(leg: Leg, params: GaitParams) -> float:
    """Step time [s] of a leg: the request's own, else the gait's (turn) step time."""
    req = leg.request
    if isinstance(req, Rotate):
        return req.step_time or params.turn_step_time
    return req.step_time or params.step_time


def lead_candidates(leg: Leg, stand: Pose) -> list[Side]:
    """First swing foot from standstill at ``stand`` for the first ``leg``, preferred first: the
    side its arc moves to (LIP_MATH §5 table, "leader"), else the side it turns to; a turn in
    place must lead with its leader. The other side is tried when the preferred one fails."""
    req = leg.request
    if isinstance(req, Rotate):
        return [Side.LEFT if req.angle > 0 else Side.RIGHT]
    tgt = leg.target or compose(stand, req.forward, req.sideways, req.turn)
    _, vy, dth = se2_log(*relative(stand, tgt))
    if abs(vy) > EPS:
        first = Side.LEFT if vy > 0 else Side.RIGHT
    else:
        first = Side.RIGHT if dth < 0 else Side.LEFT
    return [first, first.other]


def onspot_footholds(
    origin: Pose, first: Side, k: int, legs: list[Leg], params: GaitParams
) -> list[Foothold]:
    """``k`` on-spot steps at the stance ``origin`` ∘ (0, ±a), ``first`` swinging first, at the
    first leg's step time (section 4: a reversal decelerates first)."""
    out = []
    side = first
    T = leg_step_time(legs[0], params) if legs else params.step_time
    for _ in range(k):
        pose = compose(origin, 0.0, side.sign * params.half_spacing, 0.0)
        rid = legs[0].request_id if legs else None
        out.append(Foothold(side, pose, T, rid))
        side = side.other
    return out


def _last_pose_of(side: str, footholds: list[Foothold], now: Pose) -> Pose:
    for f in reversed(footholds):
        if f.side == side:
            return f.pose
    return now


def chain_footholds(
    params: GaitParams,
    legs: list[Leg],
    left: Pose,
    right: Pose,
    origin: Pose,
    *,
    first: Side,
    ramp_start: bool,
    ramp: int = 0,
) -> tuple[list[Foothold], list[Leg]]:
    """Footholds of every leg walked from ``origin`` with the feet now at ``left``/``right``,
    the first swing foot being ``first``, and the legs with their origins and targets filled
    in; a closing step brings the feet parallel at the last target (LIP_MATH §3.3 closing half
    step). ``ramp`` goes to the first leg if it is a translation (:func:`translate_footholds`)."""
    feet = {Side.LEFT: left, Side.RIGHT: right}
    out: list[Foothold] = []
    here = origin
    done = []
    for i, leg in enumerate(legs):
        req = leg.request
        T = leg_step_time(leg, params)
        last = i == len(legs) - 1
        nxt = first if not out else out[-1].side.other
        if isinstance(req, Rotate):
            tgt = end_pose(here, [req])
            fh = turn_footholds(
                here, req, nxt, params, step_time=T, last=last, request_id=leg.request_id
            )
        else:
            tgt = (
                leg.target
                if leg.target is not None
                else compose(here, req.forward, req.sideways, req.turn)
            )
            fh = translate_footholds(
                here, tgt, nxt, params, step_time=T, speed=req.speed,
                ramp_start=ramp_start and i == 0, ramp_end=last, request_id=leg.request_id,
                ramp=ramp if i == 0 and ramp_start else 0,
            )  # fmt: skip
        done.append(Leg(leg.request_id, req, tgt, here))
        out += fh
        here = tgt
    a = params.half_spacing
    if not out and done:
        # nothing to walk: the foot that swings next still comes parallel at ±a
        want = compose(here, 0.0, first.sign * a, 0.0)
        now = feet[first]
        if math.dist(now[:2], want[:2]) > 1e-9 or abs(now[2] - want[2]) > 1e-9:
            leg = done[-1]
            out.append(Foothold(first, want, leg_step_time(leg, params), leg.request_id))
    if out:
        final = out[-1]
        # the final foot lands at target ∘ (0, ±a); the other one closes parallel to it
        want = compose(here, 0.0, -final.side.sign * a, 0.0)
        side = final.side.other
        prev = _last_pose_of(side, out, feet[side])
        if math.dist(prev[:2], want[:2]) > 1e-9 or abs(prev[2] - want[2]) > 1e-9:
            out.append(Foothold(side, want, final.T, final.request_id))
    return out, done


def plan_problem(
    params: GaitParams,
    zmps: list[Point],
    supports: list[Pose],
    feet: dict[str, Pose],
    *,
    support: Side,
    queue: list[Foothold],
) -> str:
    """'' if every real ZMP lies in its support sole (``ZMP_MARGIN`` inside) and every swing of
    ``queue`` keeps ``FOOT_CLEARANCE`` from the support sole (section 1), else the first reason.
    ``feet``: the feet now (updated in place as the queue is walked)."""
    L, W = params.sole_length, params.sole_width
    for i, (z, q) in enumerate(zip(zmps, supports, strict=True)):
        if not zmp_in_sole(*z, q, L, W, margin=ZMP_MARGIN):
            return f"real ZMP {i + 1} leaves its sole by more than the {ZMP_MARGIN} m margin"
    ids = [f.request_id for f in queue]
    for i, f in enumerate(queue):
        if f.side == support:
            return f"foothold {i + 1} would swing the support foot"
        a, b = feet[f.side], f.pose
        cen = _swing_center(a, b, f)
        lo = i - CHECKED_SWINGS < 0 or ids[i - CHECKED_SWINGS] != f.request_id
        hi = i + CHECKED_SWINGS >= len(ids) or ids[i + CHECKED_SWINGS] != f.request_id
        n_checks = SWING_CHECKS if lo or hi or f.nature is Nature.ROTATE else 0
        if n_checks == 0 and soles_overlap(feet[support], b, L, W, FOOT_CLEARANCE):
            return f"foothold {i + 1} ({f.side}) lands within {FOOT_CLEARANCE} m of the other"
        for k in range(n_checks + 1 if n_checks else 0):
            s = swing_pose(a, b, k / n_checks, cen)
            if soles_overlap(feet[support], s, L, W, FOOT_CLEARANCE):
                gap = FOOT_CLEARANCE
                return f"swing {i + 1} ({f.side}) comes within {gap} m of the other sole"
        feet[f.side] = b
        support = f.side
    return ""


class StepPattern:
    """Re-entrant walk along a queue of footholds (module docstring), field frame throughout.

    Stages: ['start-shift' → 'pre-step' →] 'step'… (the last step too) → 'end-shift' → 'done'.
    Built with :meth:`from_stand` (double support, COM maybe moving) or :meth:`from_stance` (a
    foot has just landed and the other one swings next).
    """

    nature = Nature.STEP

    def __init__(self, params: GaitParams, left: Pose, right: Pose) -> None:
        self.p, self.tc = params, params.tc
        self.left, self.right = left, right
        self.queue: list[Foothold] = []
        self.legs: list[Leg] = []
        self.next_support = Side.LEFT
        self.stage = Stage.STEP
        self.start_rid: int | None = None
        self.last_rid: int | None = None
        self.T0 = 0.0
        self.y_i0 = 0.0
        self.lead = Side.LEFT
        self.message = ""
        self._start_cost = 0.0
        #: T1 [s] of this walk's start quintic when a cut from a moving COM lengthened it
        #: (section 4), else None (``GaitParams.shift_time``)
        self.start_shift_time: float | None = None
        self.stopping = False

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_stand(
        cls,
        params: GaitParams,
        left: Pose,
        right: Pose,
        state: tuple[float, float, float, float],
        legs: list[Leg],
    ) -> StepPattern:
        """A walk from double support (standing, or cutting a double-support phase)."""
        pat = cls(params, left, right)
        stand = pat._stand_pose()
        pat.legs = list(legs)
        best: tuple[float, str, StepPattern] | None = None
        ramps = range(MAX_START_RAMP + 1) if isinstance(legs[0].request, Translate) else (0,)
        for ramp in ramps:
            for lead in lead_candidates(pat.legs[0], stand):
                cand = cls(params, left, right)
                cand.legs = list(legs)
                cand.queue = cand._build(stand, lead, ramp_start=True, ramp=ramp)
                if not cand.queue:
                    continue
                cand.stage, cand.lead = Stage.START_SHIFT, lead
                cand.next_support = lead.other
                reason = cand._plan_start(state)
                score = math.inf if reason else cand._start_cost
                if best is None or score < best[0]:
                    best = (score, reason, cand)
                if not reason:
                    break  # the preferred leader works
            if best is not None and not best[1]:
                break  # the fewest steps that work
        if best is None:
            raise InfeasibleStep("nothing to walk: the requests end where the robot stands")
        if best[1]:
            raise InfeasibleStep(best[1])
        return best[2]

    @classmethod
    def from_stance(
        cls,
        params: GaitParams,
        *,
        left: Pose,
        right: Pose,
        support: Side,
        state: tuple[float, float, float, float],
        legs: list[Leg],
    ) -> StepPattern:
        """A walk that continues from single support on ``support`` (a direct connection)."""
        reason = "no legs"
        for onspot in range(MAX_ONSPOT + 1):
            pat = cls(params, left, right)
            pat.legs = list(legs)
            pat.next_support = support
            sup = pat._foot(support)
            origin = compose(sup, 0.0, -support.sign * params.half_spacing, 0.0)
            pat.queue = onspot_footholds(origin, support.other, onspot, pat.legs, params)
            first = support.other if not pat.queue else pat.queue[-1].side.other
            pat.queue += pat._build(origin, first, ramp_start=False)
            reason = pat.check(state)
            if not reason:
                if onspot:
                    pat.message = f"direct connection with {onspot} on-spot step(s)"
                return pat
        raise InfeasibleStep(f"direct connection refused: {reason}")

    def duration(self) -> float:
        """Time [s] from now to standing again, as planned (T1, T(0), the steps, T_L, T1)."""
        t = sum(f.T for f in self.queue) + self.T_last + self._shift_time(end=True)
        if self.stage is Stage.START_SHIFT:
            t += self._shift_time(end=False) + self.T0
        elif self.stage is Stage.PRE_STEP:
            t += self.T0
        return t

    def _shift_time(self, end: bool) -> float:
        """T1 [s] of the start (``end`` False) or end quintic: the turn's when the first (last)
        leg is a turn (``GaitParams.shift_time``)."""
        if not end and self.start_shift_time is not None:
            return self.start_shift_time
        leg = (self.legs[-1] if end else self.legs[0]) if self.legs else None
        return self.p.shift_time(leg is not None and isinstance(leg.request, Rotate))

    # ------------------------------------------------------------------ footholds
    def _foot(self, side: Side) -> Pose:
        return self.left if side == Side.LEFT else self.right

    def _stand_pose(self) -> Pose:
        lf, rf = self.left, self.right
        d = wrap_angle(rf[2] - lf[2])
        return (0.5 * (lf[0] + rf[0]), 0.5 * (lf[1] + rf[1]), lf[2] + 0.5 * d)

    def _build(
        self, origin: Pose, first: Side, *, ramp_start: bool, ramp: int = 0
    ) -> list[Foothold]:
        """Footholds of every leg from ``origin`` (:func:`chain_footholds`); the legs learn
        their origins and targets."""
        out, self.legs = chain_footholds(
            self.p, self.legs, self.left, self.right, origin, first=first,
            ramp_start=ramp_start, ramp=ramp,
        )  # fmt: skip
        if self.legs:
            self.last_rid = self.legs[-1].request_id
            self.start_rid = self.legs[0].request_id
        return out

    # ------------------------------------------------------------------ ZMPs (section 1)
    @property
    def T_last(self) -> float:
        T = self.queue[-1].T if self.queue else self.p.step_time
        return min(max(0.5 * T, T_MIN), T_MAX)

    def _horizon(self, queue: list[Foothold]) -> tuple[list[Point], list[float], list[Pose]]:
        sup = self._foot(self.next_support)
        poses = [sup, *[f.pose for f in queue]]
        durs = [f.T for f in queue] + [self.T_last]
        return [q[:2] for q in poses], durs, poses

    def zmps(self, state: tuple[float, float, float, float]) -> list[Point]:
        """Real ZMPs (S1) of the next ``HORIZON`` primitives from the COM ``state``; (S1′) when
        the horizon reaches the stop."""
        if len(self.queue) <= HORIZON:
            return self._rest(state)[0]
        sup, durs, _ = self._horizon(self.queue[:HORIZON])
        durs[-1] = self.queue[HORIZON].T
        return rest_zmps(state[:2], state[2:], sup, durs, self.tc)

    def _rest(self, state: tuple[float, float, float, float]) -> tuple[list[Point], list[Pose]]:
        """Real ZMPs of the whole queue to its stop and the support poses: (S1′), the COM at rest
        over the final feet (section 1, "A stop over the feet"), where all of them then lie in
        their soles, else (S1)."""
        sup, durs, poses = self._horizon(self.queue)
        c, v = state[:2], state[2:]
        plain = rest_zmps(c, v, sup, durs, self.tc)
        if len(sup) < 2:
            return plain, poses
        last = poses[-1]
        beside = next(
            (f.pose for f in reversed(self.queue) if f.side != self.queue[-1].side),
            self._foot(self.queue[-1].side.other),
        )
        mid = (0.5 * (last[0] + beside[0]), 0.5 * (last[1] + beside[1]))
        u = (math.cos(last[2]), math.sin(last[2]))
        zs = rest_zmps(c, v, sup, durs, self.tc, at=(mid, u))
        L, W = self.p.sole_length, self.p.sole_width
        if all(zmp_in_sole(*z, q, L, W, margin=ZMP_MARGIN) for z, q in zip(zs, poses, strict=True)):
            return zs, poses
        return plain, poses

    def check(self, state: tuple[float, float, float, float]) -> str:
        """'' if the plan from ``state`` keeps every ZMP in its sole and the soles apart."""
        zs, poses = self._rest(state)
        feet = {Side.LEFT: self.left, Side.RIGHT: self.right}
        return plan_problem(self.p, zs, poses, feet, support=self.next_support, queue=self.queue)

    # ------------------------------------------------------------------ start (section 2)
    def _plan_start(self, state: tuple[float, float, float, float]) -> str:
        """Choose T(0) (section 2); '' if feasible, else the reason."""
        tc, a = self.tc, self.p.half_spacing
        stand = self._stand_pose()
        fr = Frame(stand[0], stand[1], stand[2])
        sig = self.lead.sign
        cx, _ = fr.to_local(state[:2])

        def after_prestep(th: float) -> tuple[float, float, float, float]:
            x, y = fr.point((cx, 0.0))
            vx, vy = fr.vec((0.0, -sig * th * a / tc))
            return (x, y, vx, vy)

        lo, hi = math.tanh(T_MIN / tc), math.tanh(T_MAX / tc)
        sup0 = self._foot(self.next_support)[:2]
        z0 = self.zmps(after_prestep(0.0))[0]
        z1 = self.zmps(after_prestep(1.0))[0]
        d0 = (z0[0] - sup0[0], z0[1] - sup0[1])
        d1 = (z1[0] - z0[0], z1[1] - z0[1])
        nn = d1[0] ** 2 + d1[1] ** 2
        th = -(d0[0] * d1[0] + d0[1] * d1[1]) / nn if nn > 0 else 0.5 * (lo + hi)
        th = min(max(th, lo), hi)
        self.T0 = tc * math.atanh(th)
        C0 = math.cosh(self.T0 / tc)
        self.y_i0 = sig * (C0 - 1.0) / C0 * a
        st = after_prestep(th)
        self._start_cost = math.hypot(d0[0] + th * d1[0], d0[1] + th * d1[1])
        return self.check(st)

    # ------------------------------------------------------------------ segments
    def next_segment(self, state: tuple[float, float, float, float], t0: float) -> Segment | None:
        """The segment starting at boundary time t0 [s] from the COM ``state`` (field frame)."""
        p, tc = self.p, self.tc
        c, v = (state[0], state[1]), (state[2], state[3])
        match self.stage:
            case Stage.START_SHIFT:
                self.stage = Stage.PRE_STEP
                return self._start_shift(c, v, t0)
            case Stage.PRE_STEP:
                self.stage = Stage.STEP
                lead = self._foot(self.lead)
                stand = self._stand_pose()
                fr = Frame(stand[0], stand[1], stand[2])
                cx, _ = fr.to_local(c)
                _, ly = fr.to_local(lead[:2])
                z = fr.point((cx, ly))
                return self._still(
                    Phase.PRE_STEP, t0, self.T0, side=self.lead, ankle=lead[:2], c=c, v=v, z=z,
                    rid=self.start_rid,
                )  # fmt: skip
            case Stage.STEP if self.queue:
                return self._step(c, v, t0)
            case Stage.STEP:  # the queue has run out: the last step
                self.stage = Stage.END_SHIFT
                sup = self._foot(self.next_support)
                z = rest_zmps(c, v, [sup[:2]], [self.T_last], tc)[0]
                z = _clamp_in_sole(z, sup, p)
                return self._still(
                    Phase.LAST_STEP, t0, self.T_last, side=self.next_support, ankle=sup[:2], c=c,
                    v=v, z=z, rid=self.last_rid,
                )  # fmt: skip
            case Stage.END_SHIFT:
                self.stage = Stage.DONE
                mid = self._stand_pose()[:2]
                return self._shift(Phase.END_SHIFT, t0, c, v, mid, end=True)
            case _:
                return None

    def _start_shift(self, c: Point, v: Point, t0: float) -> Segment:
        """The start quintic (section 2) from the COM (c, v) to rest at y_i0 of the stand."""
        stand = self._stand_pose()
        fr = Frame(stand[0], stand[1], stand[2])
        cx, _ = fr.to_local(c)
        return self._shift(Phase.START_SHIFT, t0, c, v, fr.point((cx, self.y_i0)), end=False)

    def _shift(
        self, phase: Phase, t0: float, c: Point, v: Point, goal: Point, *, end: bool
    ) -> Segment:
        """The start (``end`` False) or end quintic from the COM (c, v) to rest at ``goal``."""
        seg = shift_segment(
            IDENTITY, phase, t0, self._shift_time(end=end), c0=c, c1=goal,
            feet=(self.left, self.right), tc=self.tc, v0=v,
        )  # fmt: skip
        return self._tag(seg, self.last_rid if end else self.start_rid)

    def _still(
        self, phase: Phase, t0: float, T: float, *, side: Side, ankle: Point, c: Point, v: Point,
        z: Point, rid: int | None,
    ) -> Segment:  # fmt: skip
        """A LIP primitive in double support (both feet down, ZMP under ``side``'s ankle): from
        the COM (``c``, ``v``) with LIP ZMP ``z``, the desired ZMP at ``ankle``, request ``rid``."""
        feet = (self.left, self.right)
        seg = lip_segment(
            IDENTITY,
            phase,
            t0,
            T,
            support=side,
            zmp_desired=ankle,
            c0=c,
            v0=v,
            zmp=z,
            feet0=feet,
            feet1=feet,
            tc=self.tc,
        )
        return self._tag(seg, rid)

    def _tag(self, seg: Segment, rid: int | None) -> Segment:
        seg.request_id = rid
        return seg

    def _step(self, c: Point, v: Point, t0: float) -> Segment:
        p, tc = self.p, self.tc
        sup_side = self.next_support
        sup = self._foot(sup_side)
        z = self.zmps((c[0], c[1], v[0], v[1]))[0]
        z = _clamp_in_sole(z, sup, p)
        f = self.queue.pop(0)
        a = self._foot(f.side)
        before = (self.left, self.right)
        if f.side == Side.LEFT:
            self.left = f.pose
        else:
            self.right = f.pose
        after = (self.left, self.right)
        phase = Phase.CLOSING_STEP if not self.queue else Phase.STEP
        seg = lip_segment(
            IDENTITY, phase, t0, f.T, support=sup_side, zmp_desired=sup[:2], c0=c, v0=v, zmp=z,
            feet0=before, feet1=after, swing=f.side, height=p.swing_height, tc=tc,
            arc_center=_swing_center(a, f.pose, f), nature=f.nature,
        )  # fmt: skip
        self.next_support = f.side
        return self._tag(seg, f.request_id)

    # ------------------------------------------------------------------ re-entrance
    def can_replan(self) -> bool:
        return self.stage is Stage.STEP

    def can_halt(self) -> bool:
        return self.stage is Stage.STEP and not self.stopping

    def halt(
        self,
        state: tuple[float, float, float, float],
        rid: int | None = None,
        *,
        ramp: bool = True,
    ) -> str:
        """Stop as soon as the sole margins allow: the swing foot closes parallel next to the
        support foot, else (with ``ramp``) half a step on (section 1, "A halt half a step on"),
        else after up to ``MAX_ONSPOT`` on-spot steps. Returns a note ('' = at once)."""
        if not self.can_halt():
            return ""
        self.stopping = True
        sup = self._foot(self.next_support)
        origin = compose(sup, 0.0, -self.next_support.sign * self.p.half_spacing, 0.0)
        rid = self.last_rid if rid is None else rid
        self.last_rid = rid
        T = self.queue[0].T if self.queue else self.p.step_time
        a = self.p.half_spacing
        end = Leg(rid, self.legs[-1].request, origin, origin, halt=True) if self.legs else None
        # the swing foot closes beside the support (k = 1), or after k − 1 on-spot steps; a
        # cruise too fast to stop on its support foot closes half a step on (section 1, "A halt
        # half a step on"): tried after the halt at once, before the extra on-spot steps
        plans = [(0.0, k) for k in range(1, MAX_ONSPOT + 2)]
        on = -relative(sup, self._foot(self.next_support.other))[0]
        if abs(on) > EPS and ramp:
            plans.insert(1, (0.5 * on, 2))
        for dx, k in plans:
            side, q = self.next_support.other, []
            for _ in range(k):
                q.append(Foothold(side, compose(origin, dx, side.sign * a, 0.0), T, rid))
                side = side.other
            self.queue = q
            if not self.check(state):
                if end is not None and dx != 0.0:
                    end = Leg(rid, end.request, compose(origin, dx, 0.0, 0.0), origin, halt=True)
                self.legs = [end] if end else []
                if dx != 0.0:
                    return f"halt half a step on ({dx:+.3f} m)"
                return "" if k == 1 else f"halt after {k - 1} extra on-spot step(s)"
        self.queue = self.queue[:1]
        self.legs = [end] if end else []
        return "halt with the ZMP clamped into the sole"

    @property
    def halting(self) -> bool:
        return self.stopping or self.stage in (Stage.END_SHIFT, Stage.DONE)

    @property
    def frame(self) -> Frame:
        """Heading frame of the stance: mid-point of the landed feet, yaw of the next support."""
        mid = self._stand_pose()
        return Frame(mid[0], mid[1], self._foot(self.next_support)[2])

    @property
    def target(self) -> Point:
        """Final feet mid-point (local to :attr:`frame`)."""
        end = self.legs[-1].target if self.legs and self.legs[-1].target else self._stand_pose()
        return self.frame.to_local(end[:2])

    def planned_footsteps(self, t_boundary: float) -> list[Footstep]:
        """Future footholds as planned ``Footstep``s with estimated landing times, field frame."""
        t = t_boundary
        if self.stage is Stage.START_SHIFT:
            t += self._shift_time(end=False) + self.T0
        elif self.stage is Stage.PRE_STEP:
            t += self.T0
        out = []
        for f in self.queue:
            t += f.T
            out.append(Footstep(f.side, f.pose[0], f.pose[1], f.pose[2], t, False))
        return out


def double_support_hull(pat: StepPattern) -> list[Point]:
    """The hull of both soles of ``pat``, each ``ZMP_MARGIN`` inside (anticlockwise)."""
    L, W, m = pat.p.sole_length, pat.p.sole_width, ZMP_MARGIN
    return hull_points([q for f in (pat.left, pat.right) for q in sole_corners(*f, L, W, grow=-m)])


def start_shift_margin(
    pat: StepPattern, state: tuple[float, float, float, float], hull: list[Point] | None = None
) -> float:
    """Least signed distance [m] of the start quintic's LIP ZMP p = x − T_C²ẍ of ``pat`` inside
    the double support (``hull``, default :func:`double_support_hull`; negative outside) over
    ``SHIFT_SAMPLES`` intervals, from the COM ``state`` (section 4, "A cut from a moving COM")."""
    seg = pat._start_shift((state[0], state[1]), (state[2], state[3]), 0.0)
    if hull is None:
        hull = double_support_hull(pat)
    least = math.inf
    for i in range(SHIFT_SAMPLES + 1):
        _, _, _, _, zx, zy = seg.com(seg.T * i / SHIFT_SAMPLES)
        least = min(least, signed_distance_inside(hull, (zx, zy)))
    return least


def fit_start_shift(pat: StepPattern, state: tuple[float, float, float, float]) -> None:
    """Lengthen the start quintic of ``pat``, a cut from the moving COM ``state``, when the
    gait's T1 asks for a ZMP further outside the soles than the same quintic from rest: the
    shortest of ``SHIFT_STRETCH`` × T1 that does not; T1 when none does (a longer double support
    that still leaves the soles only delays the first step). Section 4, "A cut from a moving
    COM"; sets ``pat.start_shift_time``."""
    pat.start_shift_time = None
    base = pat._shift_time(end=False)
    hull = double_support_hull(pat)  # the feet are the same for every duration tried
    want = min(0.0, start_shift_margin(pat, (state[0], state[1], 0.0, 0.0), hull)) - 1e-9
    if start_shift_margin(pat, state, hull) >= want:
        return
    for k in SHIFT_STRETCH:
        pat.start_shift_time = k * base
        if start_shift_margin(pat, state, hull) >= want:
            return
    pat.start_shift_time = None
