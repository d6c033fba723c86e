"""Obstacles on the field: discs (robots, goal posts, the ball) and oriented boxes.

Field frame, metres and radians (ARCHITECTURE.md conventions). For planning every obstacle is
inflated by ``robot_radius + clearance`` (Minkowski sum with the robot's disc): an inflated disc is
a disc of radius ``radius + margin``; an inflated box is a rounded rectangle, i.e. all points within
``margin`` of the box. The robot's centre is then valid iff it lies outside every inflated shape.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import ClassVar

from planner.errors import InvalidObstacle, InvalidPlanRequest
from planner.limits import MAX_OBSTACLES, OBSTACLE_LIMITS


class ObstacleKind(StrEnum):
    """An obstacle's shape: a disc (robots, goal posts, the ball) or an oriented box."""

    DISC = "disc"
    BOX = "box"


def _check_fields(obj: Disc | Box) -> None:
    """Every numeric field of ``obj`` inside ``OBSTACLE_LIMITS`` (``InvalidObstacle`` otherwise)."""
    owner = type(obj).__name__
    for f in fields(obj):
        bound = OBSTACLE_LIMITS.get(f.name)
        if bound is not None:
            bound.check(f"{owner}.{f.name}", getattr(obj, f.name), InvalidObstacle)


@dataclass(frozen=True)
class Disc:
    """A disc obstacle centred at (x, y) [m] with ``radius`` [m].

    ``is_ball`` marks the ball, which ``plan_path(avoid_ball=False)`` ignores.
    """

    kind: ClassVar[ObstacleKind] = ObstacleKind.DISC
    x: float
    y: float
    radius: float
    is_ball: bool = False

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Re-check every field (a frozen dataclass can still be forged with object.__setattr__)."""
        _check_fields(self)
        if not isinstance(self.is_ball, bool):
            raise InvalidObstacle(f"Disc.is_ball must be True or False, got {self.is_ball!r}")

    def __repr__(self) -> str:
        ball = " ball" if self.is_ball else ""
        return f"Disc(({self.x:+.3f}, {self.y:+.3f}) r={self.radius:.3f}{ball})"


@dataclass(frozen=True)
class Box:
    """A rectangle centred at (x, y) [m], sides ``size_x`` × ``size_y`` [m], yaw ``yaw`` [rad]."""

    kind: ClassVar[ObstacleKind] = ObstacleKind.BOX
    x: float
    y: float
    size_x: float
    size_y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Re-check every field (a frozen dataclass can still be forged with object.__setattr__)."""
        _check_fields(self)

    def corners(self) -> list[tuple[float, float]]:
        """The four corners [m] in the field frame, anticlockwise from (+x, +y) in the box frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = 0.5 * self.size_x, 0.5 * self.size_y
        out = []
        for u, v in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
            out.append((self.x + c * u - s * v, self.y + s * u + c * v))
        return out

    def __repr__(self) -> str:
        return (
            f"Box(({self.x:+.3f}, {self.y:+.3f}) {self.size_x:.3f}x{self.size_y:.3f} "
            f"yaw={math.degrees(self.yaw):+.1f}deg)"
        )


Obstacle = Disc | Box


def obstacle_of_kind(
    kind: ObstacleKind,
    x: float,
    y: float,
    *,
    radius: float = 0.0,
    size_x: float = 0.0,
    size_y: float = 0.0,
    yaw: float = 0.0,
    is_ball: bool = False,
) -> Obstacle:
    """The ``Disc`` (``radius``, ``is_ball``) or ``Box`` (``size_x``, ``size_y``, ``yaw``) of
    ``kind`` at (x, y) [m]; the other kind's arguments are ignored. ``InvalidObstacle`` for an
    unknown kind or a value out of ``OBSTACLE_LIMITS``."""
    match kind:
        case ObstacleKind.DISC:
            return Disc(x, y, radius, is_ball=is_ball)
        case ObstacleKind.BOX:
            return Box(x, y, size_x, size_y, yaw)
        case _:
            raise InvalidObstacle(
                f"obstacle kind must be one of {[k.value for k in ObstacleKind]}, got {kind!r}"
            )


def obstacle_tuple(obstacles: Iterable[Obstacle]) -> tuple[Obstacle, ...]:
    """``obstacles`` as a tuple, checked: an iterable (not a string) of at most
    ``MAX_OBSTACLES`` ``Disc``/``Box`` values. Raises ``InvalidPlanRequest`` for the container,
    ``InvalidObstacle`` for an element. Re-checks each element's fields, so a value forged past
    the constructor (``object.__setattr__``) is caught too."""
    if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, Iterable):
        raise InvalidPlanRequest(
            f"obstacles must be a sequence of Disc/Box, got {type(obstacles).__name__}"
        )
    out: list[Obstacle] = []
    for o in obstacles:
        if len(out) == MAX_OBSTACLES:
            raise InvalidPlanRequest(
                f"obstacles: more than the {MAX_OBSTACLES} allowed in one query"
            )
        if not isinstance(o, (Disc, Box)):
            raise InvalidObstacle(f"obstacle must be a Disc or a Box, got {type(o).__name__}")
        o.validate()
        out.append(o)
    return tuple(out)
