"""Soccer scenario keys: ``[ball]`` and ``[[robots]]`` (teams, start poses, roles or goals).

Schema (README.md, "Soccer"): ``[ball]`` x, y [m] inside the field lines (the ball's kind follows
the field: RoboCup 3D or SPL, sim/physics/ball.py). Each ``[[robots]]`` table: ``team`` (one of
``Team``), ``x``, ``y``, ``yaw_deg``, and either ``role`` (one of ``Role``; ``player`` by default)
or a goal pose ``goal_x``, ``goal_y``, ``goal_yaw_deg`` (role ``goto``: it walks there and stays).
Two robots closer than ``MIN_START_SEPARATION`` at the start, a ball off the field or an unknown
team or role are ``InvalidScenario`` naming the file, line and key, like every other key.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from enum import StrEnum

from app.errors import InvalidScenario
from sim.physics.arena import MAX_ROBOTS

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
    from app.scenario import _coordinate, _pose, _Reader, _yaw

    if not (top.has("ball") or top.has("robots")):
        return None
    for key, why in UNUSED_IN_A_MATCH.items():
        if top.has(key):
            problem = f"not used in a soccer match ([ball] and [[robots]]): {why}"
            raise InvalidScenario(path, key, problem, _table_line(text, key))
    if not top.has("ball"):
        raise top.fail("ball", "missing table [ball]: [[robots]] play with a ball")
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
