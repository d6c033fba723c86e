"""Planar geometry of the support: sole rectangles, convex hull, point-in-polygon.

These run several times per physics tick (measurement, estimate, detector, walk statistics) on
4–8 points, so they work on plain float tuples: numpy's per-call overhead on (4, 2) arrays is
several times the arithmetic. The hull and the point-in-polygon distance are the gait's
(:func:`sim.gait.footsteps.hull_points`, :func:`sim.gait.footsteps.signed_distance_inside`,
re-exported here: the gait checks a start shift's ZMP with them), and so are the sole corners
(one formula for every sole, :func:`sim.gait.footsteps.sole_corners`); the corners differ from
the earlier matrix form ``corners @ R(yaw)ᵀ + (x, y)`` only in the rounding of the sums
(checked to 1e-12 m on random poses, tests/test_physics_world.py).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from sim.gait.footsteps import hull_points, signed_distance_inside
from sim.gait.footsteps import sole_corners as gait_sole_corners
from sim.robot.model import SOLE_SIZE

__all__ = [
    "convex_hull",
    "corners_hull",
    "flat_sole_corners",
    "hull_points",
    "signed_distance_inside",
    "sole_corner_points",
    "sole_corners",
]

_LENGTH, _WIDTH = SOLE_SIZE[0], SOLE_SIZE[1]


def sole_corner_points(x: float, y: float, yaw: float) -> list[tuple[float, float]]:
    """The four corners [m] of :func:`sole_corners` as float pairs, same order: the model's
    sole (``SOLE_SIZE``) through the one sole formula, :func:`sim.gait.footsteps.sole_corners`."""
    return gait_sole_corners(x, y, yaw, _LENGTH, _WIDTH)


def sole_corners(x: float, y: float, yaw: float) -> np.ndarray:
    """(4, 2) corners [m] of a sole centred on the ankle (x, y) with heading ``yaw`` [rad]."""
    return np.array(sole_corner_points(float(x), float(y), float(yaw)))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (K, 2) of ``points`` (N, 2), anticlockwise, Andrew's monotone chain."""
    pts = map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist())
    return np.array(hull_points(pts), dtype=float).reshape(-1, 2)


def corners_hull(corners: np.ndarray, which: Iterable[int]) -> np.ndarray:
    """Convex hull (K, 2) of the soles ``which`` (indices into ``corners`` (2, 4, 2): each
    sole's four corners on the ground); (0, 2) when ``which`` is empty."""
    pts = [tuple(q) for k in which for q in corners[k].tolist()]
    return np.array(hull_points(pts), dtype=float).reshape(-1, 2)


def flat_sole_corners(feet: np.ndarray) -> np.ndarray:
    """(2, 4, 2) corners of flat soles at ``feet`` (2, 4: x, y, z, yaw of each ankle)."""
    return np.array([sole_corner_points(f[0], f[1], f[3]) for f in np.asarray(feet).tolist()])
