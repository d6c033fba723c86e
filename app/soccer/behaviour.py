"""A robot's soccer behaviour: a small state machine, decided every ``DECIDE_PERIOD``.

States (``State``):

* ``approach`` — the team's attacker plans (OMPL, the ball and the other robots as obstacles)
  to the stand-off pose ``STANDOFF`` behind the ball on the line from the aim point in the goal
  through the ball, the ball in front of one foot (planner/approach.py), and re-plans when the
  ball has moved ``BALL_MOVED`` from where the plan assumed it. The ball's position is taken
  where it will come to rest (``ball + v·|v| / (2·c_rr·g)``, sim/physics/ball.py). When no
  stand-off can be planned to (``STANDOFFS`` for every aim: each in an obstacle, next to a
  robot or off the field) it stands and reports ``NO_STANDOFF``, which the match logs once as
  an error event.
* ``dribble`` — once the robot (at the pose its next chain starts from) has the ball ahead
  within ``ALIGN_*``, it walks through the ball towards the goal, to the pose ``PUSH_THROUGH``
  beyond the ball on the same line, one arc re-issued every period from the new ball position
  (re-entrant: it takes effect at the next step, the walk does not stop). The foot pushes the
  ball on; when the ball is off line by ``LOST_*`` the robot approaches again.
* ``concede`` — the match's duel rule (app/soccer/match.py) gave the ball to the other team's
  attacker: step sideways off its line through the ball to ``CONCEDE_SIDE`` and stay out of the
  duel for ``CONCEDE_TIME``, then approach again (planned round the robots, no dribble at once).
* ``hold`` — a team-mate is on the ball: walk back to the start pose and stand there.
* ``goto`` — walk to the robot's own goal pose (re-planned every ``ROUTE_PERIOD`` around moving
  robots), then ``done``.
* ``stand`` — a static robot (a defender to pass): never walks.

The match decides who is the attacker (team rule, app/soccer/match.py) and when a goal is scored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from app.scenario import PlannerSettings
from app.soccer.player import Player
from app.soccer.spec import Role
from planner import Disc, Field, PathStatus
from planner.approach import (
    aim_point,
    approach_pose,
    ball_in_robot_frame,
    choose_aim,
    is_goal,
)
from sim.gait.frames import wrap_angle

#: Behaviour decisions are taken this often while walking [s] (and at once when standing).
DECIDE_PERIOD = 0.5
#: A re-plan forced by the yield rule (another robot stopped for this one) waits at least this
#: long after the last decision [s].
FORCED_PERIOD = 0.3
#: Robots walking to a hold or goto pose re-plan round the moving robots this often [s].
ROUTE_PERIOD = 1.0
#: Planned stand-off of the robot's reference point behind the ball [m]: beyond the planner's
#: keep-out around the ball (robot radius + clearance + ball radius + the match's ball margin
#: = 0.4 m by default).
STANDOFF = 0.45
#: Stand-offs tried in turn when the first is not a valid goal (near a post or a line) [m].
STANDOFFS = (STANDOFF, 0.6)
#: Paths keep this much more from the ball than from other obstacles [m]: the open-loop robot
#: drifts up to the re-plan threshold from its path, and a swing foot that grazes the ball
#: rolls it under the next step.
BALL_MARGIN = 0.1
#: Stepping clear of the ball or a robot goes this much beyond the planner's keep-out [m]
#: (from the ball: robot radius + clearance + ball radius + BALL_MARGIN + this = 0.44 m).
STEP_CLEAR_MARGIN = 0.05
#: A dribble walks to this far beyond the ball [m] before the next decision re-aims it.
PUSH_THROUGH = 0.3
#: Re-plan the approach when the ball's rest point moved this far [m].
BALL_MOVED = 0.12
#: Enter the dribble: ball ahead within (forward [m]), lateral error [m], heading error [rad].
ALIGN_FORWARD = (0.1, 0.65)
ALIGN_LATERAL = 0.06
ALIGN_HEADING = math.radians(20.0)
#: Leave the dribble when the ball is behind the toes, this far off line or this far off aim.
LOST_FORWARD = 0.08
LOST_LATERAL = 0.13
LOST_HEADING = math.radians(40.0)
#: Aim points off the goal's centre, as a fraction of the goal width, for a blocked centre.
AIM_SPREAD = 0.3
#: The ball's path to the aim passes other robots' centres by more than this [m] (robot radius +
#: clearance + a ball and a half: the pushing robot walks beside the ball's line).
AIM_CLEAR = 0.55
#: A detour point lies this far beside the robot in the way [m].
DETOUR = 0.75
#: After walking into a standing robot, plan round it (no dribble) for this long [s].
BLOCKED_TIME = 3.0
#: A robot that concedes a duel for the ball keeps out of it this long [s] (2.5 s: the shipped
#: 2v2 scored no goal in 90 s in physics with the ``paper`` preset, duel after duel) ...
CONCEDE_TIME = 4.0
#: ... stepping sideways to this distance from the other attacker's line through the ball [m]
#: (two footprints and a ball: the dribbling robot walks past) ...
CONCEDE_SIDE = 0.6
#: ... unless it is this far from the other attacker already [m] (beyond the yield rule's
#: ``YIELD_DISTANCE``).
CONCEDE_CLEAR = 0.75
#: The error a robot reports when no stand-off behind the ball (``STANDOFFS`` × the aims) can be
#: planned to: each lies off the field, in an obstacle or in the keep-out of a robot or the ball.
NO_STANDOFF = (
    "robot {index}: no stand-off behind the ball can be planned to (each lies off the field, in "
    "an obstacle or next to a robot or the ball): it stands until one can"
)
#: A hold or goto pose counts as reached within these [m, rad].
HOLD_TOLERANCE = (0.1, math.radians(12.0))


class State(StrEnum):
    APPROACH = "approach"
    DRIBBLE = "dribble"
    CONCEDE = "concede"
    HOLD = "hold"
    GOTO = "goto"
    DONE = "done"
    STAND = "stand"


@dataclass(frozen=True)
class View:
    """What a robot knows when it decides (field frame): the field, the ball's rest point
    (x, y) [m] and radius [m], the other robots' positions, the other robots and the ball as
    planner obstacles, the planner
    settings, the match time [s] and a seed for this decision."""

    field: Field
    ball_rest: tuple[float, float]
    ball_radius: float
    robots: list[tuple[float, float]]
    obstacles: list[Disc]
    settings: PlannerSettings
    t: float
    seed: int


class Behaviour:
    """The state machine of one player (module docstring)."""

    def __init__(self, player: Player) -> None:
        self.player = player
        match player.role:
            case Role.STATIC:
                self.state = State.STAND
            case Role.GOTO:
                self.state = State.GOTO
            case _:
                self.state = State.HOLD
        self._next = 0.0
        self._last = -math.inf
        self._was_walking = False
        self._bumped_until = -math.inf  # walked into a standing robot (``blocked``)
        self._concession_block_until = -math.inf  # a conceded duel's (``concede``)
        self.conceded_until = -math.inf
        #: the attacker that won the last duel this robot conceded (index) and where it is (x, y)
        #: [m] (the match updates it while the robot keeps out)
        self.winner = -1
        self.winner_at: tuple[float, float] = (0.0, 0.0)
        self._stepping = False  # its step aside is under way
        self._planned_ball: tuple[float, float] | None = None
        self.side = 1
        player.state = self.state.value

    def _set(self, state: State) -> None:
        if state is not self.state:
            self._planned_ball = None
        self.state = state
        self.player.state = state.value

    def update(self, view: View, attacker: bool, force: bool = False) -> None:
        """Decide (every ``DECIDE_PERIOD``, at once when the robot stands or ``force``)."""
        p = self.player
        if self.state in (State.STAND, State.DONE):
            return
        stopped = self._was_walking and not p.walking  # a chain just ended: decide at once
        self._was_walking = p.walking
        force = force and view.t - self._last >= FORCED_PERIOD
        if not (force or stopped or view.t >= self._next):
            return
        self._last = view.t
        self._next = view.t + (DECIDE_PERIOD if attacker else ROUTE_PERIOD)
        match self.state:
            case State.GOTO:
                self._goto(view)
            case _ if attacker:
                self._attack(view)
            case _:
                self._hold(view)

    # ---- goto and hold ------------------------------------------------------------------
    def _reach(self, view: View, goal: tuple[float, float, float]) -> bool:
        """Walk (planned) to ``goal``; True once the robot stands there."""
        p = self.player
        here = p.chain_start()[0]
        pos = math.hypot(goal[0] - here[0], goal[1] - here[1])
        head = abs(wrap_angle(goal[2] - here[2]))
        if pos <= HOLD_TOLERANCE[0] and head <= HOLD_TOLERANCE[1]:
            if not p.walking:
                return True
            return False
        status = p.plan_to(view.field, view.obstacles, goal, view.settings, view.seed)
        if status is PathStatus.INVALID_START:
            p.last_error = ""
            self._step_clear(view, here)
        elif status is PathStatus.INVALID_GOAL:
            # a robot stands on the goal: plan there anyway, it will have moved on by then
            free = [o for o in view.obstacles if not _covers(o, goal, view.settings)]
            if len(free) < len(view.obstacles):
                p.last_error = ""
                p.plan_to(view.field, free, goal, view.settings, view.seed)
        return False

    def _goto(self, view: View) -> None:
        goal = self.player.spec.goal
        assert goal is not None
        if self._reach(view, goal):
            self.player.metrics.reached = True
            self._set(State.DONE)

    def _hold(self, view: View) -> None:
        self._set(State.HOLD)
        self._reach(view, self.player.spec.start)

    # ---- attack -------------------------------------------------------------------------
    def _goal_aims(self, view: View) -> list[tuple[float, float]]:
        x, _ = aim_point(view.field, self.player.team.direction)
        w = AIM_SPREAD * view.field.goal_width
        return [(x, 0.0), (x, w), (x, -w)]

    def _aim(self, view: View) -> tuple[float, float]:
        """The goal centre, else a point off centre in the goal mouth, else a detour beside the
        first robot in the way (planner.approach.choose_aim)."""
        aims = self._goal_aims(view)
        return choose_aim(
            view.field, view.ball_rest, aims, view.robots, clear=AIM_CLEAR, detour=DETOUR
        )

    def _aims(self, view: View, first: tuple[float, float]) -> list[tuple[float, float]]:
        """``first``, then the goal's other aim points (approach fall-backs)."""
        return [first] + [a for a in self._goal_aims(view) if a != first]

    def retarget(self) -> None:
        """Decide afresh at the next tick (the ball was moved by hand): a duel conceded for the
        ball where it was is over."""
        self._planned_ball = None
        self._next = -math.inf
        self._concession_block_until = -math.inf
        self.conceded_until = -math.inf

    @property
    def blocked_until(self) -> float:
        """Until when [s] the robot approaches planned round the robots, no dribble: after
        walking into a standing robot (``blocked``) or conceding a duel (``concede``)."""
        return max(self._bumped_until, self._concession_block_until)

    def blocked(self, t: float) -> None:
        """The robot walked into a standing robot: approach (planned round it) for a while."""
        self._bumped_until = t + BLOCKED_TIME

    def concede(self, t: float, winner: int, at: tuple[float, float]) -> None:
        """The duel rule gave the ball to attacker ``winner`` (index), standing at ``at`` (x, y)
        [m]: step off its line and keep out for ``CONCEDE_TIME``, then approach planned round it
        (module docstring)."""
        self.conceded_until = t + CONCEDE_TIME
        self._concession_block_until = self.conceded_until + BLOCKED_TIME
        self.winner, self.winner_at = winner, at
        self._stepping = False
        self._next = -math.inf  # decide at once
        self._set(State.CONCEDE)

    def conceding(self, t: float) -> bool:
        """True while the robot keeps out of a duel it conceded."""
        return t < self.conceded_until

    def _concede(self, view: View) -> None:
        """Step sideways off the winner's line (from it through the ball's rest point) to
        ``CONCEDE_SIDE`` from that line, keeping the heading: from where the running walk lets a
        new chain start (no halt first), and again once standing if the winner came close. A
        robot that far off already, or ``CONCEDE_CLEAR`` from the winner, halts its walk (it
        led into the duel); a step off the field is not taken."""
        p = self.player
        if p.walking and self._stepping:
            return
        here = p.chain_start()[0]
        target = self._aside(view, here)
        if target is None:
            p.stop()
            self._stepping = False
        else:
            self._stepping = p.walk_relative(target)

    def _aside(self, view: View, here: tuple) -> tuple[float, float, float] | None:
        """The pose ``CONCEDE_SIDE`` off the winner's line beside ``here`` (the robot's heading),
        on the robot's side of it, else on the other; None when ``here`` is clear of the duel
        or neither lies on the field."""
        wx, wy = self.winner_at
        if math.hypot(here[0] - wx, here[1] - wy) >= CONCEDE_CLEAR:
            return None
        ux, uy = view.ball_rest[0] - wx, view.ball_rest[1] - wy
        n = math.hypot(ux, uy)
        if n < 1e-6:  # the winner on the ball's rest point: its line runs through this robot
            ux, uy = here[0] - wx, here[1] - wy
            n = math.hypot(ux, uy)
        if n < 1e-6:
            ux, uy, n = math.cos(here[2]), math.sin(here[2]), 1.0
        ux, uy = ux / n, uy / n
        lat = ux * (here[1] - wy) - uy * (here[0] - wx)  # left of the winner's line > 0
        if abs(lat) >= CONCEDE_SIDE - HOLD_TOLERANCE[0]:
            return None
        side = 1.0 if lat >= 0.0 else -1.0
        for move in (side * (CONCEDE_SIDE - abs(lat)), -side * (CONCEDE_SIDE + abs(lat))):
            tx, ty = here[0] - uy * move, here[1] + ux * move
            if view.field.contains(tx, ty, view.settings.robot_radius):
                return (tx, ty, here[2])
        return None

    def _attack(self, view: View) -> None:
        p = self.player
        if self.conceding(view.t):
            self._concede(view)
            return
        ball = view.ball_rest
        aim = self._aim(view)
        start = p.chain_start()[0]
        fwd, left = ball_in_robot_frame(start, ball)
        offset = p.params.half_spacing
        push = math.atan2(aim[1] - ball[1], aim[0] - ball[0])
        head = abs(wrap_angle(push - start[2]))
        if self.state is not State.DRIBBLE:
            self.side = 1 if left >= 0.0 else -1
        lateral = abs(left - self.side * offset)
        if view.t < self.blocked_until:
            ok = False  # walked into a standing robot while dribbling: go round it
        elif self.state is State.DRIBBLE:
            ok = fwd > LOST_FORWARD and lateral < LOST_LATERAL and head < LOST_HEADING
        else:
            lo, hi = ALIGN_FORWARD
            ok = lo < fwd < hi and lateral < ALIGN_LATERAL and head < ALIGN_HEADING
        if ok:
            self._set(State.DRIBBLE)
            target = approach_pose(ball, aim, -PUSH_THROUGH, offset, self.side)
            p.walk_relative(target)
            return
        self._set(State.APPROACH)
        if is_goal(view.field, ball, 0.0, p.team.direction):
            return  # it rolls in: nothing to do
        if (
            p.walking
            and self._planned_ball is not None
            and math.dist(self._planned_ball, ball) < BALL_MOVED
        ):
            return
        status = PathStatus.INVALID_GOAL
        # a stand-off next to a robot or a line is no goal: try further back, then other aims
        for target, standoff in [(a, d) for a in self._aims(view, aim) for d in STANDOFFS]:
            goal = approach_pose(ball, target, standoff, offset, self.side)
            if not view.field.contains(goal[0], goal[1], view.settings.robot_radius):
                continue
            status = p.plan_to(view.field, view.obstacles, goal, view.settings, view.seed)
            if status is not PathStatus.INVALID_GOAL:
                break
            p.last_error = ""
        if status is PathStatus.INVALID_GOAL:
            # the match logs it once (not at every decision while it lasts): no silent standing
            p.last_error = NO_STANDOFF.format(index=p.index)
        if status is PathStatus.INVALID_START:
            # too close to the ball or a robot to plan from here: step away from it first
            p.last_error = ""
            self._step_clear(view, start)
            return
        self._planned_ball = ball if status is PathStatus.EXACT else None

    def _step_clear(self, view: View, here: tuple) -> None:
        """Too close to the ball or another robot to plan from ``here``: step straight away
        from the nearest of them (the ball or a robot, by the gap between the robot centre and
        its disc) to the planner's keep-out distance plus ``STEP_CLEAR_MARGIN``, keeping the
        heading (walking round a ball at the feet steps on it). Backing off from the ball
        alone left two robots pressed together for good (physics, ``fast`` preset 2v2)."""
        near = min(
            (o for o in view.obstacles if isinstance(o, Disc)),
            key=lambda o: math.hypot(o.x - here[0], o.y - here[1]) - o.radius,
        )
        s = view.settings
        keep = near.radius + s.robot_radius + s.clearance + STEP_CLEAR_MARGIN
        self._step_away(here, (near.x, near.y), keep)

    def _step_away(self, start: tuple, centre: tuple[float, float], keep: float) -> None:
        """Walk straight away from ``centre`` to ``keep`` [m] from it, keeping the heading."""
        dx, dy = start[0] - centre[0], start[1] - centre[1]
        n = math.hypot(dx, dy)
        if n < 1e-6:
            dx, dy, n = -math.cos(start[2]), -math.sin(start[2]), 1.0
        target = (centre[0] + dx / n * keep, centre[1] + dy / n * keep, start[2])
        self.player.walk_relative(target)


def _covers(o: object, goal: tuple, settings: PlannerSettings) -> bool:
    """True if disc ``o`` (a robot's) grown by the planner's margin covers ``goal``."""
    if not isinstance(o, Disc) or o.is_ball:
        return False
    grown = o.radius + settings.robot_radius + settings.clearance
    return math.hypot(goal[0] - o.x, goal[1] - o.y) < grown


def ball_rest_point(position: np.ndarray, velocity: np.ndarray, deceleration: float):
    """Where a ball rolling at ``velocity`` [m/s] from ``position`` stops (sim/physics/ball.py:
    d = v²/(2·c_rr·g) along v), as (x, y) [m]."""
    speed = float(np.hypot(*velocity))
    if speed < 1e-6:
        return (float(position[0]), float(position[1]))
    d = speed * speed / (2.0 * deceleration)
    return (
        float(position[0] + velocity[0] / speed * d),
        float(position[1] + velocity[1] / speed * d),
    )
