"""Soccer match rules found wanting by an audit: a player that cannot plan any stand-off says so
(once), an own goal is no success, the ball put back after going out lands clear of the robots,
and the reported numbers are rounded like the rest (kinematic matches of a few seconds)."""

from __future__ import annotations

from app.scenario import parse_scenario
from app.soccer.behaviour import NO_STANDOFF
from app.soccer.match import Match
from app.telemetry import EventKind


def _match_text(ball, robots, extra: str = "", time_limit: float = 3.0) -> str:
    """A kinematic SPL match: the ball, robots as (team, x, y[, extra keys]), then ``extra``."""
    text = (
        f'name = "rules"\nmode = "kinematic"\ntime_limit = {time_limit}\n\n'
        f'[field]\nkind = "spl"\n\n[ball]\nx = {ball[0]}\ny = {ball[1]}\n\n'
    )
    for team, x, y, *keys in robots:
        text += f'[[robots]]\nteam = "{team}"\nx = {x}\ny = {y}\n' + "".join(keys) + "\n"
    return text + extra


def _played(text: str) -> Match:
    m = Match(parse_scenario(text, "rules.toml"))
    try:
        m.run()
    finally:
        m.close()
    return m


def test_a_player_that_cannot_plan_any_stand_off_logs_one_error() -> None:
    """A box just behind the ball (ball and robot clear of it, so the file loads) covers every
    stand-off: the attacker stood for the whole match and events.log said nothing (each failed
    stand-off cleared the error). Now one error event, not one per decision."""
    box = '[[obstacles]]\nkind = "box"\nx = 0.55\ny = 0.0\nsize_x = 0.6\nsize_y = 1.2\n'
    m = _played(_match_text((1.0, 0.0), [("blue", -1.0, 0.0)], box))
    errors = [e.message for e in m.events if e.kind == EventKind.ERROR]
    assert errors == [NO_STANDOFF.format(index=0)]


def test_a_ball_no_red_robot_put_into_blues_goal_is_an_own_goal_and_no_success(tmp_path) -> None:
    """soccer_midfield (blue only) with the ball in blue's goal: "goal for red at 0.02 s" passed
    expect = "goal". Red has no robot that could have scored it: an own goal, a failure."""
    from dataclasses import replace

    from app.scenario import load_scenario
    from app.soccer.report import play_match
    from app.soccer.seeds import with_ball

    sc = with_ball(load_scenario("soccer_midfield"), (-4.7, 0.0)).with_mode("kinematic")
    out = play_match(replace(sc, time_limit=1.0), tmp_path)
    m = out.metrics
    assert m["scored"] and m["scoring_team"] == "red" and m["own_goal"]
    assert not out.ok and out.verdict == "own goal for red at 0.02 s"
    goals = [ln for ln in (tmp_path / "events.log").read_text().splitlines() if "goal" in ln]
    assert len(goals) == 1
    assert goals[0].endswith("own goal for red at t = 0.02 s (no robot touched the ball)")


def test_a_ball_put_back_after_going_out_lands_clear_of_every_robot() -> None:
    """A robot stands at (0, 2.7), 0.3 m inside the SPL side line; the ball out at (0, 3.1) was
    put back at (0.0, 2.7), on the robot's centre. Now at the nearest point clear of its disc
    (the planner's robot radius + the ball's), to within the search grid's step, and the event
    rounds the point like the out point."""
    import re

    import numpy as np

    from app.soccer.match import BALL_BACK_INSIDE, PUT_BACK_STEP
    from planner.limits import DEFAULT_ROBOT_RADIUS

    text = _match_text((-2.0, 0.0), [("blue", 0.0, 2.7, 'role = "static"\n')])
    m = Match(parse_scenario(text, "rules.toml"))
    try:
        m.arena.place_ball((0.0, 3.1))
        m.tick()
        ball = m.arena.ball.position[:2].copy()
    finally:
        m.close()
    clear = DEFAULT_ROBOT_RADIUS + m.ball_spec.radius
    d = float(np.hypot(ball[0] - 0.0, ball[1] - 2.7))
    assert clear <= d <= clear + np.sqrt(2.0) * PUT_BACK_STEP, (ball, d)
    hx, hy = m.field.half_size
    assert abs(ball[0]) <= hx - BALL_BACK_INSIDE + 1e-9
    assert abs(ball[1]) <= hy - BALL_BACK_INSIDE + 1e-9
    outs = [e.message for e in m.events if e.message.startswith("ball out")]
    assert len(outs) == 1 and m.metrics.ball_outs == 1
    assert re.fullmatch(
        r"ball out at \(0\.00, 3\.10\): back in at \(-?\d+\.\d\d, -?\d+\.\d\d\)", outs[0]
    )


def test_reached_is_null_without_a_robot_sent_to_a_goal_pose_and_goal_time_is_rounded() -> None:
    """metrics.json said "reached": true for a match with no goto robot (all([]) is True), and
    goal_time carried the tick sum's float noise (15.779999999999752) where sim_time is
    rounded."""
    import json

    from app.runner import _json_safe

    ticks = 101  # 101 × 0.02 s summed is 2.0200000000000014
    text = _match_text((-2.0, 0.0), [("blue", -3.0, 0.0, 'role = "static"\n')])
    m = Match(parse_scenario(text, "rules.toml"))
    try:
        for _ in range(ticks - 1):
            m.tick()
        m.arena.place_ball((m.field.half_size[0] + 0.2, 0.0))  # over blue's attacking goal line
        m.tick()
        metrics = m.metrics_dict(1.0)
    finally:
        m.close()
    assert metrics["scored"] and metrics["goal_time"] == metrics["sim_time"] == round(
        ticks * 0.02, 6
    )
    assert metrics["reached"] is None
    assert json.loads(json.dumps({k: _json_safe(v) for k, v in metrics.items()}))["reached"] is None
    goto = _match_text(
        (-2.0, 0.0), [("blue", -3.0, 0.0, "goal_x = -3.0\ngoal_y = 1.0\n")], time_limit=0.1
    )
    assert _played(goto).metrics_dict(1.0)["reached"] is False


def test_the_start_checks_use_the_files_own_robot_radius():
    """The start checks used the planner's default 0.2 m whatever the file's [planner]
    robot_radius: 0.3 m robots 0.32 m from the ball passed."""
    import pytest

    from app.errors import InvalidScenario

    text = (
        'name = "r"\n[field]\nkind = "spl"\n[ball]\nx = 1.0\ny = 0.0\n'
        '[[robots]]\nteam = "blue"\nx = 0.68\ny = 0.0\n'
    )
    parse_scenario(text, "r.toml")  # 0.32 m: clear of a 0.2 m disc and the 0.05 m ball
    with pytest.raises(InvalidScenario, match=r"robots\[0\].x\] starts 0.32 m from the ball: "
                       r"a robot's disc \(0.3 m\)"):  # fmt: skip
        parse_scenario(text + "[planner]\nrobot_radius = 0.3\n", "r.toml")


def test_a_goal_pose_inside_an_obstacle_is_refused_at_load():
    """A goto robot's goal pose on an obstacle was only refused in play, by its planner."""
    import pytest

    from app.errors import InvalidScenario

    text = (
        'name = "g"\n[field]\nkind = "spl"\n[ball]\nx = 1.0\ny = 0.0\n'
        '[[robots]]\nteam = "blue"\nx = -2.0\ny = 0.0\ngoal_x = 2.0\ngoal_y = 2.0\n'
        "[[obstacles]]\nx = 2.1\ny = 2.0\nradius = 0.3\n"
    )
    says = (
        r"g.toml:11: \[robots\[0\].goal_x\] its goal pose's disc \(0.2 m radius\) at "
        r"\(2.00, 2.00\) overlaps obstacles\[0\]"
    )
    with pytest.raises(InvalidScenario, match=says):
        parse_scenario(text, "g.toml")
    parse_scenario(text.replace("x = 2.1", "x = 2.6"), "g.toml")  # 0.6 m away: clear
