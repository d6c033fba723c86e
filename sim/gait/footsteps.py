"""Step count and footholds of a translation (paper eqs 18-19, LIP_MATH §3.3), sole geometry.

Footholds are ankle centres. The sole is modelled as a rectangle ``sole_length`` × ``sole_width``
centred on the ankle and aligned with the foot yaw; two soles must keep ``FOOT_CLEARANCE`` between
them at every instant (checked with the separating-axis test).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from sim.gait.errors import GaitError

#: Tolerance ε of the paper's step-count procedure [m] (LIP_MATH §3.3).
EPS = 0.001
#: Round-off allowance of step-count ceilings, n = ⌈x/limit − CEIL_TOL⌉ (turn and arc steps): a
#: turn that is a multiple of its step limit up to round-off (20° as a heading difference,
#: 0.34906585039886595 rad, against Δ_arc = 0.3490658503988659) takes that many steps, not one
#: more.
CEIL_TOL = 1e-9
#: Smallest gap kept between the two sole rectangles [m].
FOOT_CLEARANCE = 0.005


def nb_steps(d_fwd: float, d_sdw: float, max_x: float, max_y: float) -> int:
    """Number of steps of a translation (d_fwd, d_sdw) [m] with step limits max_x, max_y [m].

    Exactly the paper's procedure (LIP_MATH §3.3), ε = 1 mm; returns at least 1 so that
    l_x = d_fwd/N and l_y = 2 d_sdw/N are always defined.
    """
    for name, v in (("d_fwd", d_fwd), ("d_sdw", d_sdw), ("max_x", max_x), ("max_y", max_y)):
        if not math.isfinite(v):
            raise GaitError(f"nb_steps: {name} must be finite, got {v!r}")
    if max_x <= 0.0 or max_y <= 0.0:
        raise GaitError(f"nb_steps: step limits must be > 0, got {max_x!r}, {max_y!r}")
    ax, ay = abs(d_fwd), abs(d_sdw)
    nx = math.floor(ax / max_x)
    if ax - nx * max_x > EPS:
        nx += 1
    if ay > EPS and nx % 2 == 1:
        nx += 1
    ny = math.floor(ay / max_y)
    rem = ay - ny * max_y
    ny *= 2
    if rem > EPS:
        ny += 2
    return max(nx, ny, 1)


def translation_footholds(
    origin: tuple[float, float],
    s: int,
    n: int,
    *,
    lx: float,
    ly: float,
    a: float,
    end_ramp: bool = False,
) -> list[tuple[float, float]]:
    """Footholds P(2)..P(N+1) (+ closing P(N+2) if l_x ≠ 0) in the walk frame [m] (eq 18-19).

    ``origin`` is the virtual standing mid-point, ``s`` = +1 if the left foot leads, −1 otherwise;
    P(k) = origin + ((k−1) l_x, s a + (k/2) l_y) for even k (leader),
    origin + ((k−1) l_x, −s a + ((k−1)/2) l_y) for odd k (follower) (LIP_MATH §3.3).
    ``end_ramp`` (N ≥ 2) halves the last forward step: P(N+1) and the closing foothold move back
    by l_x/2, so the walk covers (N − ½) l_x (sim/gait/translation.py, "A stop the ZMP cannot
    make").
    """
    ox, oy = origin
    out: list[tuple[float, float]] = []
    for k in range(2, n + 2):
        if k % 2 == 0:
            out.append((ox + (k - 1) * lx, oy + s * a + 0.5 * k * ly))
        else:
            out.append((ox + (k - 1) * lx, oy - s * a + 0.5 * (k - 1) * ly))
    back = 0.5 * lx if end_ramp and n >= 2 else 0.0
    if back:
        out[-1] = (out[-1][0] - back, out[-1][1])
    if abs(lx) > 1e-12:
        # closing half step: the foot that did not land last comes parallel to the last one
        last = out[-1] if out else (ox, oy - s * a)
        side = 1 if (n + 1) % 2 == 0 else -1  # side (in units of s) of the last foothold
        out.append((ox + n * lx - back, last[1] - side * s * 2.0 * a))
    return out


def sole_corners(
    x: float, y: float, yaw: float, length: float, width: float, *, grow: float = 0.0
) -> list[tuple[float, float]]:
    """Corners [m] of the sole rectangle centred on the ankle (x, y), grown by ``grow`` [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = 0.5 * length + grow, 0.5 * width + grow
    return [
        (x + c * dx - s * dy, y + s * dx + c * dy)
        for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
    ]


def soles_overlap(
    f1: tuple[float, float, float],
    f2: tuple[float, float, float],
    length: float,
    width: float,
    clearance: float = FOOT_CLEARANCE,
) -> bool:
    """True if two soles (x, y, yaw) come closer than ``clearance`` [m] (separating-axis test).

    Each rectangle is grown by clearance/2, so False guarantees a gap of at least ``clearance``
    along some separating axis of the rectangles.
    """
    g = 0.5 * clearance
    hl, hw = 0.5 * length + g, 0.5 * width + g
    # sole_corners and the projections written out: the same floating-point operations in the
    # same order (the same answer to the bit), without building lists (3x faster)
    x, y, c1, s1 = f1[0], f1[1], math.cos(f1[2]), math.sin(f1[2])
    a0, a1 = x + c1 * hl - s1 * hw, y + s1 * hl + c1 * hw
    a2, a3 = x + c1 * -hl - s1 * hw, y + s1 * -hl + c1 * hw
    a4, a5 = x + c1 * -hl - s1 * -hw, y + s1 * -hl + c1 * -hw
    a6, a7 = x + c1 * hl - s1 * -hw, y + s1 * hl + c1 * -hw
    x, y, c2, s2 = f2[0], f2[1], math.cos(f2[2]), math.sin(f2[2])
    b0, b1 = x + c2 * hl - s2 * hw, y + s2 * hl + c2 * hw
    b2, b3 = x + c2 * -hl - s2 * hw, y + s2 * -hl + c2 * hw
    b4, b5 = x + c2 * -hl - s2 * -hw, y + s2 * -hl + c2 * -hw
    b6, b7 = x + c2 * hl - s2 * -hw, y + s2 * hl + c2 * -hw
    for ax, ay in ((c1, s1), (-s1, c1), (c2, s2), (-s2, c2)):
        p0, p1, p2, p3 = ax * a0 + ay * a1, ax * a2 + ay * a3, ax * a4 + ay * a5, ax * a6 + ay * a7
        q0, q1, q2, q3 = ax * b0 + ay * b1, ax * b2 + ay * b3, ax * b4 + ay * b5, ax * b6 + ay * b7
        if max(p0, p1, p2, p3) < min(q0, q1, q2, q3) or max(q0, q1, q2, q3) < min(p0, p1, p2, p3):
            return False
    return True


def zmp_in_sole(
    zx: float,
    zy: float,
    foot: tuple[float, float, float],
    length: float,
    width: float,
    *,
    margin: float = 0.0,
) -> bool:
    """True if the point (zx, zy) [m] lies inside the sole of ``foot`` shrunk by ``margin`` [m]."""
    x, y, yaw = foot
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = zx - x, zy - y
    u = c * dx + s * dy
    v = -s * dx + c * dy
    return abs(u) <= 0.5 * length - margin + 1e-12 and abs(v) <= 0.5 * width - margin + 1e-12


def hull_points(points: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    """Convex hull of float pairs, anticlockwise, Andrew's monotone chain
    (``sim.physics.geometry.convex_hull`` is its array form)."""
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
