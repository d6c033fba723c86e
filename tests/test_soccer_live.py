"""A match behind the browser UI (app/soccer/live.py, app/ui/server.py): the session interface,
its commands, and the server drawing every robot and swapping the session kind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app import commands as C
from app.pacing import wait_for
from app.session import Session
from app.soccer.live import SoccerSession, open_session

#: [s] a server loop gets to show a swapped session on 2 busy cores
SLOW = 30.0


def _ticks(s, n: int) -> None:
    for _ in range(n):
        s.tick()


def test_soccer_session_shows_a_robot_moves_the_ball_and_refuses_the_rest() -> None:
    s = SoccerSession.from_name("soccer_2v2", mode="kinematic")
    try:
        s.submit(C.Play())
        _ticks(s, 25)
        tel = s.snapshot()
        assert len(tel.robots) == 4 and tel.shown_robot == 0 and tel.t == pytest.approx(0.5)
        assert tel.score.startswith("blue 0 : 0 red")
        assert tel.obstacles[0].is_ball
        # the shown robot is recorded like a one-robot session's (UI plots, scrub, CSV)
        assert len(s.telemetry_log.recording()) == 25 and tel.history.shape == (25, 9)
        assert {r.team for r in tel.robots} == {"blue", "red"}
        s.submit(C.SelectRobot(3))
        s.submit(C.MoveObstacle(0, 1.0, -1.0))
        s.submit(C.MoveObstacle(0, 1.0, -1.0, radius=tel.obstacles[0].radius))  # as typed: ok
        for bad in (C.SelectRobot(4), C.SelectRobot(True), C.MoveObstacle(0, 1e300, 0.0),
                    C.MoveObstacle(0, math.nan, 0.0), C.SetTarget(1.0, 1.0, 0.0),
                    C.MoveObstacle(0, 0.0, 0.0, radius=1.0)):  # fmt: skip
            s.submit(bad)
        _ticks(s, 2)
        tel = s.snapshot()
        assert tel.shown_robot == 3
        assert len(s.telemetry_log.recording()) == 2  # afresh for the newly shown robot
        assert tel.pose[0] == pytest.approx(tel.robots[3].pose[0])
        assert (tel.obstacles[0].x, tel.obstacles[0].y) == pytest.approx((1.0, -1.0), abs=0.02)
        errors = [e.message for e in tel.events if e.kind == "error"]
        assert errors == [
            "there is no robot number 4",
            "robot index must be an integer, got True",
            "ball (1e+300, 0) is off the spl field",
            "ball position is not a finite number",
            "SetTarget is not available in a soccer match",
            "the ball keeps the field's size (radius 0.05 m): only its position can be set",
        ]  # a typed radius of 1 m was ignored and the move reported as done
        s.submit(C.Reset())
        _ticks(s, 1)
        assert s.snapshot().t == 0.0 and s.snapshot().obstacles[0].x == pytest.approx(0.3)
    finally:
        s.stop()
    assert s.snapshot().scenario == "soccer_2v2"  # a late reader still gets the last snapshot


def test_a_restarted_match_keeps_the_robot_shown() -> None:
    """A mode switch (or a gait change) restarts the match from its kick-off; the Robot picker
    went back to robot 0. Another scenario starts at robot 0."""
    s = SoccerSession.from_name("soccer_2v2", mode="kinematic")
    try:
        s.submit(C.SelectRobot(2))
        s.submit(C.SetMode("physics"))
        _ticks(s, 1)
        assert s.snapshot().shown_robot == 2 and s.mode == "physics"
        assert any(e.message.endswith("robot 2 shown") for e in s.snapshot().events)
        s.submit(C.LoadScenario("soccer_midfield"))
        _ticks(s, 1)
        assert s.snapshot().shown_robot == 0
    finally:
        s.stop()


def test_open_session_picks_the_kind_of_session() -> None:
    a = open_session("soccer_midfield", mode="kinematic")
    b = open_session("narrow_gap", mode="kinematic", planning="sync")
    try:
        assert isinstance(a, SoccerSession) and isinstance(b, Session)
    finally:
        a.stop()
        b.stop()


def test_server_draws_every_robot_and_swaps_the_session_kind() -> None:
    from app.ui.server import PlaygroundServer

    srv = PlaygroundServer(port=8743, scenario="soccer_2v2", mode="kinematic")

    try:
        assert wait_for(lambda: len(srv.scene.team.robots) == 3, SLOW)  # the shown robot is /robot
        assert srv.gui.robot.options[2] == "robot 2 · red · player"
        # the controls a match refuses are greyed out only while a match is loaded
        assert wait_for(lambda: all(c.disabled for c in srv.gui.match_refused_controls()), SLOW)
        srv.submit(C.SetSpeed(4.0))
        assert wait_for(lambda: srv.session.speed_factor == 4.0, SLOW)
        srv.submit(C.LoadScenario("narrow_gap"))
        assert isinstance(srv.session, Session)
        assert srv.session.speed_factor == 4.0  # the playback speed carries over (it was ×1)
        assert wait_for(lambda: not srv.scene.team.robots, SLOW)
        assert wait_for(lambda: not any(c.disabled for c in srv.gui.match_refused_controls()), SLOW)
        srv.submit(C.LoadScenario("soccer_defenders"))
        assert isinstance(srv.session, SoccerSession)
        assert wait_for(lambda: len(srv.scene.team.robots) == 3, SLOW)
        assert wait_for(lambda: srv.gui.push.button.disabled and srv.gui.replan.disabled, SLOW)
    finally:
        srv.stop()


def test_each_robots_footprints_have_their_own_checkbox() -> None:
    from app.ui.server import PlaygroundServer

    srv = PlaygroundServer(port=8744, scenario="soccer_2v2", mode="kinematic")

    def drawn(index: int) -> int:  # footprints robot ``index``'s batch shows
        return int(np.count_nonzero(srv.scene.team.feet[index].handle.batched_scales))

    try:
        boxes = srv.gui.footprint_boxes
        assert wait_for(lambda: sorted(boxes) == [0, 1, 2, 3], SLOW)
        assert [boxes[i].label for i in range(4)] == [
            "robot 0 · blue",
            "robot 1 · blue",
            "robot 2 · red",
            "robot 3 · red",
        ]
        srv.submit(C.Play())
        # robot 2 (red attacker) walks: its batch shows its executed footholds
        assert wait_for(lambda: 2 in srv.scene.team.feet and drawn(2) >= 4, SLOW)
        tel = srv.session.snapshot()
        assert drawn(2) >= len(tel.robots[2].footsteps) - 2  # the batch follows within a frame
        boxes[2].value = False
        assert wait_for(lambda: not srv.scene.team.feet[2].handle.visible, SLOW)
        assert srv.scene.team.feet[1].handle.visible and srv.scene.feet_done.visible
        boxes[0].value = False  # the shown robot: its own footprints layer
        assert wait_for(lambda: not srv.scene.feet_done.visible, SLOW)
        assert not srv.scene.feet_plan.visible and srv.scene.team.feet[3].handle.visible
        boxes[2].value = True
        assert wait_for(lambda: srv.scene.team.feet[2].handle.visible, SLOW)
        assert srv.scene.view.hidden_footprints == {0}
        srv.submit(C.LoadScenario("soccer_defenders"))  # new robots: new boxes, all ticked
        assert wait_for(lambda: srv.gui.footprint_boxes is not boxes, SLOW)
        assert all(b.value for b in srv.gui.footprint_boxes.values())
        assert srv.scene.view.hidden_footprints == frozenset()
    finally:
        srv.stop()


@pytest.mark.physics
def test_the_balance_switch_reaches_every_robot_of_a_live_match() -> None:
    """C.SetBalance in a physics match: every robot's balance room goes off and on at once, the
    shown robot's estimate and the switch reach the UI's telemetry, a Reset keeps the switch,
    and a non-bool is refused by name with nothing changed."""
    s = SoccerSession.from_name("soccer_2v2", mode="physics")
    try:
        s.submit(C.Play())
        _ticks(s, 5)
        tel = s.snapshot()
        assert tel.stabilise and tel.balance is not None
        assert all(p.balance.stabiliser is not None for p in s.match.players)
        s.submit(C.SetBalance(False))
        _ticks(s, 2)
        tel = s.snapshot()
        # off: estimate and flag only (the samples pass unchanged), as in a one-robot session
        assert not tel.stabilise and tel.balance is not None
        assert all(p.balance.stabiliser is None for p in s.match.players)
        s.submit(C.Reset())
        _ticks(s, 1)
        assert all(p.balance.stabiliser is None for p in s.match.players)  # kept over a reset
        s.submit(C.SetBalance("yes"))
        s.submit(C.SetBalance(True))
        _ticks(s, 2)
        errors = [e.message for e in s.snapshot().events if e.kind == "error"]
        assert "balance switch must be a bool, got 'yes'" in errors
        assert all(p.balance.stabiliser is not None for p in s.match.players)
        assert s.snapshot().stabilise
    finally:
        s.stop()


def test_the_planner_panel_of_a_match_shows_the_shown_robots_planning() -> None:
    """A match has no session plan: the panel said "no plan yet" while every robot planned.
    It now says that each robot plans its own paths, and shows the shown robot's."""
    from app.ui.gui import plan_stats_markdown

    s = SoccerSession.from_name("soccer_2v2", mode="kinematic")
    try:
        assert "no path now" in plan_stats_markdown(s.snapshot())
        s.submit(C.Play())
        for _ in range(100):
            s.tick()
        tel = s.snapshot()
        text = plan_stats_markdown(tel)
        assert "no plan yet" not in text and "every robot plans its own paths" in text
        assert f"**robot 0** {tel.replans} plan" in text and tel.replans >= 1
        length = float(np.hypot(*np.diff(tel.path[:, :2], axis=0).T).sum())
        assert f"current path {length:.2f} m" in text
        s.submit(C.SelectRobot(2))
        s.tick()
        assert "**robot 2**" in plan_stats_markdown(s.snapshot())
    finally:
        s.stop()


def test_a_gait_preset_restarts_a_live_match_with_every_robot_on_it() -> None:
    """The Gait folder in a match: a preset (``SetGait`` with gait and gains) puts every robot
    on that gait and gains and restarts the match from its kick-off, playing on; a Reset keeps
    it; a gait the legs cannot walk and a non-gait are refused by name, nothing changed.
    Before, every gait change in a match was refused ("SetGait is not available")."""
    from dataclasses import replace

    from app.presets import preset_command

    s = SoccerSession.from_name("soccer_2v2", mode="kinematic")
    try:
        s.submit(C.Play())
        _ticks(s, 20)
        fast = preset_command("fast")
        s.submit(fast)
        _ticks(s, 5)
        tel = s.snapshot()
        assert tel.t == pytest.approx(0.1) and tel.gait_params == fast.params
        assert tel.notice == "gait applied to every robot: the match restarts from its kick-off"
        assert all(p.params == fast.params for p in s.match.players)
        assert s.scenario.balance == fast.balance
        s.submit(C.Reset())
        _ticks(s, 1)
        assert all(p.params == fast.params for p in s.match.players)
        match = s.match
        s.submit(C.SetGait(params=replace(fast.params, max_step_x=0.2)))  # out of leg
        s.submit(C.SetGait(params="fast"))
        _ticks(s, 1)
        errors = [e.message for e in s.snapshot().events if e.kind == "error"]
        assert errors[-2].startswith(
            "gait change refused, the previous gait stays: UnreachablePose: left foot pose"
        )
        assert errors[-1] == "gait parameters must be a GaitParams"
        assert s.match is match and all(p.params == fast.params for p in s.match.players)
    finally:
        s.stop()
