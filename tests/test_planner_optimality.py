"""Asymptotically optimal planners against the exact reference, and the reference itself
against hand-computable cases.

Path quality is checked with an iteration bound (seeded, so reproducible and independent of the
machine's speed; PRM* grows its roadmap in the calling thread then, ``planner.ompl_planner``
docstring, "Seeding"); the issue's "0.5 s budget" wording is the bench's table
(``playground bench planner``, ``planner.bench.optimality_table``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import Box, Disc, Field, PathStatus, plan_path
from planner.bench import OPTIMALITY_FIELDS, narrow_gap_field, robot_field
from planner.collision import Scene
from planner.reference import shortest_path, shortest_path_length

OPTIMIZING = ("RRT*", "InformedRRT*", "BIT*", "PRM*")
#: Iterations per run (of the 8 restarts): measured 2026-12-24 on the 20 fields, max length /
#: reference 1.0162 (RRT*), 1.0046 (InformedRRT*), 1.0193 (BIT*), the same at 1000, and 1.0095
#: (PRM*); at 100 iterations RRT* reaches 1.0353 and PRM* 1.0191: fewer give longer paths.
ITERATIONS = 300
#: Error bound [m] of the reference length: its segments and arcs may intrude on the grown
#: obstacles by <= 2.1e-6 m (planner.reference), which shortens a path by at most that times the
#: total turning (< 2π rad here); 1e-5 m covers it.
REF_BOUND = 1e-5


@pytest.mark.parametrize("planner", OPTIMIZING)
def test_optimal_planners_within_5_percent_of_reference(planner: str) -> None:
    # Issue acceptance: every one of the 20 seeded 22-robot fields is within 1.05 x the exact
    # shortest path, and no path is shorter than the reference's error bound.
    ratios = []
    for seed in range(OPTIMALITY_FIELDS):
        fld, obs, s, g = robot_field(seed)
        ref = shortest_path_length(fld, obs, s, g)
        path = plan_path(
            fld, obs, s, g, planner=planner, seed=seed + 1, max_iterations=ITERATIONS,
            time_limit=10.0,
        )  # fmt: skip
        assert path.ok, path
        assert path.length >= ref - REF_BOUND, (seed, path, ref)
        ratios.append(path.length / ref)
    r = np.array(ratios)
    print(
        f"\n{planner}: length/reference over {OPTIMALITY_FIELDS} fields: min {r.min():.4f} "
        f"median {np.median(r):.4f} p90 {np.quantile(r, 0.9):.4f} max {r.max():.4f}"
    )
    worst = int(np.argmax(r))
    assert r.max() <= 1.05, f"field {worst}: {r[worst]:.4f} x reference"


def test_reference_around_one_disc_matches_closed_form() -> None:
    # start and goal symmetric about a disc: two tangents plus the arc between tangent points
    fld = Field.robocup3d()
    R = 0.5 + 0.25
    d = 5.0
    p = shortest_path(fld, [Disc(0.0, 0.0, 0.5)], (-d, 0.0), (d, 0.0))
    tangent = math.sqrt(d * d - R * R)
    arc = R * (math.pi - 2.0 * math.acos(R / d))
    assert p.length == pytest.approx(2 * tangent + arc, abs=1e-9)
    drawn = np.hypot(*np.diff(p.points, axis=0).T).sum()
    assert drawn == pytest.approx(p.length, abs=1e-4)


def test_reference_around_a_box_matches_closed_form() -> None:
    # a wall 2 m long across the line: tangent to the grown corners, straight along the side
    fld = Field.robocup3d()
    box = Box(0.0, 0.0, 0.2, 2.0)
    m = 0.25
    p = shortest_path(fld, [box], (-3.0, 0.0), (3.0, 0.0))
    # by symmetry: the path goes over the top corners (±0.1, 1.0), grown by m
    c = np.array([-0.1, 1.0])
    s = np.array([-3.0, 0.0])
    dist = np.hypot(*(c - s))
    tangent = math.sqrt(dist * dist - m * m)
    ang_to_c = math.atan2(c[1] - s[1], c[0] - s[0]) + math.asin(m / dist)
    arc = m * ang_to_c  # turn from the tangent direction to horizontal along the top side
    expected = 2 * tangent + 2 * arc + 0.2
    assert p.length == pytest.approx(expected, abs=1e-9)


def test_reference_path_is_free_and_no_planner_beats_it_on_the_gap() -> None:
    fld, obs, s, g = narrow_gap_field()
    ref = shortest_path(fld, obs, s, g)
    scene = Scene.build(fld, obs, 0.2, 0.05)
    assert scene.points_clearance(ref.points).min() >= -1e-4
    for name in ("RRTConnect", "BIT*"):
        path = plan_path(fld, obs, s, g, planner=name, seed=3, max_iterations=ITERATIONS)
        assert path.ok, path
        assert path.length >= ref.length - REF_BOUND


def test_reference_statuses() -> None:
    fld = Field.robocup3d()
    obs = [Disc(0.0, 0.0, 0.3)]
    assert shortest_path(fld, obs, (0.1, 0.0), (5.0, 0.0)).status is PathStatus.INVALID_START
    assert shortest_path(fld, obs, (-5.0, 0.0), (50.0, 0.0)).status is PathStatus.INVALID_GOAL
    ring = [Disc(math.cos(a), math.sin(a), 0.2) for a in np.linspace(0, 2 * math.pi, 16)]
    assert math.isinf(shortest_path_length(fld, ring, (-10.0, 0.0), (0.0, 0.0)))
    assert shortest_path(fld, ring, (-10.0, 0.0), (0.0, 0.0)).status is PathStatus.NO_PATH
    assert shortest_path(fld, [], (-10.0, 0.0), (0.0, 0.0)).status is PathStatus.EXACT


def _crowded(n: int, seed: int) -> list[Disc | Box]:
    rng = np.random.default_rng(seed)
    obs: list[Disc | Box] = [
        Disc(float(x), float(y), float(r))
        for x, y, r in rng.uniform((-14.0, -9.5, 0.2), (14.0, 9.5, 0.3), size=(n, 3))
    ]
    return obs + [Box(2.0, 3.0, 1.0, 0.4, 0.3), Box(-6.0, -2.0, 0.3, 2.0, -1.0)]


@pytest.mark.parametrize("block", [16, 1 << 20])
def test_vectorised_masks_in_blocks_match_the_dense_clearance(
    block: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The reference's masks go in blocks and measure a disc only near it (planner.collision
    # _near_discs); the answer must be the dense one to the bit, also for the bitangents, which
    # touch their own circles (clearance ~0, within the tolerance).
    from planner import collision
    from planner.reference import SEGMENT_TOL, _bitangents, _circles

    monkeypatch.setattr(collision, "_BLOCK", block)
    scene = Scene.build(Field.robocup3d(), _crowded(20, 7), 0.2, 0.05)
    rng = np.random.default_rng(3)
    ta, tb, _, _ = _bitangents(_circles(scene))
    a = np.vstack([ta, rng.uniform((-15.0, -10.0), (15.0, 10.0), size=(500, 2))])
    b = np.vstack([tb, a[-500:] + rng.normal(0.0, 2.0, size=(500, 2))])
    for tol in (SEGMENT_TOL, 0.0, 0.3, -0.1):
        pts = np.vstack([a, b])
        assert np.array_equal(scene.points_free_mask(pts, tol), scene.points_clearance(pts) >= -tol)
        d = b - a
        w = scene.discs[None, :, :2] - a[:, None, :]
        t = np.clip((w * d[:, None, :]).sum(axis=2) / (d * d).sum(axis=1)[:, None], 0.0, 1.0)
        e = w - t[:, :, None] * d[:, None, :]
        dense = (np.sqrt((e * e).sum(axis=2)) - scene.discs[None, :, 2] >= -tol).all(axis=1)
        ends = (scene.points_clearance(a) >= -tol) & (scene.points_clearance(b) >= -tol)
        for cx, cy, c, s, hx, hy, r in scene.boxes:
            dense &= (
                collision._segments_rect_dist(a - (cx, cy), b - (cx, cy), c, s, hx, hy) >= r - tol
            )
        got = scene.segments_free_mask(a, b, tol)
        assert np.array_equal(got, dense & ends)
        assert 0 < got.sum() < len(got)


def test_reference_length_does_not_depend_on_the_block_size(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from planner import collision

    fld, obs = Field.robocup3d(), _crowded(30, 11)
    ref = shortest_path(fld, obs, (-14.0, 0.0), (14.0, 0.5))
    monkeypatch.setattr(collision, "_BLOCK", 64)
    small = shortest_path(fld, obs, (-14.0, 0.0), (14.0, 0.5))
    assert ref.status is PathStatus.EXACT
    assert small.length == ref.length
    assert np.array_equal(small.points, ref.points)
