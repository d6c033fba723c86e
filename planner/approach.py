"""Soccer geometry for the planner: where to stand behind the ball, when it is a goal, and how a
moving robot is seen as an obstacle.

Field frame (ARCHITECTURE.md): origin at the centre spot, x towards the opponent goal, y left;
metres, radians. A team attacks towards ``+x`` (``direction = +1``) or ``-x`` (``-1``).

Approach pose
-------------
With B the ball's centre and P the aim point inside the opponent goal (:func:`aim_point`), the
push direction is d = (P − B)/|P − B| and n = (−d_y, d_x) its left normal. A robot standing at

    A = B − D·d − s·o·n,   heading atan2(d_y, d_x),

has the goal straight ahead beyond the ball, and the ball D ahead of its reference point and
``o`` to its side ``s`` (+1: left, −1: right): in front of one foot's toe, which pushes it along
d (a ball between the feet meets the soles' inner corners and leaves sideways). D, o are the
caller's (app/soccer: D ≈ 0.45 m for the planned stand-off, o = the gait's half foot spacing).
:func:`ball_in_robot_frame` gives (forward, left) of the ball seen from a pose, to check
alignment.

Goal
----
The ball is in the goal when it has *fully* crossed the goal line between the posts (the Laws of
the Game): centre beyond the line by more than its radius, |y| < goal_width/2 (the posts' inner
faces lie on ±goal_width/2, planner/field.py), and not beyond the back of the goal.

Moving robots
-------------
Another robot at (x, y) moving at v [m/s] is a disc centred at its position ``lead`` seconds
ahead, of radius footprint + |v|·horizon (its sole area plus the distance it may cover before the
next replan), so a plan keeps the robot-radius-plus-clearance margin from everywhere it may be.
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import InvalidPlanRequest
from planner.field import Field
from planner.limits import OBSTACLE_LIMITS
from planner.obstacles import Disc

#: How deep into the goal (beyond the line) the push aims [m]: past the line, short of the net.
AIM_DEPTH = 0.2


def _finite(name: str, *vals: float) -> None:
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InvalidPlanRequest(f"{name} must be finite numbers, got {vals!r}")


def aim_point(field: Field, direction: int = 1) -> tuple[float, float]:
    """Where a team attacking towards ``direction`` (+1 / −1 along x) pushes the ball [m]."""
    if direction not in (1, -1):
        raise InvalidPlanRequest(f"direction must be +1 or -1, got {direction!r}")
    return (direction * (0.5 * field.length + AIM_DEPTH), 0.0)


def approach_pose(
    ball: tuple[float, float],
    aim: tuple[float, float],
    distance: float,
    offset: float = 0.0,
    side: int = 1,
) -> tuple[float, float, float]:
    """A = B − D·d − s·o·n facing d (module docstring, "Approach pose") as (x, y, yaw)."""
    _finite("approach_pose arguments", *ball, *aim, distance, offset)
    if side not in (1, -1):
        raise InvalidPlanRequest(f"side must be +1 (left) or -1 (right), got {side!r}")
    dx, dy = aim[0] - ball[0], aim[1] - ball[1]
    n = math.hypot(dx, dy)
    if n < 1e-9:
        raise InvalidPlanRequest("the ball is at the aim point: no push direction")
    dx, dy = dx / n, dy / n
    x = ball[0] - distance * dx + side * offset * dy
    y = ball[1] - distance * dy - side * offset * dx
    return (x, y, math.atan2(dy, dx))


def ball_in_robot_frame(
    pose: tuple[float, float, float], ball: tuple[float, float]
) -> tuple[float, float]:
    """(forward, left) [m] of the ball's centre seen from ``pose`` (x, y, yaw)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = ball[0] - pose[0], ball[1] - pose[1]
    return (c * dx + s * dy, -s * dx + c * dy)


def is_goal(field: Field, ball: tuple[float, float], radius: float, direction: int = 1) -> bool:
    """True iff the ball (centre, ``radius`` [m]) is wholly across the goal line that a team
    attacking towards ``direction`` scores on, between the posts (module docstring, "Goal")."""
    x = direction * ball[0]
    line = 0.5 * field.length
    return bool(
        line + radius < x <= line + field.goal_depth and abs(ball[1]) < 0.5 * field.goal_width
    )


def moving_obstacle(
    position: tuple[float, float],
    velocity: tuple[float, float],
    footprint: float,
    horizon: float,
    lead: float = 0.0,
) -> Disc:
    """Disc for a robot at ``position`` moving at ``velocity`` (module docstring, "Moving
    robots"): centre ``lead`` s ahead, radius ``footprint`` + |v|·``horizon``, capped to the
    planner's largest disc."""
    _finite("moving_obstacle arguments", *position, *velocity, footprint, horizon, lead)
    v = np.asarray(velocity, dtype=float)
    r = footprint + float(np.hypot(*v)) * horizon
    r = min(max(r, 1e-3), OBSTACLE_LIMITS["radius"].hi)
    return Disc(float(position[0] + v[0] * lead), float(position[1] + v[1] * lead), r)
