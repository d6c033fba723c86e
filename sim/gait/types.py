"""Value types produced by the walking engine: samples and footsteps (field frame, SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import TypeVar

import numpy as np

from sim.gait.errors import GaitError
from sim.sides import Side, Support


class Phase(StrEnum):
    """The stage of the walk a segment (and its samples) belongs to (LIP_MATH §2–5).

    A walk: start shift (phase 1), pre-step (phase 2), the first, ordinary and closing steps
    (phase 3), the last step and the end shift; a turn in place has the same stages with
    ``turn-`` names (its inner steps are ``turn-step``, a closing one ``turn-close-step``).
    ``stand`` is the phase of a sample while the robot stands (no walk running).
    """

    START_SHIFT = "start-shift"
    PRE_STEP = "pre-step"
    FIRST_STEP = "first-step"
    STEP = "step"
    CLOSING_STEP = "closing-step"
    LAST_STEP = "last-step"
    END_SHIFT = "end-shift"
    TURN_START_SHIFT = "turn-start-shift"
    TURN_PRE_STEP = "turn-pre-step"
    TURN_STEP = "turn-step"
    TURN_CLOSE_STEP = "turn-close-step"
    TURN_LAST_STEP = "turn-last-step"
    TURN_END_SHIFT = "turn-end-shift"
    STAND = "stand"


#: The pre-steps: the double-support primitive before a walk's or a turn's first swing.
PRE_STEPS = frozenset({Phase.PRE_STEP, Phase.TURN_PRE_STEP})

_E = TypeVar("_E", bound=StrEnum)


def enum_member(kind: type[_E], value: object, what: str) -> _E:
    """``value`` as a member of ``kind`` (its plain string is accepted); GaitError otherwise."""
    if type(value) is kind:
        return value
    try:
        return kind(value)
    except ValueError:
        names = ", ".join(repr(m.value) for m in kind)
        raise GaitError(f"{what} must be one of {names}, got {value!r}") from None


@dataclass(frozen=True)
class Footstep:
    """A foothold: ankle centre (x, y) [m] and yaw [rad] in the field frame, landing time [s].

    ``executed`` is True once the foot has landed there; planned footholds are False.
    """

    side: Side
    x: float
    y: float
    yaw: float
    t_land: float
    executed: bool = False

    def __post_init__(self) -> None:
        if type(self.side) is not Side:  # the engine's own footsteps skip this
            object.__setattr__(self, "side", enum_member(Side, self.side, "Footstep side"))

    def __repr__(self) -> str:
        state = "done" if self.executed else "plan"
        return (
            f"Footstep({self.side.letter} x={self.x:+.4f} y={self.y:+.4f} "
            f"yaw={math.degrees(self.yaw):+.1f}deg t={self.t_land:.3f}s {state})"
        )


@dataclass(frozen=True)
class GaitSample:
    """One engine sample at time ``t`` [s], field frame.

    ``com``/``com_vel`` are (3,) [m, m/s] with z = z_G; ``zmp_desired`` is the support ankle P(n),
    ``zmp_lip`` the real ZMP P*(n) of the LIP (or x − T_C² ẍ in polynomial phases, LIP_MATH §1);
    feet are (x, y, z, yaw) with z the swing height above the ground. ``request_id`` is the id
    returned by ``WalkEngine.request`` for the request being executed (None when standing).
    ``torso_yaw_offset`` [rad] is the torso's yaw over the feet's mean yaw (sim/gait/segments.py,
    "Torso yaw"; 0 outside a swing).
    """

    t: float
    phase: Phase
    support: Support
    com: np.ndarray
    com_vel: np.ndarray
    zmp_desired: np.ndarray
    zmp_lip: np.ndarray
    left_foot: np.ndarray
    right_foot: np.ndarray
    request_id: int | None
    torso_yaw_offset: float = 0.0

    def __post_init__(self) -> None:
        if type(self.phase) is Phase and type(self.support) is Support:
            return  # the engine's own samples: one check on the tick path
        object.__setattr__(self, "phase", enum_member(Phase, self.phase, "GaitSample phase"))
        support = enum_member(Support, self.support, "GaitSample support")
        object.__setattr__(self, "support", support)

    def __repr__(self) -> str:
        c, z = self.com, self.zmp_lip
        return (
            f"GaitSample(t={self.t:.3f} {self.phase} {self.support} "
            f"com=({c[0]:+.4f},{c[1]:+.4f}) zmp=({z[0]:+.4f},{z[1]:+.4f}) req={self.request_id})"
        )
