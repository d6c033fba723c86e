"""UI handlers without a browser: pure GUI-value -> command functions, and their viser binding."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.commands import AddObstacle, MoveObstacle, RemoveObstacle, SetGait, SetPlanner, SetTarget
from app.errors import InvalidArgument
from app.scenario import ObstacleSpec
from app.ui import handlers as h
from app.ui.gui import speed_from_label, speed_label
from app.ui.plots import newest_subsample, plot_series
from planner.field import Field
from planner.ompl_planner import PathStatus
from sim.gait.params import PARAM_RANGES, GaitParams

BOUNDS = h.Bounds(-15.3, 15.3, -10.3, 10.3)
DISC = ObstacleSpec(kind="disc", x=2.0, y=1.0, radius=0.3)
BOX = ObstacleSpec(kind="box", x=-3.0, y=0.0, size_x=1.0, size_y=0.4, yaw=math.pi / 2)
BALL = ObstacleSpec(kind="disc", x=0.5, y=0.5, radius=0.042, is_ball=True)


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi + 1e-6, math.pi - 1e-6))
def test_yaw_quaternion_round_trip(yaw: float) -> None:
    assert h.yaw_from_wxyz(h.wxyz_from_yaw(yaw)) == pytest.approx(yaw, abs=1e-9)


def test_drag_on_free_spot_gives_set_target_with_plane_pose() -> None:
    cmd = h.target_command((4.0, -2.5, 0.3), h.wxyz_from_yaw(math.radians(30)), BOUNDS, (DISC,))
    assert isinstance(cmd, SetTarget)
    assert (cmd.x, cmd.y) == (4.0, -2.5)
    assert math.degrees(cmd.yaw) == pytest.approx(30.0, abs=1e-6)


@pytest.mark.parametrize(
    ("pos", "words"),
    [((16.0, 0.0), "off the field"), ((0.0, -11.0), "off the field"), ((2.1, 1.1), "inside")],
)
def test_bad_target_is_refused_in_words(pos: tuple[float, float], words: str) -> None:
    with pytest.raises(h.UiInputError, match=words):
        h.target_command((*pos, 0.0), (1.0, 0, 0, 0), BOUNDS, (DISC, BOX))


def test_target_inside_box_and_nan_refused_but_ball_is_not_an_obstacle() -> None:
    with pytest.raises(h.UiInputError, match="inside obstacle 1"):
        h.target_command((-3.0, 0.45, 0.0), (1.0, 0, 0, 0), BOUNDS, (DISC, BOX))
    with pytest.raises(h.UiInputError, match="not a number"):
        h.target_command((float("nan"), 0.0, 0.0), (1.0, 0, 0, 0), BOUNDS)
    cmd = h.target_command((0.5, 0.5, 0.0), (1.0, 0, 0, 0), BOUNDS, (BALL,), robot_radius=0.0)
    assert (cmd.x, cmd.y) == (0.5, 0.5)


def test_box_test_is_exact_rectangle() -> None:
    # BOX is 1.0 x 0.4 m turned 90 deg: it spans x in [-3.2, -2.8], y in [-0.5, 0.5].
    assert h.obstacle_at(-3.0, 0.49, (BOX,)) == 0
    assert h.obstacle_at(-2.79, 0.0, (BOX,)) is None
    assert h.obstacle_at(-2.79, 0.0, (BOX,), robot_radius=0.02) == 0
    assert h.obstacle_at(-3.0, 0.51, (BOX,)) is None


def test_obstacle_drag_and_removal_commands() -> None:
    assert h.move_obstacle_command(1, (3.0, 2.0, 0.0), 2, BOUNDS) == MoveObstacle(1, 3.0, 2.0)
    with pytest.raises(h.UiInputError, match="no obstacle number 2"):
        h.move_obstacle_command(2, (3.0, 2.0, 0.0), 2, BOUNDS)
    with pytest.raises(h.UiInputError, match="off the field"):
        h.move_obstacle_command(0, (30.0, 2.0, 0.0), 2, BOUNDS)
    assert h.remove_obstacle_command(None, 3) == RemoveObstacle(2)
    assert h.remove_obstacle_command(0, 3) == RemoveObstacle(0)
    with pytest.raises(h.UiInputError, match="no obstacles"):
        h.remove_obstacle_command(None, 0)


def test_added_obstacle_is_ahead_and_clear() -> None:
    pose = (0.0, 0.0, math.pi / 2)
    cmd = h.add_obstacle_command(pose, target=(0.0, 5.0, 0.0), obstacles=(), bounds=BOUNDS)
    assert isinstance(cmd, AddObstacle)
    assert (cmd.x, cmd.y) == pytest.approx((0.0, 1.0), abs=1e-9)
    # An obstacle where the first candidate would go pushes the new one elsewhere, still ahead.
    busy = (ObstacleSpec(kind="disc", x=0.0, y=1.0, radius=0.2),)
    cmd = h.add_obstacle_command(pose, (0.0, 5.0, 0.0), busy, BOUNDS)
    assert math.hypot(cmd.x, cmd.y - 1.0) > 0.5
    assert cmd.y > 0.0  # ahead of a robot facing +y


def test_no_free_spot_is_an_error() -> None:
    small = h.Bounds(-0.5, 0.5, -0.5, 0.5)
    with pytest.raises(h.UiInputError, match="no free spot"):
        h.add_obstacle_command((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (), small)


def test_gait_sliders_build_params_in_si_units() -> None:
    base = GaitParams()
    values = h.gait_slider_values(base)
    assert values["θmax [deg]"] == pytest.approx(40.0, abs=1e-9)
    values["θmax [deg]"] = 30.0
    values["T_st [s]"] = 0.3
    cmd = h.gait_command(base, values)
    assert isinstance(cmd, SetGait)
    assert cmd.params.max_step_turn == pytest.approx(math.radians(30.0), abs=1e-12)
    assert cmd.params.step_time == 0.3
    assert cmd.params.sample_time == base.sample_time


def test_a_gait_beyond_the_sliders_keeps_its_values_when_another_slider_moves() -> None:
    """T_st 0.8 s and θmax 75° lie beyond their sliders' extents (0.6 s, 60°) but
    inside the gait's ranges: moving ℓx sends every slider's value, and those two stay exactly
    as the session holds them (before, the sliders' clipped 0.6 s and 60° were sent)."""
    base = GaitParams(step_time=0.8, max_step_turn=math.radians(75.0))
    values = h.gait_slider_values(base)
    assert values["T_st [s]"] == 0.8 and values["θmax [deg]"] == pytest.approx(75.0)
    values["ℓx [m]"] = 0.05
    params = h.gait_command(base, values).params
    assert params == replace(base, max_step_x=0.05)
    # a typed value is checked against the gait's own range, not the slider's extent
    assert h.gait_command(base, {"T_st [s]": 1.5}).params.step_time == 1.5
    lo, hi = PARAM_RANGES["step_time"]
    with pytest.raises(h.UiInputError, match=rf"T_st \[s\] must lie in \[{lo:g}, {hi:g}\]"):
        h.gait_command(base, {"T_st [s]": 2.5})
    for label, (name, lo, hi, _step, scale) in h.GAIT_SLIDERS.items():  # extents inside ranges
        r_lo, r_hi = PARAM_RANGES[name]
        assert r_lo <= lo * scale + 1e-12 and hi * scale <= r_hi + 1e-12, label


def test_extreme_or_invalid_gait_is_refused() -> None:
    base = GaitParams()
    with pytest.raises(h.UiInputError, match="must lie in"):
        h.gait_command(base, {"z_G [m]": 2.0})
    with pytest.raises(h.UiInputError, match="unknown gait slider"):
        h.gait_command(base, {"speed": 1.0})
    # Within the slider ranges, but the whole set fails GaitParams' validation (here a forged
    # base whose sample time no GaitParams accepts).
    coarse = GaitParams()
    object.__setattr__(coarse, "sample_time", 0.5)
    with pytest.raises(h.UiInputError, match="invalid gait parameters.*sample_time"):
        h.gait_command(coarse, {"T_st [s]": 0.30})


def test_planner_speed_mode_validation() -> None:
    assert h.planner_command(name="BIT*") == SetPlanner(name="BIT*")
    assert h.planner_command(time_limit=0.5, clearance=0.1).clearance == 0.1
    for bad in ({"name": "A*"}, {"time_limit": 0.0}, {"clearance": -0.1}):
        with pytest.raises(h.UiInputError):
            h.planner_command(**bad)
    assert h.speed_command(8.0).factor == 8.0
    with pytest.raises(h.UiInputError):
        h.speed_command(16.0)
    assert h.mode_command("kinematic").mode == "kinematic"
    with pytest.raises(h.UiInputError):
        h.mode_command("fast")
    assert speed_from_label("×0.25") == 0.25
    assert speed_label(3.0) in ("×2", "×4")
    assert speed_label(1.0) == "×1"


def test_planner_sliders_lie_inside_the_planners_ranges_and_their_ends_are_accepted() -> None:
    from planner.limits import DEFAULT_CLEARANCE, DEFAULT_TIME_LIMIT, PLAN_LIMITS

    for key, (_label, lo, hi, step) in h.PLANNER_SLIDERS.items():
        assert PLAN_LIMITS[key].contains(lo) and PLAN_LIMITS[key].contains(hi), key
        assert 0.0 < step <= hi - lo, key
        for end in (lo, hi):  # a slider dragged to either end is a valid command
            assert getattr(h.planner_command(**{key: end}), key) == end
    defaults = {"time_limit": DEFAULT_TIME_LIMIT, "clearance": DEFAULT_CLEARANCE}
    for key, v in defaults.items():  # the default settings show on their slider unclipped
        _label, lo, hi, _step = h.PLANNER_SLIDERS[key]
        assert lo <= v <= hi, key


def test_drag_throttle_leading_and_trailing_edge() -> None:
    th = h.DragThrottle(0.05)
    a, b, c = SetTarget(1, 0, 0), SetTarget(2, 0, 0), SetTarget(3, 0, 0)
    assert th.offer(a, 0.00) is a
    assert th.offer(b, 0.01) is None
    assert th.flush(0.02) is None  # interval not over yet
    assert th.flush(0.06) is b  # trailing edge: the last pose is not lost
    assert th.flush(0.20) is None
    assert th.offer(c, 0.07) is None
    assert th.release(c, 0.08) is c
    assert th.flush(1.0) is None


def test_field_bounds_follow_planner_field() -> None:
    from app.ui.scene import field_bounds, field_geometry

    f = Field.spl()
    b = field_bounds(f)
    assert (b.x_min, b.x_max, b.y_min, b.y_max) == pytest.approx((-4.5, 4.5, -3.0, 3.0))
    g = field_geometry(f)
    assert g.half_length == 4.5 and len(g.goals) == 2
    assert g.segments.shape[1:] == (2, 2)


def test_plot_series_window_and_columns() -> None:
    t = np.arange(0, 10, 0.02)
    hist = np.column_stack([t] + [t * k for k in range(1, 9)])
    ts, com, zdes, zlip, cop = plot_series(hist, "y", window=2.0)
    assert ts[0] >= t[-1] - 2.0 - 1e-12 and ts[-1] == t[-1]
    np.testing.assert_allclose(com, ts * 2)  # com_y is column 2
    np.testing.assert_allclose(cop, ts * 8)  # cop_y is column 8
    assert len(plot_series(np.zeros((0, 9)), "x")[0]) == 2
    with pytest.raises(InvalidArgument, match="axis"):
        plot_series(hist, "z")


@pytest.mark.parametrize("n", [0, 1, 2, 240, 241, 600, 1500])
def test_newest_subsample_keeps_the_newest_sample_and_the_bound(n: int) -> None:
    keep = newest_subsample(n, 240)
    assert keep.size <= 240 and np.all(np.diff(keep) > 0)
    if n <= 240:
        np.testing.assert_array_equal(keep, np.arange(n))
    else:
        assert keep[-1] == n - 1  # the line ends at the current value
        stride = np.unique(np.diff(keep))
        assert stride.size == 1  # evenly strided
        s = int(stride[0])
        assert keep[0] < s  # reaches back to the oldest stride
        assert (n - 1) // (s - 1) + 1 > 240  # and the stride is the smallest within the bound
    with pytest.raises(InvalidArgument, match="max_points"):
        newest_subsample(n, 1)


def test_gait_slider_values_are_rounded_for_people() -> None:
    values = h.gait_slider_values(GaitParams(max_step_turn=math.radians(30.0)))
    assert values["θmax [deg]"] == 30.0  # not 29.999999999999996
    assert repr(values["θmax [deg]"]) == "30.0"


def test_snap_back_after_a_refused_release_and_wait_after_an_accepted_one() -> None:
    snap = h.SnapBack(settle=1.0)
    accepted = (1.0, 2.0, 0.5)
    assert snap.follow(accepted, 0.0)  # idle: the gizmo shows the session's pose
    snap.start()
    assert not snap.follow(accepted, 0.1)  # the user holds it
    snap.end(None, 0.2)  # refused (in a wall, off the field)
    assert snap.follow(accepted, 0.2)  # back to the accepted pose at once
    snap.start()
    snap.end((4.0, 0.0, 0.0), 1.0)  # accepted, not yet applied by the session
    assert not snap.follow(accepted, 1.1)  # no flicker back to the old pose
    assert snap.follow((4.0, 0.0, 0.0), 1.2)  # the session shows it: follow again
    assert snap.follow(accepted, 1.3)  # and later changes are followed
    snap.start()
    snap.end((5.0, 0.0, 0.0), 2.0)
    assert not snap.follow(accepted, 2.5)
    assert snap.follow(accepted, 3.0)  # the session never took it: its pose is the truth
    with pytest.raises(InvalidArgument, match="settle"):
        h.SnapBack(settle=float("nan"))


def test_an_event_equal_to_the_last_is_still_news() -> None:
    """Paused, Replan now logs an event equal by value to the last one (same t, same words):
    after a refusal was cleared by that accepted action, the line stayed blank."""
    from app.telemetry import Event

    board = h.MessageBoard()
    first = Event(2.0, "replanned", "RRTConnect exact: 3.00 m")
    assert board.observe((first,)) == "✅ RRTConnect exact: 3.00 m"
    board.refuse("target (+16.03, +3.00) m is off the field")
    board.accepted()  # Replan now went through
    again = Event(2.0, "replanned", "RRTConnect exact: 3.00 m")
    assert again == first and again is not first
    assert board.observe((first, again)) == "✅ RRTConnect exact: 3.00 m"
    assert board.observe((first, again)) == "✅ RRTConnect exact: 3.00 m"  # the same snapshot


def test_messages_are_replaced_not_stacked() -> None:
    from app.telemetry import Event

    board = h.MessageBoard()
    err = Event(1.0, "error", "start is inside an obstacle")
    assert board.observe((err,)) == "❌ start is inside an obstacle"
    ok = Event(2.0, "planned", "RRTConnect exact: 3.00 m")
    text = board.observe((err, ok))
    assert text == "✅ RRTConnect exact: 3.00 m" and "obstacle" not in text  # success replaces
    assert board.observe((err, ok)) == text  # the same snapshot again changes nothing
    assert board.refuse("target (40.00, +0.00) m is off the field").startswith("⚠️ target")
    assert board.observe((err, ok)) == "⚠️ target (40.00, +0.00) m is off the field"
    replan = Event(2.5, "replanned", "RRTConnect exact: 2.90 m")
    assert board.observe((ok, replan)).startswith("⚠️ target")  # a routine replan keeps it
    assert board.observe((ok, replan), notice="gait change applied").startswith("⚠️ target")
    assert board.observe((ok, replan)).startswith("⚠️ target")
    board.accepted()  # the next drag went through: the refusal is no longer true
    assert board.text == ""
    assert board.observe((ok,), notice="gait change applied") == "ℹ️ gait change applied"
    reached = Event(3.0, "reached", "goal 1 reached: 12 mm, 1.0 deg off")
    assert board.observe((ok, reached), notice="gait change applied").startswith("✅ goal 1")
    board.accepted()  # a success shown is not a refusal: it stays
    assert board.text.startswith("✅ goal 1")


def test_path_word_says_reached_instead_of_none() -> None:
    from app.telemetry import Event
    from app.ui.gui import path_word

    class Tel:
        path_status = None
        events = (Event(1.0, "planned", "p"), Event(9.0, "reached", "goal 1 reached"))

    assert path_word(Tel()) == "reached"
    Tel.events = (Event(1.0, "reached", "r"), Event(2.0, "no_path", "no path"))
    assert path_word(Tel()) == "none"
    Tel.path_status = PathStatus.EXACT
    assert path_word(Tel()) == "exact"


def test_a_robots_footprint_checkbox_hides_and_shows_only_that_robot() -> None:
    hidden = h.footprints_hidden(frozenset(), 2, False, 4)
    assert hidden == {2}
    hidden = h.footprints_hidden(hidden, 0, False, 4)
    assert hidden == {0, 2}
    assert h.footprints_hidden(hidden, 2, True, 4) == {0}
    assert h.footprints_hidden(hidden, 1, True, 4) == hidden  # already shown: unchanged
    for bad in (4, -1, 10**300, True):  # a checkbox of another match, or no index at all
        with pytest.raises(h.UiInputError, match="no robot number"):
            h.footprints_hidden(hidden, bad, False, 4)
    assert h.footprint_label(3, "red") == "robot 3 · red"


def test_messages_count_in_the_singular_for_one() -> None:
    from app.words import count

    assert (count(1, "request"), count(0, "robot"), count(4, "robot")) == (
        "1 request", "0 robots", "4 robots"
    )  # fmt: skip
    with pytest.raises(h.UiInputError, match=r"in this match \(1 robot\)"):
        h.footprints_hidden(frozenset(), 3, True, 1)


def test_another_scenario_starts_the_message_line_afresh() -> None:
    """After a match, 'ℹ️ 4 robots; robot 0 shown' stayed on until the next session had news."""
    from app.telemetry import Event

    board = h.MessageBoard()
    assert board.observe((Event(0.0, "info", "4 robots; robot 0 shown"),)).endswith("shown")
    board.reset()  # the server: tel.scenario changed
    assert board.observe(()) == ""
    assert board.observe((Event(0.1, "planned", "RRTConnect exact: 3.00 m"),)).startswith("✅")


def test_the_status_says_when_the_machine_cannot_keep_the_playback_speed() -> None:
    """At ×8 on a loaded machine the session ran ×4.5 while the status said ×8."""
    from app.ui.gui import status_markdown
    from tests.test_ui_scene import make_telemetry

    meter = h.RateMeter(window=2.0, min_span=0.5)
    assert meter.add(0.0, 10.0, playing=True) is None  # not enough seen yet
    assert meter.add(1.0, 14.5, playing=True) == pytest.approx(4.5)
    assert meter.add(1.1, 0.0, playing=True) is None  # time went back: a reset
    assert meter.add(1.2, 0.1, playing=False) is None
    tel = make_telemetry(playing=True, speed_factor=8.0)
    assert "×8 (×4.5 achieved)" in status_markdown(tel, 4.5)
    assert "achieved" not in status_markdown(tel, 7.6) and "×8" in status_markdown(tel, None)


def test_the_plan_length_shows_without_a_shortest_reference() -> None:
    """A plan from a start in an obstacle's margin has no exact reference (shortest = inf): the
    whole length line vanished, and the folder said nothing of the plan's length."""
    import math

    from app.planning import PlanStage
    from app.ui.gui import plan_stats_markdown
    from tests.test_ui_scene import make_telemetry

    tel = make_telemetry(plan_stage=PlanStage.FINAL, plan_length=4.2, plan_shortest=math.inf)
    assert "**length** 4.20 m · shortest: no exact route from here" in plan_stats_markdown(tel)
    tel = make_telemetry(plan_stage=PlanStage.FINAL, plan_length=4.2, plan_shortest=4.0)
    assert "shortest 4.00 m (×1.050)" in plan_stats_markdown(tel)
    # not computed yet (nan; the worker's reference follows the plan, 0.2 s or a 60 s PRM*'s
    # final stage later): it said no route exists
    tel = make_telemetry(plan_stage=PlanStage.FIRST, plan_length=4.2, plan_shortest=math.nan)
    assert "**length** 4.20 m · shortest: computing…" in plan_stats_markdown(tel)


def test_a_fall_is_no_longer_reached_in_the_path_word() -> None:
    """Pushed off the goal and fallen, Status said "path reached"."""
    from app.telemetry import Event
    from app.ui.gui import path_word

    class Tel:
        path_status = None
        events = (Event(9.0, "reached", "goal 1 reached"), Event(12.0, "fell", "fell at (1, 2)"))

    assert path_word(Tel()) == "none"


def test_a_fall_and_its_advice_in_one_tick_are_both_shown() -> None:
    """The fall's advice (a notice) came in the same snapshot as the fall event and replaced
    it, so "❌ the robot fell" was never seen; a routine event's notice still replaces it."""
    from app.telemetry import Event

    board = h.MessageBoard()
    fell = Event(3.0, "fell", "the robot fell at (8.00, -2.75)")
    text = board.observe([fell], "the robot stands where it fell: Replan now walks on")
    assert text.startswith("❌ the robot fell at (8.00, -2.75)") and "Replan now" in text
    board = h.MessageBoard()
    text = board.observe([Event(3.0, "replanned", "replanned")], "gait change applied")
    assert text == "ℹ️ gait change applied"


@pytest.mark.parametrize("bad", [100.0, 0.1, -3.0, 0.0, 1e300, math.nan, True, "abc", None])
def test_a_push_strength_outside_its_range_is_refused(bad) -> None:
    with pytest.raises(h.UiInputError, match=r"push strength must lie in \[0.25, 6\] N s"):
        h.push_strength(bad)
    assert h.push_strength(6.0) == 6.0 and h.push_strength(0.25) == 0.25


def test_readouts_never_show_minus_zero_and_say_when_nothing_is_measured_yet() -> None:
    from app.ui.gui import balance_markdown, feet_markdown, mm
    from sim.physics.world import Mode

    assert (mm(-0.0004), mm(0.0004), mm(-0.0006), mm(math.nan)) == ("+0", "+0", "-1", "n/a")

    class Tel:
        mode, t, foot_contact, foot_force = Mode.PHYSICS, 0.0, (False, False), (0.0, 0.0)
        balance, balance_flag, stabilise, recorded_balance = None, False, True, None

    assert "not measured yet" in feet_markdown(Tel())
    assert balance_markdown(Tel()).startswith("no balance estimate yet")
    Tel.t = 0.02
    assert "in the air" in feet_markdown(Tel())  # measured: it is
    Tel.mode = Mode.KINEMATIC
    assert balance_markdown(Tel()) == "balance estimate: physics mode only"
    Tel.mode, Tel.recorded_balance, Tel.balance_flag = Mode.PHYSICS, (-0.035, 0.01, -0.0002), True
    text = balance_markdown(Tel())
    assert "loss of balance" in text and "recorded at t 0.02 s" in text
    assert "**margin** -35 mm" in text and "sag +10 lat +0 mm" in text
