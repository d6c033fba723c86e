"""Planner bench (``playground bench planner`` / ``python -m planner.bench``) and shipped fields.

The fields: ``robot_field(seed)`` places 22 robots (discs, r 0.2–0.3 m) at random in the central
band of the RoboCup 3D field between a start at (−12, 0) and a goal at (12, 0), rejecting robots
that would cover the start or goal; ``narrow_gap_field()`` is a wall of robots across the field with
one gap 0.12 m wider than the grown robot (so the gap is the only way through).
"""

from __future__ import annotations

import math

import numpy as np

from planner.field import Field
from planner.obstacles import Disc

START = (-12.0, 0.0, 0.0)
GOAL = (12.0, 0.0, 0.0)


def robot_field(
    seed: int, n: int = 22, band: float = 4.0, robot_radius: float = 0.2, clearance: float = 0.05
) -> tuple[Field, list[Disc], tuple[float, float, float], tuple[float, float, float]]:
    """(field, obstacles, start, goal): ``n`` robot discs, radii uniform in [0.2, 0.3] m, centres
    uniform in x ∈ [−10, 10], y ∈ [−band, band] m, seeded by ``seed``."""
    rng = np.random.default_rng(seed)
    out: list[Disc] = []
    margin = robot_radius + clearance
    while len(out) < n:
        x, y = rng.uniform(-10.0, 10.0), rng.uniform(-band, band)
        r = rng.uniform(0.2, 0.3)
        if any(math.hypot(x - p[0], y - p[1]) < r + margin + 0.05 for p in (START, GOAL)):
            continue
        out.append(Disc(float(x), float(y), float(r)))
    return Field.robocup3d(), out, START, GOAL


def narrow_gap_field(
    gap: float = 0.12, robot_radius: float = 0.2, clearance: float = 0.05
) -> tuple[Field, list[Disc], tuple[float, float, float], tuple[float, float, float]]:
    """(field, obstacles, start, goal) on the SPL field: a wall of touching r = 0.2 m discs along
    x = 0 from touchline to touchline, with one opening that leaves ``gap`` [m] of free width for
    the robot centre beyond 2 × (robot_radius + clearance), at y = 1.0 m."""
    fld = Field.spl()
    r = 0.2
    grown = r + robot_radius + clearance
    # centres of the two discs bounding the opening: free width between grown discs = gap
    half_open = grown + 0.5 * gap
    y_top = 0.5 * fld.width + fld.border
    obs: list[Disc] = []
    y = 1.0 + half_open
    while y - r < y_top:
        obs.append(Disc(0.0, float(y), r))
        y += 2.0 * r
    y = 1.0 - half_open
    while y + r > -y_top:
        obs.append(Disc(0.0, float(y), r))
        y -= 2.0 * r
    return fld, obs, (-3.5, -2.0, 0.0), (3.5, -2.0, 0.0)


def run_bench() -> None:
    """Print the planner bench table (filled in below)."""
    raise NotImplementedError


if __name__ == "__main__":
    run_bench()
