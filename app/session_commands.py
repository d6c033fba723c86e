"""The session's command handling: user and scenario commands applied between ticks.

``SessionCommands`` is a part of ``app.session.Session`` (a mixin: it works on the session's
world, plan and settings and calls its planning and following methods). Every command is
validated before anything changes: bad input raises ``InvalidCommand`` (or the owning package's
named error) with a one-line message that ``_drain_commands`` turns into an error event. A gait
change is dry-run through the leg kinematics first (app/gaitcheck.py) and refused with the
reason if the legs cannot walk it; a gait that fails all the same in a walk is reverted.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from app import commands as C
from app.errors import InvalidCommand, InvalidScenario
from app.gaitcheck import gait_refusal
from app.pacing import drain
from app.scenario import (
    FIELD_HALF_SIZE,
    Action,
    ObstacleSpec,
    Scenario,
    load_scenario,
)
from app.telemetry import EventKind
from planner import PLANNERS, ObstacleKind, PlannerError, PlannerName
from planner.limits import OBSTACLE_LIMITS, PLAN_LIMITS
from sim.balance.stabiliser import StabiliserGains
from sim.gait import GaitError, GaitParams
from sim.gait.frames import wrap_angle
from sim.physics.errors import PhysicsError
from sim.physics.world import MODES, Mode

#: The notice of a push made while paused, and the one that replaces it once it acts.
PUSH_WAITING = "push waiting: it acts once the simulation runs (Play or Step)"
PUSH_ACTED = "the push acted"


class SessionCommands:
    """Command application for ``Session`` (see the module docstring)."""

    def _drain_commands(self) -> bool:
        return drain(
            self._cmds, self._apply, (InvalidCommand, GaitError, PlannerError), self._error
        )

    def _error(self, message: str) -> None:
        self._event(EventKind.ERROR, message)

    def _check_point(self, x: float, y: float, what: str) -> None:
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InvalidCommand(f"{what} is not a finite number")
        hx, hy = FIELD_HALF_SIZE[self.scenario.field_kind]
        if abs(x) > hx or abs(y) > hy:
            raise InvalidCommand(f"{what} ({x:.6g}, {y:.6g}) is off the field")

    def _apply(self, cmd: C.Command) -> bool:
        """Apply one command; returns True for a single step. Raises InvalidCommand on bad input."""
        match cmd:
            case C.SetTarget():
                self._check_point(cmd.x, cmd.y, "target")
                if not math.isfinite(cmd.yaw):
                    raise InvalidCommand("target heading is not a finite number")
                self._retarget(np.array([cmd.x, cmd.y, wrap_angle(cmd.yaw)]))
            case C.MoveObstacle():
                o = self._obstacle(cmd.index)
                self._check_point(cmd.x, cmd.y, "obstacle")
                moved = replace(o, x=float(cmd.x), y=float(cmd.y), **cmd.shape())
                moved.planner_obstacle()  # the planner's ranges (InvalidObstacle otherwise)
                self.obstacles[cmd.index] = moved
                self._obstacles_changed()
            case C.AddObstacle():
                self._check_point(cmd.x, cmd.y, "obstacle")
                try:
                    OBSTACLE_LIMITS["radius"].check("obstacle radius", cmd.radius, PlannerError)
                except PlannerError as e:
                    raise InvalidCommand(str(e)) from e
                self.obstacles.append(
                    ObstacleSpec(ObstacleKind.DISC, float(cmd.x), float(cmd.y), cmd.radius)
                )
                self._obstacles_changed()
            case C.RemoveObstacle():
                self._obstacle(cmd.index)
                del self.obstacles[cmd.index]
                self._obstacles_changed()
            case C.SetGait():
                self._set_gait_and_gains(cmd)
            case C.SetPlanner():
                self._set_planner(cmd)
            case C.ReplanNow():
                self._request_plan(EventKind.REPLANNED)
            case C.Play():
                self.playing = True
            case C.Pause():
                self.playing = False
            case C.StepOnce():
                return True
            case C.Reset():  # the scenario's start, in the current mode
                self._reload(self.origin, self.mode, keep_playing=False)
            case C.SetSpeed():
                lo, hi = C.PLAYBACK_RANGE
                if not (math.isfinite(cmd.factor) and lo <= cmd.factor <= hi):
                    raise InvalidCommand(
                        f"speed factor must be within {lo}..{hi}, got {cmd.factor}"
                    )
                self.speed_factor = float(cmd.factor)
            case C.SetMode():
                if cmd.mode not in MODES:
                    raise InvalidCommand(
                        f"mode must be one of {', '.join(MODES)}, got {cmd.mode!r}"
                    )
                if cmd.mode != self.mode:
                    self._switch_mode(Mode(cmd.mode))
            case C.Push():
                if self.mode != Mode.PHYSICS:
                    raise InvalidCommand("a push needs physics mode")
                try:
                    self.world.push(np.array([cmd.fx, cmd.fy, cmd.fz], dtype=float), cmd.duration)
                except PhysicsError as e:
                    raise InvalidCommand(str(e)) from None
                if not self.playing:  # it starts with the world's next step
                    self.notice = PUSH_WAITING
            case C.SetBalance():
                if not isinstance(cmd.enabled, bool):
                    raise InvalidCommand(f"balance switch must be a bool, got {cmd.enabled!r}")
                self.stabilise = cmd.enabled
                self.balance = self._new_balance()
            case C.LoadScenario():
                try:
                    sc = load_scenario(cmd.name)
                except InvalidScenario as e:
                    raise InvalidCommand(str(e)) from None
                self._reload(sc, sc.mode, keep_playing=False)
            case _:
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

    def _switch_mode(self, mode: Mode) -> None:
        """Restart in ``mode`` standing where the robot is, keeping target, obstacles, settings."""
        x, y, yaw = (float(v) for v in self.pose)
        keep = (self.target.copy(), list(self.obstacles), self.planner_settings, self.auto_replan)
        unresolved = self._unresolved_target  # a retarget still being judged stays restorable
        start = replace(self.scenario.start, x=x, y=y, yaw=yaw)
        sc = replace(self.scenario, start=start, obstacles=tuple(keep[1]), events=())
        self._reload(sc, mode, keep_playing=self.playing, origin=self.origin)
        self.target, self.obstacles, self.planner_settings, self.auto_replan = keep
        self._unresolved_target = unresolved
        self._event(EventKind.INFO, f"switched to {mode} mode")
        # a notice too: the event line is replaced by the replan's at once, and the counts and
        # the recording restarting is worth saying
        self.notice = f"switched to {mode} mode: the recording and the counts start afresh"
        self._request_plan(EventKind.REPLANNED)

    def _numbered(self, number: int) -> int:
        """Where the scenario's obstacle ``number`` (``ObstacleSpec.number``) is in the list now:
        an obstacle removed before, or added in the browser, shifts the others."""
        for i, o in enumerate(self.obstacles):
            if o.number == number:
                return i
        raise InvalidCommand(f"the scenario's obstacle {number} is no longer on the field")

    def _obstacle(self, index: int) -> ObstacleSpec:
        if isinstance(index, bool) or not isinstance(index, int):
            raise InvalidCommand(f"obstacle index must be an integer, got {index!r}")
        if not 0 <= index < len(self.obstacles):
            raise InvalidCommand(f"there is no obstacle number {index}")
        return self.obstacles[index]

    def _set_gait_and_gains(self, cmd: C.SetGait) -> None:
        """The gait (:meth:`_set_gait`) and, if given, the stabiliser gains to walk it with: in
        force from the next engine start (``Session._new_engine`` builds the controller), at
        once when standing; a refused gait changes neither."""
        if not (cmd.balance is None or isinstance(cmd.balance, StabiliserGains)):
            raise InvalidCommand("balance gains must be StabiliserGains or None")
        before = self.scenario
        if cmd.balance is not None:
            self.scenario = replace(self.scenario, balance=cmd.balance)
        try:
            self._set_gait(cmd.params)
        except (InvalidCommand, GaitError):
            self.scenario = before
            raise
        if self.scenario.balance != before.balance and self.engine.segment is None:
            self.balance = self._new_balance()

    def _set_gait(self, params: GaitParams) -> None:
        """Refuse a gait the legs cannot walk (app/gaitcheck.py dry run) before anything changes;
        otherwise apply it now (standing: the plan is re-derived, so its estimate and footprints
        follow) or at the next walk start. A gait that still fails in a walk is reverted."""
        if not isinstance(params, GaitParams):
            raise InvalidCommand("gait parameters must be a GaitParams")
        if params == self.params and self._pending_params is None:
            return
        reason = gait_refusal(params)
        if reason is not None:
            self.metrics.gait_refusals += 1
            raise InvalidCommand(f"gait change refused, the previous gait stays: {reason}")
        if self.engine.segment is None:  # not moving (a chain handed over may wait: re-derived)
            self._gait_fallback = (self.params, self._gains_in_force)
            self.params = params
            self._pending_params = None
            self._new_engine(self.pose)
            # an event, not a notice: the same words again must still replace an older
            # refusal on the message line (a notice of the same text is no news there)
            self._event(EventKind.INFO, "gait change applied (robot standing)")
            self._rederive_plan()
        else:
            self._pending_params = params
            self._event(EventKind.INFO, "gait change takes effect at the next walk start")

    def _rederive_plan(self) -> None:
        """The standing robot's plan, decomposed again for the gait in force (no OMPL call)."""
        plan = self._plan
        if plan is None:
            return
        legs = list(plan.paths)
        start, ref = self._start_prediction()
        wp = np.array(legs[0].waypoints, dtype=float)
        wp[0] = start
        legs[0] = replace(legs[0], waypoints=wp)
        self._install_plan(plan.number, legs, start, ref)
        if self._plan is not None and self._plan.requests:
            self._issue_plan(ref)

    def _revert_gait(self) -> bool:
        """After a walk failure: back to the gait before the last change and the stabiliser
        gains it walked with (a preset's ``[balance]`` came with the change), if there was one;
        both are in force from the engine the recovery builds."""
        if self._gait_fallback is None:
            return False
        (self.params, gains), self._gait_fallback = self._gait_fallback, None
        self._pending_params = None
        self.scenario = replace(self.scenario, balance=gains)
        self.notice = "gait change reverted: the legs could not follow it"
        return True

    def _set_planner(self, cmd: C.SetPlanner) -> None:
        s = self.planner_settings
        if cmd.name is not None:
            if cmd.name not in PLANNERS:
                raise InvalidCommand(f"unknown planner {cmd.name!r}")
            s = replace(s, name=PlannerName(cmd.name))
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
        changed, self.planner_settings = s != self.planner_settings, s
        if not changed or self.finished:
            return  # at the goal: the next plan (a new target) is made with them anyway
        if self.auto_replan:  # the drawn plan was made with other settings (a route through
            self._request_plan(EventKind.REPLANNED)  # a clearance now larger, say)
        else:
            self.notice = "auto-replan is off: the new planner settings apply at Replan now"

    def _retarget(self, target: np.ndarray) -> None:
        previous = self.target
        self.target = target
        self._corrections = 0
        self.finished = False
        if self.auto_replan:
            self._request_plan(EventKind.REPLANNED, previous_target=previous)
        else:  # at the old plan's end the session plans for the target in force by itself
            self.notice = (
                "auto-replan is off: the robot walks the old plan to its end (or Replan now), "
                "then plans for the new target"
            )

    def _problem_changed(self, *, goal: bool = False) -> None:
        """The obstacles changed while the session ran, or (``goal``) the planner took a new
        goal (a refused target changes nothing): L* (``shortest_length``, the exact shortest
        route of the problem as loaded) no longer describes the walk, so it and
        ``path_efficiency`` become nan (n/a); a new goal is not reached yet."""
        self.metrics.shortest_length = math.nan
        self.metrics.path_efficiency = math.nan
        if goal:  # "reached" is the goal's in force
            self.metrics.reached = False
            self.metrics.time_to_reach = math.nan

    def _obstacles_changed(self) -> None:
        self._problem_changed()
        if self.auto_replan:
            self._request_plan(EventKind.REPLANNED)
        else:
            self.notice = "auto-replan is off: the robot walks the old plan until Replan now"

    def _timed_event(self, ev) -> None:
        # logged first: what the event causes (a replan, a refusal) follows it in the log
        self._event(EventKind.INFO, f"scenario event at t={ev.t:.2f} s: {ev.action}")
        refusals = self.target_refusals  # a planner planning in step refuses a target at once
        try:
            match ev.action:
                case Action.RETARGET:
                    self._apply(C.SetTarget(ev.x, ev.y, ev.yaw))
                case Action.MOVE_OBSTACLE:
                    self._apply(C.MoveObstacle(self._numbered(ev.index), ev.x, ev.y))
                case Action.REMOVE_OBSTACLE:
                    self._apply(C.RemoveObstacle(self._numbered(ev.index)))
                case Action.ADD_OBSTACLE:
                    self._apply(C.AddObstacle(ev.x, ev.y, ev.radius))
                    self.obstacles[-1] = replace(self.obstacles[-1], number=ev.index)
                case Action.PUSH:
                    self._apply(C.Push(ev.force[0], ev.force[1], ev.duration, ev.force[2]))
        except (InvalidCommand, GaitError, PlannerError) as e:
            self._event(EventKind.ERROR, str(e))
            self.metrics.refused_events.append(f"{ev.action} at t={ev.t:.2f} s refused: {e}")
            return
        if self.target_refusals > refusals:
            self.metrics.refused_events.append(
                f"{ev.action} at t={ev.t:.2f} s refused: {self.last_error}"
            )
