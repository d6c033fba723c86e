"""Obstacles on the field: discs (robots, goal posts, the ball) and oriented boxes.

Field frame, metres and radians (ARCHITECTURE.md conventions). For planning every obstacle is
inflated by ``robot_radius + clearance`` (Minkowski sum with the robot's disc): an inflated disc is
a disc of radius ``radius + margin``; an inflated box is a rounded rectangle, i.e. all points within
``margin`` of the box. The robot's centre is then valid iff it lies outside every inflated shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.errors import InvalidObstacle


def _num(owner: str, name: str, value: float, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidObstacle(f"{owner}.{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidObstacle(f"{owner}.{name} must be finite, got {value!r}")
    if positive and v <= 0.0:
        raise InvalidObstacle(f"{owner}.{name} must be > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class Disc:
    """A disc obstacle centred at (x, y) [m] with ``radius`` [m].

    ``is_ball`` marks the ball, which ``plan_path(avoid_ball=False)`` ignores.
    """

    x: float
    y: float
    radius: float
    is_ball: bool = False

    def __post_init__(self) -> None:
        _num("Disc", "x", self.x)
        _num("Disc", "y", self.y)
        _num("Disc", "radius", self.radius, positive=True)

    def __repr__(self) -> str:
        ball = " ball" if self.is_ball else ""
        return f"Disc(({self.x:+.3f}, {self.y:+.3f}) r={self.radius:.3f}{ball})"


@dataclass(frozen=True)
class Box:
    """A rectangle centred at (x, y) [m], sides ``size_x`` × ``size_y`` [m], yaw ``yaw`` [rad]."""

    x: float
    y: float
    size_x: float
    size_y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _num("Box", "x", self.x)
        _num("Box", "y", self.y)
        _num("Box", "size_x", self.size_x, positive=True)
        _num("Box", "size_y", self.size_y, positive=True)
        _num("Box", "yaw", self.yaw)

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
