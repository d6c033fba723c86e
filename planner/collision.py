"""Exact collision geometry of the robot's centre against inflated obstacles.

The robot is a disc of radius ``robot_radius``; every obstacle is grown by ``robot_radius +
clearance`` (Minkowski sum, see ``planner.obstacles``). A centre point is free iff it is inside the
planning area shrunk by ``robot_radius`` and outside every grown shape (touching is allowed).

Two implementations of the same geometry:

* ``Scene.point_free`` / ``Scene.segment_free``: scalar pure-Python checks for OMPL's callbacks
  (the C++→Python call costs ~0.1 µs, numpy's per-call overhead ~1 µs per operation, so a tight
  scalar loop with bounding-box rejection is the fastest body). Point checks use a uniform grid
  of 0.5 m cells listing the obstacles that can reach each cell. Segment checks are analytic:
  point–segment distance for discs; for boxes, the distance between the segment and the rectangle
  (zero if they intersect, else the least of the four corner–segment and two endpoint–rectangle
  distances, exact for two disjoint convex sets). There is no sampling resolution: a motion is
  valid iff the whole straight segment is free. ``Scene.between_free`` is the segment check
  without its two end-point checks, for callers that know them (``ompl_planner.tighten`` tests
  each sample's point once per round instead of once per segment: 7.4 → 2.8 ms per tightening
  over 134 soccer paths, the same output to the bit).
* ``Scene.points_clearance``: vectorised numpy version returning the signed clearance [m]
  (distance to the nearest grown boundary, negative inside), for tests' diagnostics and the
  escape search; ``Scene.points_free_mask`` / ``Scene.segments_free_mask``: vectorised free tests
  (clearance ≥ −tol) for the reference shortest path, measuring a disc only from the points and
  segments near it and working in blocks of ``_BLOCK`` pairs, so that memory stays bounded
  (~150 000 bitangents against 256 discs: 2.6 GB in one broadcast).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from planner.errors import InvalidPlanRequest
from planner.field import Field
from planner.limits import PLAN_LIMITS
from planner.obstacles import Box, Disc, obstacle_tuple

_CELL = 0.5
#: Points (or segments) × discs handled at once by the vectorised checks: their temporaries are a
#: few arrays of this many floats (8 MB each) whatever the number of points, so the reference
#: path's ~150 000 bitangents against 256 discs no longer need gigabytes (2.6 GB before).
_BLOCK = 1 << 20


def _rect_point_dist2(u: float, v: float, hx: float, hy: float) -> float:
    du = abs(u) - hx
    dv = abs(v) - hy
    du = du if du > 0.0 else 0.0
    dv = dv if dv > 0.0 else 0.0
    return du * du + dv * dv


def _seg_point_dist2(ax: float, ay: float, dx: float, dy: float, px: float, py: float) -> float:
    l2 = dx * dx + dy * dy
    wx, wy = px - ax, py - ay
    if l2 <= 0.0:
        return wx * wx + wy * wy
    t = (wx * dx + wy * dy) / l2
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    ex, ey = wx - t * dx, wy - t * dy
    return ex * ex + ey * ey


def _seg_hits_rect(au: float, av: float, bu: float, bv: float, hx: float, hy: float) -> bool:
    """Liang–Barsky: does segment a→b (box frame) meet the rectangle [−hx,hx]×[−hy,hy]?"""
    t0, t1 = 0.0, 1.0
    du, dv = bu - au, bv - av
    for p, q in ((-du, au + hx), (du, hx - au), (-dv, av + hy), (dv, hy - av)):
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            r = q / p
            if p < 0.0:
                if r > t1:
                    return False
                if r > t0:
                    t0 = r
            else:
                if r < t0:
                    return False
                if r < t1:
                    t1 = r
    return True


#: The escape search (:meth:`Scene.escape`): ring spacing [m], directions per ring, and the
#: clearance [m] the exit point keeps beyond the margin.
ESCAPE_RING = 0.005
ESCAPE_DIRECTIONS = 64
ESCAPE_KEEP = 0.01


@dataclass
class Scene:
    """Grown obstacles and the planning area for one planning query (not shared across processes;
    rebuild it from the plain ``Field`` and obstacle values)."""

    field: Field
    robot_radius: float
    clearance: float
    discs: np.ndarray  # (D, 3): cx, cy, grown radius R
    boxes: np.ndarray  # (B, 7): cx, cy, cos(yaw), sin(yaw), half x, half y, margin R
    bounds: tuple[float, float, float, float]  # area for the robot centre
    _grid: dict = field(default_factory=dict, repr=False)
    _disc_t: list = field(default_factory=list, repr=False)
    _box_t: list = field(default_factory=list, repr=False)

    @classmethod
    def build(
        cls,
        fld: Field,
        obstacles: Iterable[Disc | Box],
        robot_radius: float,
        clearance: float,
        *,
        avoid_ball: bool = True,
        include_fixed: bool = True,
    ) -> Scene:
        """Grow ``obstacles`` (plus the field's goal posts and nets if ``include_fixed``) by
        ``robot_radius + clearance`` [m]. Raises ``InvalidPlanRequest`` for a field that is not a
        ``Field``, a radius or clearance outside ``PLAN_LIMITS`` or a bad obstacle list, and
        ``InvalidObstacle`` for a bad obstacle (``planner.limits``)."""
        if not isinstance(fld, Field):
            raise InvalidPlanRequest(f"field must be a planner Field, got {type(fld).__name__}")
        fld.validate()
        robot_radius = PLAN_LIMITS["robot_radius"].check(
            "robot_radius", robot_radius, InvalidPlanRequest
        )
        clearance = PLAN_LIMITS["clearance"].check("clearance", clearance, InvalidPlanRequest)
        if not isinstance(avoid_ball, bool):
            raise InvalidPlanRequest(f"avoid_ball must be True or False, got {avoid_ball!r}")
        margin = robot_radius + clearance
        obs = list(obstacle_tuple(obstacles))
        if include_fixed:
            obs += list(fld.fixed_obstacles())
        discs, boxes = [], []
        for o in obs:
            if isinstance(o, Disc):
                if o.is_ball and not avoid_ball:
                    continue
                discs.append((o.x, o.y, o.radius + margin))
            else:
                boxes.append(
                    (
                        o.x,
                        o.y,
                        math.cos(o.yaw),
                        math.sin(o.yaw),
                        0.5 * o.size_x,
                        0.5 * o.size_y,
                        margin,
                    )
                )
        sc = cls(
            field=fld,
            robot_radius=float(robot_radius),
            clearance=float(clearance),
            discs=np.array(discs, dtype=float).reshape(-1, 3),
            boxes=np.array(boxes, dtype=float).reshape(-1, 7),
            bounds=fld.bounds(float(robot_radius)),
        )
        sc._index()
        return sc

    # -- scalar checks for OMPL ---------------------------------------------------------------
    def _index(self) -> None:
        self._disc_t = [tuple(map(float, d)) + (float(d[2]) ** 2,) for d in self.discs]
        self._box_t = []
        for b in self.boxes:
            cx, cy, c, s, hx, hy, r = map(float, b)
            ex = abs(c) * hx + abs(s) * hy + r
            ey = abs(s) * hx + abs(c) * hy + r
            self._box_t.append((cx, cy, c, s, hx, hy, r, r * r, ex, ey))
        x0, x1, y0, y1 = self.bounds
        grid: dict[tuple[int, int], tuple[list, list]] = {}
        # Only cells of the planning area are ever looked up (point_free rejects the rest first),
        # so an obstacle's cell range is clipped to them.
        ni, nj = math.floor((x1 - x0) / _CELL), math.floor((y1 - y0) / _CELL)

        def cells(cx: float, cy: float, ex: float, ey: float):
            i0 = max(0, math.floor((cx - ex - x0) / _CELL))
            i1 = min(ni, math.floor((cx + ex - x0) / _CELL))
            j0 = max(0, math.floor((cy - ey - y0) / _CELL))
            j1 = min(nj, math.floor((cy + ey - y0) / _CELL))
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    yield grid.setdefault((i, j), ([], []))

        for d in self._disc_t:
            for cell in cells(d[0], d[1], d[2], d[2]):
                cell[0].append(d)
        for b in self._box_t:
            for cell in cells(b[0], b[1], b[8], b[9]):
                cell[1].append(b)
        self._grid = grid

    def point_free(self, x: float, y: float) -> bool:
        """True iff the robot centre at (x, y) [m] is in the area and outside all grown shapes."""
        x0, x1, y0, y1 = self.bounds
        if not (x0 <= x <= x1 and y0 <= y <= y1):  # also rejects NaN
            return False
        cell = self._grid.get((math.floor((x - x0) / _CELL), math.floor((y - y0) / _CELL)))
        if cell is None:
            return True
        for cx, cy, _r, r2 in cell[0]:
            dx, dy = x - cx, y - cy
            if dx * dx + dy * dy < r2:
                return False
        for cx, cy, c, s, hx, hy, _r, r2, _ex, _ey in cell[1]:
            dx, dy = x - cx, y - cy
            if _rect_point_dist2(c * dx + s * dy, -s * dx + c * dy, hx, hy) < r2:
                return False
        return True

    def segment_free(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """True iff the whole segment a→b [m] is free (analytic, no sampling)."""
        if not (self.point_free(ax, ay) and self.point_free(bx, by)):
            return False  # the area is convex: both ends inside means the segment is inside
        return self.between_free(ax, ay, bx, by)

    def between_free(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """:meth:`segment_free` for ends already known to be free (``point_free``): the rest
        of the test, for callers that check many segments from the same points."""
        lo_x, hi_x = (ax, bx) if ax < bx else (bx, ax)
        lo_y, hi_y = (ay, by) if ay < by else (by, ay)
        dx, dy = bx - ax, by - ay
        for cx, cy, r, r2 in self._disc_t:
            if cx + r < lo_x or cx - r > hi_x or cy + r < lo_y or cy - r > hi_y:
                continue
            if _seg_point_dist2(ax, ay, dx, dy, cx, cy) < r2:
                return False
        for cx, cy, c, s, hx, hy, _r, r2, ex, ey in self._box_t:
            if cx + ex < lo_x or cx - ex > hi_x or cy + ey < lo_y or cy - ey > hi_y:
                continue
            if self._seg_box_dist2(ax - cx, ay - cy, bx - cx, by - cy, c, s, hx, hy) < r2:
                return False
        return True

    @staticmethod
    def _seg_box_dist2(
        ax: float, ay: float, bx: float, by: float, c: float, s: float, hx: float, hy: float
    ) -> float:
        au, av = c * ax + s * ay, -s * ax + c * ay
        bu, bv = c * bx + s * by, -s * bx + c * by
        if _seg_hits_rect(au, av, bu, bv, hx, hy):
            return 0.0
        du, dv = bu - au, bv - av
        best = min(_rect_point_dist2(au, av, hx, hy), _rect_point_dist2(bu, bv, hx, hy))
        for pu, pv in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
            d2 = _seg_point_dist2(au, av, du, dv, pu, pv)
            if d2 < best:
                best = d2
        return best

    def escape(self, x: float, y: float, keep: float = ESCAPE_KEEP) -> tuple[float, float] | None:
        """The nearest point to (x, y) [m] with clearance ≥ ``keep`` [m] that a straight exit
        reaches without ever going deeper than (x, y) is, searched on rings every
        ``ESCAPE_RING`` out to the depth plus ``keep`` (``ESCAPE_DIRECTIONS`` directions a ring,
        the freest first), for a robot centre that a walk or a push left inside an obstacle's
        margin (the clearance, or up to the robot radius: the robot's disc then overlaps the
        obstacle, and walking straight out only ever lessens that). None when the centre lies
        inside an obstacle itself (clearance below −(robot radius + clearance)) or no such
        point lies within reach."""
        c0 = float(self.points_clearance(np.array([[x, y]]))[0])
        if c0 >= keep:
            return (x, y)
        if c0 < -(self.clearance + self.robot_radius):
            return None
        p0 = np.array([x, y])
        a = np.linspace(0.0, 2.0 * np.pi, ESCAPE_DIRECTIONS, endpoint=False)
        dirs = np.column_stack([np.cos(a), np.sin(a)])
        for r in np.arange(ESCAPE_RING, keep - c0 + 2.0 * ESCAPE_RING, ESCAPE_RING):
            pts = p0 + r * dirs
            cl = self.points_clearance(pts)
            u = np.linspace(0.0, 1.0, int(math.ceil(r / ESCAPE_RING)) + 1)[:, None]
            for k in np.argsort(-cl, kind="stable"):
                if cl[k] < keep:
                    break
                along = self.points_clearance(p0 + u * (pts[k] - p0))
                if along.min() >= c0 - 1e-12:
                    return (float(pts[k, 0]), float(pts[k, 1]))
        return None

    # -- vectorised clearance -----------------------------------------------------------------
    def points_clearance(self, pts: np.ndarray) -> np.ndarray:
        """Signed clearance [m] of robot-centre points (N, 2): distance to the nearest grown
        obstacle boundary or area edge, negative when inside an obstacle or outside the area."""
        p = np.asarray(pts, dtype=float).reshape(-1, 2)
        out = self._area_boxes_clearance(p)
        for k in _row_blocks(len(p), len(self.discs)):
            q = p[k]
            d = np.hypot(
                q[:, None, 0] - self.discs[None, :, 0], q[:, None, 1] - self.discs[None, :, 1]
            )
            out[k] = np.minimum(out[k], (d - self.discs[None, :, 2]).min(axis=1))
        return out

    def _area_boxes_clearance(self, p: np.ndarray) -> np.ndarray:
        """``points_clearance`` of points (N, 2) without the discs (area edges and boxes)."""
        x0, x1, y0, y1 = self.bounds
        out = np.minimum.reduce([p[:, 0] - x0, x1 - p[:, 0], p[:, 1] - y0, y1 - p[:, 1]])
        for cx, cy, c, s, hx, hy, r in self.boxes:
            out = np.minimum(
                out, _rect_signed_distance(p[:, 0] - cx, p[:, 1] - cy, c, s, hx, hy) - r
            )
        return out

    def points_free_mask(self, pts: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """``points_clearance(pts) >= -tol`` to the bit, for many points (N, 2): a disc is only
        measured from the points near it (``_near_discs``), the others clear it anyway."""
        p = np.asarray(pts, dtype=float).reshape(-1, 2)
        ok = self._area_boxes_clearance(p) >= -tol
        for i, j in _near_discs(p, p, self.discs, tol):
            c = np.hypot(p[i, 0] - self.discs[j, 0], p[i, 1] - self.discs[j, 1])
            ok[i[~(c - self.discs[j, 2] >= -tol)]] = False
        return ok

    def segments_free_mask(self, a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Vectorised exact test of segments a[i]→b[i] (N, 2): True where the segment keeps
        clearance >= −``tol`` [m] from every grown obstacle and both ends are in the area."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        ok = self.points_free_mask(a, tol) & self.points_free_mask(b, tol)
        d = b - a
        l2 = np.maximum((d * d).sum(axis=1), 1e-300)
        for i, j in _near_discs(a, b, self.discs, tol):
            wx, wy = self.discs[j, 0] - a[i, 0], self.discs[j, 1] - a[i, 1]
            t = np.clip((wx * d[i, 0] + wy * d[i, 1]) / l2[i], 0.0, 1.0)
            ex, ey = wx - t * d[i, 0], wy - t * d[i, 1]
            dist = np.sqrt(ex * ex + ey * ey) - self.discs[j, 2]
            ok[i[~(dist >= -tol)]] = False
        for cx, cy, c, s, hx, hy, r in self.boxes:
            ok &= _segments_rect_dist(a - (cx, cy), b - (cx, cy), c, s, hx, hy) >= r - tol
        return ok


def _rect_signed_distance(dx, dy, c: float, s: float, hx: float, hy: float):  # noqa: ANN001, ANN202
    """Signed distance [m] of points at (dx, dy) from a rectangle's centre (arrays or floats) to
    its boundary (half sizes hx, hy along its axes; cos/sin c, s of its yaw): > 0 outside."""
    u, v = c * dx + s * dy, -s * dx + c * dy
    qu, qv = np.abs(u) - hx, np.abs(v) - hy
    outside = np.hypot(np.maximum(qu, 0.0), np.maximum(qv, 0.0))
    inside = np.minimum(np.maximum(qu, qv), 0.0)
    return outside + inside


def signed_distance(shape: Disc | Box, x, y):  # noqa: ANN001, ANN201 - floats or numpy arrays
    """Signed distance [m] from the point(s) (x, y) to the boundary of the obstacle ``shape``
    (not grown by any radius): positive outside, negative inside."""
    dx, dy = np.subtract(x, shape.x), np.subtract(y, shape.y)
    if isinstance(shape, Disc):
        return np.hypot(dx, dy) - shape.radius
    c, s = math.cos(shape.yaw), math.sin(shape.yaw)
    return _rect_signed_distance(dx, dy, c, s, 0.5 * shape.size_x, 0.5 * shape.size_y)


def _row_blocks(rows: int, cols: int) -> list[slice]:
    """Slices of ``rows`` so that each block has at most ``_BLOCK`` rows × ``cols`` entries
    (at least one row; none when there are no columns, so callers skip the work)."""
    if cols == 0:
        return []
    step = max(1, _BLOCK // cols)
    return [slice(k, min(k + step, rows)) for k in range(0, rows, step)]


def _near_discs(
    a: np.ndarray, b: np.ndarray, discs: np.ndarray, tol: float
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Index pairs (segment i, disc j) of segments a→b (N, 2) (points when a is b) whose bounding
    box, grown by the disc's radius + |tol| + 1 µm, holds the disc's centre, in blocks of at most
    about ``_BLOCK`` candidate pairs (the discs in the box's x range, found in the discs sorted by
    x). Any other disc is farther than its radius + |tol| from the segment, so its clearance is
    above |tol| whatever the round-off: leaving it out changes no test against −tol."""
    if len(discs) == 0:
        return
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    g = discs[:, 2] + (abs(tol) + 1e-6)
    order = np.argsort(discs[:, 0], kind="stable")
    xs, reach = discs[order, 0], float(g.max())
    left = np.searchsorted(xs, lo[:, 0] - reach, side="left")
    count = np.searchsorted(xs, hi[:, 0] + reach, side="right") - left
    ends = np.cumsum(count)
    start = 0
    while start < len(a):
        before = int(ends[start] - count[start])
        stop = max(start + 1, int(np.searchsorted(ends, before + _BLOCK, side="right")))
        c = count[start:stop]
        i = np.repeat(np.arange(start, stop), c)
        j = order[np.repeat(left[start:stop] - np.cumsum(c) + c, c) + np.arange(c.sum())]
        near = (discs[j, 0] > lo[i, 0] - g[j]) & (discs[j, 0] < hi[i, 0] + g[j])
        near &= (discs[j, 1] > lo[i, 1] - g[j]) & (discs[j, 1] < hi[i, 1] + g[j])
        yield i[near], j[near]
        start = stop


def _segments_rect_dist(
    a: np.ndarray, b: np.ndarray, c: float, s: float, hx: float, hy: float
) -> np.ndarray:
    """Distance [m] from segments a→b (box-centred frame, (N, 2)) to the rectangle."""
    au = c * a[:, 0] + s * a[:, 1]
    av = -s * a[:, 0] + c * a[:, 1]
    bu = c * b[:, 0] + s * b[:, 1]
    bv = -s * b[:, 0] + c * b[:, 1]

    def pt_rect(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.hypot(np.maximum(np.abs(u) - hx, 0.0), np.maximum(np.abs(v) - hy, 0.0))

    best = np.minimum(pt_rect(au, av), pt_rect(bu, bv))
    du, dv = bu - au, bv - av
    l2 = np.maximum(du * du + dv * dv, 1e-300)
    for pu, pv in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
        t = np.clip(((pu - au) * du + (pv - av) * dv) / l2, 0.0, 1.0)
        best = np.minimum(best, np.hypot(au + t * du - pu, av + t * dv - pv))
    # Intersection (Liang–Barsky, vectorised): the segment meets the rectangle -> distance 0.
    t0 = np.zeros_like(au)
    t1 = np.ones_like(au)
    hit = np.ones(au.shape, dtype=bool)
    for p, q in ((-du, au + hx), (du, hx - au), (-dv, av + hy), (dv, hy - av)):
        zero = p == 0.0
        hit &= ~(zero & (q < 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(zero, 0.0, q / np.where(zero, 1.0, p))
        neg, pos = (p < 0.0) & ~zero, (p > 0.0) & ~zero
        t0 = np.where(neg, np.maximum(t0, r), t0)
        t1 = np.where(pos, np.minimum(t1, r), t1)
    hit &= t0 <= t1
    return np.where(hit, 0.0, best)
