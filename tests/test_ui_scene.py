"""The viser scene and GUI bindings on a real viser server, fed hand-made telemetry values."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import viser
from viser import TransformControlsEvent

from app.commands import (
    AddObstacle,
    Command,
    MoveObstacle,
    Play,
    SetGait,
    SetPlanner,
    SetTarget,
)
from app.errors import InvalidArgument
from app.scenario import ObstacleSpec
from app.telemetry import Telemetry
from app.ui import handlers as h
from app.ui.gui import PlaygroundGui
from app.ui.scene import URDF_PATH, PlaygroundScene, field_bounds, field_geometry
from planner.field import Field
from sim.gait.params import GaitParams
from sim.gait.types import Footstep


def make_telemetry(**changes: object) -> Telemetry:
    """A standing robot at the origin facing +x, target 3 m ahead, one disc obstacle."""
    tel = Telemetry(
        t=0.0,
        mode="kinematic",
        playing=False,
        speed_factor=1.0,
        scenario="cross_field",
        field_kind="robocup3d",
        pose=np.zeros(3),
        base_position=np.array([0.0, 0.0, 0.33]),
        base_wxyz=np.array([1.0, 0.0, 0.0, 0.0]),
        joint_names=(),
        joint_angles=np.zeros(0),
        gait=None,
        com_measured=np.array([0.01, 0.0, 0.26]),
        cop=np.array([np.nan, np.nan]),
        support_polygon=np.zeros((0, 2)),
        target=np.array([3.0, 0.0, 0.0]),
        obstacles=(ObstacleSpec(kind="disc", x=1.5, y=0.8, radius=0.2),),
        path=np.zeros((0, 3)),
        path_status=None,
        plan_requests=(),
        plan_estimated_time=0.0,
        current_request_index=-1,
        footsteps_executed=(),
        footsteps_planned=(),
        com_trail=np.zeros((0, 3)),
        history=np.zeros((0, 9)),
        events=(),
        speed=0.0,
        distance_to_goal=3.0,
        replans=0,
        falls=0,
        last_error="",
        notice="",
        planner_name="RRTConnect",
        planner_time_limit=0.2,
        clearance=0.05,
        auto_replan=True,
    )
    return replace(tel, **changes)


@pytest.fixture
def server():
    srv = viser.ViserServer(host="127.0.0.1", port=8311, verbose=False)
    yield srv
    srv.stop()


class Recorder:
    """The command sink the GUI and scene hand their commands to (stands for Session.submit)."""

    def __init__(self) -> None:
        self.commands: list[Command] = []
        self.tel = make_telemetry()

    def submit(self, cmd: Command) -> None:
        self.commands.append(cmd)


def build(server: viser.ViserServer, rec: Recorder):
    field = Field.robocup3d()
    bounds = field_bounds(field)
    gui: PlaygroundGui | None = None

    def on_target(phase: str, pos: np.ndarray, wxyz: np.ndarray) -> None:
        assert gui is not None
        if phase == "end":
            gui.guarded(lambda _e: h.target_command(pos, wxyz, bounds, rec.tel.obstacles))(None)

    def on_obstacle(i: int, phase: str, pos: np.ndarray) -> None:
        assert gui is not None
        if phase == "end":
            n = len(rec.tel.obstacles)
            gui.guarded(lambda _e: h.move_obstacle_command(i, pos, n, bounds))(None)

    scene = PlaygroundScene(server, field_geometry(field), on_target, on_obstacle)
    gui = PlaygroundGui(
        server,
        submit=rec.submit,
        snapshot=lambda: rec.tel,
        bounds=lambda: bounds,
        gait_base=GaitParams,
        scenarios=("cross_field", "slalom"),
        scenario="cross_field",
        selected_obstacle=lambda: scene.selected_obstacle,
    )
    return scene, gui


def drag(handle: viser.TransformControlsHandle, scene_cb, position, wxyz=(1.0, 0, 0, 0)) -> None:
    """What viser does when a browser drags a gizmo: set its pose, fire start/update/end."""
    handle.position = position
    handle.wxyz = wxyz
    for phase in ("start", "update", "end"):
        scene_cb(TransformControlsEvent(client=None, client_id=None, target=handle, phase=phase))


def test_target_drag_submits_set_target(server: viser.ViserServer) -> None:
    rec = Recorder()
    scene, gui = build(server, rec)
    scene.update(rec.tel)
    drag(scene.target, scene._target_event, (5.0, -2.0, 0.0), h.wxyz_from_yaw(math.pi / 4))
    assert len(rec.commands) == 1
    cmd = rec.commands[0]
    assert isinstance(cmd, SetTarget)
    assert (cmd.x, cmd.y) == pytest.approx((5.0, -2.0), abs=1e-6)
    assert math.degrees(cmd.yaw) == pytest.approx(45.0, abs=1e-4)
    assert gui.ui_message == ""


def test_target_drag_into_obstacle_shows_message_and_submits_nothing(
    server: viser.ViserServer,
) -> None:
    rec = Recorder()
    scene, gui = build(server, rec)
    scene.update(rec.tel)
    drag(scene.target, scene._target_event, (1.5, 0.8, 0.0))
    assert rec.commands == []
    assert "inside obstacle 0" in gui.ui_message
    assert "inside obstacle 0" in gui.message_md.content
    drag(scene.target, scene._target_event, (40.0, 0.0, 0.0))
    assert "off the field" in gui.message_md.content
    assert "inside obstacle" not in gui.message_md.content  # replaced, not stacked


def test_obstacle_drag_and_buttons(server: viser.ViserServer) -> None:
    rec = Recorder()
    scene, gui = build(server, rec)
    scene.update(rec.tel)
    assert not scene.obstacle_gizmo.visible  # no gizmo until an obstacle is clicked
    scene.select_obstacle(0)
    assert scene.obstacle_gizmo.visible and scene.selected_obstacle == 0
    np.testing.assert_allclose(scene.obstacle_gizmo.position, (1.5, 0.8, 0.0))
    drag(scene.obstacle_gizmo, scene.obstacles._on_gizmo, (2.0, 2.0, 0.0))
    assert rec.commands == [MoveObstacle(index=0, x=2.0, y=2.0)]
    assert scene.selected_obstacle == 0
    gui.play.value = True  # what a click does on the server side
    gui.add_obstacle.value = True
    gui.remove_obstacle.value = True
    assert rec.commands[1] == Play()
    assert isinstance(rec.commands[2], AddObstacle)
    assert rec.commands[3].index == 0  # the selected obstacle


def test_gait_slider_change_and_invalid_value(server: viser.ViserServer) -> None:
    rec = Recorder()
    _scene, gui = build(server, rec)
    gui.gait["T_st [s]"].value = 0.3
    gui.flush(math.inf)  # the slider settled
    assert isinstance(rec.commands[-1], SetGait)
    assert rec.commands[-1].params.step_time == pytest.approx(0.3)
    n = len(rec.commands)
    gui.gait["ℓx [m]"].value = 0.5  # beyond the slider's range: refused
    gui.flush(math.inf)  # the slider settled
    assert len(rec.commands) == n
    assert "must lie in" in gui.message_md.content


def test_sliders_stretch_to_show_a_value_beyond_their_extent(server: viser.ViserServer) -> None:
    """T_st 0.8 s and a budget of 5 s lie beyond their sliders (0.6 s, 2 s): the sliders
    stretch to show them (before, they showed 0.6 and 2.0), moving another gait slider keeps
    T_st at 0.8 s, and a gait back inside the extent gives the slider its extent back."""
    rec = Recorder()
    _scene, gui = build(server, rec)
    gait = GaitParams(step_time=0.8)
    gui.sync_controls(make_telemetry(planner_time_limit=5.0, clearance=0.8), gait=gait)
    assert rec.commands == []
    slider = gui.gait["T_st [s]"]
    assert (slider.value, slider.min, slider.max) == (0.8, 0.10, 0.8)
    assert (gui.time_limit.value, gui.time_limit.max) == (5.0, 5.0)
    assert (gui.clearance.value, gui.clearance.max) == (0.8, 0.8)
    gui._gait_base = lambda: gait
    gui.gait["ℓx [m]"].value = 0.05
    gui.flush(math.inf)  # the slider settled
    assert rec.commands[-1].params == replace(gait, max_step_x=0.05)
    gui.sync_controls(make_telemetry(), gait=GaitParams(step_time=0.3))
    assert (slider.value, slider.min, slider.max) == (0.3, 0.10, 0.60)
    assert (gui.time_limit.min, gui.time_limit.max) == h.PLANNER_SLIDERS["time_limit"][1:3]


def test_a_value_the_ui_refuses_returns_to_the_sessions_at_the_next_sync(
    server: viser.ViserServer,
) -> None:
    """A budget of 100 s or a T_st of 5 s typed into a slider's number box is refused; the
    control kept the refused value, and the browser's slider clamped it into its extent on
    blur and sent that (2 s, 0.6 s) as if chosen. The next sync puts the session's back."""
    rec = Recorder()
    _scene, gui = build(server, rec)
    gait = GaitParams()
    gui.sync_controls(rec.tel, gait=gait)
    gui.time_limit.value = 100.0
    gui.flush(math.inf)  # the slider settled
    gui.gait["T_st [s]"].value = 5.0
    gui.flush(math.inf)  # the slider settled
    assert rec.commands == [] and "must lie in" in gui.message_md.content
    gui.sync_controls(rec.tel, gait=gait)
    assert gui.time_limit.value == rec.tel.planner_time_limit
    assert gui.gait["T_st [s]"].value == gait.step_time
    assert rec.commands == []


def test_the_preset_picker_names_the_gait_in_force(server: viser.ViserServer) -> None:
    """It kept showing 'fast' after a slider moved the gait off it (and 'fast' could not be
    picked again); it shows the preset the session's gait is, else '(sliders)'."""
    from app.presets import preset_command
    from app.ui.gui import NO_PRESET

    rec = Recorder()
    _scene, gui = build(server, rec)
    fast = preset_command("fast").params
    gui.sync_controls(rec.tel, gait=fast)
    assert gui.preset.value == "fast"
    gui.sync_controls(rec.tel, gait=replace(fast, step_time=0.3))
    assert gui.preset.value == NO_PRESET and rec.commands == []
    gui.preset.value = "fast"  # picked again: a command
    assert rec.commands[-1].params == fast


def test_a_slider_sends_its_settled_value_only(server: viser.ViserServer) -> None:
    """Viser sends every keystroke of a slider's number box: typing "100" into Budget applied
    1 s, then 10 s, and only 100 was refused (the budget ended at 10 s). A slider's command now
    waits until it has not moved for SLIDER_SETTLE; a drag's many steps are one command."""
    import time

    from app.ui.settle import SLIDER_SETTLE

    rec = Recorder()
    _scene, gui = build(server, rec)
    gui.sync_controls(rec.tel, gait=GaitParams())
    for typed in (1.0, 10.0, 100.0):  # key by key
        gui.time_limit.value = typed
        gui.flush(time.monotonic())  # a frame in between: not settled yet
    assert rec.commands == []
    gui.flush(time.monotonic() + SLIDER_SETTLE)
    assert rec.commands == [] and "Budget [s] must lie in [0.05, 2] on its slider, got 100" in (
        gui.message_md.content
    )
    gui.sync_controls(rec.tel, gait=GaitParams())
    assert gui.time_limit.value == rec.tel.planner_time_limit  # back to the session's 0.2 s
    for v in (0.25, 0.26, 0.27, 0.28):  # a drag over four steps
        gui.gait["T_st [s]"].value = v
    gui.flush(math.inf)
    assert len(rec.commands) == 1 and rec.commands[0].params.step_time == 0.28


def test_internal_error_in_callback_is_shown_not_raised(server: viser.ViserServer) -> None:
    rec = Recorder()
    _scene, gui = build(server, rec)

    def broken(_e: object) -> Command:
        raise RuntimeError("boom")

    gui.guarded(broken)(None)
    assert "internal error" in gui.message_md.content and "boom" in gui.message_md.content


def test_sync_controls_does_not_echo_commands(server: viser.ViserServer) -> None:
    rec = Recorder()
    _scene, gui = build(server, rec)
    gui.sync_controls(
        make_telemetry(planner_name="BIT*", mode="physics", speed_factor=4.0, scenario="slalom"),
        gait=GaitParams(step_time=0.3),
    )
    assert rec.commands == []
    assert gui.planner.value == "BIT*" and gui.mode.value == "physics"
    assert gui.speed.value == "×4" and gui.scenario.value == "slalom"
    assert gui.gait["T_st [s]"].value == pytest.approx(0.3)
    # The user picks another planner; until the session applies it, a sync must not revert it.
    gui.planner.value = "PRM*"
    gui.sync_controls(make_telemetry(planner_name="BIT*", mode="physics", speed_factor=4.0))
    assert gui.planner.value == "PRM*"
    assert rec.commands == [SetPlanner(name="PRM*")]


def test_scene_follows_telemetry_and_footprints_grow_without_rebuilds(
    server: viser.ViserServer,
) -> None:
    rec = Recorder()
    scene, _gui = build(server, rec)
    steps = tuple(
        Footstep("left" if i % 2 else "right", 0.05 * i, 0.05 if i % 2 else -0.05, 0.0, 0.24 * i)
        for i in range(10)
    )
    tel = make_telemetry(
        base_position=np.array([1.0, 2.0, 0.31]),
        base_wxyz=h.wxyz_from_yaw(0.5),
        path=np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.2], [3.0, 0.0, 0.0]]),
        footsteps_executed=steps,
        footsteps_planned=steps[:3],
        com_trail=np.array([[0.0, 0.0, 0.26], [0.05, 0.01, 0.26]]),
        support_polygon=np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.05]]),
        target=np.array([4.0, 1.0, 1.0]),
    )
    scene.update(tel)
    np.testing.assert_allclose(scene.robot_root.position, (1.0, 2.0, 0.31), atol=1e-9)
    np.testing.assert_allclose(scene.target.position, (4.0, 1.0, 0.0), atol=1e-9)
    assert h.yaw_from_wxyz(scene.target.wxyz) == pytest.approx(1.0, abs=1e-6)
    segs = np.asarray(scene.path_line.points)
    assert scene.path_line.visible and segs.shape[1:] == (2, 3)
    # The path in pieces of at most 0.5 m, through the three waypoints, joined end to end.
    assert np.all(np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1) <= 0.5 + 1e-6)
    np.testing.assert_allclose(segs[1:, 0], segs[:-1, 1])
    for wp in ([0.0, 0.0], [1.0, 0.5], [3.0, 0.0]):
        assert np.min(np.linalg.norm(segs[:, 0, :2] - wp, axis=1)) < 1e-6 or np.allclose(
            segs[-1, 1, :2], wp, atol=1e-6
        )
    assert scene.support.points.shape == (3, 2, 3)
    assert np.count_nonzero(scene.feet_done.handle.batched_scales) == 10
    assert scene.feet_done.rebuilds == 0
    many = tuple(replace(steps[0], x=0.01 * i) for i in range(100))
    scene.update(replace(tel, footsteps_executed=many))
    assert scene.feet_done.capacity == 128 and scene.feet_done.rebuilds == 1
    scene.update(replace(tel, footsteps_executed=many[:90]))
    assert scene.feet_done.rebuilds == 1
    assert np.count_nonzero(scene.feet_done.handle.batched_scales) == 90


def test_obstacle_nodes_rebuilt_only_when_the_set_changes(server: viser.ViserServer) -> None:
    rec = Recorder()
    scene, _gui = build(server, rec)
    scene.update(rec.tel)
    first = scene.obstacles.nodes[0]
    moved = (ObstacleSpec(kind="disc", x=-1.0, y=-1.0, radius=0.2),)
    scene.update(make_telemetry(obstacles=moved))
    assert scene.obstacles.nodes[0] is first
    np.testing.assert_allclose(first.position, (-1.0, -1.0, 0.0))
    two = moved + (ObstacleSpec(kind="box", x=3.0, y=3.0, size_x=0.5, size_y=0.3),)
    scene.update(make_telemetry(obstacles=two))
    assert len(scene.obstacles.nodes) == 2


def test_robot_urdf_is_shown_when_the_model_exists(server: viser.ViserServer) -> None:
    if not URDF_PATH.exists():
        pytest.fail(f"{URDF_PATH} is missing: the browser cannot show the robot")
    rec = Recorder()
    scene, _gui = build(server, rec)
    assert scene.urdf is not None
    names = scene._urdf_joints
    assert len(names) >= 12
    scene.update(make_telemetry(joint_names=names, joint_angles=np.full(len(names), 0.1)))


def test_current_request_is_highlighted_as_a_leg_or_a_turn_arc(server: viser.ViserServer) -> None:
    scene, _gui = build(server, Recorder())
    scene.update(make_telemetry())
    assert not scene.current_request.visible
    walk = np.array([[0.0, 0.0, 0.0], [1.2, 0.5, 0.0]])
    scene.update(make_telemetry(current_request_span=walk, current_request_index=0))
    assert scene.current_request.visible
    pts = np.asarray(scene.current_request.points).reshape(-1, 3)
    np.testing.assert_allclose(pts[0, :2], (0.0, 0.0), atol=1e-6)
    np.testing.assert_allclose(pts[-1, :2], (1.2, 0.5), atol=1e-6)
    turn = np.array([[2.0, 1.0, 0.0], [2.0, 1.0, math.pi / 2]])
    scene.update(make_telemetry(current_request_span=turn, current_request_index=1))
    pts = np.asarray(scene.current_request.points).reshape(-1, 3)
    r = np.hypot(pts[:, 0] - 2.0, pts[:, 1] - 1.0)
    np.testing.assert_allclose(r, 0.3, atol=1e-6)  # an arc about the turning robot
    end = math.atan2(pts[-1, 1] - 1.0, pts[-1, 0] - 2.0)
    assert end == pytest.approx(math.pi / 2, abs=1e-6)  # sweeping to the new heading


def _frame_matrix(frame: viser.FrameHandle) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = viser.transforms.SO3(np.asarray(frame.wxyz, dtype=float)).as_matrix()
    t[:3, 3] = np.asarray(frame.position, dtype=float)
    return t


def test_robot_link_frames_match_yourdfpy_and_the_project_fk(server: viser.ViserServer) -> None:
    """The direct poser shows what ViserUrdf.update_cfg (yourdfpy FK) and sim.robot's
    link_poses give, for random joint vectors inside the limits; unchanged joints are not
    re-sent."""
    from sim.robot.kinematics import link_poses

    scene, _gui = build(server, Recorder())
    assert scene.urdf is not None and scene.poser is not None
    assert scene.poser.fast  # frames after the first are sent by app.ui.scene.send_pose
    robot = scene.urdf._urdf
    joints = list(robot.joint_map.values())
    names = scene._urdf_joints
    limits = scene.urdf.get_actuated_joint_limits()
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = np.array([rng.uniform(*limits[n]) for n in names])
        scene.update(make_telemetry(joint_names=names, joint_angles=q))
        robot.update_cfg(q)
        poses = {joints[0].parent: np.eye(4)}
        for jt, frame in zip(joints, scene.poser.frames, strict=True):
            shown = _frame_matrix(frame)
            np.testing.assert_allclose(shown, robot.get_transform(jt.child, jt.parent), atol=1e-9)
            poses[jt.child] = poses[jt.parent] @ shown
        fk = link_poses(dict(zip(names, q, strict=True)))
        for link, pose in fk.items():  # the URDF's numbers carry 10 significant digits
            np.testing.assert_allclose(poses[link], pose, atol=1e-8, err_msg=link)
    # Unchanged angles send nothing; a moved joint re-sends exactly its frame.
    assert scene.poser.update(q) == 0
    q2 = q.copy()
    q2[names.index("LKneePitch")] += 0.1
    assert scene.poser.update(q2) == 1
    robot.update_cfg(q2)
    knee = next(i for i, jt in enumerate(joints) if jt.name == "LKneePitch")
    np.testing.assert_allclose(
        _frame_matrix(scene.poser.frames[knee]),
        robot.get_transform(joints[knee].child, joints[knee].parent),
        atol=1e-9,
    )
    with pytest.raises(InvalidArgument, match="finite joint values"):
        scene.poser.update(np.full(len(names) - 1, 0.1))


def test_unchanged_footprints_and_path_are_not_resent(server: viser.ViserServer) -> None:
    scene, _gui = build(server, Recorder())
    steps = tuple(Footstep("left", 0.1 * i, 0.05, 0.0, 0.24 * i, executed=True) for i in range(5))
    tel = make_telemetry(
        footsteps_executed=steps, path=np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    )
    scene.update(tel)
    uploads = scene.feet_done.uploads
    points = scene.path_line.points.copy()
    scene.update(replace(tel, t=0.02, footsteps_executed=tuple(replace(s) for s in steps)))
    assert scene.feet_done.uploads == uploads  # equal content, new objects: nothing sent
    more = steps + (Footstep("right", 0.6, -0.05, 0.0, 1.2, executed=True),)
    scene.update(replace(tel, footsteps_executed=more, path=np.array([[0, 0, 0], [2.0, 1, 0]])))
    assert scene.feet_done.uploads == uploads + 1
    assert np.count_nonzero(scene.feet_done.handle.batched_scales) == 6
    assert not np.array_equal(scene.path_line.points, points)
    np.testing.assert_allclose(scene.path_line.points[-1, 1], (2.0, 1.0, 0.02), atol=1e-6)


def test_com_trail_is_bounded_and_ends_at_the_newest_sample(server: viser.ViserServer) -> None:
    from app.ui.scene import TRAIL_POINTS

    scene, _gui = build(server, Recorder())
    t = np.linspace(0.0, 3.0, 1500)
    trail = np.column_stack([0.2 * t, 0.03 * np.sin(8.0 * t), np.full(t.shape, 0.26)])
    scene.update(make_telemetry(com_trail=trail))
    segs = np.asarray(scene.com_trail.points)
    assert scene.com_trail.visible and segs.shape[0] <= TRAIL_POINTS - 1
    np.testing.assert_allclose(segs[-1, 1], trail[-1], atol=1e-6)  # float32 on the wire
    np.testing.assert_allclose(segs[1:, 0], segs[:-1, 1])  # one connected polyline


def test_refused_drags_snap_back_and_accepted_ones_wait_for_the_session(
    server: viser.ViserServer,
) -> None:
    rec = Recorder()
    scene, gui = build(server, rec)
    scene.update(rec.tel)  # target (3, 0, 0), obstacle 0 at (1.5, 0.8)
    drag(scene.target, scene._target_event, (1.5, 0.8, 0.0))  # into the obstacle: refused
    scene.update(rec.tel)
    np.testing.assert_allclose(scene.target.position, (3.0, 0.0, 0.0), atol=1e-9)
    drag(scene.target, scene._target_event, (5.0, -1.0, 0.0))  # accepted, still queued
    scene.update(rec.tel)
    np.testing.assert_allclose(scene.target.position, (5.0, -1.0, 0.0), atol=1e-9)
    rec.tel = make_telemetry(target=np.array([5.0, -1.0, 0.0]))  # the session applied it
    scene.update(rec.tel)
    np.testing.assert_allclose(scene.target.position, (5.0, -1.0, 0.0), atol=1e-9)
    assert gui.message_md.content == ""  # the refusal went away with the accepted drag

    scene.select_obstacle(0)
    drag(scene.obstacle_gizmo, scene.obstacles._on_gizmo, (40.0, 0.0, 0.0))  # off the field
    assert "off the field" in gui.message_md.content
    scene.update(rec.tel)
    np.testing.assert_allclose(scene.obstacle_gizmo.position, (1.5, 0.8, 0.0), atol=1e-9)
    np.testing.assert_allclose(scene.obstacles.nodes[0].position, (1.5, 0.8, 0.0), atol=1e-9)
    drag(scene.obstacle_gizmo, scene.obstacles._on_gizmo, (0.1, 0.0, 0.0))  # onto the robot
    scene.update(rec.tel)  # the scene refuses it as the server does: it snaps back at once
    np.testing.assert_allclose(scene.obstacle_gizmo.position, (1.5, 0.8, 0.0), atol=1e-9)


def test_removing_or_reloading_clears_the_obstacle_selection(server: viser.ViserServer) -> None:
    """The selection is an index: after obstacle 0 is removed it named the next obstacle (the
    gizmo jumped to it and a second Remove took it), and it outlived a scenario load."""
    rec = Recorder()
    two = (*make_telemetry().obstacles, ObstacleSpec(kind="disc", x=-4.0, y=2.0, radius=0.3))
    rec.tel = make_telemetry(obstacles=two)
    scene, _gui = build(server, rec)
    scene.update(rec.tel)
    scene.select_obstacle(0)
    rec.tel = make_telemetry(obstacles=two[1:])  # obstacle 0 removed
    scene.update(rec.tel)
    assert scene.selected_obstacle is None and not scene.obstacle_gizmo.visible
    scene.select_obstacle(0)
    moved = make_telemetry(obstacles=(replace(two[1], x=-3.0),))  # a move keeps it selected
    scene.update(moved)
    assert scene.selected_obstacle == 0
    scene.update(replace(moved, scenario="slalom"))
    assert scene.selected_obstacle is None


def test_layers_hide_from_the_gui_and_markers_lie_on_the_soles(
    server: viser.ViserServer,
) -> None:
    from app.ui.scene import LAYERS, SOLE_TOP

    scene, gui = build(server, Recorder())
    assert set(gui.layer_boxes) == set(LAYERS) == set(scene.layers)
    gui.layer_boxes["cop"].value = False
    assert not scene.layers["cop"].visible and scene.layers["zmp_des"].visible
    scene.update(make_telemetry(cop=np.array([0.02, 0.05])))
    z = scene.markers["cop"].position[2]
    assert scene.markers["cop"].visible and SOLE_TOP <= z < SOLE_TOP + 0.01


def test_legend_colours_are_the_scene_colours() -> None:
    from app.ui.gui import legend_markdown
    from app.ui.scene import COLOR

    legend = legend_markdown()
    for key in ("left_done", "left_plan", "right_done", "right_plan", "support", "path"):
        assert "#{:02x}{:02x}{:02x}".format(*COLOR[key]) in legend, key
    assert COLOR["support"] != COLOR["next_waypoint"]  # the support polygon is not yellow


def test_urdf_poser_frames_equal_the_urdf_forward_kinematics(server: viser.ViserServer) -> None:
    """The scene poses the NAO's joint frames itself (origin ⊗ joint rotation, viser's SO3):
    every frame's transform relative to its parent link equals yourdfpy's forward kinematics of
    the same joint vector to 1e-9, for seeded random joint vectors inside ±2 rad."""
    from viser.extras import ViserUrdf

    from app.ui.scene import UrdfPoser

    urdf = ViserUrdf(server, URDF_PATH, root_node_name="/poser_check")
    poser = UrdfPoser(urdf)
    robot = urdf._urdf  # noqa: SLF001 - the model the poser reads
    joints = list(robot.joint_map.values())
    rng = np.random.default_rng(7)
    for _ in range(5):
        cfg = rng.uniform(-2.0, 2.0, poser.dof)
        wxyz, xyz = poser.transforms(cfg)
        robot.update_cfg(cfg)
        for i, jt in enumerate(joints):
            want = robot.get_transform(jt.child, jt.parent)
            got = viser.transforms.SE3.from_rotation_and_translation(
                viser.transforms.SO3(wxyz[i]), xyz[i]
            ).as_matrix()
            np.testing.assert_allclose(got, want, atol=1e-9, err_msg=jt.name)


def test_camera_presets_are_an_enum_and_an_unknown_one_is_refused_by_name(
    server: viser.ViserServer,
) -> None:
    from app.ui import camera as cam
    from app.ui.viewer import CAMERA_BUTTONS, Viewer

    viewer = Viewer.of(server)
    lens = cam.Lens.for_canvas(1440.0, 900.0)
    assert set(CAMERA_BUTTONS.values()) == set(cam.Preset)
    # a preset's plain name is the preset: the same view
    field = viewer.view(cam.Preset.FIELD, lens)
    same = viewer.view("field", lens)
    assert np.array_equal(field.position, same.position)
    assert np.array_equal(field.look_at, same.look_at)
    with pytest.raises(InvalidArgument, match="unknown camera preset 'zoom'; choose one of over"):
        viewer.view("zoom", lens)


def test_a_match_greys_out_what_it_refuses_and_a_robot_session_gets_it_back(
    server: viser.ViserServer,
) -> None:
    from app.telemetry import RobotView

    rec = Recorder()
    rec.tel = make_telemetry(mode="physics")
    scene, gui = build(server, rec)
    refused = gui.match_refused_controls()
    push = gui.physics_only_controls()
    assert len(refused) == 14 and len(push) == 3 and not any(c.disabled for c in refused)
    zero = np.zeros(3)
    robot = RobotView(0, "blue", "player", "approach", zero, zero, np.r_[1.0, zero], np.zeros(25))
    match = replace(rec.tel, robots=(robot,))
    gui.sync_controls(match)
    scene.update(match)
    assert all(c.disabled for c in refused)
    # the target shows the shown robot's goal with nothing to drag
    t = scene.target
    assert t.active_axes == (False, False, False) and t.disable_rotations and t.disable_sliders
    # what a match takes stays usable: play, mode, scenario, the gait, the ball's inputs
    kept = [gui.play, gui.mode, gui.scenario, gui.preset, gui.stabilise, *gui.gait.values()]
    assert not any(c.disabled for c in [*kept, *gui.entry.obstacle.values()])
    gui.sync_controls(rec.tel)  # a one-robot scenario loaded again
    scene.update(rec.tel)
    assert not any(c.disabled for c in refused)
    assert t.active_axes == (True, True, False) and not t.disable_rotations
    # kinematic mode greys out the push alone (a push needs physics), and physics gives it back
    gui.sync_controls(replace(rec.tel, mode="kinematic"))
    assert [c.disabled for c in refused] == [c in push for c in refused]
    assert not gui.stabilise.disabled  # the switch is kept for the next physics walk
    gui.sync_controls(rec.tel)
    assert not any(c.disabled for c in refused)
