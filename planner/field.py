"""Soccer field geometry: lines for drawing, the planning area, and the goals' fixed obstacles.

Field frame: origin at the centre spot, x towards the opponent goal, y left (ARCHITECTURE.md).
Two fields are provided:

* ``Field.robocup3d()`` — RoboCup 3D simulation league: 30 × 20 m, goals 2.1 m wide, 0.6 m deep,
  0.8 m high, penalty areas 1.8 × 3.9 m, centre circle radius 2 m.
* ``Field.spl()`` — RoboCup Standard Platform League: 9 × 6 m, goals 1.5 m wide, 0.5 m deep,
  0.8 m high, penalty areas 1.65 × 4.0 m, goal areas 0.6 × 2.2 m, centre circle radius 0.75 m.

Planning area: the field rectangle grown by ``border`` [m] on every side (0.5 m for 3D, 0.7 m for
SPL, the SPL rule's border strip). The robot's whole disc must stay inside it, so its centre lies in
the area shrunk by the robot radius. Goals are obstacles automatically (``fixed_obstacles``): each
post is a ``Disc`` of ``post_radius`` centred on the goal line at y = ±(goal_width/2 + post_radius),
and each side net is a thin ``Box`` from the post to the back of the goal, so paths cannot enter a
goal from the side. A goal's mouth stays open.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidField
from planner.limits import FIELD_LIMITS
from planner.obstacles import Box, Disc
from sim.fields import FieldKind

#: The field kinds' names, for messages and the scenario loader's choice.
KINDS = tuple(k.value for k in FieldKind)


@dataclass(frozen=True)
class Field:
    """Field dimensions [m]. Build with ``Field.robocup3d()`` or ``Field.spl()``.

    Every dimension must be a number inside ``planner.limits.FIELD_LIMITS``; otherwise
    ``InvalidField`` (a ``ValueError``) names it and its range."""

    kind: FieldKind
    length: float
    width: float
    goal_width: float
    goal_depth: float
    goal_height: float
    penalty_depth: float
    penalty_width: float
    centre_circle_radius: float
    border: float
    post_radius: float = 0.05
    goal_area_depth: float = 0.0
    goal_area_width: float = 0.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Re-check every field (a frozen dataclass can still be forged with object.__setattr__)."""
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise InvalidField(f"Field.kind must be one of {KINDS}, got {self.kind!r}")
        object.__setattr__(self, "kind", FieldKind(self.kind))
        for name, bound in FIELD_LIMITS.items():
            bound.check(f"Field.{name}", getattr(self, name), InvalidField)

    @classmethod
    def robocup3d(cls) -> Field:
        """The RoboCup 3D simulation field (ARCHITECTURE.md reference numbers)."""
        return cls(
            kind=FieldKind.ROBOCUP3D,
            length=30.0,
            width=20.0,
            goal_width=2.1,
            goal_depth=0.6,
            goal_height=0.8,
            penalty_depth=1.8,
            penalty_width=3.9,
            centre_circle_radius=2.0,
            border=0.5,
        )

    @classmethod
    def spl(cls) -> Field:
        """The RoboCup SPL field (9 × 6 m, 0.7 m border strip)."""
        return cls(
            kind=FieldKind.SPL,
            length=9.0,
            width=6.0,
            goal_width=1.5,
            goal_depth=0.5,
            goal_height=0.8,
            penalty_depth=1.65,
            penalty_width=4.0,
            centre_circle_radius=0.75,
            border=0.7,
            goal_area_depth=0.6,
            goal_area_width=2.2,
        )

    @property
    def half_size(self) -> tuple[float, float]:
        """(half length, half width) [m]: the field lines lie at x = ±hx, y = ±hy."""
        return 0.5 * self.length, 0.5 * self.width

    @classmethod
    def by_kind(cls, kind: str) -> Field:
        """``Field.robocup3d()`` or ``Field.spl()`` by ``kind`` name; ``InvalidField`` otherwise."""
        match kind:
            case FieldKind.ROBOCUP3D:
                return cls.robocup3d()
            case FieldKind.SPL:
                return cls.spl()
            case _:
                raise InvalidField(f"unknown field kind {kind!r}; expected one of {KINDS}")

    # -- planning area -------------------------------------------------------------------------
    def bounds(self, margin: float = 0.0) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) [m] of the planning area shrunk by ``margin`` [m]."""
        hx, hy = (h + self.border - margin for h in self.half_size)
        return (-hx, hx, -hy, hy)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """True iff (x, y) lies in the planning area shrunk by ``margin`` (boundary included)."""
        x0, x1, y0, y1 = self.bounds(margin)
        return bool(x0 <= x <= x1 and y0 <= y <= y1)

    # -- drawing -------------------------------------------------------------------------------
    def lines(self) -> np.ndarray:
        """Straight field lines as (K, 2, 2) segments [m]: outline, halfway line, penalty and goal
        areas."""
        hx, hy = self.half_size
        segs = [
            ((-hx, -hy), (hx, -hy)),
            ((hx, -hy), (hx, hy)),
            ((hx, hy), (-hx, hy)),
            ((-hx, hy), (-hx, -hy)),
            ((0.0, -hy), (0.0, hy)),
        ]
        for depth, width in (
            (self.penalty_depth, self.penalty_width),
            (self.goal_area_depth, self.goal_area_width),
        ):
            if depth <= 0.0 or width <= 0.0:
                continue
            w = 0.5 * width
            for sx in (-1.0, 1.0):
                xl, xi = sx * hx, sx * (hx - depth)
                segs += [((xl, w), (xi, w)), ((xi, w), (xi, -w)), ((xi, -w), (xl, -w))]
        return np.array(segs, dtype=float)

    def circles(self) -> np.ndarray:
        """Circles to draw as (M, 3) rows (cx, cy, r) [m]: the centre circle."""
        return np.array([[0.0, 0.0, self.centre_circle_radius]])

    def goal_posts(self) -> tuple[Disc, ...]:
        """The four goal posts as discs (left/right of each goal)."""
        hx = 0.5 * self.length
        py = 0.5 * self.goal_width + self.post_radius
        return tuple(
            Disc(sx * hx, sy * py, self.post_radius) for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)
        )

    def goal_nets(self) -> tuple[Box, ...]:
        """Each goal's two side nets as thin boxes from the goal line to the back of the goal."""
        hx = 0.5 * self.length
        py = 0.5 * self.goal_width + self.post_radius
        t = 2.0 * self.post_radius
        return tuple(
            Box(sx * (hx + 0.5 * self.goal_depth), sy * py, self.goal_depth, t)
            for sx in (-1.0, 1.0)
            for sy in (-1.0, 1.0)
        )

    def fixed_obstacles(self) -> tuple[Disc | Box, ...]:
        """Obstacles every plan includes: goal posts and side nets."""
        return self.goal_posts() + self.goal_nets()

    def __repr__(self) -> str:
        return f"Field({self.kind} {self.length:g}x{self.width:g} m, border {self.border:g} m)"
