"""A soccer match: N robots, a ball and both goals in one arena, played headless tick by tick.

Per tick (``GaitParams.sample_time``): every player's engine gives a sample (in physics corrected
by its balance room, the session's stabiliser and capture-step reflex at the scenario's
``[balance]`` gains, app/soccer/player.py; ``stabilise=False`` walks open loop) → the arena advances
all robots and the ball together (sim/physics/arena.py; physics or the kinematic push model) →
book-keeping (touches, ball distance, falls, robot separations) → goal check → ball out of the
field is put back (clear of the robots, ``put_back_point``) → the team rule picks each team's
attacker → behaviours decide (app/soccer/behaviour.py) → the yield rule.

Team rule: among a team's ``player`` robots the one nearest the ball's rest point is the attacker
(a new one takes over only when nearer by ``TAKE_OVER`` m); the others hold their start poses.

Duel rule (before the yield rule): when the two teams' attackers are within ``YIELD_DISTANCE``
of each other and both within ``DUEL_BALL`` of the ball's rest point, the one farther from the
ball (on a tie the higher index) concedes (``Behaviour.concede``: it steps sideways off the
other's line through the ball, from where its running walk lets it, and keeps out for a
while); while it keeps out the yield rule does not stop it for the winner, and the winner
stops for it, and does not start again, while it walks within ``YIELD_DISTANCE`` ahead (a
winner dribbling on walked into it while it stepped aside; one stopped only while walking
re-planned at once and came a step nearer each time).
Without it two attackers met head on at the ball, the ball between them, and pushed into each
other (touching soles for up to 167 ticks, or no goal in 90 s): each stopped for the other in
turn and walked on again at its next decision.

Yield rule: a walking robot that has a walking robot of higher priority (lower index) within
``YIELD_DISTANCE`` ahead (within ±``YIELD_BEARING`` of its heading), or a standing one within
``YIELD_STANDING`` ahead, stops; the other one re-plans at once (the stopped robot is an obstacle
of its planner), and a robot stopped by a standing one plans round it for a while instead of
dribbling (``Behaviour.blocked``). A robot walking to a target that lies behind it as seen from
the standing one (stepping clear of it) is not stopped: two robots pressed together that could
not plan from there stood facing each other for good before. A walking robot also stops
for a walking robot of higher priority that walks a route (``goto``, ``hold``) at it: within
``YIELD_DISTANCE``, the stopping robot within ±``YIELD_APPROACH`` of the other's heading and
the two closing in faster than ``YIELD_CLOSING`` (their smoothed velocities); the other one
re-plans round it. Without it a robot of higher priority coming from the side walked into one
that could not see it (the ``paper`` preset's physics crossing: two ticks of touching soles);
at the ball the attackers' own rule holds (the clause for them too made the ``fast`` kinematic
2v2's attackers walk through each other), and without the closing speed a robot walked round
by a robot that kept it in its heading stood for most of 30 s. This keeps robots apart in
kinematic mode, where nothing physical stops them.

Goal: the ball wholly across a goal line between the posts (planner.approach.is_goal); it counts
for the team attacking that goal and the match ends. It is that team's goal when one of its
robots touched the ball last (among the robots touching it at the last tick any did); otherwise
(the defending team's robots touched it last, or none has since kick-off or since the ball was
put down by hand) it is an own goal (``own_goal``, event "own goal for <team>"), which
``expect = "goal"`` does not accept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from app.errors import InvalidArgument
from app.scenario import Expect, Scenario
from app.soccer.behaviour import BALL_MARGIN, Behaviour, State, View, ball_rest_point
from app.soccer.player import Player, PlayerMetrics
from app.soccer.spec import Role, Team, goal_structure
from app.telemetry import Event, EventKind
from planner import Box, Disc, Field
from planner.approach import is_goal
from planner.collision import signed_distance
from planner.limits import SEED_STRIDE, derive_seed
from sim.gait.footsteps import soles_overlap
from sim.gait.frames import wrap_angle
from sim.physics.arena import Arena, Post, Wall
from sim.physics.ball import BALLS
from sim.robot.model import SOLE_SIZE

#: A player takes over the ball from its team's attacker when nearer by this much [m].
TAKE_OVER = 0.5
#: Yield rule (module docstring): distance [m] and bearing [rad] ahead that make a robot stop.
YIELD_DISTANCE = 0.6
YIELD_BEARING = math.radians(70.0)
#: ... and a walking robot also stops for a walking robot of higher priority within
#: ``YIELD_DISTANCE`` that has it within this bearing [rad] of its own heading (walks at it).
YIELD_APPROACH = math.radians(45.0)
#: The states in which a robot walks a route (not the ball): only these make others yield by
#: walking at them (at the ball the attackers' own yield rule holds).
ROUTING = (State.GOTO, State.HOLD)
#: ... and only while it closes in faster than this [m/s] (not while it walks round or past).
YIELD_CLOSING = 0.03
#: A standing robot makes a robot walking at it stop this close [m]: two NAOs' soles and arms
#: stay apart down to ~0.3 m between centres (sole half-diagonal 0.09 m + 0.05 m hip offset,
#: shoulders ±0.15 m).
YIELD_STANDING = 0.32
#: The duel rule holds for two attackers both this near the ball's rest point [m] (a stand-off
#: is ``STANDOFF`` = 0.45 m behind it).
DUEL_BALL = 0.6
#: Other robots are planned around where they may be within this horizon [s].
OBSTACLE_HORIZON = 1.0
#: Two soles whose centres are farther apart than a sole's diagonal cannot overlap [m].
SOLE_DIAGONAL = math.hypot(SOLE_SIZE[0], SOLE_SIZE[1])
#: A ball out of the field is put back this far inside the nearest line [m] ...
BALL_BACK_INSIDE = 0.3
#: ... at the free point (clear of every robot's disc, the goal posts, side nets and obstacles)
#: nearest to that one, searched on a grid of this step [m] within ``PUT_BACK_REACH`` steps, then
#: on grids twice as coarse and twice as wide (the point is the nearest to within a step).
PUT_BACK_STEP = 0.01
PUT_BACK_REACH = 64


@dataclass
class MatchMetrics:
    """What a match reports (the runner writes it to metrics.json)."""

    scored: bool = False
    scoring_team: str = ""
    #: the goal was not put in by the scoring team's robots (module docstring, "Goal")
    own_goal: bool = False
    goal_time: float = math.nan
    ball_touches: int = 0
    ball_distance: float = 0.0
    sim_time: float = 0.0
    fell: bool = False
    falls: int = 0
    sole_overlaps: int = 0
    min_robot_distance: float = math.inf
    ball_outs: int = 0
    robots: list[PlayerMetrics] = field(default_factory=list)


def fixed_parts(fld: Field) -> tuple[tuple[Post, ...], tuple[Wall, ...]]:
    """The goals' posts (cylinders), side nets and back nets (boxes) of ``fld`` for the arena."""
    h = fld.goal_height
    posts = tuple(Post(d.x, d.y, d.radius, h) for d in fld.goal_posts())
    walls = [Wall(b.x, b.y, b.size_x, b.size_y, h, b.yaw) for b in fld.goal_nets()]
    hx, t = 0.5 * fld.length, 2.0 * fld.post_radius
    width = fld.goal_width + 4.0 * fld.post_radius
    walls += [Wall(s * (hx + fld.goal_depth + 0.5 * t), 0.0, t, width, h) for s in (-1.0, 1.0)]
    return posts, tuple(walls)


def _bearing(a: Player, d: np.ndarray) -> float:
    """|angle| [rad] between ``a``'s heading and the offset ``d`` [m] from it."""
    return abs(wrap_angle(math.atan2(float(d[1]), float(d[0])) - float(a.pose[2])))


def _closing(a: Player, b: Player, d: np.ndarray, dist: float) -> float:
    """How fast [m/s] ``b`` (at offset ``d`` from ``a``, ``dist`` away) closes in on ``a``
    (their smoothed velocities)."""
    if dist <= 0.0:
        return math.inf
    rv = b.velocity - a.velocity
    return -float(rv[0] * d[0] + rv[1] * d[1]) / dist


def _leaving(a: Player, d: np.ndarray) -> bool:
    """True if ``a`` walks to a target on the far side from the robot at offset ``d`` [m]."""
    if a.chain_target is None:
        return False
    tx, ty = a.chain_target[0] - a.pose[0], a.chain_target[1] - a.pose[1]
    return tx * float(d[0]) + ty * float(d[1]) < 0.0


class Match:
    """The match of a soccer scenario (``scenario.soccer``); see the module docstring."""

    def __init__(
        self, scenario: Scenario, mode: str | None = None, *, stabilise: bool = True
    ) -> None:
        if scenario.soccer is None:
            raise InvalidArgument(f"scenario {scenario.name} has no [ball] and [[robots]]")
        self.scenario = scenario.with_mode(mode or scenario.mode)
        self.mode = self.scenario.mode
        self.field = Field.by_kind(scenario.field_kind)
        self.params = scenario.gait
        self.ball_spec = BALLS[scenario.field_kind]
        posts, walls = fixed_parts(self.field)
        extra = [o.planner_obstacle() for o in scenario.obstacles if not o.is_ball]
        posts += tuple(Post(o.x, o.y, o.radius, 0.5) for o in extra if isinstance(o, Disc))
        walls += tuple(
            Wall(o.x, o.y, o.size_x, o.size_y, 0.5, o.yaw) for o in extra if isinstance(o, Box)
        )
        self.static_obstacles = extra
        self.arena = Arena(
            self.params,
            mode=self.mode,  # type: ignore[arg-type]
            ball=self.ball_spec,
            ball_position=scenario.soccer.ball,
            posts=posts,
            walls=walls,
        )
        self.players: list[Player] = []
        for i, rs in enumerate(scenario.soccer.robots):
            k = self.arena.add_robot(rs.start)
            gains = self.scenario.balance if stabilise else None
            self.players.append(Player(i, rs, self.params, self.arena.robots[k], gains))
        self.behaviours = [Behaviour(p) for p in self.players]
        self.attackers: dict[Team, int | None] = {t: None for t in Team}
        self.t = 0.0
        self.metrics = MatchMetrics(robots=[p.metrics for p in self.players])
        self.events: list[Event] = []
        self.finished = False
        self._ball_prev = self.arena.ball.position.copy()
        self._touching: set[int] = set()
        self._last_touch: set[int] = set()  # the robots touching the ball at the last such tick
        self._decisions = 0
        self._last_errors: dict[int, str] = {}
        self.ball_trail: list[np.ndarray] = []

    # ---- ticking ------------------------------------------------------------------------
    def tick(self) -> None:
        """One sample period of the whole match (module docstring)."""
        samples = [p.next_sample() for p in self.players]
        tilts = [p.foot_tilt() for p in self.players]
        measurements = self.arena.tick(samples, tilts)
        self.t += self.params.sample_time
        self.metrics.sim_time = self.t
        for i in self.arena.failed:
            self._event(EventKind.ERROR, f"robot {i}: the legs cannot follow the walk: standing")
            self.players[i].recover()
        for p, m in zip(self.players, measurements, strict=True):
            p.observe(m)
            for kind, message in p.note_balance(self.t):
                self._event(kind, message)
            if m.fell:
                p.metrics.fell, self.metrics.fell = True, True
                p.metrics.falls += 1
                self.metrics.falls += 1
                self._event(
                    EventKind.FELL, f"robot {p.index} fell at ({p.pose[0]:.2f}, {p.pose[1]:.2f})"
                )
                if not self.scenario.success.allow_fall:
                    self.finished = True
                p.recover()
        self._book_ball()
        self._book_separation()
        if self._check_goal() or self.finished:
            self.finished = True
            return
        self._team_rule()
        self._decide()

    def run(self, on_tick=None) -> MatchMetrics:  # noqa: ANN001 - a callable(Match)
        """Play to a goal, a fall (unless allowed), every goto robot done, or the time limit."""
        limit = self.scenario.time_limit - 1e-9
        while not self.finished and self.t < limit:
            self.tick()
            if on_tick is not None:
                on_tick(self)
            if self._all_done():
                self.finished = True
        return self.metrics

    def _all_done(self) -> bool:
        goto = [b for b in self.behaviours if b.player.role is Role.GOTO]
        return (
            self.scenario.success.expect is not Expect.GOAL
            and bool(goto)
            and all(b.state is State.DONE for b in goto)
        )

    # ---- book-keeping -------------------------------------------------------------------
    def _book_ball(self) -> None:
        ball = self.arena.ball
        self.metrics.ball_distance += float(np.hypot(*(ball.position - self._ball_prev)))
        self._ball_prev = ball.position.copy()
        self.ball_trail.append(ball.position.copy())
        now = set(self.arena.touches)
        if now:
            self._last_touch = now
        for i in now - self._touching:
            self.metrics.ball_touches += 1
            self.players[i].metrics.touches += 1
        self._touching = now

    def _book_separation(self) -> None:
        sole = (SOLE_SIZE[0], SOLE_SIZE[1])
        for i, a in enumerate(self.players):
            for b in self.players[i + 1 :]:
                d = float(np.hypot(*(a.pose[:2] - b.pose[:2])))
                self.metrics.min_robot_distance = min(self.metrics.min_robot_distance, d)
                if d > 0.5:
                    continue
                fa, fb = a.measurement.feet, b.measurement.feet
                if any(
                    math.hypot(f[0] - g[0], f[1] - g[1]) < SOLE_DIAGONAL
                    and soles_overlap((f[0], f[1], f[3]), (g[0], g[1], g[3]), *sole, clearance=0.0)
                    for f in fa
                    for g in fb
                ):
                    self.metrics.sole_overlaps += 1

    def _check_goal(self) -> bool:
        ball = self.arena.ball.position
        for team in Team:
            if is_goal(self.field, tuple(ball), self.ball_spec.radius, team.direction):
                own = not any(self.players[i].team is team for i in self._last_touch)
                self.metrics.scored, self.metrics.own_goal = True, own
                self.metrics.scoring_team = team.value
                self.metrics.goal_time = round(self.t, 6)  # as sim_time is reported
                what = "own goal" if own else "goal"
                self._event(
                    EventKind.GOAL, f"{what} for {team.value} at t = {self.t:.2f} s{self._by()}"
                )
                return True
        hx, hy = self.field.half_size
        x, y = float(ball[0]), float(ball[1])
        r = self.ball_spec.radius
        if abs(x) > hx + r or abs(y) > hy + r:
            inside = self.put_back_point(x, y)
            self.arena.place_ball(inside)
            self._ball_prev = np.array(inside)
            self.metrics.ball_outs += 1
            self._event(
                EventKind.INFO,
                f"ball out at ({x:.2f}, {y:.2f}): back in at ({inside[0]:.2f}, {inside[1]:.2f})",
            )
        return False

    def put_back_point(self, x: float, y: float) -> tuple[float, float]:
        """Where a ball out at (x, y) [m] is put back: ``BALL_BACK_INSIDE`` inside the nearest
        line, moved to the nearest point (along the line or further in) where it is clear of
        every robot's disc (the scenario's planner robot radius), the goal posts, side nets
        and obstacles (``PUT_BACK_STEP``); the clipped point itself if nothing is free."""
        hx, hy = self.field.half_size
        lx, ly = hx - BALL_BACK_INSIDE, hy - BALL_BACK_INSIDE
        x0, y0 = float(np.clip(x, -lx, lx)), float(np.clip(y, -ly, ly))
        r = self.ball_spec.radius
        robots = [(float(p.pose[0]), float(p.pose[1])) for p in self.players]
        shapes = [shape for _, shape in goal_structure(self.field)] + list(self.static_obstacles)
        step = PUT_BACK_STEP
        while True:
            off = np.arange(-PUT_BACK_REACH, PUT_BACK_REACH + 1) * step
            gx, gy = np.meshgrid(x0 + off, y0 + off)
            free = (np.abs(gx) <= lx + 1e-9) & (np.abs(gy) <= ly + 1e-9)
            for rx, ry in robots:
                free &= np.hypot(gx - rx, gy - ry) >= self.scenario.planner.robot_radius + r
            for shape in shapes:
                free &= signed_distance(shape, gx, gy) >= r
            d = np.where(free, np.hypot(gx - x0, gy - y0), np.inf)
            i = int(np.argmin(d))
            if d.flat[i] <= PUT_BACK_REACH * step:  # no point off this grid is nearer
                return (float(gx.flat[i]), float(gy.flat[i]))
            if PUT_BACK_REACH * step > 2.0 * max(lx, ly):  # the grid covers the field
                return (x0, y0)
            step *= 2.0

    def _by(self) -> str:
        """Who touched the ball last, for the goal event: " (last touched by robot 0, blue)"."""
        if not self._last_touch:
            return " (no robot touched the ball)"
        who = ", ".join(
            f"robot {i}, {self.players[i].team.value}" for i in sorted(self._last_touch)
        )
        return f" (last touched by {who})"

    def _event(self, kind: EventKind, message: str) -> None:
        self.events.append(Event(self.t, kind, message))

    def ball_moved(self) -> None:
        """The ball was put somewhere by hand: it is the attackers' new target at once."""
        self._ball_prev = self.arena.ball.position.copy()
        self._last_touch = set()  # a ball put down by hand is no robot's touch
        for b in self.behaviours:
            b.retarget()

    # ---- decisions ----------------------------------------------------------------------
    def ball_rest(self) -> tuple[float, float]:
        b = self.arena.ball
        return ball_rest_point(b.position, b.velocity, self.ball_spec.deceleration)

    def _team_rule(self) -> None:
        rest = np.array(self.ball_rest())
        for team in Team:
            cands = [
                p for p in self.players if p.team is team and p.role is Role.PLAYER
            ]  # fmt: skip
            if not cands:
                continue
            dist = {p.index: float(np.hypot(*(p.pose[:2] - rest))) for p in cands}
            best = min(dist, key=dist.__getitem__)
            cur = self.attackers[team]
            if cur is None or dist[best] < dist[cur] - TAKE_OVER:
                if cur != best:
                    self._event(EventKind.INFO, f"{team.value}: robot {best} goes to the ball")
                self.attackers[team] = best

    def _obstacles_for(self, me: Player) -> list:
        bx, by = self.ball_rest()
        r = self.ball_spec.radius + BALL_MARGIN
        out: list = [Disc(bx, by, r, is_ball=True)]
        out += [p.obstacle(OBSTACLE_HORIZON) for p in self.players if p is not me]
        return out + list(self.static_obstacles)

    def _decide(self) -> None:
        rest = self.ball_rest()
        yielded = self._yield_rule()
        for b in self.behaviours:
            p = b.player
            if p.index in yielded:
                continue
            self._decisions += 1
            seed = derive_seed(self.scenario.planner.seed, SEED_STRIDE * self._decisions)
            others = [(float(q.pose[0]), float(q.pose[1])) for q in self.players if q is not p]
            view = View(self.field, rest, self.ball_spec.radius, others, self._obstacles_for(p),
                        self.scenario.planner, self.t, seed)  # fmt: skip
            b.update(view, self.attackers[p.team] == p.index, force=p.index in self._replan)
            if p.last_error:
                if p.last_error != self._last_errors.get(p.index):
                    self._event(EventKind.ERROR, p.last_error)
                self._last_errors[p.index] = p.last_error
                p.last_error = ""

    def _yield_rule(self) -> set[int]:
        """Robots that stop this tick (module docstring); fills ``_replan`` with the others."""
        self._duel_rule()
        stopped = self._winners_waiting()
        self._replan: set[int] = set()
        for a in self.players:
            if not a.walking or a.role is Role.STATIC or a.index in stopped:
                continue
            for b in self.players:
                if b is a or self._keeps_out_of(a, b):  # stepping off a duel's winner's line
                    continue
                d = b.pose[:2] - a.pose[:2]
                dist = float(np.hypot(*d))
                if dist > YIELD_DISTANCE:
                    continue
                bearing = _bearing(a, d)
                if (
                    b.walking
                    and b.index < a.index
                    and self.behaviours[b.index].state in ROUTING
                    and _bearing(b, -d) <= YIELD_APPROACH
                    and _closing(a, b, d, dist) > YIELD_CLOSING
                ):
                    stopped.add(a.index)  # a routing robot of higher priority walks at this one
                    a.stop()
                    self._replan.add(b.index)
                    break
                if bearing > YIELD_BEARING:
                    continue
                if b.walking and b.index < a.index:
                    stopped.add(a.index)
                    a.stop()
                    self._replan.add(b.index)
                    break
                if not b.walking and dist < YIELD_STANDING and not _leaving(a, d):
                    stopped.add(a.index)
                    a.stop()
                    self.behaviours[a.index].blocked(self.t)
                    break
        self._replan -= stopped
        return stopped

    def _winners_waiting(self) -> set[int]:
        """Duel winners that stop (or, standing, do not start) while the robot that conceded to
        them walks within ``YIELD_DISTANCE`` ahead, stepping aside (module docstring)."""
        out: set[int] = set()
        for b in self.players:
            keep_out = self.behaviours[b.index]
            if not (b.walking and keep_out.conceding(self.t)):
                continue
            a = self.players[keep_out.winner]
            d = b.pose[:2] - a.pose[:2]
            if float(np.hypot(*d)) <= YIELD_DISTANCE and _bearing(a, d) <= YIELD_BEARING:
                out.add(a.index)
                a.stop()
        return out

    def _keeps_out_of(self, p: Player, q: Player) -> bool:
        """True while ``p`` keeps out of a duel it conceded to ``q``."""
        keep_out = self.behaviours[p.index]
        return keep_out.conceding(self.t) and keep_out.winner == q.index

    def _duel_rule(self) -> None:
        """Let the attacker farther from the ball concede a duel for it (module docstring); it
        decides this tick (``Behaviour.concede``): no halt before it steps aside."""
        idx = [i for i in self.attackers.values() if i is not None]
        if len(idx) != 2:
            return
        a, b = (self.players[i] for i in idx)
        for p, q in ((a, b), (b, a)):  # a robot keeping out follows where the winner is
            if self._keeps_out_of(p, q):
                self.behaviours[p.index].winner_at = (float(q.pose[0]), float(q.pose[1]))
        if a.team is b.team or float(np.hypot(*(a.pose[:2] - b.pose[:2]))) > YIELD_DISTANCE:
            return
        if any(self.behaviours[p.index].conceding(self.t) for p in (a, b)):
            return
        rest = np.asarray(self.ball_rest())
        da, db = (float(np.hypot(*(p.pose[:2] - rest))) for p in (a, b))
        if max(da, db) > DUEL_BALL:
            return
        loser, winner = (a, b) if (da, a.index) > (db, b.index) else (b, a)
        wx, wy = (float(v) for v in winner.pose[:2])
        self.behaviours[loser.index].concede(self.t, winner.index, (wx, wy))
        self._event(
            EventKind.INFO,
            f"{loser.team.value}: robot {loser.index} concedes the ball to robot {winner.index}",
        )

    # ---- results ------------------------------------------------------------------------
    def close(self) -> None:
        self.arena.close()

    def metrics_dict(self, wall_time: float) -> dict:
        m = self.metrics
        goto = [p for p in self.players if p.role is Role.GOTO]
        return {
            "scenario": self.scenario.name,
            "mode": self.mode,
            "scored": m.scored,
            "scoring_team": m.scoring_team,
            "own_goal": m.own_goal,
            "goal_time": m.goal_time,
            "ball_touches": m.ball_touches,
            "ball_distance": m.ball_distance,
            "sim_time": round(m.sim_time, 6),
            "wall_time": round(wall_time, 3),
            "real_time_factor": round(m.sim_time / wall_time, 2) if wall_time > 0 else None,
            "fell": m.fell,
            "falls": m.falls,
            "sole_overlaps": m.sole_overlaps,
            "min_robot_distance": m.min_robot_distance,
            "ball_outs": m.ball_outs,
            # every robot sent to a goal pose is there; None (null) when none was sent
            "reached": all(p.metrics.reached for p in goto) if goto else None,
            "robots": [
                {
                    "index": p.index,
                    "team": p.team.value,
                    "role": p.role.value,
                    "state": p.state,
                    "distance_walked": p.metrics.distance_walked,
                    "ball_touches": p.metrics.touches,
                    "replans": p.metrics.replans,
                    "fell": p.metrics.fell,
                    "reached": p.metrics.reached,
                    "balance_flags": p.metrics.balance_flags,
                    "reflexes": p.metrics.reflexes,
                }
                for p in self.players
            ],
        }
