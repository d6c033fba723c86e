"""Truthful state (issue 15): the plan's estimate follows a gait change, a replan while paused
clears the old route's planned footprints, plan statistics reach the telemetry."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from app import commands as C
from app.scenario import load_scenario
from app.session import Session
from planner import estimate_time


def _session() -> Session:
    return Session(load_scenario("paper_fig3_forward").with_mode("kinematic"), planning="sync")


def test_the_estimate_follows_a_gait_change_made_while_standing():
    s = _session()
    try:
        s.submit(C.SetTarget(s.pose[0] + 2.0, s.pose[1], 0.0))
        s.tick()
        before = s.snapshot().plan_estimated_time
        slower = replace(s.params, max_step_x=0.5 * s.params.max_step_x)
        s.submit(C.SetGait(slower))
        s.tick()
        tel = s.snapshot()
        assert tel.gait_params == slower
        # half the step length: about twice the steps; the estimate is the new decomposition's
        assert tel.plan_estimated_time > 1.5 * before, (before, tel.plan_estimated_time)
        assert tel.plan_estimated_time == estimate_time(list(s.plan_requests), slower)
        s.playing = True
        for _ in range(100):  # the re-derived chain is the one the engine walks
            s.tick()
        assert s.metrics.distance_walked > 0.1 and not s.last_error
    finally:
        s.stop()


def test_a_replan_while_paused_clears_the_old_routes_planned_footprints():
    s = _session()
    try:
        s.submit(C.SetTarget(s.pose[0] + 3.0, s.pose[1], 0.0))
        s.playing = True
        for _ in range(100):
            s.tick()
        s.playing = False
        old = s.snapshot().footsteps_planned
        assert len(old) > 10 and max(f.x for f in old) > s.pose[0] + 1.0  # the route ahead
        s.submit(C.SetTarget(s.pose[0], s.pose[1] + 2.0, math.pi / 2))
        s.tick()
        tel = s.snapshot()
        seg = s.engine.segment
        # only the footholds of the step under way remain: the old route's are gone, the new
        # chain's are not known before the primitive boundary (LIP_MATH §5)
        assert 0 < len(tel.footsteps_planned) <= 2
        assert all(f.t_land <= seg.t0 + seg.T + 1e-9 for f in tel.footsteps_planned)
        np.testing.assert_allclose(tel.path[-1][:2], (s.pose[0], s.pose[1] + 2.0), atol=1e-6)
        assert tel.plan_stage == "final" and not tel.plan_failure
        assert tel.plan_length >= tel.plan_shortest - 2e-6
    finally:
        s.stop()


def test_plan_statistics_reach_the_planner_panel_and_the_runner_metrics():
    from app.runner import metrics_dict
    from app.ui.gui import plan_stats_markdown

    s = _session()
    try:
        text = plan_stats_markdown(s.snapshot())
        assert "states" in text and "shortest" in text and "failed" not in text
        s.submit(C.SetTarget(40.0, 0.0, 0.0))  # refused by the session: off the field
        s.submit(C.SetTarget(1.5, 0.5, 0.0))
        s.run_headless()
        m = metrics_dict(s, 1.0)
        assert m["reached"] and m["plans"] >= 2 and not m["plan_failures"]
        assert 1.0 - 1e-6 <= m["plan_length_ratio"] < 1.05
        assert 0.0 < m["planning_time_mean"] <= m["planning_time_max"]
        assert m["plan_states"] > 0 and m["gait_refusals"] == 0
    finally:
        s.stop()


def test_the_gait_sliders_show_a_change_waiting_for_the_next_walk_start():
    """While walking, T_st 0.4 s waits for the next walk start; a refused ℓx after it snapped
    every slider to the gait in force (T_st 0.24 s) although 0.4 s was still to come. The
    sliders and the base of the next slider change are the waiting gait now."""
    from app.pacing import wait_for
    from app.ui.server import PlaygroundServer

    srv = PlaygroundServer(port=0, scenario="paper_fig3_forward", mode="kinematic")
    try:
        s, gui = srv.session, srv.gui
        assert wait_for(lambda: s.snapshot().path.shape[0] > 0)
        s.submit(C.Play())
        assert wait_for(lambda: s.engine.segment is not None)
        gui.gait["T_st [s]"].value = 0.4
        assert wait_for(lambda: s.snapshot().gait_pending is not None)
        tel = s.snapshot()
        assert tel.gait_pending.step_time == 0.4 and tel.gait_params.step_time == 0.24
        assert srv.gait_base() == tel.gait_pending
        gui.gait["ℓx [m]"].value = 0.12  # the legs cannot walk it at 0.4 s: refused
        assert wait_for(lambda: s.snapshot().gait_refusals == 1)
        assert wait_for(lambda: gui.gait["ℓx [m]"].value == tel.gait_pending.max_step_x)
        assert gui.gait["T_st [s]"].value == 0.4
        assert s.snapshot().gait_pending.step_time == 0.4
    finally:
        srv.stop()


def test_a_target_and_an_obstacle_drag_through_the_servers_own_callbacks():
    """The scene's gizmo callbacks as the server wires them (``_on_target``/``_on_obstacle``:
    phase, throttle, auto-replan, the checks of the handlers): a drag's start sends nothing, an
    update moves the target at once (auto-replan) and the end always lands; with auto-replan off
    only the end does; a drag into an obstacle is refused in words and changes nothing."""
    from app.pacing import wait_for
    from app.ui.handlers import DragPhase
    from app.ui.server import PlaygroundServer

    q = np.array([1.0, 0.0, 0.0, 0.0])  # wxyz, yaw 0
    srv = PlaygroundServer(port=0, scenario="paper_fig3_forward", mode="kinematic")
    try:
        s, gui = srv.session, srv.gui
        assert wait_for(lambda: s.snapshot().path.shape[0] > 0)
        before = s.snapshot().target.copy()
        srv._on_target(DragPhase.START, np.array([2.0, 1.0, 0.0]), q)
        assert wait_for(lambda: s.commands_applied)
        np.testing.assert_array_equal(s.snapshot().target, before)  # a start sends nothing
        srv._on_target(DragPhase.UPDATE, np.array([2.0, 1.0, 0.0]), q)
        assert wait_for(lambda: tuple(s.snapshot().target[:2]) == (2.0, 1.0))
        srv._on_target(DragPhase.END, np.array([2.5, 1.5, 0.0]), q)
        assert wait_for(lambda: tuple(s.snapshot().target[:2]) == (2.5, 1.5))

        gui.auto_replan.value = False
        assert wait_for(lambda: not s.snapshot().auto_replan)
        srv._on_target(DragPhase.UPDATE, np.array([3.0, -1.0, 0.0]), q)
        assert wait_for(lambda: s.commands_applied)
        assert tuple(s.snapshot().target[:2]) == (2.5, 1.5)  # moves on release only
        srv._on_target(DragPhase.END, np.array([3.0, -1.0, 0.0]), q)
        assert wait_for(lambda: tuple(s.snapshot().target[:2]) == (3.0, -1.0))

        gui.auto_replan.value = True
        assert wait_for(lambda: s.snapshot().auto_replan)
        s.submit(C.AddObstacle(1.0, 2.0))
        assert wait_for(lambda: len(s.snapshot().obstacles) == 1)
        srv._on_obstacle(0, DragPhase.END, np.array([0.0, -2.0, 0.0]))
        assert wait_for(
            lambda: (s.snapshot().obstacles[0].x, s.snapshot().obstacles[0].y) == (0.0, -2.0)
        )
        srv._on_target(DragPhase.END, np.array([0.05, -2.0, 0.0]), q)  # onto that obstacle
        assert "obstacle" in gui.message_md.content
        assert wait_for(lambda: s.commands_applied)
        assert tuple(s.snapshot().target[:2]) == (3.0, -1.0)
    finally:
        srv.stop()


def test_a_refused_drop_puts_the_dragged_target_or_obstacle_back_where_the_drag_began():
    """With auto-replan on, a drag's updates move the target (and replan) as it goes; a drop
    off the field was refused, and the target stayed at the last point the drag passed over,
    replanned to, while the message named the refused point. The same for an obstacle."""
    from app.pacing import wait_for
    from app.ui.handlers import DragPhase
    from app.ui.server import PlaygroundServer

    q = np.array([1.0, 0.0, 0.0, 0.0])  # wxyz, yaw 0
    srv = PlaygroundServer(port=0, scenario="paper_fig3_forward", mode="kinematic")
    try:
        s, gui = srv.session, srv.gui
        assert wait_for(lambda: s.snapshot().path.shape[0] > 0)
        before = tuple(s.snapshot().target[:2])
        srv._on_target(DragPhase.START, np.array([*before, 0.0]), q)
        srv._on_target(DragPhase.UPDATE, np.array([2.0, 1.0, 0.0]), q)
        assert wait_for(lambda: tuple(s.snapshot().target[:2]) == (2.0, 1.0))
        srv._on_target(DragPhase.END, np.array([99.0, 1.0, 0.0]), q)  # off the field
        assert "off the field" in gui.message_md.content
        assert "back where the drag began" in gui.message_md.content
        assert wait_for(lambda: tuple(s.snapshot().target[:2]) == before)

        s.submit(C.AddObstacle(1.0, 2.0))
        assert wait_for(lambda: len(s.snapshot().obstacles) == 1)
        srv._on_obstacle(0, DragPhase.START, np.array([1.0, 2.0, 0.0]))
        srv._on_obstacle(0, DragPhase.UPDATE, np.array([1.0, 3.0, 0.0]))
        ob = lambda: (s.snapshot().obstacles[0].x, s.snapshot().obstacles[0].y)  # noqa: E731
        assert wait_for(lambda: ob() == (1.0, 3.0))
        srv._on_obstacle(0, DragPhase.END, np.array([1.0, 99.0, 0.0]))
        assert "obstacle 0 is back where the drag began" in gui.message_md.content
        assert wait_for(lambda: ob() == (1.0, 2.0))
    finally:
        srv.stop()


def test_a_typed_push_strength_outside_its_range_is_refused_and_the_box_returns():
    """The strength was a slider: viser clamped a typed 100 to 6 N s and pushed that, the box
    still reading 100; then a number box, which sent a typed 1e300 as 1300. It is a text box
    now, checked once typing pauses (the text left as typed); Push refuses it, pushes nothing
    and puts the last accepted strength back."""
    from app.commands import Push
    from app.pacing import wait_for
    from app.ui.server import PlaygroundServer

    srv = PlaygroundServer(port=0, scenario="paper_fig3_forward", mode="physics")
    try:
        sent: list = []
        srv.gui._submit = sent.append
        box = srv.gui.push.strength
        box.value = "2.5"
        assert wait_for(lambda: srv.gui.push._accepted == 2.5)
        box.value = "1e300"
        assert wait_for(
            lambda: "push strength must lie in [0.25, 6] N s, got 1e300" in srv.gui.ui_message
        )
        assert box.value == "1e300"  # not rewritten while the user may still be typing
        srv.gui.push.button.value = True  # Push
        assert box.value == "2.5" and not any(isinstance(c, Push) for c in sent)
        assert srv.gui.ui_message.endswith("got 1e300")  # as typed
        box.value = "3"  # accepted: the refusal leaves the message line
        assert wait_for(lambda: srv.gui.push._accepted == 3.0)
        assert wait_for(lambda: "push strength" not in srv.gui.message_md.content)
    finally:
        srv.stop()
