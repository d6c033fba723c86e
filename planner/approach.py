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

Aim past robots
---------------
:func:`choose_aim` picks where to push: the first of the candidate aim points (in the goal mouth)
whose segment from the ball passes every robot's centre by more than ``clear`` [m]; if none is
clear, a detour point ``detour`` [m] beside the first robot that blocks the direct line and the
robots abreast of it (on the side that needs the smaller turn, the other side if that one is
blocked too), at the first robot's distance along the line. Pushing there and re-choosing at
every decision dribbles around the robots one at a time.

Moving robots
-------------
Another robot at (x, y) moving at v [m/s] is a disc centred at its position ``lead`` seconds
ahead, of radius footprint + |v|·horizon (its sole area plus the distance it may cover before the
next replan), so a plan keeps the robot-radius-plus-clearance margin from everywhere it may be.

Checked numerically (tests/test_soccer_geometry.py): the approach pose sees the ball at exactly
(D, s·o) and the aim beyond it on the same line (1e-9 m) for balls across the field and both
sides; the goal rule at the line, the posts and the back of the goal; a detour clears every
robot of a wall of three by more than ``clear``.
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import InvalidPlanRequest
from planner.field import Field
from planner.limits import OBSTACLE_LIMITS
from planner.obstacles import Disc
from sim.gait.frames import relative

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
    return (direction * (field.half_size[0] + AIM_DEPTH), 0.0)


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
    forward, left, _ = relative(pose, (ball[0], ball[1], pose[2]))
    return (forward, left)


def is_goal(field: Field, ball: tuple[float, float], radius: float, direction: int = 1) -> bool:
    """True iff the ball (centre, ``radius`` [m]) is wholly across the goal line that a team
    attacking towards ``direction`` scores on, between the posts (module docstring, "Goal")."""
    x = direction * ball[0]
    line = field.half_size[0]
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


def segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]):
    """Distance [m] from point ``p`` to the segment ``a``–``b``."""
    ax, ay = b[0] - a[0], b[1] - a[1]
    n2 = ax * ax + ay * ay
    u = 0.0 if n2 < 1e-18 else max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / n2))
    return math.hypot(p[0] - a[0] - u * ax, p[1] - a[1] - u * ay)


def choose_aim(
    field: Field,
    ball: tuple[float, float],
    aims: list[tuple[float, float]],
    robots: list[tuple[float, float]],
    *,
    clear: float,
    detour: float,
) -> tuple[float, float]:
    """Where to push the ball (module docstring, "Aim past robots")."""
    _finite("choose_aim arguments", *ball, clear, detour)
    if not aims:
        raise InvalidPlanRequest("choose_aim needs at least one aim point")

    def is_clear(target: tuple[float, float]) -> bool:
        return all(segment_distance(r, ball, target) > clear for r in robots)

    for aim in aims:
        if is_clear(aim):
            return aim
    aim = aims[0]
    dx, dy = aim[0] - ball[0], aim[1] - ball[1]
    n = math.hypot(dx, dy)
    if n < 1e-9:
        return aim
    dx, dy = dx / n, dy / n

    def lat(r: tuple[float, float]) -> float:  # > 0: left of the line
        return -(r[0] - ball[0]) * dy + (r[1] - ball[1]) * dx

    def along(r: tuple[float, float]) -> float:
        return (r[0] - ball[0]) * dx + (r[1] - ball[1]) * dy

    ahead = [r for r in robots if segment_distance(r, ball, aim) <= clear]
    first = min(ahead, key=along)
    # the robots standing abreast of the first one are passed together
    group = [r for r in robots if abs(along(r) - along(first)) < clear]
    left, right = max(lat(r) for r in group) + detour, min(lat(r) for r in group) - detour
    sides = (right, left) if abs(right) < abs(left) else (left, right)
    a = along(first)
    for lateral in sides:
        cand = (ball[0] + a * dx - lateral * dy, ball[1] + a * dy + lateral * dx)
        if field.contains(cand[0], cand[1], 0.3) and is_clear(cand):
            return cand
    return aim
