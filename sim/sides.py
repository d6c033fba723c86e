"""The robot's sides and supports, below every room of ``sim`` (it imports nothing of the project).

``sim.robot`` (a leg per side) and ``sim.gait`` (footsteps, supports) import neither each other,
so the one name list they share lives here, as :mod:`sim.angles` holds the one angle wrap;
every room (and the planner and the app) imports them from here.

Both are ``StrEnum``: a member is the string it names (``Side.LEFT == "left"``), so telemetry,
CSV columns, JSON and dict keys read the same as before the enum.
"""

from __future__ import annotations

from enum import StrEnum


class Side(StrEnum):
    """A leg (or a foot) of the robot."""

    LEFT = "left"
    RIGHT = "right"

    @property
    def other(self) -> Side:
        """The other leg."""
        return Side.RIGHT if self is Side.LEFT else Side.LEFT

    @property
    def sign(self) -> int:
        """+1 for the left leg, −1 for the right one: the side's direction along the robot's y."""
        return 1 if self is Side.LEFT else -1

    @property
    def index(self) -> int:
        """0 for the left leg, 1 for the right one: the order of every (left, right) pair."""
        return 0 if self is Side.LEFT else 1

    @property
    def letter(self) -> str:
        """ "L" or "R", the prefix of the NAO's joint and link names."""
        return "L" if self is Side.LEFT else "R"


#: The legs, left first: the order of every (left, right) pair.
SIDES = (Side.LEFT, Side.RIGHT)


class Support(StrEnum):
    """What carries the robot at a tick: one foot, or both (double support and standing)."""

    LEFT = "left"
    RIGHT = "right"
    DOUBLE = "double"

    @property
    def side(self) -> Side | None:
        """The supporting leg, None in double support."""
        return None if self is Support.DOUBLE else Side(self.value)
