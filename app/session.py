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
not advance while planning, as if planning were instantaneous). Async results carry a plan number;
a result older than the newest request is discarded.
"""

from __future__ import annotations

import math
import multiprocessing
import queue
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from app import commands as C
from app.errors import InvalidArgument, InvalidCommand, InvalidScenario
from app.follower import (
    Plan,
    as_pose,
    expected_poses,
    finished_count,
    inverse,
    issue_chain,
    measured_map,
    plan_drift,
    predicted_start,
    times,
)
from app.scenario import (
    FIELD_HALF_SIZE,
    ObstacleSpec,
    PlannerSettings,
    Scenario,
    load_scenario,
)
from app.telemetry import Event, ObstacleView, Telemetry
from planner import (
    PLANNERS,
    Box,
    Disc,
    Field,
    Path,
    PathStatus,
    PlannerError,
    decompose,
    estimate_time,
    plan_path,
)
from planner.limits import OBSTACLE_LIMITS, PLAN_LIMITS
from planner.reference import shortest_path_length
from sim.balance.controller import BalanceController
from sim.balance.stabiliser import StabiliserGains
from sim.gait import GaitError, GaitParams, Stop, WalkEngine
from sim.gait.frames import Pose, wrap_angle
from sim.gait.types import Footstep, GaitSample
from sim.physics.errors import PhysicsError
from sim.physics.walk import COP_EDGE_TOLERANCE, cop_margin, is_single_support
from sim.physics.world import World, standing_sample
from sim.robot.errors import RobotError

#: Plot history kept in telemetry [s] and COM trail length [samples].
HISTORY_SECONDS = 10.0
TRAIL_SAMPLES = 1500
MAX_EVENTS = 200
#: Events kept for the runner's log (a long interactive session stays flat in memory).
MAX_ALL_EVENTS = 20_000
MAX_EXECUTED_FOOTSTEPS = 600
#: Goal-tolerance corrections per goal before giving up.
MAX_CORRECTIONS = 3
#: Drift after a request beyond which the rest of the path is re-decomposed from the measured
#: pose [m, rad] (below ``replan_drift``; a full replan happens beyond that).
REDECOMPOSE_DRIFT = 0.005
REDECOMPOSE_YAW = math.radians(1.0)
#: Long requests are checked for drift at a foot landing at least this often [s] as well.
DRIFT_CHECK_PERIOD = 1.0


def to_planner_obstacle(o: ObstacleSpec) -> Disc | Box:
    if o.kind == "disc":
        return Disc(o.x, o.y, o.radius, is_ball=o.is_ball)
    return Box(o.x, o.y, o.size_x, o.size_y, o.yaw)


def obstacle_view(o: ObstacleSpec) -> ObstacleView:
    return ObstacleView(o.kind, o.x, o.y, o.radius, o.size_x, o.size_y, o.yaw, o.is_ball)


@dataclass
class Metrics:
    """Running metrics of one session (what the runner writes to metrics.json)."""

    reached: bool = False
    goals_reached: int = 0
    fell: bool = False
    falls: int = 0
    no_path: bool = False
    sim_time: float = 0.0
    path_length: float = 0.0
    distance_walked: float = 0.0
    final_position_error: float = math.nan
    final_heading_error_deg: float = math.nan
    replans: int = 0
    reentry_delays: list[float] = field(default_factory=list)
    max_zmp_error: float = 0.0
    single_support_samples: int = 0
    cop_inside_samples: int = 0
    requests_executed: int = 0
    stops: int = 0
    time_to_reach: float = math.nan
    shortest_length: float = math.nan
    path_efficiency: float = math.nan
    #: times [s] the loss-of-balance flag rose (physics mode, sim.balance)
    balance_flags: list[float] = field(default_factory=list)

    @property
    def cop_inside_fraction(self) -> float:
        if self.single_support_samples == 0:
            return math.nan
        return self.cop_inside_samples / self.single_support_samples

    @property
    def mean_speed(self) -> float:
        return self.distance_walked / self.sim_time if self.sim_time > 0 else 0.0


def _plan_job(
    field_kind: str,
    obstacles: list,
    start: tuple,
    goals: list[tuple],
    settings: PlannerSettings,
    seed: int,
) -> list[Path]:
    """Worker-process entry point: plain arguments in, one ``Path`` per goal (a tour) out; it
    stops after the first leg that has no usable path."""
    out: list[Path] = []
    here = start
    for i, goal in enumerate(goals):
        path = plan_path(
            Field.by_kind(field_kind),
            obstacles,
            here,
            goal,
            planner=settings.name,
            time_limit=settings.time_limit,
            robot_radius=settings.robot_radius,
            clearance=settings.clearance,
            seed=(seed + 7919 * i) % (2**32 - 1) + 1,
        )
        out.append(path)
        if not path.ok or path.status != PathStatus.EXACT:
            break
        here = goal
    return out


def _ignore_sigint() -> None:
    """Planning worker: Ctrl-C to the process group is the parent's to handle."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _warm_up() -> int:
    import ompl  # noqa: F401 - import cost paid at start-up, not on the first drag

    return 0


class Session:
    """A playground session; see the module docstring. Thread-safe ``submit``/``snapshot``."""

    def __init__(self, scenario: Scenario, mode: str | None = None, planning: str = "async"):
        if planning not in ("async", "sync"):
            raise InvalidArgument(f"planning must be 'async' or 'sync', got {planning!r}")
        self._planning = planning
        self._lock = threading.RLock()
        self._cmds: queue.SimpleQueue = queue.SimpleQueue()
        self._executor: ProcessPoolExecutor | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.playing = False
        self.speed_factor = 1.0
        #: balance stabiliser on (physics mode; ``C.SetBalance`` switches it)
        self.stabilise = True
        self._load(scenario, mode or scenario.mode)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_name(cls, name: str, mode: str | None = None, planning: str = "async") -> Session:
        return cls(load_scenario(name), mode=mode, planning=planning)

    def _load(self, scenario: Scenario, mode: str, origin: Scenario | None = None) -> None:
        #: the scenario as loaded: Reset returns to its start whatever happened since
        self.origin = origin or scenario
        self.scenario = scenario.with_mode(mode)
        self.mode = mode
        self.field = Field.by_kind(scenario.field_kind)
        self.obstacles: list[ObstacleSpec] = list(scenario.obstacles)
        self.planner_settings = scenario.planner
        self.auto_replan = True
        self.params = scenario.gait
        self._pending_params: GaitParams | None = None
        self.notice = ""
        s = scenario.start
        self._start_pose = np.array([s.x, s.y, s.yaw])
        self.goals = list(scenario.goals)
        self.goal_index = 0
        g = self.goals[0]
        self.target = np.array([g.x, g.y, g.yaw])
        self._timed = deque(scenario.events)
        self.t = 0.0
        self.metrics = Metrics()
        self.events: deque[Event] = deque(maxlen=MAX_EVENTS)
        self._all_events: deque[Event] = deque(maxlen=MAX_ALL_EVENTS)
        self.last_error = ""
        self.world = World(self.params, mode=mode)
        self.balance = self._new_balance()
        self._new_engine(self._start_pose)
        self.measurement = self.world.reset(self._start_pose, self._standing(self._start_pose))
        self.pose = np.array(self.measurement.pose, dtype=float)
        self._feet_mid = 0.5 * (self.measurement.feet[0, :2] + self.measurement.feet[1, :2])
        self._plan: Plan | None = None
        self._plan_number = 0
        self._pending: Future | None = None
        self._pending_number = 0
        self._pending_kind = ""
        self._issued_id: int | None = None
        self._issued_started = False
        self._issued_while_walking = False
        self._corrections = 0
        self._was_moving = False
        self._moved_once = False
        self._last_segment = None
        self._last_drift_check = 0.0
        self.metrics.shortest_length = self._shortest_length()
        self._executed: deque[Footstep] = deque(maxlen=MAX_EXECUTED_FOOTSTEPS)
        self._trail: deque[np.ndarray] = deque(maxlen=TRAIL_SAMPLES)
        n_hist = int(round(HISTORY_SECONDS / self.params.sample_time))
        self._history: deque[tuple] = deque(maxlen=n_hist)
        self._speed = 0.0
        self.finished = False
        self.gait_sample: GaitSample = self._standing(self._start_pose)
        self._snapshot: Telemetry | None = None
        self._tick_count = 0
        self._request_plan("planned")

    def _shortest_length(self) -> float:
        """L* [m]: the exact shortest route from the start through the goals (planner.reference)
        for the scenario's robot radius and clearance; nan if a leg has none."""
        obstacles = [to_planner_obstacle(o) for o in self.obstacles]
        s = self.scenario.start
        here, total = (s.x, s.y, s.yaw), 0.0
        try:
            for g in self.goals:
                goal = (g.x, g.y, g.yaw)
                total += shortest_path_length(
                    self.field, obstacles, here, goal, self.planner_settings.robot_radius,
                    self.planner_settings.clearance,
                )  # fmt: skip
                here = goal
        except PlannerError:
            return math.nan
        return total if math.isfinite(total) else math.nan

    def _standing(self, pose: np.ndarray) -> GaitSample:
        return standing_sample(tuple(float(v) for v in pose), self.params)

    def _new_balance(self) -> BalanceController | None:
        """Estimate + loss-of-balance flag in physics mode, with the stabiliser if switched on."""
        if self.mode != "physics":
            return None
        return BalanceController(self.params, StabiliserGains() if self.stabilise else None)

    def _new_engine(self, pose: np.ndarray) -> None:
        """A fresh engine at ``pose``: walks start from the measured pose (path-level loop)."""
        old = getattr(self, "engine", None)
        if old is not None:
            self._executed.extend(f for f in old.footsteps if f.executed)
        self.engine = WalkEngine(self.params, pose=tuple(float(v) for v in pose))
        self._engine_t0 = self.t
        if getattr(self, "balance", None) is not None:
            self.balance.reset()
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
        self._stop.clear()
        self._ensure_executor()
        self._thread = threading.Thread(target=self._loop, name="session", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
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
            self._snapshot = None

    def run_headless(self, on_tick: Callable[[Session], None] | None = None) -> Metrics:
        """Play the scenario to its end (finished, idle or time limit) as fast as possible.

        ``on_tick(self)`` is called after every tick (the runner records its rows there).
        """
        self.playing = True
        limit = self.scenario.time_limit - 1e-9
        while not (self.finished or self.idle) and self.t < limit:
            self.tick()
            if on_tick is not None:
                on_tick(self)
            if self._pending is not None:
                time.sleep(0.001)  # async planning: let the worker answer
        if not self.finished:
            self._final_errors()
        return self.metrics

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

    def _loop(self) -> None:
        next_t = time.perf_counter()
        while not self._stop.is_set():
            try:
                self.tick()
            except Exception as e:  # noqa: BLE001 - the server never dies from a user action
                with self._lock:
                    self._event("error", f"internal error: {type(e).__name__}: {e}")
                    self.playing = False
            period = self.params.sample_time / max(self.speed_factor, 1e-6)
            next_t += period
            delay = next_t - time.perf_counter()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -0.5:
                next_t = time.perf_counter()

    def _ensure_executor(self) -> None:
        if self._planning == "async" and self._executor is None:
            ctx = multiprocessing.get_context("forkserver")
            self._executor = ProcessPoolExecutor(
                max_workers=1, mp_context=ctx, initializer=_ignore_sigint
            )
            self._executor.submit(_warm_up)

    # ------------------------------------------------------------------ commands

    def _drain_commands(self) -> bool:
        step = False
        while True:
            try:
                cmd = self._cmds.get_nowait()
            except queue.Empty:
                return step
            try:
                step |= self._apply(cmd)
            except (InvalidCommand, GaitError, PlannerError) as e:
                self._event("error", str(e))

    def _check_point(self, x: float, y: float, what: str) -> None:
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InvalidCommand(f"{what} is not a finite number")
        hx, hy = FIELD_HALF_SIZE[self.scenario.field_kind]
        if abs(x) > hx or abs(y) > hy:
            raise InvalidCommand(f"{what} ({x:.2f}, {y:.2f}) is off the field")

    def _apply(self, cmd: C.Command) -> bool:
        """Apply one command; returns True for a single step. Raises InvalidCommand on bad input."""
        if isinstance(cmd, C.SetTarget):
            self._check_point(cmd.x, cmd.y, "target")
            if not math.isfinite(cmd.yaw):
                raise InvalidCommand("target heading is not a finite number")
            self._retarget(np.array([cmd.x, cmd.y, wrap_angle(cmd.yaw)]))
        elif isinstance(cmd, C.MoveObstacle):
            o = self._obstacle(cmd.index)
            self._check_point(cmd.x, cmd.y, "obstacle")
            self.obstacles[cmd.index] = replace(o, x=float(cmd.x), y=float(cmd.y))
            self._obstacles_changed()
        elif isinstance(cmd, C.AddObstacle):
            self._check_point(cmd.x, cmd.y, "obstacle")
            try:
                OBSTACLE_LIMITS["radius"].check("obstacle radius", cmd.radius, PlannerError)
            except PlannerError as e:
                raise InvalidCommand(str(e)) from e
            self.obstacles.append(ObstacleSpec("disc", float(cmd.x), float(cmd.y), cmd.radius))
            self._obstacles_changed()
        elif isinstance(cmd, C.RemoveObstacle):
            self._obstacle(cmd.index)
            del self.obstacles[cmd.index]
            self._obstacles_changed()
        elif isinstance(cmd, C.SetGait):
            self._set_gait(cmd.params)
        elif isinstance(cmd, C.SetPlanner):
            self._set_planner(cmd)
        elif isinstance(cmd, C.ReplanNow):
            self._request_plan("replanned")
        elif isinstance(cmd, C.Play):
            self.playing = True
        elif isinstance(cmd, C.Pause):
            self.playing = False
        elif isinstance(cmd, C.StepOnce):
            return True
        elif isinstance(cmd, C.Reset):  # the scenario's start, in the current mode
            self._reload(self.origin, self.mode, keep_playing=False)
        elif isinstance(cmd, C.SetSpeed):
            lo, hi = C.SPEED_RANGE
            if not (math.isfinite(cmd.factor) and lo <= cmd.factor <= hi):
                raise InvalidCommand(f"speed factor must be within {lo}..{hi}, got {cmd.factor}")
            self.speed_factor = float(cmd.factor)
        elif isinstance(cmd, C.SetMode):
            if cmd.mode not in ("kinematic", "physics"):
                raise InvalidCommand(f"mode must be 'kinematic' or 'physics', got {cmd.mode!r}")
            if cmd.mode != self.mode:
                self._switch_mode(cmd.mode)
        elif isinstance(cmd, C.Push):
            if self.mode != "physics":
                raise InvalidCommand("a push needs physics mode")
            try:
                self.world.push(np.array([cmd.fx, cmd.fy, cmd.fz], dtype=float), cmd.duration)
            except PhysicsError as e:
                raise InvalidCommand(str(e)) from None
        elif isinstance(cmd, C.SetBalance):
            if not isinstance(cmd.enabled, bool):
                raise InvalidCommand(f"balance switch must be a bool, got {cmd.enabled!r}")
            self.stabilise = cmd.enabled
            self.balance = self._new_balance()
        elif isinstance(cmd, C.LoadScenario):
            try:
                sc = load_scenario(cmd.name)
            except InvalidScenario as e:
                raise InvalidCommand(str(e)) from None
            self._reload(sc, sc.mode, keep_playing=False)
        else:
            raise InvalidCommand(f"unknown command {cmd!r}")
        return False

    def _reload(
        self, scenario: Scenario, mode: str, keep_playing: bool, origin: Scenario | None = None
    ) -> None:
        playing = self.playing and keep_playing
        old_world = self.world
        self._load(scenario, mode, origin)
        close = getattr(old_world, "close", None)
        if close is not None:
            close()
        self.playing = playing

    def _switch_mode(self, mode: str) -> None:
        """Restart in ``mode`` standing where the robot is, keeping target, obstacles, settings."""
        x, y, yaw = (float(v) for v in self.pose)
        keep = (self.target.copy(), list(self.obstacles), self.planner_settings, self.auto_replan)
        start = replace(self.scenario.start, x=x, y=y, yaw=yaw)
        sc = replace(self.scenario, start=start, obstacles=tuple(keep[1]), events=())
        self._reload(sc, mode, keep_playing=self.playing, origin=self.origin)
        self.target, self.obstacles, self.planner_settings, self.auto_replan = keep
        self._event("info", f"switched to {mode} mode")
        self._request_plan("replanned")

    @property
    def idle(self) -> bool:
        """Nothing left to do: standing, no plan, none on its way, no command or timed event."""
        return (
            self._plan is None
            and self._pending is None
            and self._cmds.empty()
            and not self._timed
            and self.engine.is_standing
        )

    def _obstacle(self, index: int) -> ObstacleSpec:
        if isinstance(index, bool) or not isinstance(index, int):
            raise InvalidCommand(f"obstacle index must be an integer, got {index!r}")
        if not 0 <= index < len(self.obstacles):
            raise InvalidCommand(f"there is no obstacle number {index}")
        return self.obstacles[index]

    def _set_gait(self, params: GaitParams) -> None:
        if not isinstance(params, GaitParams):
            raise InvalidCommand("gait parameters must be a GaitParams")
        if self.engine.is_standing:
            self.params = params
            self._new_engine(self.pose)
            self.notice = "gait change applied (robot standing)"
        else:
            self._pending_params = params
            self.notice = "gait change takes effect at the next walk start"

    def _set_planner(self, cmd: C.SetPlanner) -> None:
        s = self.planner_settings
        if cmd.name is not None:
            if cmd.name not in PLANNERS:
                raise InvalidCommand(f"unknown planner {cmd.name!r}")
            s = replace(s, name=cmd.name)
        # the planner owns the ranges (planner.limits); its error becomes the command's
        try:
            if cmd.time_limit is not None:
                t = PLAN_LIMITS["time_limit"].check("time_limit", cmd.time_limit, PlannerError)
                s = replace(s, time_limit=t)
            if cmd.clearance is not None:
                c = PLAN_LIMITS["clearance"].check("clearance", cmd.clearance, PlannerError)
                s = replace(s, clearance=c)
        except PlannerError as e:
            raise InvalidCommand(f"planner {e}") from e
        if cmd.auto_replan is not None:
            self.auto_replan = bool(cmd.auto_replan)
        self.planner_settings = s

    def _retarget(self, target: np.ndarray) -> None:
        previous = self.target
        self.target = target
        self._corrections = 0
        self.finished = False
        if self.auto_replan:
            self._request_plan("replanned", previous_target=previous)

    def _obstacles_changed(self) -> None:
        if self.auto_replan:
            self._request_plan("replanned")

    # ------------------------------------------------------------------ planning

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

    def _request_plan(self, kind: str, previous_target: np.ndarray | None = None) -> None:
        """Plan from the pose at which the new plan will take effect (the next primitive boundary,
        predicted) through the remaining goals. ``previous_target`` is restored if the planner
        finds the new goal invalid (inside an obstacle): a bad target changes nothing."""
        self._plan_number += 1
        number = self._plan_number
        obstacles = [to_planner_obstacle(o) for o in self.obstacles]
        start = self._start_prediction()[0]
        goals = self._tour()
        seed = (self.planner_settings.seed + number) % (2**32 - 2) + 1
        if self._planning == "sync":
            try:
                paths = _plan_job(
                    self.scenario.field_kind, obstacles, start, goals, self.planner_settings, seed
                )
            except PlannerError as e:
                self._event("error", f"planning failed: {e}")
                return
            self._accept_plan(number, paths, kind, previous_target)
            return
        self._ensure_executor()
        assert self._executor is not None
        if self._pending is not None:
            self._pending.cancel()  # latest wins: a queued plan that has not started is dropped
        self._pending = self._executor.submit(
            _plan_job, self.scenario.field_kind, obstacles, start, goals,
            self.planner_settings, seed,
        )  # fmt: skip
        self._pending_number = number
        self._pending_kind = kind
        self._pending_previous = previous_target

    def _poll_plan(self) -> None:
        fut = self._pending
        if fut is None or not fut.done():
            return
        self._pending = None
        if fut.cancelled():
            return
        try:
            paths = fut.result()
        except Exception as e:  # noqa: BLE001 - a planner failure is a message, not a crash
            self._event("error", f"planning failed: {type(e).__name__}: {e}")
            return
        if self._pending_number != self._plan_number:
            return  # stale: a newer request superseded it
        self._accept_plan(self._pending_number, paths, self._pending_kind, self._pending_previous)

    def _accept_plan(
        self,
        number: int,
        paths: list[Path],
        kind: str,
        previous_target: np.ndarray | None = None,
    ) -> None:
        first = paths[0]
        if first.status == PathStatus.INVALID_GOAL and previous_target is not None:
            self.target = previous_target
            self._event("error", f"{first.message}: target not changed")
            return
        if first.status is not PathStatus.EXACT:  # an approximate path does not reach the goal
            self.metrics.no_path = True
            self._event("no_path", first.message or f"no path ({first.status.value})")
            if not self.engine.is_standing:
                self.engine.request(Stop())
            self._plan = None
            return
        self.metrics.no_path = False
        legs = []
        for p in paths:
            if p.status is not PathStatus.EXACT:
                break
            legs.append(p)
        if len(legs) < len(paths):
            bad = paths[len(legs)]
            self._event("error", f"goal {self.goal_index + len(legs) + 1}: {bad.message}")
        # the robot moved while the plan was computed: start where the chain takes effect now
        start, ref = self._start_prediction()
        wp = np.array(legs[0].waypoints, dtype=float)
        wp[0] = start
        legs[0] = replace(legs[0], waypoints=wp)
        self._install_plan(number, legs, start, ref)
        if kind == "replanned":
            self.metrics.replans += 1
        if self.metrics.path_length == 0.0:
            self.metrics.path_length = float(sum(p.length for p in legs))
        plan = self._plan
        assert plan is not None
        self._event(
            kind,
            f"{legs[0].planner} {legs[0].status.value}: {plan.path.length:.2f} m, "
            f"{len(plan.requests)} requests, ~{plan.estimated_time:.1f} s walking",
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
            map=times(start, inverse(ref)),
            estimated_time=estimate_time(requests, self.params),
        )

    def _issue_plan(self, ref: Pose | None) -> None:
        """Hand the plan's requests to the engine as one chain (app/follower.py)."""
        plan = self._plan
        assert plan is not None
        walking = not self.engine.is_standing
        if not walking:
            if self._pending_params is not None:
                self.params, self._pending_params = self._pending_params, None
                self.notice = "gait change applied at this walk start"
            self._new_engine(self.pose)
            ref = None
            plan.map = times(as_pose(self.pose), inverse(as_pose(self.engine.pose)))
        try:
            plan.ids = issue_chain(self.engine, plan.requests, ref)
        except GaitError as e:  # InfeasibleStep and bad values: a message, never a crash
            self._event("error", f"cannot walk {plan.requests[0]!r}: {e}")
            self._plan = None
            return
        plan.index = 0
        self._issued_id = plan.ids[0]
        self._issued_at = self.t
        self._issued_started = False
        self._issued_while_walking = walking

    def _issue(self, req) -> None:
        """Walk one request now, outside any plan (manual moves, tests)."""
        try:
            if self.engine.is_standing:
                self._new_engine(self.pose)
            self._issued_id = self.engine.request(req)
        except GaitError as e:  # InfeasibleStep and bad values: a message, never a crash
            self._event("error", f"cannot walk {req!r}: {e}")
            self._issued_id = None
            return
        self._issued_at = self.t
        self._issued_started = False
        self._issued_while_walking = False

    # ------------------------------------------------------------------ stepping

    def _advance(self) -> None:
        dt = self.params.sample_time
        while self._timed and self._timed[0].t <= self.t + 1e-9:
            self._timed_event(self._timed.popleft())
        sample = self.engine.step()
        bal = self.balance
        try:
            sent = bal.command(sample, self.engine) if bal is not None else sample
            try:
                m = self.world.tick(sent, bal.foot_tilt() if bal is not None else None)
            except RobotError:
                if sent is sample:
                    raise
                m = self.world.tick(sample)  # the correction is out of reach: send the plan
        except RobotError as e:  # the legs cannot follow this sample: stand, say why, replan
            self._event("error", f"the robot cannot follow the walk: {e}")
            self._recover_standing()
            return
        if bal is not None:
            was = bal.flag
            bal.observe(sample, m, self.world)
            if bal.flag and not was:
                self.metrics.balance_flags.append(self.t + dt)
                self._event("balance", f"loss of balance detected at t={self.t + dt:.2f} s")
        self.t += dt
        self._tick_count += 1
        self.gait_sample, self.measurement = sample, m
        # Distance and speed follow the measured feet mid-point: unlike the torso it does not
        # sway sideways with every step (±10 mm at T_st 0.24 s, LIP_MATH §5).
        mid = 0.5 * (m.feet[0, :2] + m.feet[1, :2])
        step_len = float(np.hypot(*(mid - self._feet_mid)))
        self._feet_mid = mid
        self.metrics.distance_walked += step_len
        self._speed += (step_len / dt - self._speed) * min(1.0, dt / 0.5)
        self.pose = np.array(m.pose, dtype=float)
        self.metrics.sim_time = self.t
        self._bookkeep(sample, m)
        if getattr(m, "fell", False):
            self._on_fall()
            return
        self._request_logic()

    def _bookkeep(self, sample: GaitSample, m) -> None:
        zerr = float(np.hypot(*(sample.zmp_lip - sample.zmp_desired)))
        if sample.support != "double":
            self.metrics.max_zmp_error = max(self.metrics.max_zmp_error, zerr)
        if is_single_support(sample):  # the same definition as sim.physics.walk
            self.metrics.single_support_samples += 1
            if np.all(np.isfinite(m.cop)):
                inside = cop_margin(m, sample.support) >= -COP_EDGE_TOLERANCE
                self.metrics.cop_inside_samples += inside
        cop = np.asarray(m.cop, dtype=float)
        self._trail.append(np.array(m.com, dtype=float))
        self._history.append(
            (
                self.t,
                *sample.com[:2],
                *sample.zmp_desired,
                *sample.zmp_lip,
                *cop[:2],
            )
        )
        if self._issued_id is not None and not self._issued_started:
            started = self._started_time(self._issued_id)
            if started is not None:
                self._issued_started = True
                if self._issued_while_walking:
                    self.metrics.reentry_delays.append(max(0.0, started - self._issued_at))
        moving = sample.phase != "stand"
        if moving and not self._was_moving and self._moved_once and not self.metrics.reached:
            self.metrics.stops += 1
        self._moved_once |= moving
        self._was_moving = moving

    def _started_time(self, rid: int) -> float | None:
        """Session time at which request ``rid``'s own motion began (None: not yet)."""
        rec = self.engine.record(rid)
        if rec is None:
            return None
        if rec.t_motion is None:
            return float(rec.t_ended) + self._engine_t0 if rec.status == "failed" else None
        return float(rec.t_motion) + self._engine_t0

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
            and self._pending is None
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
            if rec.status == "failed":
                self._event("error", f"walk request failed: {rec.message}")
                self._plan = None
                if self.engine.is_standing:
                    self._request_plan("replanned")
                return
            plan.index = k + 1
            if k == len(plan.requests) - 1:
                plan.index = k
                if self.engine.is_standing:
                    self._check_goal()
                return
            if self._pending is not None:
                continue  # a newer plan is on its way
            if k in plan.leg_ends:
                self._leg_reached(plan, k)
            elif not self._drift_check(plan):
                return

    def _leg_reached(self, plan: Plan, k: int) -> None:
        """The chain passes goal ``goal_indices[i]`` at the end of request k (leg i)."""
        i = plan.leg_ends.index(k)
        g = self.goals[plan.goal_indices[i]] if plan.goal_indices[i] < len(self.goals) else None
        here = times(measured_map(self.engine, self.measurement.feet), as_pose(plan.expected[k]))
        goal = self.target if g is None else np.array([g.x, g.y, g.yaw])
        pos = math.hypot(here[0] - goal[0], here[1] - goal[1])
        head = abs(math.degrees(wrap_angle(here[2] - goal[2])))
        sc = self.scenario.success
        if pos <= sc.position_tol and head <= sc.heading_tol_deg:
            self.metrics.goals_reached += 1
            self._event(
                "reached", f"goal {self.goal_index + 1} passed: {pos * 1000:.0f} mm, {head:.1f} deg"
            )
            self.goal_index += 1
            nxt = self.goals[self.goal_index]
            self.target = np.array([nxt.x, nxt.y, nxt.yaw])
        else:
            self._event("info", f"{pos * 1000:.0f} mm / {head:.1f} deg from the goal: replanning")
            self._request_plan("replanned")

    def _drift_check(self, plan: Plan) -> bool:
        """True to keep walking the chain; beyond the thresholds the rest is re-derived (small
        drift, no OMPL call) or re-planned, both from the predicted start of the new chain."""
        drift, dyaw = plan_drift(plan, self.engine, self.measurement.feet)
        s = self.planner_settings
        if drift > s.replan_drift or dyaw > math.radians(s.replan_heading_deg):
            self._event(
                "info", f"drifted {drift * 100:.1f} cm / {math.degrees(dyaw):.1f} deg: replanning"
            )
            self._request_plan("replanned")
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
        seg = np.diff(wp[:, :2], axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        cum = np.r_[0.0, np.cumsum(seg_len)]
        exp = plan.expected[max(plan.index - 1, 0)][:2]
        # arc length of the expected pose: projection on the nearest segment
        best, s_exp = math.inf, 0.0
        for i, (d, ln) in enumerate(zip(seg, seg_len, strict=True)):
            u = 0.0 if ln < 1e-12 else float(np.clip(np.dot(exp - wp[i, :2], d) / ln**2, 0, 1))
            dist = float(np.hypot(*(wp[i, :2] + u * d - exp)))
            if dist < best - 1e-12:
                best, s_exp = dist, cum[i] + u * ln
        remaining = wp[cum > s_exp + 1e-3]
        if len(remaining) == 0:
            remaining = wp[-1:]
        start, ref = self._start_prediction()
        new_wp = np.vstack([start, remaining])
        length = float(np.sum(np.hypot(*np.diff(new_wp[:, :2], axis=0).T)))
        legs = [replace(plan.paths[leg], waypoints=new_wp, length=length), *plan.paths[leg + 1 :]]
        self.goal_index = plan.goal_indices[leg]
        self._install_plan(plan.number, legs, start, ref)
        if self._plan is not None and self._plan.requests:
            self._issue_plan(ref)
        else:
            self._check_goal()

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
                "reached",
                f"goal {self.goal_index + 1} reached: {pos * 1000:.0f} mm, {head:.1f} deg off",
            )
            self._corrections = 0
            if self.goal_index + 1 < len(self.goals):
                self.goal_index += 1
                g = self.goals[self.goal_index]
                self.target = np.array([g.x, g.y, g.yaw])
                self._request_plan("planned")
            else:
                self.metrics.reached = True
                self.metrics.time_to_reach = self.t
                v = self.params.max_step_x / self.params.step_time
                if self.t > 0.0 and math.isfinite(self.metrics.shortest_length):
                    self.metrics.path_efficiency = self.metrics.shortest_length / (v * self.t)
                self.finished = True
                self._final_errors()
            return
        if self._corrections < MAX_CORRECTIONS:
            self._corrections += 1
            self._event("info", f"{pos * 1000:.0f} mm / {head:.1f} deg from the goal: correcting")
            self._request_plan("replanned")
        else:
            self._event("error", f"goal missed by {pos * 1000:.0f} mm / {head:.1f} deg")
            self.finished = True
            self._final_errors()

    def _recover_standing(self) -> None:
        """Stand the robot where it is (a fresh engine and world pose) and replan from there."""
        pose = self.pose.copy()
        self._new_engine(pose)
        self.measurement = self.world.reset(pose, self._standing(pose))
        self._feet_mid = 0.5 * (self.measurement.feet[0, :2] + self.measurement.feet[1, :2])
        self._issued_id = None
        self._plan = None
        if not self.finished:
            self._request_plan("replanned")

    def _on_fall(self) -> None:
        self.metrics.fell = True
        self.metrics.falls += 1
        self._event("fell", f"the robot fell at ({self.pose[0]:.2f}, {self.pose[1]:.2f})")
        if not self.scenario.success.allow_fall:
            self.finished = True
            self._final_errors()
        self._recover_standing()

    def _timed_event(self, ev) -> None:
        try:
            if ev.action == "retarget":
                self._apply(C.SetTarget(ev.x, ev.y, ev.yaw))
            elif ev.action == "move_obstacle":
                self._apply(C.MoveObstacle(ev.index, ev.x, ev.y))
            elif ev.action == "remove_obstacle":
                self._apply(C.RemoveObstacle(ev.index))
            elif ev.action == "add_obstacle":
                self._apply(C.AddObstacle(ev.x, ev.y, ev.radius))
            elif ev.action == "push":
                self._apply(C.Push(ev.force[0], ev.force[1], ev.duration, ev.force[2]))
            self._event("info", f"scenario event at t={ev.t:.2f} s: {ev.action}")
        except (InvalidCommand, GaitError, PlannerError) as e:
            self._event("error", str(e))

    def _event(self, kind: str, message: str) -> None:
        ev = Event(self.t, kind, message)
        self.events.append(ev)
        self._all_events.append(ev)
        if kind in ("error", "no_path"):
            self.last_error = message

    # ------------------------------------------------------------------ telemetry

    def _build_snapshot(self) -> Telemetry:
        m, s = self.measurement, self.gait_sample
        plan = self._plan
        executed = tuple(self.executed_footsteps())
        planned = tuple(f for f in self.engine.footsteps if not f.executed)
        hist = np.array(self._history, dtype=float).reshape(-1, 9)
        trail = np.array(self._trail, dtype=float).reshape(-1, 3)
        cop = np.asarray(getattr(m, "cop", (math.nan, math.nan)), dtype=float)[:2]
        return Telemetry(
            t=self.t,
            mode=self.mode,
            playing=self.playing,
            speed_factor=self.speed_factor,
            scenario=self.scenario.name,
            field_kind=self.scenario.field_kind,
            pose=self.pose.copy(),
            base_position=np.array(m.base_position, dtype=float),
            base_wxyz=np.array(m.base_wxyz, dtype=float),
            joint_names=tuple(m.joint_names),
            joint_angles=np.array(m.joint_angles, dtype=float),
            gait=s,
            com_measured=np.array(m.com, dtype=float),
            cop=cop,
            support_polygon=np.array(getattr(m, "support_polygon", np.zeros((0, 2)))),
            target=self.target.copy(),
            obstacles=tuple(obstacle_view(o) for o in self.obstacles),
            path=np.array(plan.path.waypoints) if plan else np.zeros((0, 3)),
            path_status=plan.path.status.value if plan else "none",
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
            current_request_span=self._current_span(plan),
            gait_params=self.params,
            balance=self.balance.state if self.balance is not None else None,
            balance_flag=bool(self.balance is not None and self.balance.flag),
            stabilise=self.stabilise,
        )

    @staticmethod
    def _current_span(plan: Plan | None) -> np.ndarray:
        if plan is None or not 0 <= plan.index < len(plan.requests):
            return np.zeros((0, 3))
        before = plan.start_pose if plan.index == 0 else plan.expected[plan.index - 1]
        return np.array([before, plan.expected[plan.index]], dtype=float)


__all__ = ["Metrics", "Session"]
