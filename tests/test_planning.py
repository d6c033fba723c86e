"""The planner client (issue 15): statistics, failure reasons in words, latest-wins cancellation
of a running solve, and the order in which plans may be drawn. Real OMPL, real worker process."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from app import commands as C
from app.planning import PlannerClient, PlanStage, failure_reason
from app.scenario import PlannerSettings, load_scenario, parse_scenario
from app.session import Session
from planner import Box, Field, PathStatus, plan_path
from planner.reference import shortest_path
from tests.test_hardening_runner import WALLED

FIELD = Field.by_kind("robocup3d")
#: a 6 m wall between start and goal: a route exists around either end
WALL = (Box(0.0, 0.0, 0.2, 6.0, 0.0),)


def _job(**kw) -> dict:
    base = dict(
        field_kind="robocup3d",
        obstacles=(),
        start=(-3.0, 0.0, 0.0),
        goals=((3.0, 0.0, 0.0),),
        settings=PlannerSettings(name="RRTConnect", time_limit=0.2),
        seed=5,
    )
    return base | kw


def _one(client: PlannerClient, **kw):
    client.submit(**_job(**kw))
    results, errors = client.poll()
    assert not errors and len(results) == 1
    return results[0]


def test_statistics_of_a_plan_compare_it_with_the_exact_shortest_route():
    client = PlannerClient("sync")
    res = _one(client, obstacles=WALL)
    st = res.stats
    ref = shortest_path(FIELD, WALL, (-3.0, 0.0), (3.0, 0.0), robot_radius=0.2, clearance=0.05)
    assert st.failure == "" and res.exact
    assert st.shortest == ref.length  # the same reference, same inflation
    # never shorter than the exact shortest (2 µm: the reference's arc tolerance); the ratio is
    # the two lengths' (how close the planner gets is tested iteration-bounded elsewhere)
    assert st.length >= ref.length - 2e-6
    assert st.length == sum(p.length for p in res.paths)
    assert st.ratio == pytest.approx(st.length / ref.length, rel=1e-12), st
    assert st.states > 0 and 0.0 < st.first_solution_time <= st.planning_time
    assert client.accepted[-1][:2] == (1, "final")


def test_failures_say_why_in_words():
    client = PlannerClient("sync")
    st = _one(client, obstacles=WALL, goals=((0.0, 0.0, 0.0),)).stats
    assert st.failure.startswith("invalid goal:") and "inside an obstacle" in st.failure
    st = _one(client, start=(-20.0, 0.0, 0.0)).stats
    assert st.failure.startswith("invalid start:") and "off the field" in st.failure
    walled = parse_scenario(WALLED, "walled.toml")
    obstacles = tuple(o.planner_obstacle() for o in walled.obstacles)
    st = _one(client, obstacles=obstacles, start=(0.0, 0.0, 0.0), goals=((4.0, 0.0, 0.0),)).stats
    assert st.failure.startswith("infeasible:"), st
    # a route exists, but one planner iteration cannot grow around a 6 m wall: a timeout
    path = plan_path(FIELD, WALL, (-3.0, 0.0), (3.0, 0.0), max_iterations=1, seed=3)
    assert path.status in (PathStatus.NO_PATH, PathStatus.APPROXIMATE)
    ref = shortest_path(FIELD, WALL, (-3.0, 0.0), (3.0, 0.0), robot_radius=0.2, clearance=0.05)
    reason = failure_reason(path, ref.status, ref.length)
    assert reason.startswith("timeout:") and f"{ref.length:.2f} m route exists" in reason


def test_a_cancel_ends_a_running_solve_at_its_next_termination_check():
    calls = [0]

    def cancel() -> bool:
        calls[0] += 1
        return calls[0] > 50  # well inside the first run of a 30 s budget

    path = plan_path(
        FIELD, WALL, (-3.0, 0.0), (3.0, 0.0), planner="RRT*", time_limit=30.0, cancel=cancel
    )
    assert path.status is PathStatus.CANCELLED and len(path.waypoints) == 0
    # the solve stopped where cancel turned true: a few checks after it (the current run's
    # phase end and the between-runs check), not a whole 30 s budget of iterations
    assert calls[0] <= 55, calls
    assert path.iterations <= 52


def test_a_superseded_running_plan_is_stopped_and_never_drawn():
    client = PlannerClient("async")
    try:
        client.start()
        slow = PlannerSettings(name="RRT*", time_limit=30.0)
        client.submit(**_job(obstacles=WALL, settings=slow))
        # wait for the first stage (a first solution) so that the final stage is surely running
        deadline = time.monotonic() + 60.0
        drawn = []
        while not drawn and time.monotonic() < deadline:
            drawn, _ = client.poll()
            time.sleep(0.01)
        assert [r.job.stage for r in drawn] == [PlanStage.FIRST]
        client.submit(**_job(obstacles=WALL, goals=((3.0, 2.0, 0.0),)))
        results = []
        while client.busy and time.monotonic() < deadline:
            got, errors = client.poll()
            assert not errors
            results += got
            time.sleep(0.01)
        assert not client.busy  # the 30 s solve did not hold the worker: it was stopped
        assert [(r.job.number, r.job.stage) for r in results] == [(2, PlanStage.FINAL)]
        np.testing.assert_allclose(results[0].paths[0].waypoints[-1][:2], (3.0, 2.0))
    finally:
        client.shutdown()


def _kill_worker(client: PlannerClient) -> None:
    import os
    import signal

    pids = list(client._executor._processes)  # the pool's one worker
    assert len(pids) == 1
    os.kill(pids[0], signal.SIGKILL)


def _until(client: PlannerClient, done, timeout: float = 60.0) -> tuple[list, list]:
    """Poll until ``done(results, errors)``; everything polled so far."""
    results: list = []
    errors: list = []
    deadline = time.monotonic() + timeout
    while not done(results, errors) and time.monotonic() < deadline:
        got, errs = client.poll()
        results += got
        errors += errs
        time.sleep(0.01)
    return results, errors


def test_a_dead_worker_is_reported_and_replaced_without_a_reset():
    """A worker killed mid-solve: the client says so (a PlannerError), plans the newest request
    again on a fresh worker once, and when that one dies too says so and plans the next request
    on yet another worker: nothing needs a Reset or a new client."""
    from app.errors import PlanningWorkerDied

    client = PlannerClient("async")
    try:
        client.start()
        slow = PlannerSettings(name="RRT*", time_limit=30.0)
        client.submit(**_job(obstacles=WALL, settings=slow))
        results, _ = _until(client, lambda r, e: r)
        assert [(r.job.number, r.job.stage) for r in results] == [(1, PlanStage.FIRST)]
        _kill_worker(client)  # the final stage is running
        results, errors = _until(client, lambda r, e: r)
        assert [type(e) for e in errors] == [PlanningWorkerDied]
        assert "plans the newest request again" in str(errors[0])
        # the same request, renumbered, on a fresh worker: its first solution comes back
        assert [(r.job.number, r.job.stage) for r in results] == [(2, PlanStage.FIRST)]
        assert results[0].job.settings == slow
        _kill_worker(client)
        results, errors = _until(client, lambda r, e: e)
        assert not results and [type(e) for e in errors] == [PlanningWorkerDied]
        assert "plan again" in str(errors[0]) and "newest request again" not in str(errors[0])
        assert not client.busy  # nothing resubmitted a second time
        client.submit(**_job(obstacles=WALL))
        results, errors = _until(client, lambda r, e: r or e)
        assert not errors and [(r.job.number, r.job.stage) for r in results] == [
            (3, PlanStage.FINAL)
        ]
        assert results[0].exact
    finally:
        client.shutdown()


def test_an_invalid_goal_is_said_once_by_an_optimising_planner():
    """RRT* runs two stages; a goal inside an obstacle is refused by the first and the final
    stage's identical answer is not handed back (the UI showed the refusal twice)."""
    client = PlannerClient("async")
    try:
        client.start()
        client.submit(
            **_job(obstacles=WALL, goals=((0.0, 0.0, 0.0),), settings=PlannerSettings("RRT*", 1.0))
        )
        results, errors = _until(client, lambda r, e: r and not client.busy)
        assert not errors and not client.busy
        assert [(r.job.stage, r.paths[0].status) for r in results] == [
            (PlanStage.FIRST, PathStatus.INVALID_GOAL)
        ]
    finally:
        client.shutdown()


def test_during_a_drag_no_plan_older_than_the_drawn_one_replaces_it():
    sc = load_scenario("cross_field").with_mode("kinematic")
    s = Session(sc, planning="async")
    try:
        deadline = time.monotonic() + 60.0
        while s.plan_path is None and time.monotonic() < deadline:  # the worker is up
            s.tick()
            time.sleep(0.005)
        s.submit(C.SetPlanner(name="RRT*", time_limit=0.3))
        g = sc.goals[0]
        targets = [(g.x - 0.05 * k, g.y + 0.04 * k, 0.0) for k in range(20)]
        for x, y, yaw in targets:  # a 1 s drag at 20 Hz: one re-target per 50 ms
            s.submit(C.SetTarget(x, y, yaw))
            t_next = time.monotonic() + 0.05
            while time.monotonic() < t_next:
                s.tick()
                time.sleep(0.005)
        deadline = time.monotonic() + 60.0
        while s.planner_client.busy and time.monotonic() < deadline:
            s.tick()
            time.sleep(0.005)
        keys = [(n, stage == "final") for n, stage, _t in s.planner_client.accepted]
        assert keys == sorted(set(keys)), keys  # strictly increasing (number, stage)
        newest = s.planner_client.newest
        assert keys[-1] == (newest, True)  # the released target's full plan is the last drawn
        np.testing.assert_allclose(s.plan_path.waypoints[-1][:2], targets[-1][:2], atol=1e-9)
        # the exact shortest route follows the plan from the worker; then the statistics hold it
        while not math.isfinite(s.snapshot().plan_shortest) and time.monotonic() < deadline:
            s.tick()
            time.sleep(0.005)
        tel = s.snapshot()
        assert tel.plan_stage == "final" and tel.plan_length >= tel.plan_shortest - 2e-6
    finally:
        s.stop()


def test_a_start_that_drifted_into_the_clearance_margin_walks_out_first():
    """A walking robot can end a step inside an obstacle's clearance margin (not touching it):
    the session's planning (``escape`` on the first leg) leaves the margin straight first
    instead of answering "invalid start" until the user resets. Deeper than the margin (the
    robot's disc overlaps the obstacle: a push, or a physics walk drifting 2 cm further, as
    the ``fast`` preset's tour did) it walks out too; with the centre inside the obstacle
    itself it still refuses."""
    from planner import Disc
    from planner.collision import ESCAPE_KEEP, Scene

    disc = (Disc(0.0, 0.0, 0.3),)  # grown by 0.2 + 0.05 m: 0.55 m
    start, goal = (-0.54, 0.0, 0.0), (3.0, 0.0, 0.0)  # 10 mm inside the margin
    kw = dict(robot_radius=0.2, clearance=0.05, seed=3, max_iterations=500)
    assert plan_path(FIELD, disc, start, goal, **kw).status is PathStatus.INVALID_START
    p = plan_path(FIELD, disc, start, goal, escape=True, **kw)
    assert p.status is PathStatus.EXACT and "inside the clearance margin" in p.message
    assert p.exit_note.startswith("start 10 mm inside the clearance margin: the path leaves")
    scene = Scene.build(FIELD, disc, 0.2, 0.05)
    wp = p.waypoints[:, :2]
    assert tuple(p.waypoints[0]) == start and tuple(p.waypoints[-1][:2]) == goal[:2]
    exit_len = float(np.hypot(*(wp[1] - wp[0])))
    # clearance changes by at most the distance moved: 10 mm deficit + ESCAPE_KEEP is the least
    # exit; the search reaches no further than the margin (0.05 m) + ESCAPE_KEEP
    assert 0.01 + ESCAPE_KEEP - 1e-9 <= exit_len <= 0.05 + ESCAPE_KEEP + 1e-9
    assert scene.points_clearance(wp[1:2])[0] >= ESCAPE_KEEP - 1e-9
    assert scene.segments_free_mask(wp[1:-1], wp[2:]).all()  # the rest is a planned path
    assert p.length == pytest.approx(float(np.hypot(*np.diff(wp, axis=0).T).sum()))
    deep = plan_path(FIELD, disc, (-0.45, 0.0, 0.0), goal, escape=True, **kw)
    assert deep.status is PathStatus.EXACT and "100 mm too close to an obstacle" in deep.message
    exit_len = float(np.hypot(*(deep.waypoints[1, :2] - deep.waypoints[0, :2])))
    assert 0.10 + ESCAPE_KEEP - 1e-9 <= exit_len <= 0.10 + ESCAPE_KEEP + 0.006  # one ring
    inside = plan_path(FIELD, disc, (-0.25, 0.0, 0.0), goal, escape=True, **kw)
    assert inside.status is PathStatus.INVALID_START and "0.300 m too close" in inside.message
    # the session's client plans from there (first leg only: goals stay checked)
    res = _one(PlannerClient("sync"), obstacles=disc, start=start)
    assert res.exact and res.paths[0].waypoints[0][0] == start[0]
    bad = _one(PlannerClient("sync"), obstacles=disc, goals=((-0.54, 0.0, 0.0),))
    assert bad.stats.failure.startswith("invalid goal:")


def test_an_escape_never_goes_deeper_and_ends_clear():
    """``Scene.escape`` on 300 seeded starts near 12 random discs and boxes: a start inside an
    obstacle itself gets None; every exit found ends at least ``ESCAPE_KEEP`` clear and its
    straight segment, sampled every millimetre, never comes closer to any obstacle than the
    start was; and at least 20 of the starts inside a margin are walked out of."""
    from planner import Box, Disc
    from planner.collision import ESCAPE_KEEP, Scene

    rng = np.random.default_rng(11)
    obstacles = [Disc(*rng.uniform(-3, 3, 2), rng.uniform(0.1, 0.4)) for _ in range(8)]
    obstacles += [
        Box(*rng.uniform(-3, 3, 2), *rng.uniform(0.1, 0.5, 2), rng.uniform(-np.pi, np.pi))
        for _ in range(4)
    ]
    scene = Scene.build(FIELD, obstacles, 0.2, 0.05)
    found = 0
    for _ in range(300):
        p = rng.uniform(-3.5, 3.5, 2)
        c0 = float(scene.points_clearance(p[None])[0])
        e = scene.escape(*p)
        if c0 < -0.25:
            assert e is None
            continue
        if e is None:
            continue
        found += c0 < ESCAPE_KEEP
        end = np.array(e)
        assert scene.points_clearance(end[None])[0] >= ESCAPE_KEEP - 1e-12
        n = max(2, int(np.ceil(np.hypot(*(end - p)) / 0.001)) + 1)
        along = scene.points_clearance(p + np.linspace(0, 1, n)[:, None] * (end - p))
        assert along.min() >= c0 - 1e-9
    assert found >= 20


def test_a_session_whose_planning_worker_died_plans_again_without_a_reset():
    """The session keeps playing when its worker is killed mid-solve: the event log says so,
    and a fresh worker plans the newest target again (before: "internal error:
    BrokenProcessPool", not playing, and no plan ever again, Reset included)."""
    sc = load_scenario("cross_field").with_mode("kinematic")
    s = Session(sc, planning="async")
    deadline = time.monotonic() + 60.0

    def tick_until(pred) -> None:
        while not pred():
            assert time.monotonic() < deadline, list(s.snapshot().events)[-3:]
            s.tick()
            time.sleep(0.005)

    def since(n: int) -> list:
        return list(s.snapshot().events)[n:]

    try:
        s.submit(C.SetPlanner(name="RRT*", time_limit=30.0))
        s.submit(C.Play())
        tick_until(lambda: s.plan_path is not None)
        n = len(s.snapshot().events)
        s.submit(C.SetTarget(-8.0, 2.0, 0.0))
        tick_until(lambda: any("RRT* first solution" in e.message for e in since(n)))
        _kill_worker(s._planning)  # its 30 s final stage is running
        tick_until(lambda: any("ended unexpectedly" in e.message for e in since(n)))
        m = len(s.snapshot().events)
        tick_until(lambda: any(e.kind == "replanned" for e in since(m)))
        snap = s.snapshot()
        assert snap.playing and not any("internal error" in e.message for e in since(0))
        assert np.allclose(np.asarray(snap.path)[-1][:2], (-8.0, 2.0), atol=0.05)
    finally:
        s.stop()


def test_a_final_stage_with_nothing_shorter_says_so(monkeypatch):
    """An optimising planner's full budget that finds nothing shorter than its first solution
    kept the walk on the first solution in silence: the message line still read "RRT* first
    solution" as if a better plan were to come. (Every final stage counts as no shorter here.)"""
    import app.follower

    monkeypatch.setattr(app.follower, "IMPROVEMENT_MIN", 1e9)
    s = Session(load_scenario("paper_fig3_forward").with_mode("kinematic"), planning="async")
    try:
        s.submit(C.SetPlanner(name="RRT*", time_limit=0.3))
        deadline = time.monotonic() + 60.0
        said = lambda: [e.message for e in s.snapshot().events]  # noqa: E731
        while not any("final: nothing shorter" in m for m in said()):
            assert time.monotonic() < deadline, said()[-3:]
            s.tick()
            time.sleep(0.005)
        first = [m for m in said() if "RRT* first solution" in m]
        last = next(m for m in reversed(said()) if "final: nothing shorter" in m)
        assert first and last.startswith("RRT* final: nothing shorter than the first solution (")
        assert last.endswith("m) in 0.3 s")
    finally:
        s.stop()
