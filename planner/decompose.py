"""Decompose a planned path into robot-relative walk requests, and estimate their duration.

``decompose(path, params)`` turns the waypoints of a ``Path`` (field frame) into a list of
``Rotate`` (turn in place, ``center_x = 0``) and ``Translate`` (straight walk, forward and/or
sideways in the robot frame) requests. Each request is expressed in the robot frame at the
moment it starts (LIP_MATH §5); the engine splits a request into steps within ℓx, ℓy, θmax, so one
request may be long. ``integrate(requests, start_pose)`` composes them back into a field pose.

Cost model (``estimate_time``, seconds). Every request is a walk from standstill to standstill,
as the session issues the next request after the previous one has ended; its time follows the
engine's structure (LIP_MATH §2–§4):

* Translate(f, s), step time T (``step_time`` or ``params.step_time``):
  ``N = nb_steps(f, s, ℓx, ℓy)`` (§3.3, ``sim.gait.nb_steps``);
  start = T1 (phase-1 quintic, ``phase1_time``) + T(0) (phase 2, eqs 14–15 with
  ``Th0 = tanh(T/2T_C) − |l_y|/(2aS)``, ``l_y = 2s/N``, clamped to [0.02, 0.30] s);
  walk = N primitives of T, plus the closing half step's primitive T when f ≠ 0 (§3.3: the
  next-to-last primitive of the halt, §3.4);
  halt = last primitive ≈ T(0) (§3.4 item 2, the mirror of phase 2) + final quintic T1.
* Rotate(θ), step time T (``turn_step_time``): n leader/follower pairs, i.e. 2n primitives of T;
  start = T1 + T(0), halt = T(0) + T1 (§4.5 item 4), plus one closing step T when the turn uses
  the wide stance (``turn_foot_spacing``). The duration comes from the engine's turn plan
  (``sim.gait.rotation.plan_turn``, ``TurnPlan.duration``), which picks n ≥ ⌈|θ|/θmax⌉ and the
  stance so that the soles stay apart; without it n = ⌈|θ|/θmax⌉ and T(0) = T/2.

So turning costs ≈ 0.6 s of start/halt plus 0.36 s per step pair, and every extra request adds a
halt and a restart (≈ 0.7 s). Walking sideways needs twice as many steps as forward
(§3.3: ny = 2⌈|s|/ℓy⌉), so for a short segment at a large angle to the current heading a
sidestep (or a diagonal walk) beats turn-walk-turn; for long segments turning wins.

Choice of headings: for every path segment the robot walks with some heading h (the translation is
then the segment in the frame rotated by h). Candidate headings are the start yaw, the goal yaw,
and each segment's direction plus 0, ±90° and 180°. A dynamic programme over the segments picks
the heading sequence of least total estimated time (turn between headings when they differ, walk
each segment, final turn to the goal yaw). Before that, nearly collinear waypoints are merged:
a waypoint is dropped when the replacing chord passes within ``merge_tol`` (default 5 mm) of every
dropped point, which the planner's clearance margin (5 cm by default) absorbs.

Requests are then generated closed-loop: each translation targets the next kept waypoint from the
pose integrated so far, so rounding never accumulates; translations shorter than 0.1 mm and turns
smaller than 1e-4 rad are omitted (their residue is carried by the next request).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence

import numpy as np

from planner.errors import EmptyPath
from sim.gait import GaitParams, Rotate, Translate, nb_steps

Pose = tuple[float, float, float]

#: Translations shorter than this are omitted [m].
MIN_TRANSLATION = 1e-4
#: Rotations smaller than this are omitted [rad].
MIN_ROTATION = 1e-4
#: Bounds on T(0) used by the estimate [s] (LIP_MATH §2.4 fallback range).
T0_RANGE = (0.02, 0.30)


def wrap_angle(a: float) -> float:
    """Angle wrapped to [−π, π) [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def integrate(requests: Iterable[Translate | Rotate], start_pose: Sequence[float]) -> Pose:
    """Field pose (x, y, yaw) [m, rad] after executing ``requests`` from ``start_pose``.

    Translate(f, s): the robot moves by R(yaw)·(f, s). Rotate(θ, x_c): the robot-frame point
    (x_c, 0) is the centre; the robot origin moves on the circle about it by θ and the yaw grows
    by θ (for x_c = 0 a turn in place), LIP_MATH §4.
    """
    x, y, yaw = (float(v) for v in start_pose)
    for r in requests:
        c, s = math.cos(yaw), math.sin(yaw)
        if isinstance(r, Translate):
            x += c * r.forward - s * r.sideways
            y += s * r.forward + c * r.sideways
        elif isinstance(r, Rotate):
            cx, cy = x + c * r.center_x, y + s * r.center_x
            ca, sa = math.cos(r.angle), math.sin(r.angle)
            dx, dy = x - cx, y - cy
            x, y = cx + ca * dx - sa * dy, cy + sa * dx + ca * dy
            yaw = wrap_angle(yaw + r.angle)
        else:
            raise ValueError(f"integrate: expected Translate or Rotate, got {r!r}")
    return (x, y, yaw)


def _t0_translation(params: GaitParams, step_time: float, ly: float) -> float:
    """Phase-2 duration T(0) [s] of a translation start (LIP_MATH §2.4, eqs 14–15)."""
    tc = params.tc
    s = math.sinh(step_time / tc)
    th0 = math.tanh(step_time / (2.0 * tc)) - abs(ly) / (2.0 * params.half_spacing * s)
    t0 = tc * math.atanh(th0) if 0.0 < th0 < 1.0 else T0_RANGE[0]
    return min(max(t0, T0_RANGE[0]), T0_RANGE[1])


def translate_time(
    forward: float, sideways: float, params: GaitParams, step_time: float | None = None
) -> float:
    """Estimated duration [s] of Translate(forward, sideways) from and to standstill (module
    docstring, LIP_MATH §2–§3)."""
    t = params.step_time if step_time is None else step_time
    n = nb_steps(forward, sideways, params.max_step_x, params.max_step_y)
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
    except ValueError:
        return None
    return plan.duration(t, params.phase1_time)


def rotate_time(angle: float, params: GaitParams, step_time: float | None = None) -> float:
    """Estimated duration [s] of Rotate(angle) in place from and to standstill (LIP_MATH §4):
    the engine's turn plan duration when available, else T1 + T(0) + 2n·T + T(0) + T1 with
    n = ⌈|θ|/θmax⌉ and T(0) = T/2."""
    t = params.turn_step_time if step_time is None else step_time
    n = max(1, math.ceil(abs(angle) / params.max_step_turn - 1e-9))
    # cached per 1e-6 rad: the heading programme asks for many equal angles
    plan = _turn_plan(round(angle, 6), t, params) if abs(angle) > 0.0 else None
    if plan is not None:
        return plan
    return 2.0 * params.phase1_time + t + 2 * n * t


def _rotate_time_by_steps(angle: float, params: GaitParams) -> float:
    """The heading programme's turn cost [s]: the engine's turn duration for the largest angle
    with the same step count n = ⌈|θ|/θmax⌉. The duration hardly depends on θ within one n, and
    one engine turn plan costs 1–2 ms, so evaluating it per distinct angle (hundreds per path)
    made a decomposition take ~0.2 s; per n it is cached after the first few plans."""
    n = max(1, math.ceil(abs(angle) / params.max_step_turn - 1e-9))
    return rotate_time(round(math.copysign(n * params.max_step_turn, angle), 6), params)


def estimate_time(requests: Iterable[Translate | Rotate], params: GaitParams) -> float:
    """Estimated execution time [s] of ``requests`` executed one after the other, each from and to
    standstill (cost model in the module docstring). Other request kinds (Stop) cost 0."""
    total = 0.0
    for r in requests:
        if isinstance(r, Translate):
            total += translate_time(r.forward, r.sideways, params, r.step_time)
        elif isinstance(r, Rotate):
            total += rotate_time(r.angle, params, r.step_time)
    return total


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
    seg: np.ndarray, start_yaw: float, goal_yaw: float, params: GaitParams
) -> list[float]:
    """Least-time heading per segment (dynamic programme, module docstring)."""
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
        return 0.0 if abs(d) < MIN_ROTATION else _rotate_time_by_steps(d, params)

    rot_cost = np.array([[rot(hb - ha) for hb in hs] for ha in hs])
    trans = np.empty((len(seg), m))
    for k in range(len(seg)):
        for b in range(m):
            rel = psi[k] - hs[b]
            trans[k, b] = translate_time(
                length[k] * math.cos(rel), length[k] * math.sin(rel), params
            )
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
) -> list[Translate | Rotate]:
    """Walk requests reproducing ``path`` (a ``Path`` or an (N, 2|3) array, field frame) from its
    first waypoint with heading ``start_yaw`` [rad] (default: the first waypoint's yaw) to its last
    waypoint and yaw (last yaw; 0 for an (N, 2) array). ``integrate`` of the result from the
    start pose lands on the goal within float rounding; see the module docstring for the choice
    between turning and sidestepping. Raises ``EmptyPath`` for a path without waypoints and
    ``ValueError`` for non-finite values."""
    wp = getattr(path, "waypoints", path)
    wp = np.asarray(wp, dtype=float)
    if wp.ndim != 2 or wp.shape[1] not in (2, 3):
        raise ValueError(f"decompose: waypoints must be (N, 2) or (N, 3), got shape {wp.shape}")
    if len(wp) == 0:
        raise EmptyPath("decompose: the path has no waypoints (was a path found?)")
    if not np.isfinite(wp).all():
        raise ValueError("decompose: waypoints contain NaN or inf")
    if not (isinstance(merge_tol, (int, float)) and math.isfinite(merge_tol) and merge_tol >= 0):
        raise ValueError(f"decompose: merge_tol must be finite and >= 0, got {merge_tol!r}")
    yaw0 = float(wp[0, 2]) if wp.shape[1] == 3 else 0.0
    if start_yaw is not None:
        if not math.isfinite(start_yaw):
            raise ValueError(f"decompose: start_yaw must be finite, got {start_yaw!r}")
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
        headings = _choose_headings(seg, pose[2], goal_yaw, params)
        for k, h in enumerate(headings):
            turn_to(h)
            tx, ty = xy[k + 1]
            dx, dy = tx - pose[0], ty - pose[1]
            c, s = math.cos(pose[2]), math.sin(pose[2])
            f, sd = c * dx + s * dy, -s * dx + c * dy
            if math.hypot(f, sd) >= MIN_TRANSLATION:
                t = Translate(float(f), float(sd))
                out.append(t)
                pose = integrate([t], pose)
    turn_to(goal_yaw)
    return out
