"""Following a plan as one continuous walk (the session's plan follower).

A plan is a tour: one path per goal (leg), decomposed into robot-relative requests that the
engine walks as one chain (``WalkEngine.request`` for the first, ``follow`` for the rest), so the
robot never stands still between requests or goals.

Frames. The engine plans in its own frame; the world measures the field frame. When a plan is
issued it fixes the map M (engine → field) it assumes: M = F₀ ∘ E₀⁻¹ with E₀ the engine pose the
chain starts from (``WalkEngine.next_boundary_pose``) and F₀ the field pose it was planned from.
The measured map D = f ∘ e⁻¹ (f: the measured pose of a planted foot ∘ (0, ∓a), e: the engine's,
``planted_poses``) drifts from M
open loop; the plan's drift is relative(M∘e, f). A re-plan or re-derivation starts from
D ∘ next_boundary_pose(), the field pose at which the new chain will take effect, and resets M = D.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from app.planning import IMPROVEMENT_MIN, PlanningMode, PlanResult, PlanStage
from app.telemetry import EventKind
from app.words import count
from planner import Path, PathStatus, decompose, estimate_time, integrate
from planner.collision import Scene
from planner.limits import derive_seed
from sim.gait import GaitError, Stop, WalkEngine
from sim.gait.frames import Pose, compose, inverse, relative, wrap_angle
from sim.gait.requestlog import OPEN_STATUSES, RequestStatus

#: Goal-tolerance corrections per goal before giving up.
MAX_CORRECTIONS = 3
#: Drift after a request beyond which the rest of the path is re-decomposed from the measured
#: pose [m, rad] (below ``replan_drift``; a full replan happens beyond that).
REDECOMPOSE_DRIFT = 0.005
REDECOMPOSE_YAW = math.radians(1.0)
#: Long requests are checked for drift at a foot landing at least this often [s] as well.
DRIFT_CHECK_PERIOD = 1.0


def as_pose(p: object) -> Pose:
    x, y, yaw = (float(v) for v in p)  # type: ignore[union-attr]
    return (x, y, yaw)


def feet_pose(feet: np.ndarray) -> Pose:
    """Mid-point of two feet rows (x, y, z, yaw) and their mean yaw."""
    lf, rf = feet[0], feet[1]
    d = wrap_angle(float(rf[3]) - float(lf[3]))
    return (0.5 * float(lf[0] + rf[0]), 0.5 * float(lf[1] + rf[1]), float(lf[3]) + 0.5 * d)


@dataclass
class Plan:
    """A tour being walked: ``paths`` one per leg, their requests in one chain.

    ``expected[k]``: field pose after request k (integrated from ``start_pose``); ``leg_ends[i]``:
    index of the last request of leg i, which ends at goal ``goal_indices[i]``; ``ids``: engine
    request ids of the chain; ``index``: the request being walked; ``map``: M, engine → field.
    """

    number: int
    paths: list[Path]
    requests: list
    start_pose: np.ndarray
    expected: list[np.ndarray]
    leg_ends: list[int]
    goal_indices: list[int]
    map: Pose = (0.0, 0.0, 0.0)
    ids: list[int] = field(default_factory=list)
    index: int = -1
    estimated_time: float = 0.0

    @cached_property
    def path(self) -> Path:
        """The legs as one path (waypoints concatenated) for display; built once."""
        if len(self.paths) == 1:
            return self.paths[0]
        wp = np.vstack([self.paths[0].waypoints] + [p.waypoints[1:] for p in self.paths[1:]])
        return replace(self.paths[0], waypoints=wp, length=float(sum(p.length for p in self.paths)))

    def leg_of(self, k: int) -> int:
        """The leg that request ``k`` belongs to."""
        for i, end in enumerate(self.leg_ends):
            if k <= end:
                return i
        return len(self.leg_ends) - 1


def planted_poses(engine: WalkEngine, feet: np.ndarray) -> tuple[Pose, Pose]:
    """(engine, measured) pose of the robot seen from a planted foot: the foot that supported
    the last primitive (it swings next) ∘ (0, ∓a); in double support the feet mid-point. The
    foot that has just landed is not used: in physics it still lags its target by degrees."""
    seg = engine.segment
    side = seg.swing if seg is not None and seg.swing is not None else None
    if side is None:
        return feet_pose(np.array(engine.feet)), feet_pose(feet)
    k = side.index
    off = -side.sign * engine.params.half_spacing
    e, f = engine.feet[k], feet[k]
    return (
        compose((float(e[0]), float(e[1]), float(e[3])), 0.0, off, 0.0),
        compose((float(f[0]), float(f[1]), float(f[3])), 0.0, off, 0.0),
    )


def expected_poses(requests: list, start: Pose) -> list[np.ndarray]:
    out, pose = [], start
    for r in requests:
        pose = integrate([r], pose)
        out.append(np.array(pose, dtype=float))
    return out


def measured_map(engine: WalkEngine, feet: np.ndarray) -> Pose:
    """D = f ∘ e⁻¹: the engine → field map the world measures now."""
    e, f = planted_poses(engine, feet)
    return compose(f, *inverse(e))


def measured_end_pose(measured: Pose, plan_map: Pose, expected: Pose) -> Pose:
    """Field pose the robot measures at the end of a request whose plan expected it at the field
    pose ``expected``: D ∘ M⁻¹ ∘ expected, with M the plan's engine → field map and D the one
    measured now. While the walk tracks the plan D = M and this is ``expected``; the difference
    is the drift since the plan was made (e.g. the stabiliser's foot corrections in physics)."""
    return compose(compose(measured, *inverse(plan_map)), *expected)


def plan_drift(plan: Plan, engine: WalkEngine, feet: np.ndarray) -> tuple[float, float]:
    """How far [m, rad] the measured feet are from where the plan's map puts the engine's."""
    e, f = planted_poses(engine, feet)
    d = relative(compose(plan.map, *e), f)
    return math.hypot(d[0], d[1]), abs(d[2])


def predicted_start(engine: WalkEngine, feet: np.ndarray) -> tuple[Pose, Pose]:
    """(field pose, engine pose) at which a chain issued now takes effect."""
    e = engine.next_boundary_pose()
    return compose(measured_map(engine, feet), *e), e


def issue_chain(engine: WalkEngine, requests: list, ref: Pose | None) -> list[int]:
    """Hand ``requests`` to the engine as one chain; the first replaces whatever runs."""
    ids = [engine.request(requests[0], ref=ref)]
    ids += [engine.follow(r) for r in requests[1:]]
    return ids


def finished_count(plan: Plan, engine: WalkEngine) -> int:
    """How many requests of the chain are over (finished, failed or superseded)."""
    n = 0
    for rid in plan.ids:
        rec = engine.record(rid)
        if rec is None or rec.status in OPEN_STATUSES:
            break
        n += 1
    return n


def path_arc_length(
    wp: np.ndarray, p: Sequence[float], lo: float = 0.0, hi: float = math.inf
) -> float:
    """Arc length [m] along the polyline ``wp`` (its x, y) of the point nearest to ``p`` among
    those with arc length in [lo, hi] (``lo`` if none is)."""
    xy = np.asarray(wp, dtype=float)[:, :2]
    seg = np.diff(xy, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.r_[0.0, np.cumsum(seg_len)]
    px, py = float(p[0]), float(p[1])
    best, s_best = math.inf, lo
    for i, ln in enumerate(seg_len):
        a, b = max(lo, cum[i]), min(hi, cum[i + 1])
        if a > b:
            continue
        u = 0.0 if ln < 1e-12 else ((px - xy[i, 0]) * seg[i, 0] + (py - xy[i, 1]) * seg[i, 1]) / ln
        s = min(max(cum[i] + u, a), b)
        f = 0.0 if ln < 1e-12 else (s - cum[i]) / ln
        dist = math.hypot(xy[i, 0] + f * seg[i, 0] - px, xy[i, 1] + f * seg[i, 1] - py)
        if dist < best - 1e-12:
            best, s_best = dist, s
    return float(s_best)


class PlanFollowing:
    """Planning and plan following for ``app.session.Session`` (a mixin on the session's state):
    plan requests and the results the planner client lets through (app/planning.py), their
    decomposition into one chain of requests, and the path-level closed loop at request
    boundaries (drift → re-derivation or replan, goals passed, reached or corrected; the
    session module docstring)."""

    def _tour(self) -> list[tuple]:
        """The goals still to visit: the target, then the scenario's later goals."""
        later = [(g.x, g.y, g.yaw) for g in self.goals[self.goal_index + 1 :]]
        return [tuple(float(v) for v in self.target), *later]

    def _start_prediction(self) -> tuple[Pose, Pose]:
        """(field, engine) pose a plan made now starts from: where its chain takes effect."""
        if self.engine.is_standing:
            here = as_pose(self.pose)
            return here, as_pose(self.engine.pose)
        return predicted_start(self.engine, self.measurement.feet)

    def _request_plan(self, kind: EventKind, previous_target: np.ndarray | None = None) -> None:
        """Plan from the pose at which the new plan will take effect (the next primitive boundary,
        predicted) through the remaining goals. ``previous_target`` is restored if the planner
        finds the new goal invalid (inside an obstacle): a bad target changes nothing. Sync
        planning accepts the plan before returning; async planning supersedes every older job.

        While an earlier retarget's plan is still out, every newer request restores *its*
        previous target: a second refused target then returns to the last one not refused,
        not to the first refused one (which the newer request superseded unjudged).
        """
        if self._unresolved_target is not None:
            previous_target = self._unresolved_target
        self._unresolved_target = previous_target
        self._plan_count += 1
        self._planning.submit(
            field_kind=self.scenario.field_kind,
            obstacles=tuple(o.planner_obstacle() for o in self.obstacles),
            start=tuple(float(v) for v in self._start_prediction()[0]),
            goals=tuple(self._tour()),
            settings=self.planner_settings,
            seed=derive_seed(self.planner_settings.seed, self._plan_count),
            kind=kind,
            previous_target=None if previous_target is None else tuple(previous_target),
        )
        if self._planning.mode is PlanningMode.SYNC:
            self._poll_plan()

    def _poll_plan(self) -> None:
        results, errors = self._planning.poll()
        for e in errors:
            self._event(EventKind.ERROR, f"planning failed: {e}")
        for res in results:
            self._accept_plan(res)
        update = self._planning.reference_update()
        if update is not None:
            self.plan_stats = update
            self.recorder.reference(update)

    def _accept_plan(self, res: PlanResult) -> None:
        """A result the planner client lets through (newer than the drawn one, app/planning.py)."""
        self.plan_stats = res.stats
        self.recorder.plan(res.stats)
        number, paths, kind = res.job.number, list(res.paths), res.job.kind
        if number == self._planning.newest:
            self._unresolved_target = None  # the newest request is judged
        first = paths[0]
        if first.status == PathStatus.INVALID_GOAL and res.job.previous_target is not None:
            self.target = np.array(res.job.previous_target, dtype=float)
            self.target_refusals += 1
            self._event(EventKind.ERROR, f"{res.stats.failure}: target not changed")
            return
        if res.job.previous_target is not None:  # a new target, taken: another problem
            self._problem_changed(goal=True)
        if first.status is not PathStatus.EXACT:  # an approximate path does not reach the goal
            self.metrics.no_path = True
            # an approximate path's message says how far short it ends; the reason is in stats
            approx = first.status is PathStatus.APPROXIMATE
            self._event(
                EventKind.NO_PATH, first.message if approx else res.stats.failure or first.message
            )
            if not self.engine.is_standing:
                self.engine.request(Stop())
            self._plan = None
            return
        self.metrics.no_path = False
        legs = [p for p in paths if p.status is PathStatus.EXACT]
        length = float(sum(p.length for p in legs))
        improves = length < self._drawn_length - IMPROVEMENT_MIN
        if res.job.stage is PlanStage.FINAL and self._counted_number == number and not improves:
            # the full budget found nothing shorter than the first solution: keep walking it,
            # and say so (the line kept "first solution" as if the final stage were to come)
            self._event(
                EventKind.INFO,
                f"{paths[0].planner} final: nothing shorter than the first solution "
                f"({self._drawn_length:.2f} m) in {res.job.settings.time_limit:g} s",
            )
            return
        if len(legs) < len(paths):
            self._event(
                EventKind.ERROR, f"goal {self.goal_index + len(legs) + 1}: {res.stats.failure}"
            )
        # the robot moved while the plan was computed: start where the chain takes effect now
        start, ref = self._start_prediction()
        wp = np.array(legs[0].waypoints, dtype=float)
        wp[0] = start
        legs[0] = replace(legs[0], waypoints=wp)
        self._install_plan(number, legs, start, ref)
        self._drawn_length = length
        if kind == EventKind.REPLANNED and self._counted_number != number:
            self.metrics.replans += 1
        self._counted_number = number
        if self.metrics.path_length == 0.0:
            self.metrics.path_length = length
        plan = self._plan
        assert plan is not None
        first_stage = res.job.stage is PlanStage.FIRST
        self._event(
            kind,
            f"{legs[0].planner} {'first solution' if first_stage else legs[0].status.value}: "
            f"{plan.path.length:.2f} m, {count(len(plan.requests), 'request')}, "
            f"~{plan.estimated_time:.1f} s walking"
            + (f"; {legs[0].exit_note}" if legs[0].exit_note else ""),
        )
        if plan.requests:
            self._issue_plan(ref)
        else:
            self._check_goal()

    def _install_plan(self, number: int, legs: list[Path], start: Pose, ref: Pose) -> None:
        """Decompose every leg (from the previous goal's pose) into one chain of requests."""
        requests: list = []
        leg_ends: list[int] = []
        yaw = start[2]
        for path in legs:
            requests += decompose(path, self.params, start_yaw=yaw)
            leg_ends.append(len(requests) - 1)
            yaw = float(path.waypoints[-1, 2])
        goal_indices = list(range(self.goal_index, self.goal_index + len(legs)))
        self._plan = Plan(
            number,
            legs,
            requests,
            np.array(start, dtype=float),
            expected_poses(requests, start),
            leg_ends,
            goal_indices,
            map=compose(start, *inverse(ref)),
            estimated_time=estimate_time(requests, self.params),
        )

    def _issue_plan(self, ref: Pose | None) -> None:
        """Hand the plan's requests to the engine as one chain (app/follower.py)."""
        plan = self._plan
        assert plan is not None
        walking = not self.engine.is_standing
        if not walking:
            if self._pending_params is not None:
                self._gait_fallback = (self.params, self._gains_in_force)
                self.params, self._pending_params = self._pending_params, None
                self.notice = "gait change applied at this walk start"
                # decomposed again for the new gait: its steps, footprints and estimate
                start = as_pose(plan.start_pose)
                self._install_plan(plan.number, list(plan.paths), start, start)
                plan = self._plan
                assert plan is not None
            self._new_engine(self.pose)
            ref = None
            plan.map = compose(as_pose(self.pose), *inverse(as_pose(self.engine.pose)))
        try:
            plan.ids = issue_chain(self.engine, plan.requests, ref)
        except GaitError as e:  # InfeasibleStep and bad values: a message, never a crash
            self._event(EventKind.ERROR, f"cannot walk {plan.requests[0]!r}: {e}")
            self._plan = None
            return
        plan.index = 0
        self.recorder.issued(plan.ids[0], self.t, while_walking=walking)

    def _issue(self, req) -> None:
        """Walk one request now, outside any plan (manual moves, tests)."""
        try:
            if self.engine.is_standing:
                self._new_engine(self.pose)
            rid = self.engine.request(req)
        except GaitError as e:  # InfeasibleStep and bad values: a message, never a crash
            self._event(EventKind.ERROR, f"cannot walk {req!r}: {e}")
            self.recorder.issued(None, self.t, while_walking=False)
            return
        self.recorder.issued(rid, self.t, while_walking=False)

    def _request_logic(self) -> None:
        """Follow the chain: at each request boundary check the drift and the goals."""
        plan = self._plan
        if plan is None or not plan.ids:
            return
        done = finished_count(plan, self.engine)
        seg = self.engine.segment
        if (
            done == plan.index
            and seg is not None
            and seg is not self._last_segment
            and seg.swing is not None
            and self.t - self._last_drift_check >= DRIFT_CHECK_PERIOD
            and not self._planning.busy
            and plan.index < len(plan.requests) - 1
        ):
            self._last_segment = seg
            self._last_drift_check = self.t
            if not self._drift_check(plan):
                return
        while plan.index < done and self._plan is plan:
            k = plan.index
            rec = self.engine.record(plan.ids[k])
            self.metrics.requests_executed += 1
            if rec.status == RequestStatus.FAILED:
                self._event(EventKind.ERROR, f"walk request failed: {rec.message}")
                self._plan = None
                if self.engine.is_standing:
                    self._request_plan(EventKind.REPLANNED)
                return
            plan.index = k + 1
            if k == len(plan.requests) - 1:
                plan.index = k
                if self.engine.is_standing:
                    self._check_goal()
                return
            if self._planning.busy:
                continue  # a newer plan is on its way
            if k in plan.leg_ends:
                self._leg_reached(plan, k)
            elif not self._drift_check(plan):
                return

    def _leg_reached(self, plan: Plan, k: int) -> None:
        """The chain passes goal ``goal_indices[i]`` at the end of request k (leg i)."""
        i = plan.leg_ends.index(k)
        g = self.goals[plan.goal_indices[i]] if plan.goal_indices[i] < len(self.goals) else None
        here = measured_end_pose(
            measured_map(self.engine, self.measurement.feet), plan.map, as_pose(plan.expected[k])
        )
        goal = self.target if g is None else np.array([g.x, g.y, g.yaw])
        pos = math.hypot(here[0] - goal[0], here[1] - goal[1])
        head = abs(math.degrees(wrap_angle(here[2] - goal[2])))
        sc = self.scenario.success
        if pos <= sc.position_tol and head <= sc.heading_tol_deg:
            self.metrics.goals_reached += 1
            self._event(
                EventKind.REACHED,
                f"goal {self.goal_index + 1} passed: {pos * 1000:.0f} mm, {head:.1f} deg",
            )
            self.goal_index += 1
            nxt = self.goals[self.goal_index]
            self.target = np.array([nxt.x, nxt.y, nxt.yaw])
        else:
            self._event(
                EventKind.INFO, f"{pos * 1000:.0f} mm / {head:.1f} deg from the goal: replanning"
            )
            self._request_plan(EventKind.REPLANNED)

    def _drift_check(self, plan: Plan) -> bool:
        """True to keep walking the chain; beyond the thresholds the rest is re-derived (small
        drift, no OMPL call) or re-planned, both from the predicted start of the new chain."""
        drift, dyaw = plan_drift(plan, self.engine, self.measurement.feet)
        s = self.planner_settings
        if drift > s.replan_drift or dyaw > math.radians(s.replan_heading_deg):
            self._event(
                EventKind.INFO,
                f"drifted {drift * 100:.1f} cm / {math.degrees(dyaw):.1f} deg: replanning",
            )
            self._request_plan(EventKind.REPLANNED)
            return False
        if drift > REDECOMPOSE_DRIFT or dyaw > REDECOMPOSE_YAW:
            self._redecompose(plan)
            return False
        return True

    def _redecompose(self, plan: Plan) -> None:
        """Small drift: keep the paths, re-derive the remaining requests from the predicted start
        of the new chain, folded into one chain (never a separate correction request).

        The remaining waypoints of the current leg are those beyond the expected pose's arc
        length along it; later legs are unchanged. No OMPL call.
        """
        leg = plan.leg_of(plan.index)
        wp = np.asarray(plan.paths[leg].waypoints, dtype=float)
        # where the current request starts: its predecessor's end, or the chain's start (the
        # first request's end, used before, is its last waypoint: a re-derivation during the
        # first request of a chain dropped that corner and walked straight past it)
        exp = (plan.start_pose if plan.index <= 0 else plan.expected[plan.index - 1])[:2]
        start, ref = self._start_prediction()
        # The waypoints already passed: those before the expected pose, and those the robot walks
        # past before the new chain takes effect (a waypoint merged into a straight request, or
        # a corner point that a rounded corner's arc cuts): going back to one walked backwards
        # (the physics slalom, 0.31 m). The predicted start is looked for only a little beyond
        # the expected pose, so that a later part of the path passing near it is not taken.
        s_exp = path_arc_length(wp, exp)
        ahead = 1.5 * float(np.hypot(*(np.asarray(start[:2]) - exp))) + 0.1
        s_new = max(s_exp, path_arc_length(wp, start[:2], lo=s_exp, hi=s_exp + ahead))
        cum = np.r_[0.0, np.cumsum(np.hypot(*np.diff(wp[:, :2], axis=0).T))]
        remaining = wp[cum > s_new + 1e-3]
        if len(remaining) == 0:
            remaining = wp[-1:]
        if not self._footprint_free(start, remaining[0]):
            # the drifted start's straight to the path would touch an obstacle: plan round it
            self._event(EventKind.INFO, "the way back to the path is blocked: replanning")
            self._request_plan(EventKind.REPLANNED)
            return
        new_wp = np.vstack([start, remaining])
        length = float(np.sum(np.hypot(*np.diff(new_wp[:, :2], axis=0).T)))
        legs = [replace(plan.paths[leg], waypoints=new_wp, length=length), *plan.paths[leg + 1 :]]
        self.goal_index = plan.goal_indices[leg]
        self._install_plan(plan.number, legs, start, ref)
        if self._plan is not None and self._plan.requests:
            self._issue_plan(ref)
        else:
            self._check_goal()

    def _footprint_free(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """The robot's disc (the planner's robot radius, no clearance) overlaps no obstacle on
        the straight from ``a`` to ``b`` (x, y in the field frame)."""
        scene = Scene.build(
            self.field, [o.planner_obstacle() for o in self.obstacles],
            self.planner_settings.robot_radius, 0.0, avoid_ball=False,
        )  # fmt: skip
        return scene.segment_free(float(a[0]), float(a[1]), float(b[0]), float(b[1]))

    def _goal_errors(self) -> tuple[float, float]:
        pos = float(np.hypot(*(self.pose[:2] - self.target[:2])))
        head = abs(math.degrees(wrap_angle(self.pose[2] - self.target[2])))
        return pos, head

    def _final_errors(self) -> None:
        pos, head = self._goal_errors()
        self.metrics.final_position_error = pos
        self.metrics.final_heading_error_deg = head

    def _check_goal(self) -> None:
        pos, head = self._goal_errors()
        sc = self.scenario.success
        self._plan = None
        if pos <= sc.position_tol and head <= sc.heading_tol_deg:
            self.metrics.goals_reached += 1
            self._event(
                EventKind.REACHED,
                f"goal {self.goal_index + 1} reached: {pos * 1000:.0f} mm, {head:.1f} deg off",
            )
            self._corrections = 0
            self._gait_fallback = None  # the gait in force walked to a goal
            if self.goal_index + 1 < len(self.goals):
                self.goal_index += 1
                g = self.goals[self.goal_index]
                self.target = np.array([g.x, g.y, g.yaw])
                self._request_plan(EventKind.PLANNED)
            else:
                self.metrics.reached = True
                self.metrics.time_to_reach = self.t
                v = self.params.max_step_x / self.params.step_time
                if self.t > 0.0 and self.metrics.shortest_length > 0.0:  # nan: not compared
                    self.metrics.path_efficiency = self.metrics.shortest_length / (v * self.t)
                self.finished = True
                self._final_errors()
            return
        if self._corrections < MAX_CORRECTIONS:
            self._corrections += 1
            self._event(
                EventKind.INFO, f"{pos * 1000:.0f} mm / {head:.1f} deg from the goal: correcting"
            )
            self._request_plan(EventKind.REPLANNED)
        else:
            self._event(EventKind.ERROR, f"goal missed by {pos * 1000:.0f} mm / {head:.1f} deg")
            self.finished = True
            self._final_errors()
