"""The session loop: shipped scenarios, re-entrance on re-target, bad commands, async planning."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app import commands as C
from app.errors import InvalidScenario
from app.presets import preset_command
from app.runner import play
from app.scenario import list_scenarios, load_scenario
from app.session import Session
from planner import Field
from planner.collision import Scene
from sim.gait import Rotate, Translate

#: the one-robot scenarios (soccer matches have their own tests: tests/test_soccer_match.py)
KINEMATIC = [n for n in list_scenarios() if load_scenario(n).soccer is None]
PHYSICS = KINEMATIC


def _check_outputs(out: Path, outcome, sc) -> dict:
    m = json.loads((out / "metrics.json").read_text())
    for key in (
        "reached", "fell", "sim_time", "wall_time", "path_length", "distance_walked",
        "final_position_error", "final_heading_error_deg", "mean_speed", "replans",
        "reentry_delays", "max_zmp_error", "cop_inside_fraction",
    ):  # fmt: skip
        assert key in m
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) - 1 == round(m["sim_time"] / 0.02)  # one row per 20 ms tick
    assert (out / "field.png").stat().st_size > 10_000
    assert (out / "com_zmp.png").stat().st_size > 10_000
    assert m["success"] is outcome.ok
    # a plan of several requests is walked as one chain: no standstill before the goal
    if m["requests_executed"] > 1 and m["reached"]:
        assert m["stops"] == 0, m
    assert_footprint_never_overlaps_an_obstacle(out, sc)
    return m


def assert_footprint_never_overlaps_an_obstacle(out: Path, sc) -> None:
    """The robot's disc (the planner's robot radius about its pose) never overlaps an obstacle
    or leaves the planning area: the planner's clearance margin may be used (arcs, drift), the
    footprint never. Until 2026-12-24 a re-derivation in the first request of a chain dropped
    that request's corner and walked straight on: the physics spl_penalty_marks robot came
    within 0.07 m of the centre of a 0.15 m obstacle (28 cm into the footprint), tour 8.9 cm,
    behind_ball 3.7 cm."""
    if any(e.action.endswith("_obstacle") for e in sc.events):
        return  # the obstacles change while the robot walks
    cols = (out / "trajectory.csv").read_text().splitlines()
    head = cols[0].split(",")
    ix, iy = head.index("pose_x"), head.index("pose_y")
    xy = np.array([[float(r.split(",")[ix]), float(r.split(",")[iy])] for r in cols[1:]])
    if len(xy) == 0:
        return  # nothing walked (no path)
    scene = Scene.build(
        Field.by_kind(sc.field_kind), [o.planner_obstacle() for o in sc.obstacles],
        sc.planner.robot_radius, 0.0, avoid_ball=False,
    )  # fmt: skip
    worst = float(scene.points_clearance(xy).min())  # obstacles, goal posts, the area's edge
    assert worst >= 0.0, f"the robot's disc overlaps an obstacle by {-worst * 100:.1f} cm"


@pytest.mark.parametrize("name", KINEMATIC)
def test_shipped_scenario_meets_its_criteria_kinematic(name, tmp_path):
    sc = load_scenario(name).with_mode("kinematic")
    outcome = play(sc, tmp_path / name)
    m = _check_outputs(tmp_path / name, outcome, sc)
    assert outcome.ok, outcome.verdict
    assert not m["fell"]
    if sc.success.expect == "reached":
        # kinematic: the robot is the engine, so only decomposition and engine errors remain
        assert m["final_position_error"] < 0.002
        assert m["final_heading_error_deg"] < 0.2
        assert m["cop_inside_fraction"] == 1.0
    else:
        assert m["distance_walked"] < 1e-3


@pytest.mark.physics
@pytest.mark.parametrize("name", PHYSICS)
def test_shipped_scenario_meets_its_criteria_in_physics(name, tmp_path):
    sc = load_scenario(name).with_mode("physics")
    outcome = play(sc, tmp_path / name)
    m = _check_outputs(tmp_path / name, outcome, sc)
    assert outcome.ok, outcome.verdict
    assert not m["fell"]
    assert m["balance_flags"] == []  # issue 12: the stabiliser is on, the flag never rises
    if sc.success.expect == "reached":
        assert m["cop_inside_fraction"] >= 0.95  # issue 3: COP in the sole in >= 95 %


@pytest.mark.physics
def test_a_drifted_rederivation_towards_an_obstacle_replans_round_it(tmp_path):
    # the fast preset drifts: in the physics slalom one re-derivation's straight back to the
    # path would have run the robot's disc into a pole (before the check: 4.9 cm into it), so
    # the session replans instead and the disc stays clear
    sc = load_scenario("slalom").with_mode("physics")
    fast = preset_command("fast")
    sc = replace(sc, gait=fast.params, balance=fast.balance)
    outcome = play(sc, tmp_path / "slalom")
    # the footprint, and one trajectory row per tick although the legs cannot follow a
    # sample at 3.8 s (the session stands that tick without advancing the clock; its state was
    # written a second time at the same t)
    _check_outputs(tmp_path / "slalom", outcome, sc)
    assert outcome.ok, outcome.verdict
    events = (tmp_path / "slalom" / "events.log").read_text()
    assert "the way back to the path is blocked: replanning" in events


def _run(sc, on_tick=None) -> Session:
    s = Session(sc, planning="sync")
    try:
        s.run_headless(on_tick)
    finally:
        s.stop()
    return s


def test_midwalk_retarget_reenters_at_the_next_primitive_and_is_reached():
    sc = load_scenario("retarget_midwalk").with_mode("kinematic")
    plans: list[tuple] = []

    def watch(s: Session) -> None:
        reqs = s.plan_requests
        if reqs and (not plans or plans[-1][1] is not reqs[0]):
            plans.append((s.t, reqs[0], s.engine.is_standing))

    s = _run(sc, watch)
    m = s.metrics
    assert m.reached and not m.fell
    # both re-targets happened while walking and were handed over to the running engine
    retargets = [p for p in plans if p[0] > 0.5]
    assert len(retargets) >= 2
    assert isinstance(retargets[0][1], Translate) and not retargets[0][2]
    assert isinstance(retargets[1][1], Rotate) and not retargets[1][2]
    # each took effect at the next primitive boundary: within one step time
    assert len(m.reentry_delays) >= 2
    assert all(0.0 <= d <= sc.gait.step_time + 1e-9 for d in m.reentry_delays)
    g = sc.events[-1]
    assert math.hypot(s.pose[0] - g.x, s.pose[1] - g.y) < 0.002


def test_drift_beyond_threshold_triggers_a_replan_from_the_measured_pose():
    sc = load_scenario("paper_fig3_forward").with_mode("physics")
    sc = replace(
        sc,
        goals=(replace(sc.goals[0], x=3.0, y=3.0, yaw=0.0),),
        planner=replace(sc.planner, replan_drift=0.004, replan_heading_deg=0.5),
        time_limit=40.0,
    )
    s = _run(sc)
    assert s.metrics.reached
    assert s.metrics.replans >= 1
    assert any("drifted" in e.message for e in s.all_events)


def test_bad_commands_leave_the_session_unchanged():
    s = Session(load_scenario("behind_ball").with_mode("kinematic"), planning="sync")
    try:
        target = s.target.copy()
        obstacles = list(s.obstacles)
        speed = s.speed_factor
        bad = [
            C.SetTarget(math.nan, 0.0, 0.0),
            C.SetTarget(20.0, 0.0, 0.0),
            C.SetTarget(3.0, 1.6, 0.0),  # inside the robot at (3, 1.6)
            C.MoveObstacle(99, 0.0, 0.0),
            C.MoveObstacle(0, 0.0, math.inf),
            C.AddObstacle(1.0, 1.0, radius=-1.0),
            C.SetSpeed(100.0),
            C.SetPlanner(name="A*"),
            C.SetMode("dream"),
            C.LoadScenario("no_such_scenario"),
        ]
        for cmd in bad:
            s.submit(cmd)
        s.tick()
        errors = [e.message for e in s.all_events if e.kind == "error"]
        assert len(errors) == len(bad)
        assert "not a finite number" in errors[0]
        assert "off the field" in errors[1]
        assert "inside an obstacle" in errors[2] and "target not changed" in errors[2]
        assert "no obstacle number 99" in errors[3]
        assert s.last_error == errors[-1]
        np.testing.assert_array_equal(s.target, target)
        assert s.obstacles == obstacles
        assert s.speed_factor == speed
        assert s.mode == "kinematic" and s.planner_settings.name == "RRTConnect"
        # and the session still works afterwards
        s.submit(C.SetTarget(1.0, 0.0, 0.0))
        s.tick()
        assert s.plan_path is not None and s.plan_path.waypoints[-1][0] == pytest.approx(1.0)
        assert s.snapshot().gait_params == s.params  # the UI's gait sliders follow it
        span = s.snapshot().current_request_span  # the request being walked, for the UI
        assert span.shape == (2, 3)
        np.testing.assert_allclose(span[-1], (1.0, 0.0, 0.0), atol=1e-9)
    finally:
        s.stop()


def test_async_planning_keeps_ticking_and_discards_stale_plans():
    s = Session(load_scenario("cross_field").with_mode("kinematic"), planning="async")
    try:
        s.playing = True
        s.submit(C.SetTarget(5.0, -5.0, 0.0))
        s.submit(C.SetTarget(-5.0, 6.0, 1.0))
        t_end = time.monotonic() + 30.0
        while time.monotonic() < t_end:
            s.tick()
            p = s.plan_path
            if p is not None and s.metrics.replans >= 1:
                break
            time.sleep(0.002)
        p = s.plan_path
        assert p is not None
        np.testing.assert_allclose(p.waypoints[-1][:2], (-5.0, 6.0), atol=1e-9)
        # every plan accepted after the two re-targets ends at the newest target
        assert s.metrics.replans == 1
    finally:
        s.stop()


def test_an_infeasible_request_is_reported_and_the_session_keeps_going():
    s = Session(load_scenario("goal_in_obstacle").with_mode("kinematic"), planning="sync")
    try:
        pose = s.pose.copy()
        assert s.engine.is_standing
        s._issue(Rotate(6.0, center_x=1.0))  # a 344 deg arc about a point 1 m ahead: infeasible
        assert s.last_error.startswith("cannot walk Rotate(")
        assert s.plan_path is None and s.engine.is_standing
        np.testing.assert_array_equal(s.pose, pose)
        s.submit(C.SetTarget(0.4, -0.5, 0.0))
        s.run_headless()
        assert s.metrics.goals_reached == 1
    finally:
        s.stop()


def test_reset_returns_to_the_scenario_start_after_a_mode_switch():
    sc = load_scenario("narrow_gap").with_mode("kinematic")
    s = Session(sc, planning="sync")
    try:
        s.playing = True
        for _ in range(150):
            s.tick()
        moved = s.pose.copy()
        s.submit(C.SetMode("physics"))
        s.tick()
        assert s.mode == "physics"
        s.submit(C.Reset())
        s.tick()
        start = np.array([sc.start.x, sc.start.y, sc.start.yaw])
        assert np.hypot(*(moved[:2] - start[:2])) > 0.2  # it had walked away
        assert np.hypot(*(s.pose[:2] - start[:2])) < 0.01 and s.mode == "physics"
        assert s.scenario.events == sc.events  # the scenario's timed events are back too
    finally:
        s.stop()


NUMBERED_EVENTS = """time_limit = 20.0
[robot]
x = -4.0
y = 0.0
[[goals]]
x = 4.0
y = 0.0
[[obstacles]]
x = 2.0
y = 2.0
[[obstacles]]
x = 3.0
y = 2.0
[[obstacles]]
x = 4.0
y = -2.0
[[events]]
t = 0.5
action = "remove_obstacle"
index = 0
[[events]]
t = 1.0
action = "move_obstacle"
index = 1
x = 0.0
y = -2.5
[[events]]
t = 1.2
action = "add_obstacle"
x = -1.0
y = 3.0
[[events]]
t = 1.5
action = "move_obstacle"
index = 3
x = -1.0
y = 4.0
"""


def test_timed_events_name_obstacles_by_their_number_in_the_scenario():
    """An event's index is the obstacle's number in the file (added discs take the next ones),
    not its position in the list at the time: after obstacle 0 is removed, index 1 still moves
    the file's obstacle 1. Before, it moved the file's obstacle 2 (then at position 1), and
    removing obstacle 0 twice loaded and failed at run time."""
    from app.scenario import parse_scenario

    sc = parse_scenario(NUMBERED_EVENTS, "ev.toml")
    assert [o.number for o in sc.obstacles] == [0, 1, 2]
    assert [e.index for e in sc.events] == [0, 1, 3, 3]  # the added disc is number 3
    s = Session(sc.with_mode("kinematic"), planning="sync")
    try:
        s.playing = True
        while s.t < 2.0:
            s.tick()
        assert [(o.x, o.y, o.number) for o in s.obstacles] == [
            (0.0, -2.5, 1), (4.0, -2.0, 2), (-1.0, 4.0, 3)
        ]  # fmt: skip
        assert not [e for e in s.all_events if e.kind == "error"]
    finally:
        s.stop()
    twice = NUMBERED_EVENTS.replace("index = 1\nx = 0.0", "index = 0\nx = 0.0")
    with pytest.raises(InvalidScenario, match=r"ev.toml:24: \[events\[1\].index\] no obstacle "
                       r"number 0 at t = 1 s \(removed by an earlier event\)"):  # fmt: skip
        parse_scenario(twice, "ev.toml")
    early = NUMBERED_EVENTS.replace("t = 1.5", "t = 1.1")  # before the disc is added
    with pytest.raises(InvalidScenario, match=r"no obstacle number 3 at t = 1.1 s: the file's 3"):
        parse_scenario(early, "ev.toml")


def test_two_refused_targets_in_a_row_return_to_the_last_one_not_refused():
    """Async planning: a second target sent before the first one's plan came back supersedes
    that plan unjudged. Both lie inside the obstacle at (3, 1.6); the session returns to the
    scenario's target. Before, it returned to the first refused target and kept it (a drag
    across an obstacle's margin sends such targets)."""
    from app.pacing import wait_for

    s = Session(load_scenario("behind_ball").with_mode("kinematic"), planning="async")

    def judged() -> bool:  # a tick polls the planner; busy until its results are taken
        s.tick()
        return not s.planner_client.busy

    try:
        assert wait_for(judged)
        target = s.target.copy()
        s.submit(C.SetTarget(3.0, 1.6, 0.0))
        s.submit(C.SetTarget(3.05, 1.6, 0.0))
        assert wait_for(judged)
        errors = [e.message for e in s.all_events if e.kind == "error"]
        assert errors and "target not changed" in errors[-1], errors
        np.testing.assert_array_equal(s.target, target)
        s.submit(C.SetTarget(3.0, 1.6, 0.0))  # and once judged, a refusal still restores it
        assert wait_for(judged)
        np.testing.assert_array_equal(s.target, target)
    finally:
        s.stop()


def test_a_planner_change_replans_the_drawn_plan_or_says_when_it_applies():
    """Clearance, algorithm or budget changed: the drawn plan (made with the old settings, a
    route through a clearance now larger) stayed, with nothing said. With auto-replan on it is
    made again; off, the message line says the settings apply at Replan now."""
    s = Session(load_scenario("behind_ball").with_mode("kinematic"), planning="sync")
    try:
        s.tick()
        path, plans = s.plan_path, s.metrics.plans
        s.submit(C.SetPlanner(clearance=0.5))  # the goal by the ball is then too close
        s.tick()
        assert s.metrics.plans == plans + 1 and s.plan_path is None
        assert "invalid goal" in s.last_error
        s.submit(C.SetPlanner(clearance=0.5))  # no change: no plan
        s.tick()
        assert s.metrics.plans == plans + 1
        s.submit(C.SetPlanner(clearance=0.1))  # back: planned again, a path
        s.tick()
        assert s.metrics.plans == plans + 2 and s.plan_path is not None
        path = s.plan_path
        s.submit(C.SetPlanner(auto_replan=False))
        s.tick()
        path = s.plan_path
        s.submit(C.SetPlanner(name="RRT*"))
        s.tick()
        assert s.plan_path is path and s.metrics.plans == plans + 2
        assert "apply at Replan now" in s.snapshot().notice
    finally:
        s.stop()


def test_an_accepted_gait_change_after_a_refused_one_is_news_on_the_message_line():
    """Walking: a change (pending), a refused one, then a preset accepted: the line still read
    "gait change refused", since the accepted one only set the notice it had set before."""
    from dataclasses import replace as dc_replace

    from app.ui.handlers import MessageBoard

    s = Session(load_scenario("cross_field").with_mode("kinematic"), planning="sync")
    board = MessageBoard()
    try:
        s.submit(C.Play())
        for _ in range(30):
            s.tick()
        assert s.engine.segment is not None  # walking
        p = s.params
        s.submit(C.SetGait(dc_replace(p, max_step_x=0.05)))
        s.tick()
        assert board.observe(s.snapshot().events).endswith("takes effect at the next walk start")
        s.submit(C.SetGait(dc_replace(p, step_time=0.40, max_step_x=0.12)))
        s.tick()
        assert "gait change refused" in board.observe(s.snapshot().events)
        s.submit(C.SetGait(dc_replace(p, max_step_x=0.06)))
        s.tick()
        assert board.observe(s.snapshot().events) == (
            "ℹ️ gait change takes effect at the next walk start"
        )
    finally:
        s.stop()


def test_without_auto_replan_a_change_says_the_old_plan_is_walked():
    """With auto-replan off a new target or obstacle changes nothing the robot walks until
    Replan now; the message line says so (it was silent, and the robot walked through an
    obstacle added on its path)."""
    s = Session(load_scenario("behind_ball").with_mode("kinematic"), planning="sync")
    try:
        s.submit(C.SetPlanner(auto_replan=False))
        s.tick()
        path = s.plan_path
        s.submit(C.SetTarget(1.0, -1.0, 0.0))
        s.tick()
        assert s.plan_path is path and "auto-replan is off" in s.snapshot().notice
        s.notice = ""
        s.submit(C.AddObstacle(-1.0, -2.0))
        s.tick()
        assert s.plan_path is path and "Replan now" in s.snapshot().notice
        s.submit(C.ReplanNow())
        s.tick()
        assert s.plan_path is not path
    finally:
        s.stop()


def played(sc):  # noqa: ANN001, ANN201 - a Scenario; (the stopped Session, its Metrics)
    """``sc`` played headless with sync planning to its end."""
    s = Session(sc, planning="sync")
    try:
        return s, s.run_headless()
    finally:
        s.stop()


LATE_RETARGET = """time_limit = 30.0
[robot]
x = 0.0
y = 0.0
[[goals]]
x = 1.0
y = 0.0
[[events]]
t = 12.0
action = "retarget"
x = 1.0
y = 1.0
"""


def test_an_event_after_the_goal_is_reached_is_still_played():
    """A headless run that reached its goal waits for the scenario's later events: a retarget at
    t = 12 s after the goal was reached at about 5 s was dropped, and the run said "reached".
    Reaching is the goal's in force, and L* (the loaded problem's shortest route) is n/a once
    the goal or the obstacles changed."""
    from app.scenario import parse_scenario

    sc = parse_scenario(LATE_RETARGET, "late.toml").with_mode("kinematic")
    s, m = played(sc)
    reached = [e for e in s.all_events if e.kind == "reached"]
    assert len(reached) == 2 and reached[0].t < 12.0 < reached[1].t, s.all_events
    assert m.reached and m.time_to_reach == reached[1].t
    assert math.dist(s.pose[:2], (1.0, 1.0)) < sc.success.position_tol
    assert math.isnan(m.shortest_length) and math.isnan(m.path_efficiency)
    # without the event: the run ends at the goal, with L* and the efficiency
    alone = parse_scenario(LATE_RETARGET.split("[[events]]")[0], "alone.toml")
    s, m = played(alone.with_mode("kinematic"))
    assert m.reached and s.t < 12.0
    assert m.shortest_length == pytest.approx(1.0, abs=1e-9) and 0.0 < m.path_efficiency < 1.0


def test_a_turn_in_place_has_no_path_efficiency():
    """L* of a turn in place is 0 m: the efficiency L* / (v t) is n/a, not 0."""
    s, m = played(load_scenario("paper_fig4_turn40").with_mode("kinematic"))
    assert m.reached and m.shortest_length == 0.0 and math.isnan(m.path_efficiency)


def test_a_refused_retarget_after_the_goal_leaves_it_reached():
    """A retarget the planner refuses (inside an obstacle) changes nothing: the goal stays
    reached and L* stays the loaded problem's."""
    from app.scenario import parse_scenario

    text = LATE_RETARGET.replace("y = 1.0\n", "y = 2.0\n") + (
        "[[obstacles]]\nx = 1.0\ny = 2.0\nradius = 0.3\n"
    )
    sc = parse_scenario(text, "refused.toml").with_mode("kinematic")
    s, m = played(sc)
    assert any("target not changed" in e.message for e in s.all_events), s.all_events
    assert m.reached and m.time_to_reach < 12.0
    assert m.shortest_length == pytest.approx(1.0, abs=1e-9) and m.path_efficiency > 0.0


def test_a_mode_switch_says_the_counts_start_afresh():
    """The "switched to ... mode" event was replaced on the message line by the replan's at once,
    and nothing said that the Status counts and the recording restart."""
    from app.ui.handlers import MessageBoard

    s = Session(load_scenario("paper_fig3_forward"), mode="physics", planning="sync")
    try:
        s.submit(C.SetMode("kinematic"))
        s.tick()
        tel = s.snapshot()
        assert tel.mode == "kinematic"
        assert s.notice == "switched to kinematic mode: the recording and the counts start afresh"
        assert "start afresh" in MessageBoard().observe(list(tel.events), s.notice)
    finally:
        s.stop()
