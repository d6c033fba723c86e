"""Planar geometry of the support: sole rectangles, convex hull, point-in-polygon.

These run several times per physics tick (measurement, estimate, detector, walk statistics) on
4–8 points, so they work on plain float tuples: numpy's per-call overhead on (4, 2) arrays is
several times the arithmetic. The sole corners are the gait's (one formula for every sole,
:func:`sim.gait.footsteps.sole_corners`); they differ from the earlier matrix form
``corners @ R(yaw)ᵀ + (x, y)`` only in the rounding of the sums (checked to 1e-12 m on random
poses, tests/test_physics_world.py).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from sim.gait.footsteps import sole_corners as gait_sole_corners
from sim.robot.model import SOLE_SIZE

_LENGTH, _WIDTH = SOLE_SIZE[0], SOLE_SIZE[1]


def sole_corner_points(x: float, y: float, yaw: float) -> list[tuple[float, float]]:
    """The four corners [m] of :func:`sole_corners` as float pairs, same order: the model's
    sole (``SOLE_SIZE``) through the one sole formula, :func:`sim.gait.footsteps.sole_corners`."""
    return gait_sole_corners(x, y, yaw, _LENGTH, _WIDTH)


def sole_corners(x: float, y: float, yaw: float) -> np.ndarray:
    """(4, 2) corners [m] of a sole centred on the ankle (x, y) with heading ``yaw`` [rad]."""
    return np.array(sole_corner_points(float(x), float(y), float(yaw)))


def hull_points(points: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    """Convex hull of float pairs, anticlockwise, Andrew's monotone chain (see
    :func:`convex_hull`)."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return pts
    chains = []
    for seq in (pts, pts[::-1]):
        chain: list[tuple] = []
        for p in seq:
            # pop while (o, a, p) turns clockwise or is straight: cross(a − o, p − o) ≤ 1e-12
            while len(chain) >= 2:
                (ox, oy), (ax, ay) = chain[-2], chain[-1]
                if (ax - ox) * (p[1] - oy) - (ay - oy) * (p[0] - ox) > 1e-12:
                    break
                chain.pop()
            chain.append(p)
        chains.append(chain)
    return chains[0][:-1] + chains[1][:-1]


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (K, 2) of ``points`` (N, 2), anticlockwise, Andrew's monotone chain."""
    pts = map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist())
    return np.array(hull_points(pts), dtype=float).reshape(-1, 2)


def soles_hull(feet: np.ndarray, which: Iterable[int]) -> np.ndarray:
    """Convex hull (K, 2) of the soles ``which`` (indices into ``feet`` (2, 4): x, y, z, yaw
    of the left and right ankle); (0, 2) when ``which`` is empty."""
    pts: list[tuple[float, float]] = []
    for k in which:
        x, y, _, yaw = feet[k].tolist()
        pts += sole_corner_points(x, y, yaw)
    return np.array(hull_points(pts), dtype=float).reshape(-1, 2)


def signed_distance_inside(polygon: np.ndarray, point: np.ndarray) -> float:
    """Distance [m] from ``point`` to the boundary of convex anticlockwise ``polygon`` (K ≥ 3),
    positive inside, negative outside (the most violated edge). NaN point gives NaN."""
    if isinstance(point, (tuple, list)):
        px, py = float(point[0]), float(point[1])
    else:
        px, py = (float(v) for v in np.asarray(point, dtype=float).reshape(-1)[:2])
    if not (math.isfinite(px) and math.isfinite(py)) or len(polygon) < 3:
        return float("nan")
    pts = polygon.tolist() if isinstance(polygon, np.ndarray) else polygon
    best = math.inf
    bx, by = pts[-1]
    for ax, ay in pts:
        # edge from the previous corner (bx, by) to (ax, ay); inward normal (-e_y, e_x)/|e|
        ex, ey = ax - bx, ay - by
        length = math.hypot(ex, ey)
        if length > 0.0:
            best = min(best, ((py - by) * ex - (px - bx) * ey) / length)
        bx, by = ax, ay
    return best
