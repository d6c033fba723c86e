"""Numeric entry of the target pose and of the selected obstacle: pure handlers, the GUI binding
on a real viser server, and the session applying the edited obstacle."""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser

from app.commands import MoveObstacle, SetTarget
from app.scenario import ObstacleSpec
from app.session import Session
from app.ui import handlers as h
from app.ui.entry import entry_text, obstacle_values, target_values
from tests import test_ui_scene
from tests.test_ui_overlays import BOX
from tests.test_ui_scene import Recorder, build, make_telemetry

server = test_ui_scene.server  # the same real viser server fixture

BOUNDS = h.Bounds(-15.0, 15.0, -10.0, 10.0)


def texts(values: dict[str, float]) -> dict[str, str]:
    """What the inputs show for ``values``."""
    return {k: entry_text(v) for k, v in values.items()}


DISC = ObstacleSpec(kind="disc", x=1.5, y=0.8, radius=0.2)


def test_typed_target_becomes_the_same_command_as_a_drag() -> None:
    cmd = h.target_entry_command(3.5, -2.0, -60.0, BOUNDS, (DISC,))
    drag = h.target_command((3.5, -2.0, 0.0), h.wxyz_from_yaw(math.radians(-60)), BOUNDS, (DISC,))
    assert isinstance(cmd, SetTarget) and cmd == drag
    assert cmd.yaw == pytest.approx(math.radians(-60.0), abs=1e-12)
    assert h.target_entry_command(1e-300, -1e-300, 1e-300, BOUNDS).x == 1e-300


@pytest.mark.parametrize(
    ("x", "y", "yaw", "words"),
    [
        (1e300, 0.0, 0.0, "off the field"),
        (16.0, 0.0, 0.0, "off the field"),
        (0.0, -1e300, 0.0, "off the field"),
        (1.5, 0.8, 0.0, "inside obstacle 0"),
        (0.0, 0.0, 1e300, "yaw must lie in [-360, 360] deg"),
        (0.0, 0.0, -361.0, "yaw must lie in"),
        (math.nan, 0.0, 0.0, "target x is not a finite number"),
        (0.0, math.inf, 0.0, "target y is not a finite number"),
        ("abc", 0.0, 0.0, "target x is not a number"),
    ],
)
def test_bad_typed_target_is_refused_in_one_line(x, y, yaw, words: str) -> None:
    with pytest.raises(h.UiInputError) as e:
        h.target_entry_command(x, y, yaw, BOUNDS, (DISC,))
    msg = str(e.value)
    assert words in msg and "\n" not in msg and len(msg) < 160, msg


def test_typed_obstacle_edits_position_and_shape() -> None:
    obs = (DISC, BOX)
    cmd = h.obstacle_entry_command(0, obs, BOUNDS, {"x": 2.0, "y": -1.0, "radius": 0.35})
    assert cmd == MoveObstacle(index=0, x=2.0, y=-1.0, radius=0.35)
    cmd = h.obstacle_entry_command(
        1, obs, BOUNDS, {"x": -4.0, "y": 3.0, "size_x": 0.5, "size_y": 2.0, "yaw": 90.0}
    )
    assert (cmd.size_x, cmd.size_y) == (0.5, 2.0) and cmd.yaw == pytest.approx(math.pi / 2)
    assert cmd.radius is None
    assert cmd.shape() == {"size_x": 0.5, "size_y": 2.0, "yaw": pytest.approx(math.pi / 2)}


@pytest.mark.parametrize(
    ("index", "values", "words"),
    [
        (None, {"x": 0.0, "y": 0.0, "radius": 0.2}, "select an obstacle first"),
        (5, {"x": 0.0, "y": 0.0, "radius": 0.2}, "no obstacle number 5"),
        (0, {"x": 1e300, "y": 0.0, "radius": 0.2}, "off the field"),
        (0, {"x": 0.0, "y": 3.0, "radius": 1e300}, "outside its allowed range"),
        (0, {"x": 0.0, "y": 3.0, "radius": 0.0}, "outside its allowed range"),
        (0, {"x": 0.0, "y": 3.0, "radius": math.nan}, "not a finite number"),
        (1, {"x": 0.0, "y": 3.0, "size_x": 1e-300, "size_y": 50.0, "yaw": 0.0}, "size_y"),
        (1, {"x": 0.0, "y": 3.0, "size_x": 1.0, "size_y": 1.0, "yaw": 1e300}, "yaw must lie"),
        (0, {"x": 0.1, "y": 0.0, "radius": 0.2}, "would cover the robot"),
        (0, {"x": 5.0, "y": 1.0, "radius": 0.5}, "would cover the target"),
    ],
)
def test_bad_typed_obstacle_is_refused_in_one_line(index, values, words: str) -> None:
    free = h.keep_free((0.0, 0.0, 0.0), (5.5, 1.0, 0.0))
    with pytest.raises(h.UiInputError) as e:
        h.obstacle_entry_command(index, (DISC, BOX), BOUNDS, values, free=free)
    msg = str(e.value)
    assert words in msg and "\n" not in msg and len(msg) < 160, msg


def test_a_dragged_obstacle_gets_the_typed_checks_on_the_robot_and_the_target() -> None:
    """Dragging obstacle 0 onto the robot was accepted (every plan then had an invalid start)
    while typing the same position was refused; both refuse it now, in the same words."""
    free = h.keep_free((0.0, 0.0, 0.0), (5.5, 1.0, 0.0))
    with pytest.raises(h.UiInputError, match="obstacle 0 at .* would cover the robot") as drag:
        h.move_obstacle_command(0, (0.1, 0.0), 2, BOUNDS, obstacle=DISC, free=free)
    with pytest.raises(h.UiInputError) as typed:
        h.obstacle_entry_command(0, (DISC, BOX), BOUNDS, {"x": 0.1, "y": 0.0, "radius": 0.2},
                                 free=free)  # fmt: skip
    assert str(drag.value) == str(typed.value)
    assert h.move_obstacle_command(0, (2.0, 0.0), 2, BOUNDS, obstacle=DISC, free=free) == (
        MoveObstacle(0, 2.0, 0.0)
    )


def test_gui_apply_target_submits_and_a_refusal_restores_the_inputs(
    server: viser.ViserServer,
) -> None:
    rec = Recorder()
    scene, gui = build(server, rec)
    gui.update(rec.tel)
    e = gui.entry
    assert {k: e.target[k].value for k in e.target} == texts(target_values(rec.tel.target))
    e.target["x"].value, e.target["y"].value, e.target["yaw"].value = "4", "-2.5", "45"
    e.apply_target.value = True  # what a click does on the server side
    assert rec.commands[-1] == h.target_entry_command(4.0, -2.5, 45.0, BOUNDS, rec.tel.obstacles)
    n = len(rec.commands)
    e.target["x"].value = "1e300"  # refused: a message, nothing submitted, inputs back
    e.apply_target.value = True
    assert (
        len(rec.commands) == n and "(+1e+300, -2.50) m is off the field" in gui.message_md.content
    )
    assert e.target["x"].value == "3"  # the session's target x (make_telemetry: 3 m ahead)
    rec.tel = make_telemetry(target=np.array([4.0, -2.5, math.radians(45.0)]))
    gui.update(rec.tel)  # the session applied the first one: the inputs show it
    assert (e.target["x"].value, e.target["y"].value, e.target["yaw"].value) == ("4", "-2.5", "45")


def test_a_target_the_planner_refuses_returns_the_inputs_even_if_never_shown(
    server: viser.ViserServer,
) -> None:
    """Async planning can apply and refuse a target between two GUI updates: the session's
    target never changed in any snapshot. The refusal count brings the inputs back to it (they
    kept showing the refused target before)."""
    rec = Recorder()
    _scene, gui = build(server, rec)
    gui.update(rec.tel)
    e = gui.entry
    e.target["x"].value, e.target["y"].value = "2", "0.8"  # in the margin the planner keeps free
    e.apply_target.value = True
    assert isinstance(rec.commands[-1], SetTarget)
    gui.update(rec.tel)  # nothing changed yet: the typed values stay while the command waits
    assert (e.target["x"].value, e.target["y"].value) == ("2", "0.8")
    rec.tel = make_telemetry(target_refusals=1)  # applied and refused since the last update
    gui.update(rec.tel)
    assert {k: e.target[k].value for k in e.target} == texts(target_values(rec.tel.target))


def test_gui_obstacle_inputs_follow_the_selection(server: viser.ViserServer) -> None:
    rec = Recorder()
    rec.tel = make_telemetry(obstacles=(DISC, BOX))
    scene, gui = build(server, rec)
    scene.update(rec.tel)
    e = gui.entry
    gui.update(rec.tel)
    assert not e.apply_obstacle.visible and "click an obstacle" in e.obstacle_md.content
    e.apply_obstacle.value = True
    assert "select an obstacle first" in gui.message_md.content and rec.commands == []
    scene.select_obstacle(1)
    gui.update(rec.tel)
    assert e.apply_obstacle.visible and "obstacle 1" in e.obstacle_md.content
    assert e.obstacle["size_x"].visible and not e.obstacle["radius"].visible
    assert {k: e.obstacle[k].value for k in ("x", "y", "size_x", "size_y", "yaw")} == {
        k: v for k, v in texts(obstacle_values(BOX)).items() if k != "radius"
    }
    e.obstacle["yaw"].value = "10"
    e.apply_obstacle.value = True
    assert rec.commands[-1] == MoveObstacle(
        index=1, x=-3.0, y=2.0, size_x=0.4, size_y=1.5, yaw=math.radians(10.0)
    )
    e.obstacle["size_y"].value = "1e300"
    e.apply_obstacle.value = True
    assert "size_y = 1e+300 is outside" in gui.message_md.content and len(rec.commands) == 1
    assert e.obstacle["size_y"].value == "1.5"  # back to what the session holds


def test_session_applies_an_edited_obstacle_and_refuses_a_bad_one() -> None:
    s = Session.from_name("cross_field", mode="kinematic", planning="sync")
    try:
        before = list(s.obstacles)
        i = next(k for k, o in enumerate(before) if o.kind == "disc" and not o.is_ball)
        s.submit(MoveObstacle(index=i, x=2.0, y=-6.0, radius=0.4))
        s.tick()
        assert (s.obstacles[i].x, s.obstacles[i].y, s.obstacles[i].radius) == (2.0, -6.0, 0.4)
        tel = s.snapshot()
        assert tel.obstacles[i].radius == 0.4
        s.submit(MoveObstacle(index=i, x=0.0, y=-6.0, radius=1e300))
        s.tick()
        assert s.obstacles[i].radius == 0.4 and s.obstacles[i].x == 2.0  # nothing changed
        assert "radius" in s.snapshot().events[-1].message
        assert s.snapshot().events[-1].kind == "error"
    finally:
        s.stop()
