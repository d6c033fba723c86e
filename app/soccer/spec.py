"""Soccer scenario keys: ``[ball]`` and ``[[robots]]`` (teams, start poses, roles or goals).

Schema (README.md, "Soccer"): ``[ball]`` x, y [m] inside the field lines (the ball's kind follows
the field: RoboCup 3D or SPL, sim/physics/ball.py). Each ``[[robots]]`` table: ``team`` (one of
``Team``), ``x``, ``y``, ``yaw_deg``, and either ``role`` (one of ``Role``; ``player`` by default)
or a goal pose ``goal_x``, ``goal_y``, ``goal_yaw_deg`` (role ``goto``: it walks there and stays).
Two robots closer than ``MIN_START_SEPARATION`` at the start, a ball off the field or an unknown
team or role are ``InvalidScenario`` naming the file, line and key, like every other key.

Starts are checked against what stands on the field (:func:`check_starts`, once the file's
``[[obstacles]]`` and ``[planner]`` are read): a robot's disc (the file's planner robot radius)
overlapping the ball (its radius from sim/physics/ball.py), or the ball's or a robot's disc
overlapping a goal post, a goal's side net (planner/field.py) or an obstacle, is refused on the
robot's or the ball's ``x``; so is an obstacle marked ``ball = true`` (the match has its own
ball).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from enum import StrEnum

from app.errors import InvalidScenario
from planner import Box, Disc, Field
from planner.collision import signed_distance
from planner.limits import DEFAULT_ROBOT_RADIUS
from sim.physics.arena import MAX_ROBOTS
from sim.physics.ball import BALLS

#: Two robots' start poses must be at least this far apart [m]: two NAO soles side by side span
#: 0.18 m, so closer starts overlap (the planner's robot disc is 0.2 m).
MIN_START_SEPARATION = 0.3


#: Top-level keys of a one-robot scenario that a match does not play, and what to use instead.
UNUSED_IN_A_MATCH = {
    "robot": "give each robot's start in [[robots]]",
    "goals": "give a robot goal_x, goal_y (role 'goto')",
    "events": "timed events are not played in a match",
}


class Team(StrEnum):
    """A team; blue attacks the goal at +x, red the one at −x."""

    BLUE = "blue"
    RED = "red"

    @property
    def direction(self) -> int:
        """+1 or −1: the x direction this team attacks."""
        return 1 if self is Team.BLUE else -1


class Role(StrEnum):
    """What a robot does: ``player`` follows the team rule (the robot nearest the ball goes to
    it, the others hold their start poses), ``static`` stands still (a defender to pass),
    ``goto`` walks to its goal pose and stays there."""

    PLAYER = "player"
    STATIC = "static"
    GOTO = "goto"


@dataclass(frozen=True)
class RobotSpec:
    """One robot of a soccer scenario: team, start pose (x, y [m], yaw [rad]), role, goal."""

    team: Team
    x: float
    y: float
    yaw: float
    role: Role = Role.PLAYER
    goal: tuple[float, float, float] | None = None

    @property
    def start(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)


@dataclass(frozen=True)
class SoccerSpec:
    """The ball's start (x, y) [m] and the robots, in file order."""

    ball: tuple[float, float]
    robots: tuple[RobotSpec, ...]


def _table_line(text: str, key: str) -> int:
    """1-based line of the first ``[key]`` / ``[[key]]`` header (or ``key =``) in ``text``."""
    pat = re.compile(r"^\s*(\[\[?\s*" + re.escape(key) + r"\s*\]\]?|" + re.escape(key) + r"\s*=)")
    for i, line in enumerate(text.split("\n")):
        if pat.match(line):
            return i + 1
    return 1


def parse_soccer(top, path: str, text: str, kind: str) -> SoccerSpec | None:  # noqa: ANN001
    """``[ball]`` and ``[[robots]]`` of the scenario's top table reader ``top`` (None if the file
    has neither). Raises ``InvalidScenario`` with file, line and key."""
    from app.scenario import _coordinate, _pose, _Reader, _show, _yaw

    if not (top.has("ball") or top.has("robots")):
        return None
    for key, why in UNUSED_IN_A_MATCH.items():
        if top.has(key):
            problem = f"not used in a soccer match ([ball] and [[robots]]): {why}"
            raise InvalidScenario(path, key, problem, _table_line(text, key))
    if not top.has("ball"):
        raise top.fail("ball", "missing table [ball]: [[robots]] play with a ball")
    # a table of the wrong kind is named at its header ([[ball]], [robots]), not at line 1
    for key, kind_, words in (("ball", dict, "a table [ball]"),
                              ("robots", list, "an array of tables [[robots]]")):  # fmt: skip
        if top.has(key) and not isinstance(top.table[key], kind_):
            problem = f"expected {words}, got {_show(top.table[key])}"
            raise InvalidScenario(path, key, problem, _table_line(text, key))
    br = _Reader(path, text, top.get("ball", dict), "ball", "ball")
    ball = (_coordinate(br, kind, "x"), _coordinate(br, kind, "y"))
    br.finish()
    robots: list[RobotSpec] = []
    tables = top.get("robots", list, [])
    if not tables:
        raise top.fail("robots", "at least one [[robots]] table is required with a [ball]")
    if len(tables) > MAX_ROBOTS:  # named at the first table too many
        extra = _Reader(path, text, {}, f"robots[{MAX_ROBOTS}]", "robots", nth=MAX_ROBOTS)
        raise extra.fail("team", f"{len(tables)} robots: a pitch holds at most {MAX_ROBOTS}")
    for i, t in enumerate(tables):
        if not isinstance(t, dict):
            raise top.fail("robots", "each robot must be a table [[robots]]")
        r = _Reader(path, text, t, f"robots[{i}]", "robots", nth=i)
        team = Team(r.choice("team", tuple(Team)))
        pose = _pose(r, kind)
        goal = None
        if any(r.has(k) for k in ("goal_x", "goal_y", "goal_yaw_deg")):
            if r.has("role") and r.get("role", str) != Role.GOTO:
                raise r.fail("role", "a robot with a goal pose has role 'goto'")
            gx, gy = _coordinate(r, kind, "goal_x"), _coordinate(r, kind, "goal_y")
            goal = (gx, gy, _yaw(r, "goal_yaw_deg"))
            role = Role.GOTO
        else:
            role = Role(r.choice("role", tuple(Role), Role.PLAYER))
            if role is Role.GOTO:
                raise r.fail("role", "role 'goto' needs goal_x and goal_y")
        for j, other in enumerate(robots):
            d = math.hypot(pose.x - other.x, pose.y - other.y)
            if d < MIN_START_SEPARATION:
                raise r.fail(
                    "x",
                    f"starts {d:.2f} m from robots[{j}]: robots must start at least "
                    f"{MIN_START_SEPARATION} m apart",
                )
        r.finish()
        robots.append(RobotSpec(team, pose.x, pose.y, pose.yaw, role, goal))
    return SoccerSpec(ball, tuple(robots))


def goal_structure(fld: Field) -> list[tuple[str, Disc | Box]]:
    """The goals' posts and side nets of ``fld``, each with its name for a message. (The back
    nets lie a goal's depth behind the line, out of reach of a ball or a robot on the field.)"""
    out: list[tuple[str, Disc | Box]] = []
    out += [(f"the goal post at ({d.x:.2f}, {d.y:.2f})", d) for d in fld.goal_posts()]
    out += [(f"the goal's side net at ({b.x:.2f}, {b.y:.2f})", b) for b in fld.goal_nets()]
    return out


def check_starts(
    soccer: SoccerSpec,
    kind: str,
    obstacles,  # noqa: ANN001 - the file's ObstacleSpec list
    path: str,
    text: str,
    *,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
) -> None:
    """Refuse (``InvalidScenario`` on the key, module docstring) starts that overlap: a robot's
    disc (``robot_radius`` [m], the file's ``[planner]`` one) and the ball, the ball or a
    robot's disc (at its start or its goal pose) and a goal post, a side net or one of
    ``obstacles`` (the file's ``ObstacleSpec``, in file order); and an obstacle marked
    ``ball = true``."""
    from app.scenario import _Reader

    def reader(where: str, header: str, nth: int = 0) -> _Reader:
        return _Reader(path, text, {}, where, header, nth=nth)

    for i, o in enumerate(obstacles):
        if o.is_ball:
            raise reader(f"obstacles[{i}]", "obstacles", i).fail(
                "ball", "the match has its own ball: give it in [ball], not as an obstacle"
            )
    things = goal_structure(Field.by_kind(kind))
    for i, o in enumerate(obstacles):
        things.append((f"obstacles[{i}] at ({o.x:.2f}, {o.y:.2f})", o.planner_obstacle()))
    r_ball = BALLS[kind].radius
    bx, by = soccer.ball
    for name, shape in things:
        d = float(signed_distance(shape, bx, by))
        if d < r_ball:
            raise reader("ball", "ball").fail(
                "x", f"the ball ({r_ball:g} m radius) at ({bx:.2f}, {by:.2f}) overlaps {name}"
            )
    need = robot_radius + r_ball
    for i, rs in enumerate(soccer.robots):
        r = reader(f"robots[{i}]", "robots", i)
        d = math.hypot(rs.x - bx, rs.y - by)
        if d < need:
            raise r.fail(
                "x",
                f"starts {d:.2f} m from the ball: a robot's disc ({robot_radius:g} m) "
                f"and the ball ({r_ball:g} m) need {need:.2f} m between centres",
            )
        poses = [("x", "the robot's disc", rs.x, rs.y)]
        if rs.goal is not None:  # a goal pose it could never stand at (it was refused in play)
            poses.append(("goal_x", "its goal pose's disc", rs.goal[0], rs.goal[1]))
        for key, what, x, y in poses:
            for name, shape in things:
                if float(signed_distance(shape, x, y)) < robot_radius:
                    raise r.fail(
                        key,
                        f"{what} ({robot_radius:g} m radius) at ({x:.2f}, {y:.2f}) overlaps {name}",
                    )
