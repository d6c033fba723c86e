"""Planar geometry of the support: sole rectangles, convex hull, point-in-polygon."""

from __future__ import annotations

import math

import numpy as np

from sim.robot.model import SOLE_SIZE

_HALF = np.array([0.5 * SOLE_SIZE[0], 0.5 * SOLE_SIZE[1]])
_CORNERS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]) * _HALF


def sole_corners(x: float, y: float, yaw: float) -> np.ndarray:
    """(4, 2) corners [m] of a sole centred on the ankle (x, y) with heading ``yaw`` [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    return _CORNERS @ rot.T + np.array([x, y])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (K, 2) of ``points`` (N, 2), anticlockwise, Andrew's monotone chain."""
    # plain-float tuples: sorting and the cross products on a handful of points are several
    # times faster than numpy on (8, 2) arrays (this runs every world tick)
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist())))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-12:
            lower.pop()
        lower.append(p)
    upper: list[tuple] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-12:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def signed_distance_inside(polygon: np.ndarray, point: np.ndarray) -> float:
    """Distance [m] from ``point`` to the boundary of convex anticlockwise ``polygon`` (K ≥ 3),
    positive inside, negative outside (the most violated edge). NaN point gives NaN."""
    # plain floats: on the 4-8 corners of a support polygon this is ~4x faster than numpy, and
    # it runs two or three times per physics tick (estimate, detector, walk statistics)
    px, py = (float(v) for v in np.asarray(point, dtype=float).reshape(-1)[:2])
    if not (math.isfinite(px) and math.isfinite(py)) or len(polygon) < 3:
        return float("nan")
    pts = np.asarray(polygon, dtype=float).tolist()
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
