"""A match behind the browser UI: the session interface (submit, snapshot, start, stop, tick) of
:class:`app.session.Session` for a soccer scenario.

The UI reads one :class:`app.telemetry.Telemetry` snapshot per tick: the *shown* robot's
telemetry (pose, joints, gait sample, COM, COP, support polygon, footprints, plan, plots) as for
one robot, and every robot in ``Telemetry.robots`` (team, state, torso pose and joint angles) so
that the scene draws and animates them all; the ball is obstacle 0 of ``Telemetry.obstacles``
(dragging it places the ball there: it becomes the attacker's new target), and
``Telemetry.score`` is the score line. Commands: play, pause, step, reset, speed, mode, load a
scenario, move the ball, ``SelectRobot``, a gait or preset (``SetGait``: every robot, the match
restarts from its kick-off); the others are refused with a message.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np

from app import commands as C
from app.errors import InvalidCommand, InvalidScenario
from app.gaitcheck import gait_refusal
from app.pacing import PacedLoop, drain
from app.planning import PlanningMode
from app.scenario import FIELD_HALF_SIZE, ObstacleSpec, Scenario, load_scenario
from app.soccer.match import Match
from app.telemetry import (
    Event,
    EventKind,
    RobotView,
    Telemetry,
    TelemetryRecorder,
    measured_fields,
)
from app.words import count
from planner.obstacles import ObstacleKind
from planner.ompl_planner import PathStatus
from sim.balance.stabiliser import StabiliserGains
from sim.gait.params import GaitParams
from sim.physics.errors import PhysicsError
from sim.physics.world import MODES

HISTORY_SECONDS = 10.0
TRAIL_SAMPLES = 1500
MAX_EVENTS = 200
#: Executed footholds of each robot sent for the "other robots' footprints" layer.
TEAM_FOOTSTEPS = 40


class SoccerSession(PacedLoop):
    """See the module docstring. Thread-safe ``submit``/``snapshot``."""

    def __init__(self, scenario: Scenario, mode: str | None = None) -> None:
        self._init_loop()
        self.match: Match | None = None
        self._closed = False
        self._load(scenario, mode or scenario.mode)

    def _load(self, scenario: Scenario, mode: str) -> None:
        old = self.match
        # a restart of the same match (a mode or gait change) keeps the robot shown
        same = old is not None and self.origin.name == scenario.name
        self.origin = scenario
        self.scenario = scenario.with_mode(mode)
        self.mode = self.scenario.mode
        self.match = Match(self.scenario, stabilise=self.stabilise)
        if old is not None:
            old.close()
        self.field = self.match.field
        self.params = self.scenario.gait
        self.shown = self.shown if same and self.shown < len(self.match.players) else 0
        self.notice = ""
        self._new_log()
        self._trail: deque[np.ndarray] = deque(maxlen=TRAIL_SAMPLES)
        self._events: deque[Event] = deque(maxlen=MAX_EVENTS)
        self._seen_events = 0
        self._published: Telemetry | None = None
        self._wanted = False
        self._stale = True
        robots = count(len(self.match.players), "robot")
        self._event(EventKind.INFO, f"{robots}; robot {self.shown} shown")

    @classmethod
    def from_name(cls, name: str, mode: str | None = None) -> SoccerSession:
        return cls(load_scenario(name), mode=mode)

    def _set_gait(self, params: GaitParams, gains: StabiliserGains | None) -> None:
        """Every robot's gait (and, if given, stabiliser gains), refused as the one-robot
        session refuses a gait (app/gaitcheck.py) with nothing changed; otherwise the match
        restarts from its kick-off with it, as a mode switch does (the runner's ``--preset``
        plays the same match): a robot's engine cannot change its gait inside a chain, and
        changing it for some robots at their next stop would give each a gait of its own."""
        if not isinstance(params, GaitParams):
            raise InvalidCommand("gait parameters must be a GaitParams")
        if not (gains is None or isinstance(gains, StabiliserGains)):
            raise InvalidCommand("balance gains must be StabiliserGains or None")
        if params == self.params and (gains is None or gains == self.scenario.balance):
            return
        reason = gait_refusal(params)
        if reason is not None:
            raise InvalidCommand(f"gait change refused, the previous gait stays: {reason}")
        balance = self.origin.balance if gains is None else gains
        self._load(replace(self.origin, gait=params, balance=balance), self.mode)
        self.notice = "gait applied to every robot: the match restarts from its kick-off"

    # ---- session interface --------------------------------------------------------------
    def submit(self, cmd: C.Command) -> None:
        self._cmds.put(cmd)

    def snapshot(self) -> Telemetry:
        """The latest telemetry. The ticking thread builds it after a tick when it was asked
        for (a physics tick of 4 robots takes tens of ms: the UI's 50 Hz scene loop must not
        wait for it), so a reader gets the last tick's snapshot at once."""
        self._wanted = True
        snap = self._published
        if snap is not None and not self._stale:
            return snap
        # out of date: build it now unless a tick holds the lock (then the tick will build it)
        if not self._lock.acquire(blocking=snap is None):
            return snap
        try:
            if self._published is None or self._stale:
                self._published = self._build_snapshot()
                self._stale = False
            return self._published
        finally:
            self._lock.release()

    def start(self) -> None:
        self._start_loop("soccer")

    def stop(self) -> None:
        self._join_loop()
        with self._lock:
            if self.match is not None:
                self._published = self._build_snapshot()  # a late reader gets the last one
                self._stale = False
                self.match.close()
                self._closed = True

    def tick(self) -> None:
        with self._lock:
            if self._closed:
                return
            step = self._drain()
            assert self.match is not None
            if (self.playing or step) and not self.match.finished:
                self.match.tick()
                self._book()
            self._stale = True
            if self._wanted:
                self._wanted = False
                self._published = self._build_snapshot()
                self._stale = False

    # ---- commands -----------------------------------------------------------------------
    def _drain(self) -> bool:
        return drain(self._cmds, self._apply, (InvalidCommand, PhysicsError), self._error)

    def _error(self, message: str) -> None:
        self._event(EventKind.ERROR, message)

    def _apply(self, cmd: C.Command) -> bool:
        assert self.match is not None
        match cmd:
            case C.Play():
                self.playing = True
            case C.Pause():
                self.playing = False
            case C.StepOnce():
                return True
            case C.Reset():
                self._load(self.origin, self.mode)
                self.playing = False
            case C.SetSpeed(factor=f):
                lo, hi = C.PLAYBACK_RANGE
                if not (math.isfinite(f) and lo <= f <= hi):
                    raise InvalidCommand(f"speed factor must be within {lo}..{hi}, got {f}")
                self.speed_factor = float(f)
            case C.SetMode(mode=m):
                if m not in MODES:
                    raise InvalidCommand(f"mode must be one of {', '.join(MODES)}, got {m!r}")
                if m != self.mode:
                    self._load(self.origin, m)  # a match restarts from its kick-off
            case C.LoadScenario(name=name):
                try:
                    sc = load_scenario(name)
                except InvalidScenario as e:
                    raise InvalidCommand(str(e)) from None
                if sc.soccer is None:
                    raise InvalidCommand(f"{name} is not a soccer scenario")
                self._load(sc, sc.mode)
                self.playing = False
            case C.MoveObstacle(index=0, x=x, y=y) as move:
                radius = self.match.ball_spec.radius  # the field's ball: only its place changes
                shape = move.shape()
                # the obstacle inputs show lengths to the mm: the radius typed back is within 0.5 mm
                if set(shape) - {"radius"} or not abs(shape.get("radius", radius) - radius) <= 5e-4:
                    raise InvalidCommand(
                        f"the ball keeps the field's size (radius {radius:g} m): only its "
                        "position can be set"
                    )
                self._move_ball(x, y)
            case C.SetBalance(enabled=on):
                if not isinstance(on, bool):
                    raise InvalidCommand(f"balance switch must be a bool, got {on!r}")
                self.stabilise = on
                for p in self.match.players:  # at once, as the session switches it
                    p.set_balance(self.scenario.balance if on else None)
            case C.SetGait(params=params, balance=gains):
                self._set_gait(params, gains)
            case C.SelectRobot(index=i):
                if isinstance(i, bool) or not isinstance(i, int):
                    raise InvalidCommand(f"robot index must be an integer, got {i!r}")
                if not 0 <= i < len(self.match.players):
                    raise InvalidCommand(f"there is no robot number {i}")
                self.shown = i
                self._new_log()
                self._trail.clear()
                self.notice = f"showing robot {i}"
            case _:
                raise InvalidCommand(f"{type(cmd).__name__} is not available in a soccer match")
        return False

    def _move_ball(self, x: float, y: float) -> None:
        assert self.match is not None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InvalidCommand("ball position is not a finite number")
        hx, hy = FIELD_HALF_SIZE[self.scenario.field_kind]
        if abs(x) > hx or abs(y) > hy:
            raise InvalidCommand(
                f"ball ({x:.6g}, {y:.6g}) is off the {self.scenario.field_kind} field"
            )
        self.match.arena.place_ball((float(x), float(y)))
        self.match.ball_moved()
        self._event(EventKind.INFO, f"ball placed at ({x:.2f}, {y:.2f})")

    # ---- telemetry ----------------------------------------------------------------------
    def _event(self, kind: EventKind, message: str) -> None:
        t = self.match.t if self.match is not None else 0.0
        self._events.append(Event(t, kind, message))

    def _book(self) -> None:
        assert self.match is not None
        for ev in self.match.events[self._seen_events :]:
            self._events.append(ev)
        self._seen_events = len(self.match.events)
        p = self.match.players[self.shown]
        m = p.measurement
        self._trail.append(np.array(m.com, dtype=float))
        b = p.balance
        self.telemetry_log.append(
            self.match.t,
            p.gait_sample,
            m,
            p.pose,
            balance=b.state if b else None,
            flag=bool(b and b.flag),
        )

    def _new_log(self) -> None:
        """The shown robot's recording (the UI's plots, scrub timeline and CSV), started afresh
        when the match loads or another robot is shown."""
        joints = tuple(self.match.players[self.shown].measurement.joint_names)
        self.telemetry_log = TelemetryRecorder(self.params.sample_time, joints)

    def score_line(self) -> str:
        assert self.match is not None
        met = self.match.metrics
        goals = {"blue": 0, "red": 0}
        if met.scored:
            goals[met.scoring_team] += 1
        what = "own goal" if met.own_goal else "goal"
        tail = f" · {what} at {met.goal_time:.1f} s" if met.scored else ""
        return (
            f"blue {goals['blue']} : {goals['red']} red · touches {met.ball_touches} · "
            f"ball {met.ball_distance:.1f} m{tail}"
        )

    def _build_snapshot(self) -> Telemetry:
        mt = self.match
        assert mt is not None
        p = mt.players[self.shown]
        m = p.measurement
        ball = mt.arena.ball.position
        obstacles = (
            ObstacleSpec(ObstacleKind.DISC, float(ball[0]), float(ball[1]), mt.ball_spec.radius,
                         is_ball=True),
            *(ObstacleSpec(ObstacleKind.DISC, o.x, o.y, o.radius) for o in mt.static_obstacles
              if o.kind == ObstacleKind.DISC),
        )  # fmt: skip
        steps = p.engine.footsteps
        robots = tuple(
            RobotView(
                index=q.index,
                team=q.team.value,
                role=q.role.value,
                state=q.state,
                pose=q.pose.copy(),
                base_position=np.array(q.measurement.base_position, dtype=float),
                base_wxyz=np.array(q.measurement.base_wxyz, dtype=float),
                joint_angles=np.array(q.measurement.joint_angles, dtype=float),
                footsteps=tuple(f for f in q.engine.footsteps if f.executed)[-TEAM_FOOTSTEPS:],
            )
            for q in mt.players
        )
        target = np.array(p.chain_target if p.chain_target is not None else p.pose, dtype=float)
        last_error = next(
            (e.message for e in reversed(self._events) if e.kind == EventKind.ERROR), ""
        )
        return Telemetry(
            t=mt.t,
            mode=self.mode,
            playing=self.playing,
            speed_factor=self.speed_factor,
            scenario=self.scenario.name,
            field_kind=self.scenario.field_kind,
            pose=p.pose.copy(),
            gait=p.gait_sample,
            **measured_fields(m),
            target=target,
            obstacles=obstacles,
            path=np.array(p.path) if len(p.path) else np.zeros((0, 3)),
            path_status=PathStatus.EXACT if len(p.path) else None,
            plan_requests=(),
            plan_estimated_time=0.0,
            current_request_index=-1,
            footsteps_executed=tuple(f for f in steps if f.executed),
            footsteps_planned=tuple(f for f in steps if not f.executed),
            com_trail=np.array(self._trail, dtype=float).reshape(-1, 3),
            history=self.telemetry_log.history(HISTORY_SECONDS),
            events=tuple(self._events),
            speed=float(np.hypot(*p.velocity)),
            distance_to_goal=float(np.hypot(*(p.pose[:2] - ball))),
            replans=p.metrics.replans,
            falls=mt.metrics.falls,
            last_error=last_error,
            notice=self.notice,
            planner_name=self.scenario.planner.name,
            planner_time_limit=self.scenario.planner.time_limit,
            clearance=self.scenario.planner.clearance,
            auto_replan=True,
            gait_params=self.params,
            balance=p.balance.state if p.balance is not None else None,
            balance_flag=bool(p.balance is not None and p.balance.flag),  # estimated either way
            stabilise=self.stabilise,
            robots=robots,
            shown_robot=self.shown,
            score=self.score_line(),
        )


def open_session(  # noqa: ANN201
    name: str, mode: str | None = None, planning: PlanningMode = PlanningMode.ASYNC
):
    """A :class:`SoccerSession` for a soccer scenario, else an :class:`app.session.Session`."""
    from app.session import Session

    sc = load_scenario(name)
    if sc.soccer is not None:
        return SoccerSession(sc, mode=mode)
    return Session(sc, mode=mode, planning=planning)
