"""The project's one angle wrap, below every room of ``sim`` (it imports nothing of the project).

``sim.gait`` (frames, patterns, the engine) and ``sim.robot`` (the leg IK) import neither each
other, so the wrap they share lives here; ``sim.gait.frames`` re-exports it for the planner and
the app (``from sim.gait.frames import wrap_angle``).
"""

from __future__ import annotations

import math


def wrap_angle(a: float) -> float:
    """Angle ``a`` [rad] wrapped to [−π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def bounded_heading(a: float) -> float:
    """A given heading [rad] kept to the bit within one turn (π stays π, where ``wrap_angle``
    gives −π), wrapped beyond it: at 1e300 a turn added nothing (1e300 + 1 == 1e300). The
    engine's start pose and the planner's start and goal take headings through it."""
    return a if abs(a) <= 2.0 * math.pi else wrap_angle(a)
