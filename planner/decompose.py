"""Decompose a planned path into robot-relative walk requests, and estimate their duration.

``decompose(path, params)`` turns the waypoints of a ``Path`` (field frame) into a list of
``Rotate`` (turn in place, ``center_x = 0``) and ``Translate`` (a walk forward and/or sideways
in the robot frame, straight or, at a rounded corner, on an arc with ``turn``: "Corners" below)
requests. Each request is expressed in the robot frame at the moment it starts (LIP_MATH §5);
the engine splits a request into steps within ℓx, ℓy, θmax, so one request may be long.
``integrate(requests, start_pose)`` composes them back into a field pose. The session walks
the list as one chain, without halting between requests (``sim.gait.stepping``).

Cost model (``estimate_time``, seconds). A chain's time is ``chain_duration`` (the engine's own
step plan, exact up to the 20 ms sample time), and a chained heading choice compares the steps
alone (``chained_translate_time``, ``chained_rotate_time``). The standstill model below
(``chained=False``, ``standstill_time``: every request a walk from standstill to standstill) is
the stop-and-go programme's, and what a chain the step pattern refuses is walked as. Its time
follows the engine's structure (LIP_MATH §2–§4):

* Translate(f, s), step time T (``step_time`` or ``params.step_time``):
  ``N = nb_steps(f, s, ℓx, ℓy)`` (§3.3, ``sim.gait.nb_steps``);
  start = T1 (phase-1 quintic, ``phase1_time``) + T(0) (phase 2, eqs 14–15 with
  ``Th0 = tanh(T/2T_C) − |l_y|/(2aS)``, ``l_y = 2s/N``, clamped to [0.02, 0.30] s);
  walk = N primitives of T, plus the closing half step's primitive T when f ≠ 0 (§3.3: the
  next-to-last primitive of the halt, §3.4);
  halt = last primitive ≈ T(0) (§3.4 item 2, the mirror of phase 2) + final quintic T1.
* Rotate(θ), step time T (``turn_step_time``): n leader/follower pairs, i.e. 2n primitives of T;
  start = T1 + T(0), halt = T(0) + T1 (§4.5 item 4; T1 = ``turn_phase1_time``), plus one
  closing step T when the turn uses the wide stance (``turn_foot_spacing``). The duration comes
  from the engine's turn plan (``sim.gait.rotation.plan_turn``, ``TurnPlan.duration``), which
  picks n ≥ ⌈|θ|/θmax⌉ and the stance so that the soles stay apart; without it n = ⌈|θ|/θmax⌉
  and T(0) = T/2.

So, walked from standstill, turning costs ≈ 0.6 s of start/halt plus 0.36 s per step pair, and
every extra request adds a halt and a restart (≈ 0.7 s; chained, none). Walking sideways needs
twice as many steps as forward (§3.3: ny = 2⌈|s|/ℓy⌉), so for a short segment at a large angle
to the current heading a sidestep (or a diagonal walk) beats turn-walk-turn; for long segments
turning wins.

Choice of headings: for every path segment the robot walks with some heading h (the translation is
then the segment in the frame rotated by h). Candidate headings are the start yaw, the goal yaw,
and each segment's direction plus 0, ±90° and 180°. A dynamic programme over the segments picks
the heading sequence of least total estimated time (turn between headings when they differ, walk
each segment, final turn to the goal yaw). Before that, nearly collinear waypoints are merged:
a waypoint is dropped when the replacing chord passes within ``merge_tol`` (default 5 mm) of every
dropped point, which the planner's clearance margin (5 cm by default) absorbs.

Corners (chained walks, ``round_corners``). A corner of heading change Δ [rad] between two
forward legs (each faces where it goes, crab ≤ ``MAX_CRAB``) is walked on the constant-twist arc
of sim/gait/stepping.py section 3 instead of a turn in place. Frames: the field frame for points,
the robot frame at A for the request. With d = ``corner_cut(Δ)`` [m] (the shortest arc whose
steps stay full: 2⌈|Δ|/Δ_arc⌉ + 2 steps of ℓx, Δ_arc = ``arc_turn_max``), A lies d before the
corner point P on the first leg and B d after it on the second; in A's frame
B − A = (d(1 + cos Δ), d sin Δ) and the request is ``Translate(d(1 + cos Δ), d sin Δ, turn=Δ)``;
the legs lose d each, so the poses at A and B, and every later pose, are those of the turn in
place (``integrate`` ends at the same pose). The arc is tangent to both legs (radius
R = d / tan(|Δ|/2)) and passes d·tan(|Δ|/4) inside P, towards the obstacle a tightened path
bends round: it is rounded only when that is ≤ ``CORNER_BULGE`` (3 cm of the planner's 5 cm
margin, as the approach arc), when the chord's crab tan(|Δ|/2) ≤ ``APPROACH_CRAB`` and when both
legs are ≥ d long beyond what a neighbouring arc already took. With the default gait
(ℓx 0.07 m, Δ_arc 20°): d = 0.140 / 0.141 / 0.215 / 0.295 m and the inward pass 0.6 / 1.2 /
2.8 / 5.9 cm at Δ = 10 / 20 / 30 / 45°, so corners up to 30° are rounded. Checked numerically
(tests/test_follow_continuous.py): two 3 m legs with a 10, 20 or 30° corner, walked by the
engine, end at the same pose within 1 mm and 0.1°, in 21.62 s instead of 22.16 s, with the COM
at most 4.1 cm off the planned polyline (1.7 cm with the turn in place); the property tests walk
random rounded chains within the engine's step limits, and planned paths within 5 mm +
``CORNER_BULGE`` of the walked ones (tests/test_decompose_requests.py).

Requests are then generated closed-loop: each translation targets the next kept waypoint from the
pose integrated so far, so rounding never accumulates; translations shorter than 0.1 mm and turns
smaller than 1e-4 rad are omitted (their residue is carried by the next request).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence

import numpy as np

from planner.errors import EmptyPath, InvalidPlanRequest, PlannerError
from planner.limits import parse_pose
from sim.gait import GaitParams, Rotate, Stop, Translate, nb_steps
from sim.gait.errors import GaitError
from sim.gait.footsteps import CEIL_TOL
from sim.gait.frames import Pose, compose, relative, wrap_angle
from sim.gait.requests import MAX_DISTANCE
from sim.gait.stepping import chain_duration, corner_cut
from sim.gait.translation import T_MAX, T_MIN, walk_steps

#: Translations shorter than this are omitted [m].
MIN_TRANSLATION = 1e-4
#: Rotations smaller than this are omitted [rad].
MIN_ROTATION = 1e-4


#: A translation longer than this [m] keeps its lateral component within ``MAX_CRAB`` of its
#: length and never walks backwards (a humanoid faces where it goes on long legs).
SHORT_LEG = 0.5
MAX_CRAB = 0.15
#: Largest distance [m] the final approach arc may leave the straight last segment (its
#: sagitta, chord/2 · tan(|θ|/4)); the planner's clearance margin is 5 cm by default.
APPROACH_BULGE = 0.03
#: Largest crab (lateral / forward speed) of the approach arc: it is short (< 1 m).
APPROACH_CRAB = 0.3
#: Largest distance [m] a rounded corner's arc passes inside the corner point (d·tan(|Δ|/4),
#: module docstring "Corners"): the approach arc's bound, within the 5 cm clearance margin.
CORNER_BULGE = APPROACH_BULGE


def integrate(requests: Iterable[Translate | Rotate], start_pose: Sequence[float]) -> Pose:
    """Field pose (x, y, yaw) [m, rad] after executing ``requests`` from ``start_pose`` (x, y[,
    yaw]; ``InvalidPlanRequest`` for anything else, as ``plan_path``'s start).

    Translate(f, s, turn): the robot moves by R(yaw)·(f, s) and turns by ``turn``.
    Rotate(θ, x_c): the robot-frame point (x_c, 0) is the centre; the robot origin moves on the
    circle about it by θ and the yaw grows
    by θ (for x_c = 0 a turn in place), LIP_MATH §4.
    """
    start = parse_pose("integrate: start_pose", start_pose)
    if start is None:
        raise InvalidPlanRequest(f"integrate: start_pose must be finite, got {start_pose!r:.60}")
    pose = start
    for r in requests:
        if not isinstance(r, (Translate, Rotate)):
            raise PlannerError(f"integrate: expected Translate or Rotate, got {r!r}")
        x, y, yaw = compose(pose, *r.motion)
        pose = (x, y, wrap_angle(yaw))
    return pose


def _check_params(where: str, params: object) -> None:
    """``InvalidPlanRequest`` unless ``params`` is a ``GaitParams`` (None or a dict ended in an
    AttributeError deep inside)."""
    if not isinstance(params, GaitParams):
        raise InvalidPlanRequest(f"{where}: params must be GaitParams, got {params!r:.60}")


def _t0_translation(params: GaitParams, step_time: float, ly: float) -> float:
    """Phase-2 duration T(0) [s] of a translation start (LIP_MATH §2.4, eqs 14–15)."""
    tc = params.tc
    s = math.sinh(step_time / tc)
    th0 = math.tanh(step_time / (2.0 * tc)) - abs(ly) / (2.0 * params.half_spacing * s)
    t0 = tc * math.atanh(th0) if 0.0 < th0 < 1.0 else T_MIN
    return min(max(t0, T_MIN), T_MAX)  # the engine's range (translation.py)


def translate_time(
    forward: float, sideways: float, params: GaitParams, step_time: float | None = None
) -> float:
    """Estimated duration [s] of Translate(forward, sideways) from and to standstill (module
    docstring, LIP_MATH §2–§3)."""
    t = params.step_time if step_time is None else step_time
    n = walk_steps(params, forward, sideways, t)[0]  # a fast stop's halved step counts
    t0 = _t0_translation(params, t, 2.0 * sideways / n)
    closing = t if abs(forward) / n > 1e-12 else 0.0
    return 2.0 * params.phase1_time + 2.0 * t0 + n * t + closing


@functools.lru_cache(maxsize=4096)
def _turn_plan(angle: float, t: float, params: GaitParams) -> float | None:
    """Duration [s] of the engine's own turn plan from and to standstill, or None if unavailable.

    The engine (``sim.gait.rotation.plan_turn``) picks the step count and stance (a wide stance
    opens and closes with one extra step, LIP_MATH §4.1) so that the soles stay apart and the
    ZMP stays feasible (§4.4), so the estimate asks the engine (``TurnPlan.duration``).
    """
    try:
        from sim.gait.rotation import plan_turn
    except ImportError:  # pragma: no cover - engine not present
        return None
    try:
        plan = plan_turn(angle, 0.0, t, params)
    except GaitError:
        return None
    return plan.duration(t, params.turn_phase1_time)


def rotate_time(angle: float, params: GaitParams, step_time: float | None = None) -> float:
    """Estimated duration [s] of Rotate(angle) in place from and to standstill (LIP_MATH §4):
    the engine's turn plan duration when available, else T1 + T(0) + 2n·T + T(0) + T1 with
    n = ⌈|θ|/θmax⌉ and T(0) = T/2."""
    t = params.turn_step_time if step_time is None else step_time
    n = max(1, math.ceil(abs(angle) / params.max_step_turn - CEIL_TOL))
    # cached per 1e-6 rad: the heading programme asks for many equal angles
    plan = _turn_plan(round(angle, 6), t, params) if abs(angle) > 0.0 else None
    if plan is not None:
        return plan
    return 2.0 * params.turn_phase1_time + t + 2 * n * t


def _rotate_time_by_steps(angle: float, params: GaitParams) -> float:
    """The heading programme's turn cost [s]: the engine's turn duration for the largest angle
    with the same step count n = ⌈|θ|/θmax⌉. The duration hardly depends on θ within one n, and
    one engine turn plan costs 1–2 ms, so evaluating it per distinct angle (hundreds per path)
    made a decomposition take ~0.2 s; per n it is cached after the first few plans."""
    n = max(1, math.ceil(abs(angle) / params.max_step_turn - CEIL_TOL))
    return rotate_time(round(math.copysign(n * params.max_step_turn, angle), 6), params)


def standstill_time(requests: Iterable[Translate | Rotate], params: GaitParams) -> float:
    """Estimated time [s] of ``requests`` each walked from and to standstill (the paper's
    execution, module docstring "Cost model"). Other request kinds (Stop) cost 0."""
    total = 0.0
    for r in requests:
        if isinstance(r, Translate):
            total += translate_time(r.forward, r.sideways, params, r.step_time)
        elif isinstance(r, Rotate):
            total += rotate_time(r.angle, params, r.step_time)
    return total


def estimate_time(
    requests: Iterable[Translate | Rotate], params: GaitParams, *, chained: bool = True
) -> float:
    """Estimated execution time [s] of ``requests``: chained into one walk (the default, as the
    session walks a plan: ``sim.gait.stepping.chain_duration``, exact up to the sample time), or
    each from and to standstill (``chained=False``, :func:`standstill_time`). A single straight
    translation or turn is the paper's pattern either way."""
    _check_params("estimate_time", params)
    reqs = list(requests)
    for r in reqs:
        if not isinstance(r, (Translate, Rotate, Stop)):
            raise InvalidPlanRequest(f"estimate_time: expected walk requests, got {r!r:.60}")
    reqs = [r for r in reqs if not isinstance(r, Stop)]
    single = len(reqs) == 1 and not (isinstance(reqs[0], Translate) and reqs[0].is_arc)
    if not reqs or not chained or single:
        return standstill_time(reqs, params)
    try:
        return chain_duration(reqs, params)
    except GaitError:  # a chain the step pattern refuses is walked request by request
        return standstill_time(reqs, params)


def chained_translate_time(forward: float, sideways: float, params: GaitParams) -> float:
    """Time [s] a translation adds to a chained walk: its steps only (no start, no halt)."""
    n = nb_steps(forward, sideways, params.max_step_x, params.max_step_y)
    return n * params.step_time


def chained_rotate_time(angle: float, params: GaitParams) -> float:
    """Time [s] a turn in place adds to a chained walk: 2n primitives of the turn T_st, plus the
    wide stance's opening step (the closing one is left out inside a chain)."""
    n = max(1, math.ceil(abs(angle) / params.max_step_turn - CEIL_TOL))
    wide = n * params.max_step_turn > math.radians(10.0)
    return (2 * n + (1 if wide else 0)) * params.turn_step_time


def merge_collinear(xy: np.ndarray, tol: float) -> np.ndarray:
    """Drop waypoints whose replacing chord passes within ``tol`` [m] of every dropped point."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) <= 2:
        return xy
    keep = [0]
    i = 0
    while i < len(xy) - 1:
        j = i + 1
        while j + 1 < len(xy) and _chord_dev(xy, i, j + 1) <= tol:
            j += 1
        keep.append(j)
        i = j
    return xy[keep]


def _chord_dev(xy: np.ndarray, i: int, j: int) -> float:
    a, b = xy[i], xy[j]
    d = b - a
    l2 = float(d @ d)
    pts = xy[i + 1 : j]
    if l2 <= 0.0:
        return float(np.hypot(*(pts - a).T).max())
    t = np.clip((pts - a) @ d / l2, 0.0, 1.0)
    return float(np.hypot(*(pts - a - t[:, None] * d).T).max())


def _choose_headings(
    seg: np.ndarray, start_yaw: float, goal_yaw: float, params: GaitParams, chained: bool = True
) -> list[float]:
    """Least-time heading per segment (dynamic programme, module docstring); ``chained``
    costs the walk as one chain (no start and halt per request) and keeps long legs facing
    forward (``SHORT_LEG``, ``MAX_CRAB``)."""
    psi = np.arctan2(seg[:, 1], seg[:, 0])
    length = np.hypot(seg[:, 0], seg[:, 1])
    cands = [start_yaw, goal_yaw]
    for p in psi:
        cands += [p, p + 0.5 * math.pi, p - 0.5 * math.pi, p + math.pi]
    uniq: list[float] = []
    for h in cands:
        h = wrap_angle(h)
        if all(abs(wrap_angle(h - u)) > 1e-9 for u in uniq):
            uniq.append(h)
    hs = np.array(uniq)
    m = len(hs)

    def rot(d: float) -> float:
        d = wrap_angle(d)
        if abs(d) < MIN_ROTATION:
            return 0.0
        return chained_rotate_time(d, params) if chained else _rotate_time_by_steps(d, params)

    def walk(f: float, sd: float) -> float:
        if not chained:
            return translate_time(f, sd, params)
        ln = math.hypot(f, sd)
        if ln > SHORT_LEG and (f < 0.0 or abs(sd) > MAX_CRAB * ln):
            return math.inf
        return chained_translate_time(f, sd, params)

    rot_cost = np.array([[rot(hb - ha) for hb in hs] for ha in hs])
    trans = np.empty((len(seg), m))
    for k in range(len(seg)):
        for b in range(m):
            rel = psi[k] - hs[b]
            trans[k, b] = walk(length[k] * math.cos(rel), length[k] * math.sin(rel))
    cost = np.array([rot(h - start_yaw) for h in hs]) + trans[0]
    back = []
    for k in range(1, len(seg)):
        tot = cost[:, None] + rot_cost
        arg = tot.argmin(axis=0)
        back.append(arg)
        cost = tot[arg, np.arange(m)] + trans[k]
    cost = cost + np.array([rot(goal_yaw - h) for h in hs])
    b = int(cost.argmin())
    idx = [b]
    for arg in reversed(back):
        b = int(arg[b])
        idx.append(b)
    return [float(hs[i]) for i in reversed(idx)]


def decompose(
    path: object,
    params: GaitParams,
    start_yaw: float | None = None,
    merge_tol: float = 0.005,
    *,
    chained: bool = True,
    round_corners: bool = True,
) -> list[Translate | Rotate]:
    """Walk requests reproducing ``path`` (a ``Path`` or an (N, 2|3) array, field frame) from its
    first waypoint with heading ``start_yaw`` [rad] (default: the first waypoint's yaw) to its last
    waypoint and yaw (last yaw; 0 for an (N, 2) array). ``integrate`` of the result from the
    start pose lands on the goal within float rounding, except for motions below
    ``MIN_TRANSLATION`` (0.1 mm) and ``MIN_ROTATION`` (1e-4 rad), which are left out (a path of
    1 µm gives no request and ends 1 µm off); see the module docstring for the choice
    between turning and sidestepping. ``chained`` (default) plans for one walk without halts
    (``WalkEngine.follow``): long legs face forward and the goal heading is taken on the approach
    (:func:`approach_arc`) and, with ``round_corners``, the corners between two forward legs
    on arcs (module docstring, "Corners"); ``chained=False`` is the stop-and-go programme.
    Raises ``EmptyPath`` for a path without waypoints and ``ValueError`` for non-finite values."""
    _check_params("decompose", params)
    wp = getattr(path, "waypoints", path)
    wp = np.asarray(wp, dtype=float)
    if wp.ndim != 2 or wp.shape[1] not in (2, 3):
        raise PlannerError(f"decompose: waypoints must be (N, 2) or (N, 3), got shape {wp.shape}")
    if len(wp) == 0:
        raise EmptyPath("decompose: the path has no waypoints (was a path found?)")
    if not np.isfinite(wp).all():
        raise PlannerError("decompose: waypoints contain NaN or inf")
    if not (isinstance(merge_tol, (int, float)) and math.isfinite(merge_tol) and merge_tol >= 0):
        raise PlannerError(f"decompose: merge_tol must be finite and >= 0, got {merge_tol!r}")
    yaw0 = float(wp[0, 2]) if wp.shape[1] == 3 else 0.0
    if start_yaw is not None:
        if not math.isfinite(start_yaw):
            raise PlannerError(f"decompose: start_yaw must be finite, got {start_yaw!r}")
        yaw0 = float(start_yaw)
    goal_yaw = float(wp[-1, 2]) if wp.shape[1] == 3 else 0.0
    xy = wp[:, :2]
    keep = [0] + [i for i in range(1, len(xy)) if np.hypot(*(xy[i] - xy[i - 1])) > MIN_TRANSLATION]
    xy = xy[keep]
    if len(keep) > 1 and keep[-1] != len(wp) - 1:
        xy[-1] = wp[-1, :2]
    xy = merge_collinear(xy, merge_tol)
    pose: Pose = (float(xy[0, 0]), float(xy[0, 1]), wrap_angle(yaw0))
    out: list[Translate | Rotate] = []

    def turn_to(h: float) -> None:
        nonlocal pose
        d = wrap_angle(h - pose[2])
        if abs(d) >= MIN_ROTATION:
            r = Rotate(float(d))
            out.append(r)
            pose = integrate([r], pose)

    if len(xy) > 1:
        seg = np.diff(xy, axis=0)
        headings = _choose_headings(seg, pose[2], goal_yaw, params, chained)
        for k, h in enumerate(headings):
            turn_to(h)
            tx, ty = xy[k + 1]
            f, sd, _ = relative(pose, (tx, ty, pose[2]))
            if math.hypot(f, sd) >= MIN_TRANSLATION:
                # a leg longer than one request may be (MAX_DISTANCE: a 40 m field's diagonal
                # is 68 m) is walked as equal parts, chained like any other requests
                n = max(1, math.ceil(math.hypot(f, sd) / MAX_DISTANCE))
                for _ in range(n):
                    t = Translate(float(f) / n, float(sd) / n)
                    out.append(t)
                    pose = integrate([t], pose)
    if chained and round_corners:
        out = _round_corners(out, params)
    if chained and out and isinstance(out[-1], Translate):
        last = out.pop()
        start = integrate(out, (float(xy[0, 0]), float(xy[0, 1]), wrap_angle(yaw0)))
        out += approach_arc(last, wrap_angle(goal_yaw - start[2]), params)
        pose = integrate(out, (float(xy[0, 0]), float(xy[0, 1]), wrap_angle(yaw0)))
    turn_to(goal_yaw)
    return out


def approach_arc(last: Translate, turn: float, params: GaitParams) -> list[Translate]:
    """The last straight translation, ending with a heading change ``turn`` [rad] taken on the
    approach: [straight part, arc] where the arc covers the last chord c of the segment and
    turns θa ≤ |turn|. The arc leaves the segment by its sagitta |c|/2 · tan(|θa|/4) ≤
    ``APPROACH_BULGE``, is at least (2⌈|θa|/Δ_arc⌉ + 2)·ℓx long so its steps stay full
    (sim/gait/stepping.py section 3), and crabs at most ``APPROACH_CRAB`` (the chord
    is θa/2 off the arc's mean heading); θa is the largest angle that meets all three."""
    length = math.hypot(last.forward, last.sideways)
    if abs(turn) < MIN_ROTATION or length < 2.0 * params.max_step_x or last.forward <= 0.0:
        return [last]
    ux, uy = last.forward / length, last.sideways / length
    crab = math.atan2(uy, ux)
    best = 0.0
    for n_open in range(1, 64):
        # a constant-twist arc along its chord walks at θa/2 off its heading: keep the whole
        # crab (the segment's own plus θa/2) within APPROACH_CRAB
        th = min(abs(turn), n_open * params.arc_turn_max)
        th = min(th, 2.0 * max(0.0, math.atan(APPROACH_CRAB) - abs(crab)))
        c_min = (2 * n_open + 2) * params.max_step_x
        if c_min > length:
            break
        c_max = 2.0 * APPROACH_BULGE / math.tan(th / 4.0) if th > 1e-9 else math.inf
        if c_min <= c_max and th > best:
            best = th
    th = best
    if th >= MIN_ROTATION:
        n_open = math.ceil(th / params.arc_turn_max - CEIL_TOL)
        c_min = (2 * n_open + 2) * params.max_step_x
        c = min(length, 2.0 * APPROACH_BULGE / math.tan(th / 4.0))
        c = max(c, c_min)
        out = []
        if length - c >= MIN_TRANSLATION:
            out.append(Translate(ux * (length - c), uy * (length - c)))
        out.append(Translate(ux * c, uy * c, turn=math.copysign(th, turn)))
        return out
    return [last]


def _forward_leg(r: Translate | Rotate) -> bool:
    """A straight translation that faces where it goes (crab within ``MAX_CRAB``)."""
    return (
        isinstance(r, Translate)
        and r.turn == 0.0
        and r.forward > 0.0
        and abs(r.sideways) <= MAX_CRAB * r.forward
    )


def _round_corners(reqs: list[Translate | Rotate], params: GaitParams) -> list[Translate | Rotate]:
    """Every turn in place between two forward legs replaced by an arc (module docstring,
    "Corners"), where the corner's heading change Δ allows it: the arc passes
    d·tan(|Δ|/4) ≤ ``CORNER_BULGE`` inside the corner point, its chord is Δ/2 off the heading
    (tan ≤ ``APPROACH_CRAB``), and both legs are at least d long beyond what they already give to
    a neighbouring arc (d = ``corner_cut``). The poses before and after every arc are those of
    the turn's, so ``integrate`` ends at the same pose."""
    out = list(reqs)
    k = 1
    while k + 1 < len(out):
        a, r, b = out[k - 1], out[k], out[k + 1]
        turn = isinstance(r, Rotate) and r.center_x == 0.0
        if not (turn and _forward_leg(a) and _forward_leg(b)):
            k += 1
            continue
        th = r.angle
        d = corner_cut(th, params)
        fits = (
            d * math.tan(abs(th) / 4.0) <= CORNER_BULGE
            and math.tan(abs(th) / 2.0) <= APPROACH_CRAB
            and a.forward - d >= 0.0
            and b.forward - d >= 0.0
        )
        if not fits:
            k += 1
            continue
        arc = Translate(d * (1.0 + math.cos(th)), d * math.sin(th), turn=th)
        before = Translate(a.forward - d, a.sideways)
        after = Translate(b.forward - d, b.sideways)
        out[k - 1 : k + 2] = [before, arc, after]
        k += 2  # ``after`` may be the leg before the next corner
    return [r for r in out if not _negligible(r)]


def _negligible(r: Translate | Rotate) -> bool:
    return (
        isinstance(r, Translate)
        and r.turn == 0.0
        and math.hypot(r.forward, r.sideways) < MIN_TRANSLATION
    )
