"""Allowed ranges of every planner input, and the default planner configuration.

One table per input type, in SI units (metres, seconds, radians; field frame). The constructors
(``Field``, ``Disc``, ``Box``) and ``plan_path`` enforce them; the scenario loader, the session and
the UI import them instead of keeping their own copies (ARCHITECTURE.md: each limit lives once).
A value outside its range raises the caller's named error from ``planner.errors`` (all
``ValueError`` subclasses) whose message names the value and the range, before any work is done.

Why these ranges (physical sizes of RoboCup fields and robots, and what keeps a query bounded):

* ``FIELD_LIMITS``: the two shipped fields are 30 × 20 m (3D) and 9 × 6 m (SPL). Lengths up to
  40 m keep the obstacle grid (0.5 m cells over the planning area) below ~30 000 cells; at least
  3 m leaves room for the largest robot (``robot_radius`` ≤ 1 m) to move. Goal posts and nets are
  obstacles, so their sizes must be positive.
* ``OBSTACLE_LIMITS``: a robot or post is a disc of at most 3 m radius; a box (a wall, a bench) is
  at most 40 m per side, the longest field; centres within 100 m of the centre spot (obstacles
  beyond the planning area are harmless but must not overflow the geometry); yaw within
  ±100 rad.
* ``PLAN_LIMITS``: a budget of at most 60 s; a robot radius of (0, 1] m (a NAO is 0.2 m) and a
  clearance of [0, 1] m; seeds 1..2³²−1 (OMPL's seed is 32-bit and it replaces 0 by 1, so 0 would
  silently repeat seed 1); at most 10⁷ iterations per run; ``MAX_OBSTACLES`` obstacles per query.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from planner.errors import InvalidPlanRequest, PlannerError
from sim.angles import bounded_heading
from sim.reals import show as _show  # short values in messages (a 1e300 prints as 1e+300)


@dataclass(frozen=True)
class Bound:
    """The closed range [``lo``, ``hi``] of one input in ``unit`` (``lo`` excluded when
    ``lo_open``); ``integer`` inputs must be ints (bools are never numbers here)."""

    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False
    integer: bool = False

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        if self.integer:
            return f"{self.lo:d}..{self.hi:d}{unit}"
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]{unit}"

    def contains(self, value: float) -> bool:
        """True iff the number ``value`` lies in the range (NaN never does)."""
        above = value > self.lo if self.lo_open else value >= self.lo
        return bool(above and value <= self.hi)

    def check(self, name: str, value: object, error: type[PlannerError]) -> float:
        """``value`` as a float (an int for ``integer`` bounds) if it is a number in the range;
        otherwise raises ``error`` naming ``name``, the value and the range."""
        kind = numbers.Integral if self.integer else numbers.Real
        if isinstance(value, bool) or not isinstance(value, kind):
            what = "an integer" if self.integer else "a number"
            raise error(f"{name} must be {what} in {self}, got {_show(value)}")
        v = int(value) if self.integer else float(value)
        if not self.contains(v):
            raise error(f"{name} = {_show(value)} is outside its allowed range {self}")
        return v


#: ``Field`` dimensions [m].
FIELD_LIMITS: dict[str, Bound] = {
    "length": Bound(3.0, 40.0, "m"),
    "width": Bound(3.0, 40.0, "m"),
    "goal_width": Bound(0.0, 10.0, "m", lo_open=True),
    "goal_depth": Bound(0.0, 3.0, "m", lo_open=True),
    "goal_height": Bound(0.0, 3.0, "m"),
    "penalty_depth": Bound(0.0, 20.0, "m"),
    "penalty_width": Bound(0.0, 40.0, "m"),
    "centre_circle_radius": Bound(0.0, 20.0, "m"),
    "border": Bound(0.0, 5.0, "m"),
    "post_radius": Bound(0.0, 0.5, "m", lo_open=True),
    "goal_area_depth": Bound(0.0, 20.0, "m"),
    "goal_area_width": Bound(0.0, 40.0, "m"),
}

#: ``Disc`` and ``Box`` fields [m, rad].
OBSTACLE_LIMITS: dict[str, Bound] = {
    "x": Bound(-100.0, 100.0, "m"),
    "y": Bound(-100.0, 100.0, "m"),
    "radius": Bound(0.0, 3.0, "m", lo_open=True),
    "size_x": Bound(0.0, 40.0, "m", lo_open=True),
    "size_y": Bound(0.0, 40.0, "m", lo_open=True),
    "yaw": Bound(-100.0, 100.0, "rad"),
}

#: ``plan_path`` arguments (and ``shortest_path``'s radius and clearance).
PLAN_LIMITS: dict[str, Bound] = {
    "time_limit": Bound(0.0, 60.0, "s", lo_open=True),
    "robot_radius": Bound(0.0, 1.0, "m", lo_open=True),
    "clearance": Bound(0.0, 1.0, "m"),
    "seed": Bound(1, 2**32 - 1, integer=True),
    "max_iterations": Bound(1, 10**7, integer=True),
}

#: Seed step between a job's retries and between a match's decisions (a prime, so the strides of
#: different jobs and decisions do not line up).
SEED_STRIDE = 7919


def derive_seed(base: int, k: int) -> int:
    """The ``k``-th planner seed derived from ``base``, within ``PLAN_LIMITS["seed"]``: base + k + 1
    while that is in range, wrapped into it beyond (a replan, a retry or a match decision each
    take the next ``k``, so a run is reproducible and two plans never share a seed)."""
    b = PLAN_LIMITS["seed"]
    lo, hi = int(b.lo), int(b.hi)
    return (int(base) + int(k)) % (hi - lo + 1) + lo


#: Most obstacles one query may hold (the field's goal posts and nets not counted).
MAX_OBSTACLES = 256


class PlannerName(StrEnum):
    """The OMPL planners ``plan_path`` runs (``planner.ompl_planner``), by their OMPL names."""

    RRT_CONNECT = "RRTConnect"
    RRT_STAR = "RRT*"
    INFORMED_RRT_STAR = "InformedRRT*"
    BIT_STAR = "BIT*"
    PRM_STAR = "PRM*"


#: The planner that scenarios and the UI use unless told otherwise, and its budget [s]. RRTConnect
#: with restarts and exact string pulling stays within 1.05 × the exact shortest path on the
#: shipped scenarios in a few milliseconds (``planner.ompl_planner``, "Restarts").
DEFAULT_PLANNER = PlannerName.RRT_CONNECT
DEFAULT_TIME_LIMIT = 0.2
#: Robot disc radius [m] (a NAO's footprint) and extra clearance [m] beyond it.
DEFAULT_ROBOT_RADIUS = 0.2
DEFAULT_CLEARANCE = 0.05
#: Radius [m] of an obstacle disc given without one: another robot, as large as ours.
DEFAULT_OBSTACLE_RADIUS = DEFAULT_ROBOT_RADIUS


def parse_pose(name: str, pose: object) -> tuple[float, float, float] | None:
    """(x, y, yaw) [m, rad] from a sequence (or array) of 2 or 3 real numbers, yaw 0 when absent.

    None when a value is NaN or infinite: the planner reports that as an invalid start/goal
    status, like an off-field pose. A string, a non-sequence, a wrong length or a non-number
    (a bool included) raises ``InvalidPlanRequest``."""
    if isinstance(pose, (str, bytes)) or not isinstance(pose, (Sequence, np.ndarray)):
        raise InvalidPlanRequest(
            f"{name} must be a sequence of 2 or 3 numbers (x, y[, yaw]), got {_show(pose)}"
        )
    vals = list(pose)
    if len(vals) not in (2, 3):
        raise InvalidPlanRequest(f"{name} must have 2 or 3 values (x, y[, yaw]), got {len(vals)}")
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise InvalidPlanRequest(f"{name} values must be numbers, got {_show(v)}")
    try:
        out = [float(v) for v in vals]
    except OverflowError:  # an integer beyond a float: not a finite number
        return None
    if not all(math.isfinite(v) for v in out):
        return None
    if len(out) == 2:
        return (out[0], out[1], 0.0)
    return (out[0], out[1], bounded_heading(out[2]))
