"""Path quality of the default planner configuration (issue 10, item 3): on every shipped scenario
the plan is within 1.05 x the exact shortest path, seeded and iteration-bounded (reproducible)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.scenario import PlannerSettings, Scenario, list_scenarios, load_scenario
from planner import (
    DEFAULT_CLEARANCE,
    DEFAULT_PLANNER,
    DEFAULT_ROBOT_RADIUS,
    DEFAULT_TIME_LIMIT,
    PLANNERS,
    Field,
    PlannerName,
    plan_path,
)
from planner.bench import robot_field
from planner.reference import shortest_path_length

#: Iterations per run: far more than RRTConnect needs on these fields (it stops at its first
#: solution), so the bound only makes the result reproducible.
ITERATIONS = 20_000
#: The reference may intrude on grown obstacles by <= 2.1e-6 m (planner.reference).
REF_BOUND = 1e-5


def legs(sc: Scenario) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """(start, goal) poses [m, rad] of each leg: the start pose, then the goals in order."""
    poses = [(p.x, p.y, p.yaw) for p in (sc.start, *sc.goals)]
    return list(zip(poses[:-1], poses[1:], strict=True))


def test_scenarios_default_to_the_planner_defaults() -> None:
    d = PlannerSettings()
    assert (d.name, d.time_limit) == (DEFAULT_PLANNER, DEFAULT_TIME_LIMIT)
    assert (d.robot_radius, d.clearance) == (DEFAULT_ROBOT_RADIUS, DEFAULT_CLEARANCE)


def test_planner_names_are_one_enum_from_the_loader_to_the_path() -> None:
    assert PLANNERS == tuple(PlannerName) and DEFAULT_PLANNER is PlannerName.RRT_CONNECT
    assert {load_scenario(n).planner.name for n in list_scenarios()} <= set(PlannerName)
    assert all(type(load_scenario(n).planner.name) is PlannerName for n in list_scenarios())
    # a plain name is taken (the UI's dropdown sends strings) and comes back as the member
    p = plan_path(Field.robocup3d(), [], (0.0, 0.0), (1.0, 0.0), planner="BIT*", max_iterations=50)
    assert p.planner is PlannerName.BIT_STAR and f"{p.planner}" == "BIT*"


@pytest.mark.parametrize("name", [n for n in list_scenarios() if load_scenario(n).soccer is None])
def test_default_plan_within_5_percent_of_shortest_on_shipped_scenario(name: str) -> None:
    sc = load_scenario(name)
    ps = sc.planner
    fld = Field.by_kind(sc.field_kind)
    obs = [o.planner_obstacle() for o in sc.obstacles]
    for k, (s, g) in enumerate(legs(sc)):
        ref = shortest_path_length(
            fld, obs, s, g, robot_radius=ps.robot_radius, clearance=ps.clearance
        )
        path = plan_path(
            fld,
            obs,
            s,
            g,
            planner=ps.name,
            time_limit=ps.time_limit,
            robot_radius=ps.robot_radius,
            clearance=ps.clearance,
            seed=ps.seed + k,
            max_iterations=ITERATIONS,
        )
        if math.isinf(ref):  # e.g. goal_in_obstacle: no path exists, none may be claimed
            assert not path.ok, path
            continue
        assert path.ok, (name, k, path)
        assert path.length >= ref - REF_BOUND, (name, k, path, ref)
        ratio = path.length / ref if ref > 0.0 else 1.0
        print(f"{name} leg {k}: {ps.name} {path.length:.3f} m / shortest {ref:.3f} m = {ratio:.4f}")
        assert ratio <= 1.05, (name, k, path, ref)


def _tour_fields(n: int) -> list:
    """``n`` seeded 12-robot fields with a start and goal >= 2 m apart in the robots' band."""
    rng = np.random.default_rng(7)
    out = []
    for k in range(n):
        fld, obs, _, _ = robot_field(100 + k, n=12, band=5.0)
        while True:
            s = (float(rng.uniform(-8, 8)), float(rng.uniform(-4, 4)))
            g = (float(rng.uniform(-8, 8)), float(rng.uniform(-4, 4)))
            ref = shortest_path_length(fld, obs, s, g)
            if math.isfinite(ref) and ref > 2.0:
                break
        out.append((fld, obs, s, g, ref))
    return out


def test_default_planner_within_5_percent_on_seeded_fields() -> None:
    # beyond the shipped scenarios: 20 crossings of 22 robots and 20 random legs among 12, the
    # kind of course where a single RRTConnect run was 1.1-1.4x the shortest path
    cases = [(*robot_field(k)[:4],) for k in range(20)]
    cases = [(f, o, s, g, shortest_path_length(f, o, s, g)) for f, o, s, g in cases]
    cases += _tour_fields(20)
    ratios = []
    for k, (fld, obs, s, g, ref) in enumerate(cases):
        path = plan_path(fld, obs, s, g, seed=k + 1, max_iterations=ITERATIONS)
        assert path.ok, (k, path)
        assert path.length >= ref - REF_BOUND, (k, path, ref)
        ratios.append(path.length / ref)
    r = np.array(ratios)
    print(f"\n{DEFAULT_PLANNER}: length/shortest median {np.median(r):.4f} max {r.max():.4f}")
    worst = int(np.argmax(r))
    assert r.max() <= 1.05, f"case {worst}: {r[worst]:.4f} x shortest"
