"""Planner bench (``playground bench planner`` / ``python -m planner.bench``) and shipped fields.

The fields: ``robot_field(seed)`` places 22 robots (discs, r 0.2–0.3 m) at random in the central
band of the RoboCup 3D field between a start at (−12, 0) and a goal at (12, 0), rejecting robots
that would cover the start or goal; ``narrow_gap_field()`` is a wall of robots across the field with
one gap 0.12 m wider than the grown robot (so the gap is the only way through);
``crowded_field(n)`` scatters up to 256 non-overlapping discs over the whole RoboCup 3D field
(the reference path's worst case, ``reference_table``).
"""

from __future__ import annotations

import math

import numpy as np

from planner.field import Field
from planner.limits import DEFAULT_CLEARANCE, DEFAULT_ROBOT_RADIUS
from planner.obstacles import Disc

START = (-12.0, 0.0, 0.0)
GOAL = (12.0, 0.0, 0.0)


def robot_field(
    seed: int,
    n: int = 22,
    band: float = 4.0,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    clearance: float = DEFAULT_CLEARANCE,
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
    gap: float = 0.12,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    clearance: float = DEFAULT_CLEARANCE,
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


def crowded_field(
    n: int,
    seed: int = 0,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    clearance: float = DEFAULT_CLEARANCE,
) -> tuple[Field, list[Disc], tuple[float, float, float], tuple[float, float, float]]:
    """(field, obstacles, start, goal) on the RoboCup 3D field (30 × 20 m): ``n`` non-overlapping
    discs, radii uniform in [0.2, 0.3] m, centres uniform in x ∈ [−14.5, 14.5], y ∈ [−9.5, 9.5] m,
    none covering the start or goal, seeded by ``seed`` (``n`` up to ``MAX_OBSTACLES`` = 256)."""
    rng = np.random.default_rng(seed)
    out: list[Disc] = []
    margin = robot_radius + clearance
    while len(out) < n:
        x, y, r = rng.uniform(-14.5, 14.5), rng.uniform(-9.5, 9.5), rng.uniform(0.2, 0.3)
        if any(math.hypot(x - p[0], y - p[1]) < r + margin + 0.05 for p in (START, GOAL)):
            continue
        if any(math.hypot(x - d.x, y - d.y) < r + d.radius for d in out):
            continue
        out.append(Disc(float(x), float(y), float(r)))
    return Field.robocup3d(), out, START, GOAL


#: Disc counts of the reference-path rows (``reference_table``); 256 is ``MAX_OBSTACLES``.
REFERENCE_DISCS = (50, 200, 256)


def reference_table(counts: tuple[int, ...] = REFERENCE_DISCS) -> None:
    """The exact reference path (``planner.reference.shortest_path``) on ``crowded_field(n)``:
    its time and the peak of the memory it allocates (tracemalloc, numpy included, in a second
    run, as tracing slows it), and the length. Goal: bounded memory (a few hundred MB at most at
    256 discs; 2.6 GB before the vectorised checks went in blocks). About 15 s."""
    import time
    import tracemalloc

    from planner.reference import shortest_path

    print("\nreference path on crowded fields (robocup3d, random discs r 0.2-0.3 m)")
    print(f"{'discs':>5} {'time':>8} {'peak mem':>9} {'length':>10}")
    for n in counts:
        f, o, s, g = crowded_field(n)
        t0 = time.perf_counter()
        ref = shortest_path(f, o, s, g)
        dt = time.perf_counter() - t0
        tracemalloc.start()
        shortest_path(f, o, s, g)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"{n:>5} {dt:7.2f}s {peak / 2**20:6.0f} MB {ref.length:9.4f}m")


def _fields() -> list[tuple[str, tuple]]:
    return [(f"robots seed {k}", robot_field(k)) for k in range(4)] + [
        ("narrow gap", narrow_gap_field())
    ]


def run_bench(budgets: tuple[float, ...] = (0.05, 0.1, 0.5), repeats: int = 3) -> None:
    """Per planner on the shipped fields: time to first solution (median, p95 over fields ×
    ``repeats`` seeds) and median/max length / reference at each budget [s]. Goals: first
    solution ≤ 5 ms, ≤ 1.02 × reference within 0.1 s; then ``optimality_table`` and
    ``reference_table``. About 1–2 minutes."""
    from planner.ompl_planner import PLANNERS, plan_path
    from planner.reference import shortest_path_length

    fields = _fields()
    refs = [shortest_path_length(f, o, s, g) for _, (f, o, s, g) in fields]
    head = f"{'planner':<13} {'first med':>9} {'first p95':>9} " + " ".join(
        f"{'@' + format(b, 'g') + 's med/max':>16}" for b in budgets
    )
    print(
        f"planner bench: {len(fields)} fields x {repeats} seeds; ratio = length / exact reference"
    )
    print(head)
    for name in PLANNERS:
        firsts: list[float] = []
        cols = []
        for b in budgets:
            ratios = []
            for (_, (f, o, s, g)), ref in zip(fields, refs, strict=True):
                for k in range(repeats):
                    p = plan_path(f, o, s, g, planner=name, time_limit=b, seed=k + 1)
                    ratios.append(p.length / ref if p.ok else math.inf)
                    if b == budgets[-1] and math.isfinite(p.time_to_first_solution):
                        firsts.append(p.time_to_first_solution)
            r = np.array(ratios)
            cols.append(f"{np.median(r):7.4f}/{r.max():7.4f}")
        ft = np.array(firsts) * 1e3
        print(
            f"{name:<13} {np.median(ft):7.2f}ms {np.quantile(ft, 0.95):7.2f}ms "
            + " ".join(f"{c:>16}" for c in cols)
        )
    optimality_table()
    reference_table()


#: The optimality check's seeded robot fields and wall-clock budget [s] (the issue's wording;
#: tests/test_planner_optimality.py uses the same fields with an iteration bound instead).
OPTIMALITY_FIELDS = 20
OPTIMALITY_BUDGET = 0.5


def optimality_table(
    n_fields: int = OPTIMALITY_FIELDS, budget: float = OPTIMALITY_BUDGET
) -> dict[str, np.ndarray]:
    """The issue's acceptance check as a table: length / exact reference of each asymptotically
    optimal planner on ``robot_field(0 .. n_fields − 1)`` with a ``budget`` [s] wall-clock limit
    (seed = field + 1, as in tests/test_planner_optimality.py), and of the default planner at
    its default budget: min, median, p90, max and the share of fields ≤ 1.05 (goal: all, max ≤
    1.03 for margin). Returns the ratios per row label. About ``4 × n_fields × budget`` s."""
    from planner.limits import DEFAULT_PLANNER, DEFAULT_TIME_LIMIT
    from planner.ompl_planner import OPTIMIZING, PLANNERS, plan_path
    from planner.reference import shortest_path_length

    fields = [robot_field(k) for k in range(n_fields)]
    refs = [shortest_path_length(f, o, s, g) for f, o, s, g in fields]
    print(f"\noptimality: {n_fields} robot fields, {budget:g} s budget; ratio = length / reference")
    print(
        f"{'planner':<14} {'min':>7} {'median':>7} {'p90':>7} {'max':>7} {'<=1.05':>7} "
        f"{'worst':>5} {'total max':>9}"
    )
    out: dict[str, np.ndarray] = {}
    rows = [(p, budget, p) for p in PLANNERS if p in OPTIMIZING]
    rows.append((DEFAULT_PLANNER, DEFAULT_TIME_LIMIT, f"{DEFAULT_PLANNER}@{DEFAULT_TIME_LIMIT:g}"))
    for name, b, label in rows:
        ratios, totals = [], []
        for k, ((f, o, s, g), ref) in enumerate(zip(fields, refs, strict=True)):
            p = plan_path(f, o, s, g, planner=name, time_limit=b, seed=k + 1)
            ratios.append(p.length / ref if p.ok else math.inf)
            totals.append(p.total_time)
        r = np.array(ratios)
        out[label] = r
        print(
            f"{label:<14} {r.min():7.4f} {np.median(r):7.4f} {np.quantile(r, 0.9):7.4f} "
            f"{r.max():7.4f} {np.mean(r <= 1.05):7.0%} {int(np.argmax(r)):>5} "
            f"{1e3 * max(totals):7.1f}ms"
        )
    return out


if __name__ == "__main__":
    run_bench()
