"""The session: one world (field, obstacles, robot, target) advanced in ``sample_time`` ticks.

Data flow per tick (ARCHITECTURE.md): queued commands → timed scenario events → finished plans →
``WalkEngine.step()`` → ``World.tick()`` (kinematic or PyBullet) → bookkeeping → request logic.

Path-level closed loop. A plan is made from the *measured* pose and decomposed into robot-relative
requests, fed to the engine one at a time. When a request finishes (the engine is standing again)
the measured pose is compared with the pose the plan expected there; beyond ``replan_drift`` m or
``replan_heading_deg`` the session replans from the measured pose, otherwise it issues the next
request. When all requests are done it checks the goal tolerances and replans a correction if they
are not met (at most ``MAX_CORRECTIONS`` times per goal).

Re-entrance. A new target or a moved obstacle while walking makes a new plan from the measured
pose; its first request is handed to the engine at once and takes effect at the engine's next
primitive boundary (LIP_MATH §5): a same-nature translation re-plans the remaining distance, a
rotation goes through the halt. The delay between hand-over and effect is recorded
(``Metrics.reentry_delays``).

Planning runs in a worker process (``planning="async"``, the browser default: OMPL's solve holds the
GIL) or inline (``planning="sync"``, the headless runner: deterministic, and simulated time does
not advance while planning, as if planning were instantaneous); app/planning.py owns both, the
latest-wins cancellation and the order in which results may be drawn. app/metrics.py owns the
metrics and their per-tick bookkeeping.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from app import commands as C
from app.follower import (
    Plan,
    PlanFollowing,
)
from app.metrics import HISTORY_SECONDS, Metrics, MetricsRecorder
from app.pacing import PacedLoop
from app.planning import PlannerClient, PlanningMode, PlanStats
from app.scenario import (
    ObstacleSpec,
    Scenario,
    load_scenario,
)
from app.session_commands import PUSH_ACTED, PUSH_WAITING, SessionCommands
from app.telemetry import (
    Event,
    EventKind,
    Telemetry,
    TelemetryRecorder,
    measured_fields,
)
from planner import (
    Field,
    Path,
    PlannerError,
)
from planner.reference import shortest_path_length
from sim.balance.controller import BalanceController, balance_controller
from sim.balance.stabiliser import StabiliserGains
from sim.gait import GaitParams, WalkEngine
from sim.gait.requestlog import RequestStatus
from sim.gait.types import Footstep, GaitSample
from sim.physics.walk import RELAX_TRIES
from sim.physics.world import Mode, World, standing_sample
from sim.robot.errors import RobotError

MAX_EVENTS = 200
#: Events kept for the runner's log (a long interactive session stays flat in memory).
MAX_ALL_EVENTS = 20_000
MAX_EXECUTED_FOOTSTEPS = 600


class Session(SessionCommands, PlanFollowing, PacedLoop):
    """A playground session; see the module docstring. Thread-safe ``submit``/``snapshot``."""

    def __init__(
        self,
        scenario: Scenario,
        mode: str | None = None,
        planning: PlanningMode = PlanningMode.ASYNC,
    ):
        self._planning = PlannerClient(planning)  # InvalidArgument for an unknown mode
        #: targets the planner refused so far (the GUI's inputs return to ``target`` on each)
        self.target_refusals = 0
        self._init_loop()
        self._load(scenario, mode or scenario.mode)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_name(
        cls, name: str, mode: str | None = None, planning: PlanningMode = PlanningMode.ASYNC
    ) -> Session:
        return cls(load_scenario(name), mode=mode, planning=planning)

    def _load(self, scenario: Scenario, mode: str, origin: Scenario | None = None) -> None:
        #: the scenario as loaded: Reset returns to its start whatever happened since
        self.origin = origin or scenario
        self.scenario = scenario.with_mode(mode)
        self.mode = self.scenario.mode
        self.field = Field.by_kind(scenario.field_kind)
        self.obstacles: list[ObstacleSpec] = list(scenario.obstacles)
        self.planner_settings = scenario.planner
        self.auto_replan = True
        self.params = scenario.gait
        self._pending_params: GaitParams | None = None
        #: the gait and the stabiliser gains before the last gait change: both restored if the
        #: new gait fails in a walk
        self._gait_fallback: tuple[GaitParams, StabiliserGains] | None = None
        #: the gains the running balance controller was built with (``_new_balance``)
        self._gains_in_force: StabiliserGains = self.scenario.balance
        self.notice = ""
        s = scenario.start
        self._start_pose = np.array([s.x, s.y, s.yaw])
        self.goals = list(scenario.goals)
        self.goal_index = 0
        g = self.goals[0]
        self.target = np.array([g.x, g.y, g.yaw])
        self._timed = deque(scenario.events)
        self.t = 0.0
        self.recorder = MetricsRecorder()
        self.metrics: Metrics = self.recorder.metrics
        self.plan_stats: PlanStats | None = None
        self.events: deque[Event] = deque(maxlen=MAX_EVENTS)
        self._all_events: deque[Event] = deque(maxlen=MAX_ALL_EVENTS)
        self.last_error = ""
        self.world = World(self.params, mode=mode)
        self.balance: BalanceController | None = None  # built with each engine (_new_engine)
        self._new_engine(self._start_pose)
        self.measurement = self.world.reset(self._start_pose, self._standing(self._start_pose))
        self.tick_state = (self.measurement, None)
        self.pose = np.array(self.measurement.pose, dtype=float)
        self._feet_mid = 0.5 * (self.measurement.feet[0, :2] + self.measurement.feet[1, :2])
        self._plan: Plan | None = None
        self._planning.forget()  # nothing from before a reload is ever drawn
        self._plan_count = 0  # plan requests since the load: the seeds (reproducible runs)
        #: the target to restore while a retarget's plan is out (``_request_plan``)
        self._unresolved_target: np.ndarray | None = None
        self._counted_number = 0  # the newest request number already counted as a replan
        self._drawn_length = math.inf
        self._corrections = 0
        self._last_segment = None
        self._last_drift_check = 0.0
        self.metrics.shortest_length = self._shortest_length()
        self._executed: deque[Footstep] = deque(maxlen=MAX_EXECUTED_FOOTSTEPS)
        #: the last RECORD_SECONDS of ticks (UI timeline, CSV export); Telemetry.history is its tail
        self.telemetry_log = TelemetryRecorder(
            self.params.sample_time, self.measurement.joint_names
        )
        self._speed = 0.0
        self.finished = False
        self.gait_sample: GaitSample = self._standing(self._start_pose)
        self._snapshot: Telemetry | None = None
        self._tick_count = 0
        self._request_plan(EventKind.PLANNED)

    def _shortest_length(self) -> float:
        """L* [m]: the exact shortest route from the start through the goals (planner.reference)
        for the scenario's robot radius and clearance; nan if a leg has none."""
        obstacles = [o.planner_obstacle() for o in self.obstacles]
        s = self.scenario.start
        here, total = (s.x, s.y, s.yaw), 0.0
        try:
            for g in self.goals:
                goal = (g.x, g.y, g.yaw)
                total += shortest_path_length(
                    self.field, obstacles, here, goal,
                    robot_radius=self.planner_settings.robot_radius,
                    clearance=self.planner_settings.clearance,
                )  # fmt: skip
                here = goal
        except PlannerError:
            return math.nan
        return total if math.isfinite(total) else math.nan

    def _standing(self, pose: np.ndarray) -> GaitSample:
        return standing_sample(tuple(float(v) for v in pose), self.params)

    def _new_balance(self) -> BalanceController | None:
        """Estimate + loss-of-balance flag in physics mode, with the stabiliser and the
        capture-step reflex if switched on."""
        self._gains_in_force = self.scenario.balance
        if self.mode != Mode.PHYSICS:
            return None
        # the scenario's [balance] gains; without one the path hold is off: the plan follower
        # re-derives the walk from the measured pose (app/follower.py), and the path hold would
        # steer back to the old plan on top of it (the physics slalom then ended 27 cm off and
        # needed a correction walk)
        return balance_controller(self.params, self.stabilise, gains=self.scenario.balance)

    def _new_engine(self, pose: np.ndarray) -> None:
        """A fresh engine at ``pose``: walks start from the measured pose (path-level loop)."""
        old = getattr(self, "engine", None)
        if old is not None:
            self._executed.extend(f for f in old.footsteps if f.executed)
        self.engine = WalkEngine(self.params, pose=tuple(float(v) for v in pose))
        self.world.set_walk_height(self.params.walk_height)  # ramps to it (World)
        self._engine_t0 = self.t
        self.balance = self._new_balance()  # fresh: the gait's LIP and the gains in force
        if old is not None:
            self.world.rebase(self._standing(pose))

    # ------------------------------------------------------------------ public API

    def submit(self, cmd: C.Command) -> None:
        """Queue a command; it is applied before the next tick (thread-safe)."""
        self._cmds.put(cmd)

    def snapshot(self) -> Telemetry:
        """The latest telemetry (built at most once per tick)."""
        with self._lock:
            if self._snapshot is None:
                self._snapshot = self._build_snapshot()
            return self._snapshot

    def start(self) -> None:
        """Tick in a background thread, paced to real time × ``speed_factor`` while playing."""
        if self._thread is not None:
            return
        self._planning.start()
        self._start_loop("session")

    def stop(self) -> None:
        self._join_loop()
        self._planning.shutdown()
        close = getattr(self.world, "close", None)
        if close is not None:
            close()

    def tick(self) -> None:
        """Apply queued commands, then advance one ``sample_time`` if playing (or stepping)."""
        with self._lock:
            step = self._drain_commands()
            self._poll_plan()
            if self.playing or step:
                self._advance()
                if self.notice == PUSH_WAITING:
                    self.notice = PUSH_ACTED
            self._snapshot = None

    def run_headless(self, on_tick: Callable[[Session], None] | None = None) -> Metrics:
        """Play the scenario to its end (finished, idle or time limit) as fast as possible.

        ``on_tick(self)`` is called after every tick (the runner records its rows there).
        """
        self.playing = True
        limit = self.scenario.time_limit - 1e-9
        while not (self._run_over() or self.idle) and self.t < limit:
            self.tick()
            if on_tick is not None:
                on_tick(self)
            if self._planning.busy:
                time.sleep(0.001)  # async planning: let the worker answer
        if not self.finished:
            self._final_errors()
        return self.metrics

    def _run_over(self) -> bool:
        """A headless run ends once the session is finished, unless it finished by reaching its
        goal and timed events are still to come: those are part of the scenario (a retarget at
        39 s after a goal reached at 14.9 s was never played, and nothing said so)."""
        return self.finished and not (self._timed and self.metrics.reached)

    @property
    def planner_client(self) -> PlannerClient:
        """The planner client (app/planning.py): its ``accepted`` log, newest request number."""
        return self._planning

    @property
    def lock(self) -> threading.RLock:
        """Held while a tick runs: take it to read several fields consistently."""
        return self._lock

    def commands_applied(self) -> bool:
        """Every submitted command has been taken off the queue (take ``lock`` to be sure the
        last one has been applied)."""
        return self._cmds.empty()

    @property
    def all_events(self) -> list[Event]:
        return list(self._all_events)

    @property
    def plan_path(self) -> Path | None:
        """The path being walked (None when there is no plan)."""
        return self._plan.path if self._plan is not None else None

    @property
    def plan_requests(self) -> tuple:
        """The current plan's walk requests (empty when there is no plan)."""
        return tuple(self._plan.requests) if self._plan is not None else ()

    def executed_footsteps(self) -> list[Footstep]:
        """Every foothold landed in this session, oldest first (bounded)."""
        return list(self._executed) + [f for f in self.engine.footsteps if f.executed]

    # ------------------------------------------------------------------ loop

    @property
    def idle(self) -> bool:
        """Nothing left to do: standing, no plan, none on its way, no command or timed event."""
        return (
            self._plan is None
            and not self._planning.busy
            and self._cmds.empty()
            and not self._timed
            and self.engine.is_standing
        )

    # ------------------------------------------------------------------ stepping

    def _advance(self) -> None:
        dt = self.params.sample_time
        while self._timed and self._timed[0].t <= self.t + 1e-9:
            self._timed_event(self._timed.popleft())
        sample = self.engine.step()
        bal = self.balance
        n_reflex = len(bal.reflexes) if bal is not None else 0
        try:
            sent = bal.command(sample, self.engine) if bal is not None else sample
            m = None
            for _ in range(RELAX_TRIES):
                try:
                    m = self.world.tick(sent, bal.foot_tilt() if bal is not None else None)
                    break
                except RobotError:  # raised before the world changed: ask for less
                    if sent is sample:
                        raise
                    sent = bal.relax(sample)
            if m is None:
                m = self.world.tick(sample)  # no milder correction fits: send the plan
        except RobotError as e:  # the legs cannot follow this sample: stand, say why, replan
            reverted = self._revert_gait()
            tail = "; previous gait restored" if reverted else ""
            self._event(EventKind.ERROR, f"the robot cannot follow the walk: {e}{tail}")
            self._recover_standing()
            return
        if bal is not None:
            for ev in bal.reflexes[n_reflex:]:
                # the engine's clock restarts with every engine: in session time, as the flags
                ev = replace(ev, t=ev.t + self._engine_t0, t_land=ev.t_land + self._engine_t0)
                self.metrics.reflexes.append(ev.t)
                self._event(EventKind.REFLEX, ev.describe())
            was = bal.flag
            bal.observe(sample, m, self.world)
            if bal.flag and not was:
                self.metrics.balance_flags.append(self.t + dt)
                self._event(EventKind.BALANCE, f"loss of balance detected at t={self.t + dt:.2f} s")
        self.t += dt
        self._tick_count += 1
        self.gait_sample, self.measurement = sample, m
        # this tick as measured, for the runner's row: a fall's recovery below replaces both
        self.tick_state = (m, (bal.state, bal.flag) if bal is not None else None)
        # Distance and speed follow the measured feet mid-point: unlike the torso it does not
        # sway sideways with every step (±10 mm at T_st 0.24 s, LIP_MATH §5).
        mid = 0.5 * (m.feet[0, :2] + m.feet[1, :2])
        step_len = float(np.hypot(*(mid - self._feet_mid)))
        self._feet_mid = mid
        self.metrics.distance_walked += step_len
        self._speed += (step_len / dt - self._speed) * min(1.0, dt / 0.5)
        self.pose = np.array(m.pose, dtype=float)
        self.metrics.sim_time = self.t
        self.recorder.record(self.t, sample, m, self._started_time)
        self.telemetry_log.append(
            self.t,
            sample,
            m,
            self.pose,
            balance=bal.state if bal is not None else None,
            flag=bool(bal is not None and bal.flag),
        )
        if getattr(m, "fell", False):
            self._on_fall()
            return
        self._request_logic()

    def _started_time(self, rid: int) -> float | None:
        """Session time at which request ``rid``'s own motion began (None: not yet)."""
        rec = self.engine.record(rid)
        if rec is None:
            return None
        if rec.t_motion is None:
            return (
                float(rec.t_ended) + self._engine_t0 if rec.status == RequestStatus.FAILED else None
            )
        return float(rec.t_motion) + self._engine_t0

    def _recover_standing(self) -> None:
        """Stand the robot where it is (a fresh engine and world pose) and replan from there."""
        pose = self.pose.copy()
        self._new_engine(pose)
        self.measurement = self.world.reset(pose, self._standing(pose))
        self._feet_mid = 0.5 * (self.measurement.feet[0, :2] + self.measurement.feet[1, :2])
        self.recorder.issued(None, self.t, while_walking=False)
        self._plan = None
        if not self.finished:
            self._request_plan(EventKind.REPLANNED)

    def _on_fall(self) -> None:
        self.metrics.fell = True
        self.metrics.falls += 1
        self._event(EventKind.FELL, f"the robot fell at ({self.pose[0]:.2f}, {self.pose[1]:.2f})")
        if not self.scenario.success.allow_fall:
            self.finished = True
            self._final_errors()
            self.notice = "the robot stands where it fell: Replan now (or a new target) walks on"
        self._recover_standing()

    def _event(self, kind: EventKind, message: str) -> None:
        ev = Event(self.t, kind, message)
        self.events.append(ev)
        self._all_events.append(ev)
        if kind in (EventKind.ERROR, EventKind.NO_PATH):
            self.last_error = message

    # ------------------------------------------------------------------ telemetry

    def _build_snapshot(self) -> Telemetry:
        m, s = self.measurement, self.gait_sample
        plan = self._plan
        executed = tuple(self.executed_footsteps())
        planned = tuple(f for f in self.engine.footsteps if not f.executed)
        seg = self.engine.segment
        if self.recorder.awaiting_start and seg is not None:
            # a new chain takes effect at the next primitive boundary: beyond it the engine
            # still holds the old route's footholds, which will not be walked (issue 15)
            planned = tuple(f for f in planned if f.t_land <= seg.t0 + seg.T + 1e-9)
        hist = self.telemetry_log.history(HISTORY_SECONDS)
        trail = self.recorder.trail_array()
        return Telemetry(
            t=self.t,
            mode=self.mode,
            playing=self.playing,
            speed_factor=self.speed_factor,
            scenario=self.scenario.name,
            field_kind=self.scenario.field_kind,
            pose=self.pose.copy(),
            gait=s,
            **measured_fields(m),
            target=self.target.copy(),
            obstacles=tuple(self.obstacles),
            path=np.array(plan.path.waypoints) if plan else np.zeros((0, 3)),
            path_status=plan.path.status if plan else None,
            plan_requests=tuple(repr(r) for r in plan.requests) if plan else (),
            plan_estimated_time=plan.estimated_time if plan else 0.0,
            current_request_index=plan.index if plan else -1,
            footsteps_executed=executed,
            footsteps_planned=planned,
            com_trail=trail,
            history=hist,
            events=tuple(self.events),
            speed=self._speed,
            distance_to_goal=float(np.hypot(*(self.pose[:2] - self.target[:2]))),
            replans=self.metrics.replans,
            falls=self.metrics.falls,
            last_error=self.last_error,
            notice=self.notice,
            planner_name=self.planner_settings.name,
            planner_time_limit=self.planner_settings.time_limit,
            clearance=self.planner_settings.clearance,
            auto_replan=self.auto_replan,
            current_request_span=_current_span(plan),
            gait_params=self.params,
            gait_pending=self._pending_params,
            gait_refusals=self.metrics.gait_refusals,
            target_refusals=self.target_refusals,
            **({} if self.plan_stats is None else self.plan_stats.telemetry_fields()),
            robot_radius=self.planner_settings.robot_radius,
            balance=self.balance.state if self.balance is not None else None,
            balance_flag=bool(self.balance is not None and self.balance.flag),
            stabilise=self.stabilise,
        )


def _current_span(plan: Plan | None) -> np.ndarray:
    """(2, 3) poses before and after the request being walked, as the plan expects them."""
    if plan is None or not 0 <= plan.index < len(plan.requests):
        return np.zeros((0, 3))
    before = plan.start_pose if plan.index == 0 else plan.expected[plan.index - 1]
    return np.array([before, plan.expected[plan.index]], dtype=float)


__all__ = ["Metrics", "Session"]
