"""PyBullet NAO world and its kinematic twin: standing, sensing, frames, bad input."""

from __future__ import annotations

import math
import os
import pathlib

import numpy as np
import pybullet as pb
import pytest

from sim.gait.params import GaitParams
from sim.gait.types import GaitSample
from sim.physics.client import WorldConfig, rigid_upper_body_urdf
from sim.physics.errors import PhysicsError, WorldClosed
from sim.physics.geometry import (
    convex_hull,
    corners_hull,
    flat_sole_corners,
    signed_distance_inside,
    sole_corners,
)
from sim.physics.sensing import quat_mul
from sim.physics.world import KinematicWorld, World, standing_sample
from sim.robot.errors import RobotError, UnreachablePose
from sim.robot.kinematics import JOINT_INDEX
from sim.robot.model import NAO, NAO_WALK_COM_HEIGHT, REST_POSTURE, SOLE_SIZE
from sim.robot.posture import rot_z
from sim.robot.urdf_gen import URDF_PATH, urdf_text

WEIGHT = NAO.total_mass * 9.81


@pytest.fixture(scope="module")
def standing_run():
    """10 s of standing at a non-trivial pose, every measurement kept, awake all along: asleep
    (World "Standing still") the soles' forces are the last ones solved, one reading of the
    ±5 % per-step jitter, not the solver's ongoing answer this test judges."""
    pose = (1.0, -2.0, 0.7)
    with World(config=WorldConfig(sleep_when_standing=False)) as w:
        first = w.reset(pose)
        s = standing_sample(pose)
        ms = [w.tick(s) for _ in range(int(10.0 / w.params.sample_time))]
    return pose, first, ms


@pytest.mark.physics
def test_stands_ten_seconds_with_cop_inside_support(standing_run) -> None:
    pose, first, ms = standing_run
    assert not any(m.fell for m in ms)
    margins = np.array([signed_distance_inside(m.support_polygon, m.cop) for m in ms])
    print(
        f"\nstanding 10 s: min COP margin inside the support polygon {1e3 * margins.min():.1f} mm"
    )
    assert np.all(margins > 0.0)
    # both soles loaded; the normal forces carry the weight: on average within 1 %, 95 % of the
    # single-step readings within 5 % (the iterative solver's contact impulses jitter per step)
    forces = np.array([m.force_left + m.force_right for m in ms[10:]])
    assert abs(forces.mean() - WEIGHT) < 0.01 * WEIGHT
    assert np.quantile(np.abs(forces - WEIGHT), 0.95) < 0.05 * WEIGHT
    assert np.all(np.abs(forces - WEIGHT) < 0.15 * WEIGHT)
    assert all(m.contact_left and m.contact_right for m in ms[10:])
    last = ms[-1]
    assert np.hypot(last.pose[0] - pose[0], last.pose[1] - pose[1]) < 0.005
    # awake, the yaw creeps (−0.1 to +2.5° in 10 s with the joint targets moved by round-off):
    # a robot standing still sleeps, and holds its yaw (the test below)
    assert last.com[2] == pytest.approx(NAO_WALK_COM_HEIGHT, abs=0.005)
    assert last.tilt < math.radians(1.0)


@pytest.mark.physics
def test_a_robot_standing_still_sleeps_and_does_not_turn_on_the_spot() -> None:
    """World "Standing still": awake, a NAO standing at this pose turned 4.9° in 60 s (3° of
    them between 5 and 30 s); asleep from about 2 s on, it holds its pose to the bit and its
    soles still carry its weight."""
    pose = (1.0, -2.0, 0.7)
    with World() as w:
        w.reset(pose)
        s = standing_sample(pose)
        ms = [w.tick(s) for _ in range(int(30.0 / w.params.sample_time))]
    settled, last = ms[int(5.0 / 0.02)], ms[-1]
    np.testing.assert_array_equal(last.pose, settled.pose)
    assert abs(last.pose[2] - pose[2]) < math.radians(0.5)
    # asleep, the soles' forces are the last solved reading: within the ±5 % per-step jitter of
    # an awake robot's (the test above), both soles loaded
    assert abs(last.force_left + last.force_right - WEIGHT) < 0.05 * WEIGHT
    assert last.contact_left and last.contact_right and min(last.force_left, last.force_right) > 5


@pytest.mark.physics
def test_a_push_wakes_a_sleeping_robot() -> None:
    """A sleeping body leaves Bullet's solver: without the wake a 5 N s push moved the robot
    0.2 mm; awake or woken it falls (a standing NAO falls from about 3.5 N s sideways)."""
    pose = (0.0, 0.0, 0.0)
    with World() as w:
        w.reset(pose)
        s = standing_sample(pose)
        ms = [w.tick(s) for _ in range(int(6.0 / w.params.sample_time))]
        np.testing.assert_array_equal(ms[-1].pose, ms[-50].pose)  # asleep
        w.push(np.array([0.0, 5.0 / 0.05, 0.0]), 0.05)
        assert any(w.tick(s).fell for _ in range(100))


@pytest.mark.physics
def test_a_push_acts_on_a_sleeping_arena_robot_at_once() -> None:
    """An arena skips the sub-steps of a robot asleep under its standing sample, and a push
    acts in them: it was lost (the robot did not move by 0.1 mm), or, once the push woke the
    body, waited on. A robot with a push waiting is not skipped."""
    from sim.physics.arena import Arena
    from sim.physics.ball import BALLS

    pose = (0.0, 0.0, 0.0)
    with Arena(ball=BALLS["robocup3d"], ball_position=(5.0, 5.0)) as a:
        a.add_robot(pose)
        s = standing_sample(pose, a.params)
        for _ in range(int(6.0 / a.params.sample_time)):
            a.tick([s])
        assert a.repeated > 0  # asleep and skipped
        a.robots[0].push(np.array([0.0, 5.0 / 0.05, 0.0]), 0.05)
        ms = [a.tick([s])[0] for _ in range(3)]  # 60 ms: the push's 12 sub-steps have run
        assert not a.robots[0].backend.pushing
        assert any(m.push.any() for m in ms)
        assert any(a.tick([s])[0].fell for _ in range(100))


@pytest.mark.physics
def test_a_walk_is_the_same_with_or_without_sleeping() -> None:
    """Every tick of a walk wakes the robot, and walk() settles for less than Bullet's 2 s
    sleep timeout, so no walk changes."""
    from sim.gait.requests import Rotate, Translate
    from sim.physics.walk import walk

    runs = []
    for sleep in (True, False):
        with World(config=WorldConfig(sleep_when_standing=sleep)) as w:
            r = walk([Rotate(0.5), Translate(0.3)], world=w)
            runs.append(np.array([np.r_[m.pose, m.com, m.joint_angles] for m in r.measurements]))
    assert runs[0].shape == runs[1].shape
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.physics
def test_reset_places_soles_just_above_ground(standing_run) -> None:
    pose, first, _ = standing_run
    assert np.all(first.feet[:, 2] > 0.0) and np.all(first.feet[:, 2] < 0.0005)
    np.testing.assert_allclose(first.pose, pose, atol=1e-4)
    assert first.joint_names == NAO.joint_names
    assert np.linalg.norm(first.base_wxyz) == pytest.approx(1.0)


@pytest.mark.physics
def test_worlds_coexist_and_close_independently() -> None:
    a, b = World(), World()
    try:
        assert a.backend.client != b.backend.client
        ma = a.reset((0.0, 0.0, 0.0))
        mb = b.reset((3.0, 1.0, -1.0))
        a.close()
        with pytest.raises(WorldClosed):
            a.tick(standing_sample())
        m = b.tick(standing_sample((3.0, 1.0, -1.0)))
        np.testing.assert_allclose(m.pose, mb.pose, atol=2e-3)
        assert not np.allclose(ma.pose, mb.pose)
    finally:
        a.close()
        b.close()


def test_kinematic_world_is_the_plan() -> None:
    with KinematicWorld() as w:
        m = w.reset((0.5, 0.5, 0.3))
        np.testing.assert_allclose(m.pose, (0.5, 0.5, 0.3), atol=1e-5)
        np.testing.assert_allclose(m.com, (0.5, 0.5, NAO_WALK_COM_HEIGHT), atol=1e-5)
        np.testing.assert_allclose(m.cop, (0.5, 0.5), atol=1e-12)
        assert m.force_left + m.force_right == pytest.approx(WEIGHT)
        assert len(m.support_polygon) == 4  # both soles side by side: one rectangle hull


def test_kinematic_world_rebases_when_the_plan_frame_jumps() -> None:
    """A new engine at the measured pose restarts its plan frame: the robot must not jump."""
    with KinematicWorld() as w:
        w.reset((2.0, 1.0, 0.5), standing_sample((0.0, 0.0, 0.0)))  # plan frame ≠ field frame
        m1 = w.tick(standing_sample((0.0, 0.0, 0.0)))
        np.testing.assert_allclose(m1.pose, (2.0, 1.0, 0.5), atol=1e-5)
        m2 = w.tick(standing_sample(tuple(m1.pose)))  # a new plan, built at the measured pose
        np.testing.assert_allclose(m2.pose, m1.pose, atol=1e-5)
        np.testing.assert_allclose(w.plan_to_field, (0.0, 0.0, 0.0), atol=1e-5)


def test_bad_input_is_rejected() -> None:
    with KinematicWorld() as w:
        before = w.plan_to_field.copy()
        with pytest.raises(PhysicsError, match="pose"):
            w.reset((math.nan, 0.0, 0.0))
        np.testing.assert_array_equal(w.plan_to_field, before)
        with pytest.raises(PhysicsError, match="GaitSample"):
            w.tick("stand")  # type: ignore[arg-type]
    with KinematicWorld() as w:
        m0 = w.reset((0.0, 0.0, 0.0))
        s = standing_sample()
        far = GaitSample(
            0.02,
            "step",
            "right",
            s.com,
            s.com_vel,
            s.zmp_desired,
            s.zmp_lip,
            np.array([0.5, 0.05, 0.0, 0.0]),
            s.right_foot,
            1,
        )
        with pytest.raises(UnreachablePose, match="left"):
            w.tick(far)
        assert w.time == 0.0
        np.testing.assert_array_equal(w.measure_pose(), m0.pose)
    with pytest.raises(PhysicsError, match="mode"):
        World(mode="quantum")  # type: ignore[arg-type]
    with pytest.raises(PhysicsError, match="time_step"):
        WorldConfig(time_step=0.01)
    with pytest.raises(PhysicsError, match="leg_force"):
        WorldConfig(leg_force=-1.0)
    with pytest.raises(PhysicsError, match="multiple"):
        World(GaitParams(sample_time=0.015), config=WorldConfig(time_step=0.002))
    with pytest.raises(PhysicsError, match="solver"):
        WorldConfig(solver="dantzig")
    with pytest.raises(PhysicsError, match="sleep_when_standing"):
        WorldConfig(sleep_when_standing=1)  # type: ignore[arg-type]
    with pytest.raises(RobotError, match="unknown joints"):
        urdf_text(fixed={"LTail": 0.0})


def _link_frames(body: int, c: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The torso link frame (4×4, from the base's inertial frame) and every other link's
    frame in it, by link name."""
    d = pb.getDynamicsInfo(body, -1, physicsClientId=c)
    pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
    lorn = quat_mul(orn, (-d[4][0], -d[4][1], -d[4][2], d[4][3]))
    r = np.array(pb.getMatrixFromQuaternion(lorn)).reshape(3, 3)
    lpos = np.array(pos) - r @ np.array(d[3])

    def h(p, q) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3] = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
        m[:3, 3] = p
        return m

    torso = h(lpos, lorn)
    frames = {}
    for i in range(pb.getNumJoints(body, physicsClientId=c)):
        st = pb.getLinkState(body, i, computeForwardKinematics=1, physicsClientId=c)
        name = pb.getJointInfo(body, i, physicsClientId=c)[12].decode()
        frames[name] = np.linalg.inv(torso) @ h(st[4], st[5])
    return torso, frames


def _upper_body_inertia(body: int, c: int, upper: set[str]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], COM [m] and inertia about it [kg m²] of the base and the links named
    ``upper``, world frame, summed from PyBullet's own per-link inertial frames."""
    parts = []
    d = pb.getDynamicsInfo(body, -1, physicsClientId=c)
    pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
    parts.append((d[0], np.array(pos), orn, np.array(d[2])))
    for i in range(pb.getNumJoints(body, physicsClientId=c)):
        if pb.getJointInfo(body, i, physicsClientId=c)[12].decode() in upper:
            di = pb.getDynamicsInfo(body, i, physicsClientId=c)
            st = pb.getLinkState(body, i, computeForwardKinematics=1, physicsClientId=c)
            parts.append((di[0], np.array(st[0]), st[1], np.array(di[2])))
    mass = sum(p[0] for p in parts)
    com = sum(p[0] * p[1] for p in parts) / mass
    inertia = np.zeros((3, 3))
    for m, x, q, diag in parts:
        r = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
        dx = x - com
        inertia += r @ np.diag(diag) @ r.T + m * (dx @ dx * np.eye(3) - np.outer(dx, dx))
    return mass, com, inertia


@pytest.mark.physics
def test_rigid_upper_body_is_the_motor_held_model_folded_into_the_torso() -> None:
    """The physics model (arms and head fixed at the rest posture and folded into the torso
    link) is the full URDF posed there: the 12 leg joints remain, all revolute; every leg link
    frame in the torso frame to 1e-9 m / 1e-9 (rotation entries) with the same masses; the
    folded torso's mass, COM (1e-9 m) and inertia tensor (1e-9 kg m²) equal those of the full
    model's torso, arms and head summed from PyBullet's own link inertias (the
    parallel-axis sum of urdf_gen is checked against Bullet's reading of the unfolded file);
    and the physics world reports the arms at exactly the rest angles."""
    cids = [pb.connect(pb.DIRECT) for _ in range(2)]
    try:
        full = pb.loadURDF(
            str(URDF_PATH), flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cids[0]
        )
        rigid = pb.loadURDF(
            str(rigid_upper_body_urdf()),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cids[1],
        )
        upper = set()
        for i in range(pb.getNumJoints(full, physicsClientId=cids[0])):
            info = pb.getJointInfo(full, i, physicsClientId=cids[0])
            if info[1].decode() in REST_POSTURE:
                pb.resetJointState(full, i, REST_POSTURE[info[1].decode()], physicsClientId=cids[0])
                upper.add(info[12].decode())
        n = pb.getNumJoints(rigid, physicsClientId=cids[1])
        infos = [pb.getJointInfo(rigid, i, physicsClientId=cids[1]) for i in range(n)]
        assert n == 12
        assert all(info[2] == pb.JOINT_REVOLUTE for info in infos)
        assert {info[1].decode() for info in infos} == set(JOINT_INDEX) - set(REST_POSTURE)
        torso_full, frames_full = _link_frames(full, cids[0])
        torso_rigid, frames_rigid = _link_frames(rigid, cids[1])
        np.testing.assert_allclose(torso_rigid, torso_full, atol=1e-9)
        assert set(frames_rigid) == set(frames_full) - upper
        for name, frame in frames_rigid.items():
            np.testing.assert_allclose(frame, frames_full[name], atol=1e-9)
        for i, info in enumerate(infos):
            j = next(
                k
                for k in range(pb.getNumJoints(full, physicsClientId=cids[0]))
                if pb.getJointInfo(full, k, physicsClientId=cids[0])[12] == info[12]
            )
            assert pb.getDynamicsInfo(rigid, i, physicsClientId=cids[1])[0] == pytest.approx(
                pb.getDynamicsInfo(full, j, physicsClientId=cids[0])[0]
            )
        m_full, c_full, i_full = _upper_body_inertia(full, cids[0], upper)
        m_rigid, c_rigid, i_rigid = _upper_body_inertia(rigid, cids[1], set())
        assert m_rigid == pytest.approx(m_full, rel=1e-12)
        np.testing.assert_allclose(c_rigid, c_full, atol=1e-9)
        np.testing.assert_allclose(i_rigid, i_full, atol=1e-9)
        assert np.abs(i_rigid - np.diag(np.diag(i_rigid))).max() > 1e-4  # Bullet rotated it
    finally:
        for c in cids:
            pb.disconnect(c)
    with World() as w:
        m = w.tick(standing_sample())
        for name, q in REST_POSTURE.items():
            assert m.joint_angles[JOINT_INDEX[name]] == q


def test_support_geometry() -> None:
    corners = sole_corners(0.0, 0.0, 0.0)
    np.testing.assert_allclose(np.abs(corners), [[0.08, 0.04]] * 4)
    hull = convex_hull(np.vstack([sole_corners(0, 0.05, 0), sole_corners(0, -0.05, 0)]))
    assert len(hull) == 4
    assert signed_distance_inside(hull, np.array([0.0, 0.0])) == pytest.approx(0.08)
    assert signed_distance_inside(hull, np.array([0.1, 0.0])) == pytest.approx(-0.02)
    assert math.isnan(signed_distance_inside(hull, np.array([math.nan, 0.0])))
    rot = sole_corners(1.0, 2.0, math.pi / 2)
    assert signed_distance_inside(convex_hull(rot), np.array([1.0, 2.075])) == pytest.approx(0.005)


def test_rigid_urdf_is_one_shared_file_that_other_processes_reuse(tmp_path) -> None:
    """Processes share one content-named rigid URDF in the temporary folder: a fresh process
    (as a pool or Ray worker is) gets the same path and leaves no folder of its own behind
    (before, every process left a ``nao_rigid_*`` folder: 493 of them after one working day)."""
    import subprocess
    import sys
    import tempfile

    from sim.robot.model import REST_POSTURE as REST

    path = rigid_upper_body_urdf()
    assert path.parent == pathlib.Path(tempfile.gettempdir())
    assert path.read_text(encoding="utf-8") == urdf_text(fixed=REST, merge_fixed=True)
    before = sorted(pathlib.Path(tempfile.gettempdir()).glob("nao_rigid_*"))
    code = "from sim.physics.client import rigid_upper_body_urdf as f; print(f())"
    root = str(pathlib.Path(__file__).resolve().parents[1])  # this checkout, not an install
    env = {**os.environ, "PYTHONPATH": root}
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
        env=env,
    )
    assert out.stdout.strip().splitlines()[-1] == str(path)
    assert sorted(pathlib.Path(tempfile.gettempdir()).glob("nao_rigid_*")) == before


def test_walk_height_ramps_to_a_new_gaits_and_bad_heights_change_nothing():
    """``set_walk_height``: the held COM height moves to the new one at WALK_HEIGHT_RATE (1 mm
    per 20 ms sample, never a jump that would drop the torso), a reset jumps to it, and a height
    outside the gait range (or not a number) is refused with the world unchanged."""
    from sim.physics.world import WALK_HEIGHT_RATE

    p = GaitParams(com_height=0.32)
    with World(p, mode="kinematic") as w:
        s = standing_sample((0.0, 0.0, 0.0), p)
        assert w.reset().com[2] == pytest.approx(NAO_WALK_COM_HEIGHT, abs=1e-4)
        w.set_walk_height(0.24)
        zs = [w.tick(s).com[2] for _ in range(30)]
        steps = np.diff([NAO_WALK_COM_HEIGHT, *zs])
        assert np.all(steps <= 1e-4)  # downwards only (posture tolerance 1e-5 m)
        assert np.max(-steps) == pytest.approx(WALK_HEIGHT_RATE * p.sample_time, abs=2e-5)
        assert zs[-1] == pytest.approx(0.24, abs=1e-4) and w.walk_height == 0.24
        for bad in (0.20, 0.30, math.nan, 1e300, -1e-300, "0.25", True):
            with pytest.raises(PhysicsError, match="walk height"):
                w.set_walk_height(bad)
            assert w.tick(s).com[2] == pytest.approx(0.24, abs=1e-4)
        w.set_walk_height(0.25)
        assert w.reset().com[2] == pytest.approx(0.25, abs=1e-4)


def test_float_sole_geometry_matches_the_matrix_forms() -> None:
    """The float sole corners equal the matrix form corners·R(yaw)ᵀ + (x, y) they replaced to
    1e-12 m (numpy's matmul fuses multiply-adds: 1 ulp apart), on random poses; the hull of the
    soles from floats equals the hull of the stacked corner arrays."""
    rng = np.random.default_rng(12)
    half = np.array([0.5 * SOLE_SIZE[0], 0.5 * SOLE_SIZE[1]])
    unit = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]) * half
    worst = 0.0
    for _ in range(2000):
        x, y, yaw = rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0), rng.uniform(-10.0, 10.0)
        c, s = math.cos(yaw), math.sin(yaw)
        old = unit @ np.array([[c, -s], [s, c]]).T + np.array([x, y])
        worst = max(worst, float(np.max(np.abs(sole_corners(x, y, yaw) - old))))
    assert worst < 1e-12
    for _ in range(200):
        feet = np.c_[rng.uniform(-1, 1, (2, 2)) * 0.1, np.zeros(2), rng.uniform(-3, 3, 2)]
        for which in ([0], [1], [0, 1]):
            stacked = np.vstack([sole_corners(feet[k, 0], feet[k, 1], feet[k, 3]) for k in which])
            hull = corners_hull(flat_sole_corners(feet), which)
            np.testing.assert_allclose(hull, convex_hull(stacked), atol=1e-12)
    assert corners_hull(flat_sole_corners(np.zeros((2, 4))), []).shape == (0, 2)


@pytest.mark.physics
def test_sensor_floats_match_the_matrix_forms() -> None:
    """The measurement's written-out 3×3 products equal the numpy forms they replaced to
    1e-12 (base origin = COM − R·offset [m], gyro = Rᵀω [rad/s], ankle wrench = R·w), on the
    robot put at random orientations and velocities; the ankle wrenches read from the states
    ``measure`` kept equal a fresh PyBullet query exactly."""
    rng = np.random.default_rng(7)
    with World() as w:
        w.reset((0.3, -0.2, 0.4))
        w.foot_wrenches()  # switches the ankle sensors on
        s = standing_sample((0.3, -0.2, 0.4))
        for _ in range(5):
            w.tick(s)
        sensors, b, c = w.backend.sensors, w.body, w.backend.client
        offset, q_local = sensors.layout.base_offset, sensors.layout.base_orn
        r_local = np.array(pb.getMatrixFromQuaternion(q_local)).reshape(3, 3)
        for _ in range(20):
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            pos = rng.uniform(-1.0, 1.0, 3) + (0.0, 0.0, 0.5)
            pb.resetBasePositionAndOrientation(b, pos.tolist(), q.tolist(), physicsClientId=c)
            v, om = rng.normal(size=3), rng.normal(size=3) * 3.0
            pb.resetBaseVelocity(b, v.tolist(), om.tolist(), physicsClientId=c)
            w.tick(s)  # one sample under PyBullet's dynamics from there
            m = w._last_measurement
            p_now, o_now = pb.getBasePositionAndOrientation(b, physicsClientId=c)
            rot = np.array(pb.getMatrixFromQuaternion(o_now)).reshape(3, 3) @ r_local.T
            np.testing.assert_allclose(m.base_position, np.array(p_now) - rot @ offset, atol=1e-12)
            w_now = pb.getBaseVelocity(b, physicsClientId=c)[1]
            np.testing.assert_allclose(m.gyro, rot.T @ np.array(w_now), atol=1e-12)
            cached = w.foot_wrenches()
            sensors.invalidate()
            fresh = w.foot_wrenches()
            np.testing.assert_array_equal(cached, fresh)
            ids = list(sensors.layout.foot_pair)
            states = pb.getLinkStates(b, ids, physicsClientId=c)
            joints = pb.getJointStates(b, ids, physicsClientId=c)
            for k in range(2):
                r = np.array(pb.getMatrixFromQuaternion(states[k][5])).reshape(3, 3)
                jw = np.array(joints[k][2])
                np.testing.assert_allclose(fresh[k], np.r_[r @ jw[:3], r @ jw[3:]], atol=1e-9)
            assert np.any(fresh != 0.0)


def test_posture_warm_start_matches_the_matrix_form() -> None:
    """The world's warm start, the COM in the torso's yaw frame, equals Rz(yaw)ᵀ·(com − base)
    to 1e-12 m on random samples."""
    rng = np.random.default_rng(3)
    w = KinematicWorld()
    for _ in range(50):
        x, y, yaw = rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(-3.0, 3.0)
        p = w._posture(standing_sample((x, y, yaw)))
        old = rot_z(p.base_yaw).T @ (p.com - p.base_position)
        np.testing.assert_allclose(w._com_offset, old, atol=1e-12)


def test_both_modes_run_on_a_world_backend():
    """sim/physics/backends.py: the world hands its robot's mode to one of two back-ends."""
    from sim.physics.backends import KinematicBackend, PhysicsBackend, WorldBackend

    with World() as phys, KinematicWorld() as kin:
        assert isinstance(phys.backend, PhysicsBackend) and isinstance(kin.backend, WorldBackend)
        assert isinstance(kin.backend, KinematicBackend) and isinstance(phys.backend, WorldBackend)
        assert phys.body >= 0 and kin.body == -1
        # the twin accepts a push and ignores it; physics reports the impulse it will apply,
        # force × the 4 ms sub-steps it covers (0.05 s: 12 of them)
        assert kin.push(np.array([10.0, 0.0, 0.0]), 0.05) == 0.0
        assert phys.push(np.array([10.0, 0.0, 0.0]), 0.05) == pytest.approx(10.0 * 12 * 0.004)
        assert kin.foot_wrenches().shape == (2, 6) and not kin.foot_wrenches().any()
