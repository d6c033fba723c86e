"""The walk-pattern interface: what the engine asks of the pattern it runs.

Three patterns implement it — the paper's translation (sim/gait/translation.py, LIP_MATH §2-3),
its turn (sim/gait/rotation.py, §4) and the continuous stepping of arcs, chains and direct
connections (sim/gait/stepping.py, paper §VIII) — and the engine (sim/gait/engine.py) drives any
of them the same way: at each primitive boundary ``tb`` [s] it asks ``next_segment(com, tb)``
for the next LIP or shift primitive (None: the walk has ended), with ``com`` = (x, y, ẋ, ẏ) the
COM state in the field frame [m, m/s]. ``halting`` says that the pattern has started to come to
rest (a waiting request then waits for STAND, LIP_MATH §5), ``can_replan()`` whether it can
re-plan towards a new target of its own nature at this boundary, and ``frame`` is the stance frame
it is planned in (sim/gait/frames.py). What only some patterns can do — re-plan a translation,
halt a turn, re-queue a step pattern's legs — stays on the classes and is chosen by type in
sim/gait/reentry.py; ``nature`` (``Nature``: translate, rotate, step) names the kind.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import StrEnum
from typing import Protocol, runtime_checkable

from sim.gait.frames import Frame, Point
from sim.gait.segments import Nature, Segment
from sim.gait.types import Footstep
from sim.sides import Side


class Stage(StrEnum):
    """Where a pattern is in its walk (LIP_MATH §2-4): the start shift (phase 1), the first
    primitive ``pre-step``, the cruise ``step``s, a turn's ``close``-ing steps, the ``last``
    step, the end shift and ``done``. A pattern's stage only moves forward."""

    START_SHIFT = "start-shift"
    PRE_STEP = "pre-step"
    STEP = "step"
    CLOSE = "close"
    LAST = "last"
    END_SHIFT = "end-shift"
    DONE = "done"


#: The COM state a pattern plans from: (x, y, ẋ, ẏ), field frame [m, m/s].
ComState = tuple[float, float, float, float]


@runtime_checkable
class WalkPattern(Protocol):
    """A walk pattern the engine can run (module docstring)."""

    nature: Nature

    @property
    def frame(self) -> Frame: ...

    @property
    def halting(self) -> bool: ...

    def can_replan(self) -> bool: ...

    def next_segment(self, state: ComState, t0: float) -> Segment | None: ...

    def planned_footsteps(self, t_boundary: float) -> list[Footstep]:
        """The footholds still to land, field frame, with landing times estimated from the
        boundary ``t_boundary`` [s] (the UI's planned footprints)."""
        ...


def framed_footsteps(
    frame: Frame, holds: Iterable[tuple[Side, Point, float, float]]
) -> list[Footstep]:
    """Footholds planned in ``frame`` — (local side, local point [m], local yaw [rad], landing
    time [s]) — as planned field-frame ``Footstep``s (a mirrored frame swaps the sides)."""
    out = []
    for side, pt, yaw, t_land in holds:
        x, y = frame.point(pt)
        out.append(Footstep(frame.side(side), x, y, frame.yaw + frame.m * yaw, t_land, False))
    return out
