"""Exact shortest path for the robot centre among grown discs and boxes (reference for tests and
the bench).

Method: the tangent visibility graph. Every grown obstacle is made of circles: a grown disc is one
circle; a grown box (rounded rectangle) is the convex hull of four circles of radius
``robot_radius + clearance`` at its corners, its straight sides being the outer bitangents of
adjacent corner circles. Shortest paths among such obstacles consist of straight segments tangent to
circles and arcs of those circles (the taut-string property: a locally shortest path is straight
in free space and can bend only around obstacle boundaries, which it follows on the convex side).
Graph nodes are the start, the goal and all tangent points: the two tangents from the start and
from the goal to each circle and the four bitangents of each pair of circles. Edges are the
tangent segments that are collision-free (exact segment test, ``Scene.segments_free_mask``) and
the arcs between angularly consecutive tangent points on each circle that are collision-free.
Dijkstra on this graph gives the shortest length; every edge is a feasible curve, and the true
shortest path is a chain of edges, so the result is exact up to the two tolerances below.

Bounds: segments may touch their own circles, so a segment is accepted if its clearance is at least
−1e-7 m. An arc is checked at samples at most 2 mm apart: an obstacle circle of radius R_j can then
intrude between two samples of an arc of radius R_i by at most h²/8 · (1/R_i + 1/R_j) ≈ 2e-6 m for
h = 2 mm, R ≥ 0.25 m. So the reference length is a lower bound on any path with clearance
≥ 2.1e-6 m less than requested, and the returned path has clearance ≥ −2.1e-6 m (arcs are drawn
with chords of sagitta ≤ 0.1 mm, cutting inside the circle by at most that).
The planning area's edges are not part of the graph: inside a convex area a taut string never
bends around the outer boundary; segments and arcs leaving the area are rejected.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.collision import Scene
from planner.field import Field
from planner.limits import DEFAULT_CLEARANCE, DEFAULT_ROBOT_RADIUS, parse_pose
from planner.obstacles import Box, Disc
from planner.ompl_planner import PathStatus
from sim.gait.frames import wrap_angle

SEGMENT_TOL = 1e-7
ARC_SAMPLE = 0.002
ARC_TOL = 1e-7
DRAW_SAGITTA = 1e-4


@dataclass(frozen=True)
class ReferencePath:
    """Exact shortest path: ``length`` [m] (inf without a path), ``points`` (N, 2) polyline with
    arcs drawn as fine chords, ``status`` a :class:`PathStatus`: ``EXACT``, ``NO_PATH``,
    ``INVALID_START`` or ``INVALID_GOAL``."""

    length: float
    points: np.ndarray
    status: PathStatus

    def __repr__(self) -> str:
        return f"ReferencePath({self.status} len={self.length:.4f}m n={len(self.points)})"


def _circles(scene: Scene) -> np.ndarray:
    out = [scene.discs]
    for cx, cy, c, s, hx, hy, r in scene.boxes:
        if r <= 0.0:
            continue
        for u, v in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
            out.append(np.array([[cx + c * u - s * v, cy + s * u + c * v, r]]))
    return np.vstack(out).reshape(-1, 3)


def _point_tangents(p: np.ndarray, circ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent points (K, 2) from point p to the circles, with their circle index (K,)."""
    d = p[None, :] - circ[:, :2]
    dist = np.hypot(d[:, 0], d[:, 1])
    ok = dist > circ[:, 2] + 1e-12
    base = np.arctan2(d[:, 1], d[:, 0])
    alpha = np.arccos(np.clip(circ[:, 2] / np.where(ok, dist, 1.0), -1.0, 1.0))
    pts, idx = [], []
    for sgn in (1.0, -1.0):
        ang = base + sgn * alpha
        t = circ[:, :2] + circ[:, 2:3] * np.column_stack([np.cos(ang), np.sin(ang)])
        pts.append(t[ok])
        idx.append(np.flatnonzero(ok))
    return np.vstack(pts), np.concatenate(idx)


def _bitangents(circ: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The (up to) four common tangents of each pair of circles: tangent points (K, 2) on the first
    and second circle and the circles' indices (K,), (K,)."""
    i, j = np.triu_indices(len(circ), k=1)
    c1, c2 = circ[i], circ[j]
    dx, dy = c2[:, 0] - c1[:, 0], c2[:, 1] - c1[:, 1]
    z = dx * dx + dy * dy
    out_a, out_b, out_i, out_j = [], [], [], []
    for r2s in (1.0, -1.0):
        r = r2s * c2[:, 2] - c1[:, 2]
        disc = z - r * r
        ok = (disc >= 0.0) & (z > 1e-18)
        sq = np.sqrt(np.maximum(disc, 0.0))
        for s in (1.0, -1.0):
            a = (r * dx + s * dy * sq) / np.where(ok, z, 1.0)
            b = (r * dy - s * dx * sq) / np.where(ok, z, 1.0)
            n = np.column_stack([a, b])
            t1 = c1[:, :2] - c1[:, 2:3] * n
            t2 = c2[:, :2] - (r2s * c2[:, 2:3]) * n
            out_a.append(t1[ok])
            out_b.append(t2[ok])
            out_i.append(i[ok])
            out_j.append(j[ok])
    return np.vstack(out_a), np.vstack(out_b), np.concatenate(out_i), np.concatenate(out_j)


def shortest_path(
    field: Field,
    obstacles: Sequence[Disc | Box],
    start: Sequence[float],
    goal: Sequence[float],
    *,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    clearance: float = DEFAULT_CLEARANCE,
    avoid_ball: bool = True,
) -> ReferencePath:
    """Exact shortest collision-free path of the robot centre from ``start`` to ``goal`` (x, y
    [m]; a yaw is ignored) under the same obstacle model and input checks as ``plan_path``
    (module docstring; ``planner.limits``)."""
    start_pose, goal_pose = parse_pose("start", start), parse_pose("goal", goal)
    scene = Scene.build(field, obstacles, robot_radius, clearance, avoid_ball=avoid_ball)
    empty = np.zeros((0, 2))
    if start_pose is None or not scene.point_free(*start_pose[:2]):
        return ReferencePath(math.inf, empty, PathStatus.INVALID_START)
    if goal_pose is None or not scene.point_free(*goal_pose[:2]):
        return ReferencePath(math.inf, empty, PathStatus.INVALID_GOAL)
    s, g = np.array(start_pose[:2]), np.array(goal_pose[:2])
    if scene.segment_free(s[0], s[1], g[0], g[1]):
        return ReferencePath(float(np.hypot(*(g - s))), np.array([s, g]), PathStatus.EXACT)
    circ = _circles(scene)
    # nodes: 0 = start, 1 = goal, then tangent points
    pts = [s[None], g[None]]
    owner = [np.array([-1, -1])]
    seg_a: list[np.ndarray] = []
    seg_b: list[np.ndarray] = []
    base = 2
    for k, p in enumerate((s, g)):
        tp, ti = _point_tangents(p, circ)
        ids = base + np.arange(len(tp))
        pts.append(tp)
        owner.append(ti)
        seg_a.append(np.full(len(tp), k))
        seg_b.append(ids)
        base += len(tp)
    ta, tb, ia, ib = _bitangents(circ)
    ida = base + np.arange(len(ta))
    idb = base + len(ta) + np.arange(len(tb))
    pts += [ta, tb]
    owner += [ia, ib]
    seg_a.append(ida)
    seg_b.append(idb)
    xy = np.vstack(pts)
    own = np.concatenate(owner)
    ea, eb = np.concatenate(seg_a), np.concatenate(seg_b)
    free = scene.segments_free_mask(xy[ea], xy[eb], tol=SEGMENT_TOL)
    ea, eb = ea[free], eb[free]
    w = np.hypot(*(xy[eb] - xy[ea]).T)
    adj: list[list[tuple[int, float, int]]] = [[] for _ in range(len(xy))]
    for u, v, d in zip(ea.tolist(), eb.tolist(), w.tolist(), strict=True):
        adj[u].append((v, d, -1))
        adj[v].append((u, d, -1))
    used = np.zeros(len(xy), dtype=bool)
    used[ea] = True
    used[eb] = True
    _add_arcs(scene, circ, xy, own, used=used, adj=adj)
    dist, prev = _dijkstra(adj, 0, 1)
    if not math.isfinite(dist):
        return ReferencePath(math.inf, empty, PathStatus.NO_PATH)
    return ReferencePath(dist, _draw(xy, circ, prev, 1), PathStatus.EXACT)


def _add_arcs(
    scene: Scene,
    circ: np.ndarray,
    xy: np.ndarray,
    own: np.ndarray,
    *,
    used: np.ndarray,
    adj: list[list[tuple[int, float, int]]],
) -> None:
    """Arcs between angularly consecutive used tangent points of each circle, if free."""
    arcs = []  # (u, v, circle, theta_u, dtheta)
    for c in range(len(circ)):
        ids = np.flatnonzero((own == c) & used)
        if len(ids) < 2:
            continue
        ang = np.arctan2(xy[ids, 1] - circ[c, 1], xy[ids, 0] - circ[c, 0])
        order = np.argsort(ang)
        ids, ang = ids[order], ang[order]
        nxt = np.roll(np.arange(len(ids)), -1)
        dth = np.mod(ang[nxt] - ang, 2.0 * math.pi)
        for k in range(len(ids)):
            arcs.append((int(ids[k]), int(ids[nxt[k]]), c, float(ang[k]), float(dth[k])))
    if not arcs:
        return
    samples, owner = [], []
    for n, (_u, _v, c, th, dth) in enumerate(arcs):
        r = circ[c, 2]
        m = max(2, math.ceil(r * dth / ARC_SAMPLE) + 1)
        t = th + np.linspace(0.0, dth, m)
        samples.append(circ[c, :2] + r * np.column_stack([np.cos(t), np.sin(t)]))
        owner.append(np.full(m, n))
    free = np.ones(len(arcs), dtype=bool)
    free[np.concatenate(owner)[~scene.points_free_mask(np.vstack(samples), ARC_TOL)]] = False
    for n, (u, v, c, _th, dth) in enumerate(arcs):
        if free[n]:
            d = float(circ[c, 2] * dth)
            adj[u].append((v, d, c))
            adj[v].append((u, d, c))


def _dijkstra(
    adj: list[list[tuple[int, float, int]]], src: int, dst: int
) -> tuple[float, dict[int, tuple[int, int]]]:
    dist = {src: 0.0}
    prev: dict[int, tuple[int, int]] = {}
    heap = [(0.0, src)]
    done = set()
    while heap:
        d, u = heapq.heappop(heap)
        if u in done:
            continue
        if u == dst:
            return d, prev
        done.add(u)
        for v, w, c in adj[u]:
            nd = d + w
            if nd < dist.get(v, math.inf):
                dist[v] = nd
                prev[v] = (u, c)
                heapq.heappush(heap, (nd, v))
    return math.inf, prev


def _draw(
    xy: np.ndarray, circ: np.ndarray, prev: dict[int, tuple[int, int]], dst: int
) -> np.ndarray:
    chain = [(dst, -1)]
    while chain[-1][0] in prev:
        chain.append(prev[chain[-1][0]])
    chain.reverse()  # [(node, circle of the edge leaving it)]
    out = [xy[chain[0][0]]]
    for (u, c), (v, _) in zip(chain[:-1], chain[1:], strict=True):
        if c >= 0:
            cx, cy, r = circ[c]
            a = math.atan2(xy[u, 1] - cy, xy[u, 0] - cx)
            b = math.atan2(xy[v, 1] - cy, xy[v, 0] - cx)
            d = wrap_angle(b - a)  # arcs are < π between neighbours
            step = 2.0 * math.acos(max(-1.0, 1.0 - DRAW_SAGITTA / r))
            m = max(1, math.ceil(abs(d) / step))
            t = a + d * np.arange(1, m + 1) / m
            out.extend(np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)]))
            out[-1] = xy[v]
        else:
            out.append(xy[v])
    return np.array(out)


def shortest_path_length(
    field: Field,
    obstacles: Sequence[Disc | Box],
    start: Sequence[float],
    goal: Sequence[float],
    *,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    clearance: float = DEFAULT_CLEARANCE,
    avoid_ball: bool = True,
) -> float:
    """Length [m] of ``shortest_path`` (inf when there is none or start/goal are invalid)."""
    return shortest_path(
        field, obstacles, start, goal, robot_radius=robot_radius, clearance=clearance,
        avoid_ball=avoid_ball,
    ).length  # fmt: skip
