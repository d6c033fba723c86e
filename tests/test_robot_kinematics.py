"""NAO leg kinematics: FK∘IK identity, joint limits, reach of the walking workspace."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.gait.params import GaitParams
from sim.robot.errors import RobotError, UnreachablePose
from sim.robot.kinematics import (
    LEG_INDEX,
    com_position,
    leg_fk,
    leg_ik,
    leg_ik_floats,
    legs_com,
    link_poses,
)
from sim.robot.model import (
    FOOT_HEIGHT,
    LEG_JOINT_SUFFIXES,
    LEG_JOINTS,
    NAO,
    NAO_WALK_COM_HEIGHT,
    REST_POSTURE,
    SOLE_SIZE,
)
from sim.robot.posture import _foot_frame, ankle_pose, rot_z, solve_posture

SIDES = st.sampled_from(["left", "right"])


def _limits(side: str) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([NAO.joint(n).lower for n in LEG_JOINTS[side]])
    hi = np.array([NAO.joint(n).upper for n in LEG_JOINTS[side]])
    return lo, hi


def _pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(position error [m], rotation angle error [rad]) between two 4×4 poses."""
    dp = float(np.linalg.norm(a[:3, 3] - b[:3, 3]))
    c = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1.0) / 2.0
    return dp, math.acos(max(-1.0, min(1.0, c)))


@settings(max_examples=300, deadline=None)
@given(side=SIDES, u=st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6))
def test_ik_inverts_fk_over_the_joint_box(side: str, u: list[float]) -> None:
    lo, hi = _limits(side)
    lo[3] = 0.02  # the closed form returns the knee-forward branch (q4 > 0)
    q = lo + np.array(u) * (hi - lo)
    pose = leg_fk(side, q)
    q2 = leg_ik(side, pose)
    dp, da = _pose_error(leg_fk(side, q2), pose)
    assert dp <= 1e-6 and da <= 1e-6
    assert np.all(q2 >= lo - 1e-9) and np.all(q2 <= hi + 1e-9)
    np.testing.assert_allclose(q2, q, atol=1e-6)


@settings(max_examples=200, deadline=None)
@given(
    side=SIDES,
    x=st.floats(-0.07, 0.07),
    dy=st.floats(-0.01, 0.04),
    lift=st.floats(0.0, 0.03),
    yaw_deg=st.floats(-25.0, 25.0),
)
def test_walking_workspace_is_reachable_with_yaw(
    side: str, x: float, dy: float, lift: float, yaw_deg: float
) -> None:
    """Foot poses of a walk (step ≤ 7 cm, lift ≤ 3 cm, yaw ±25° to the torso) at walk height."""
    s = 1.0 if side == "left" else -1.0
    standing = solve_posture(
        np.array([0.0, 0.0, NAO_WALK_COM_HEIGHT]),
        np.array([0.0, 0.05, 0.0, 0.0]),
        np.array([0.0, -0.05, 0.0, 0.0]),
    )
    torso = np.eye(4)
    torso[:3, 3] = standing.base_position
    foot = ankle_pose(np.array([x, s * (0.05 + dy), lift, math.radians(yaw_deg)]))
    pose = np.linalg.inv(torso) @ foot
    q = leg_ik(side, pose)
    dp, da = _pose_error(leg_fk(side, q), pose)
    assert dp <= 1e-6 and da <= 1e-6


def test_rotation_step_feet_40deg_apart_are_reachable() -> None:
    """Each foot ±20° from the torso (a 40° turn step) with the swing foot lifted and ahead."""
    p = solve_posture(
        np.array([0.0, 0.0, NAO_WALK_COM_HEIGHT]),
        np.array([0.03, 0.06, 0.02, math.radians(20.0)]),
        np.array([-0.01, -0.05, 0.0, math.radians(-20.0)]),
    )
    assert p.com_error < 1e-5
    assert p.base_yaw == pytest.approx(0.0, abs=1e-12)


def test_unreachable_poses_raise_named_error() -> None:
    far = np.eye(4)
    far[:3, 3] = (0.0, 0.05, -0.40)  # hip–ankle distance beyond thigh + tibia
    with pytest.raises(UnreachablePose, match="distance"):
        leg_ik("left", far)
    twisted = np.eye(4)
    twisted[:3, :3] = rot_z(math.radians(-60.0))  # left toe 60° inwards: HipYawPitch limit
    twisted[:3, 3] = (0.0, 0.05, -0.26)
    with pytest.raises(UnreachablePose, match="LHipYawPitch"):
        leg_ik("left", twisted)


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("b", [0.0, math.pi])
def test_hip_gimbal_pose_is_refused_naming_hip_roll(side: str, b: float) -> None:
    """HipRoll = τ (or τ ± π) puts HipYawPitch and HipPitch on one axis: the Y–X–Y angles have no
    sin b to divide by. Both legs' HipRoll limits exclude it, so the pose is refused by name
    (before: ZeroDivisionError, e.g. the right ankle at (−0.04, 0.09, −0.225) m, sole level)."""
    axis = NAO.joint(LEG_JOINTS[side][0]).axis  # HipYawPitch: Rx(τ)ŷ = (0, cos τ, sin τ)
    tau = math.atan2(axis[2], axis[1])
    q = np.array([0.2, math.atan2(math.sin(tau + b), math.cos(tau + b)), -0.3, 0.8, -0.4, 0.1])
    with pytest.raises(UnreachablePose, match="HipRoll"):
        leg_ik(side, leg_fk(side, q))
    level = np.eye(4)
    level[:3, 3] = (-0.04, 0.09 if side == "right" else -0.09, -0.225)
    with pytest.raises(UnreachablePose, match="HipRoll"):
        leg_ik(side, level)


@pytest.mark.parametrize("side", ["left", "right"])
def test_no_crossover_step_is_in_reach(side: str) -> None:
    """The swing ankle cannot pass the stance sole: with the stance sole centred at ±a
    (a = 0.05 m, half the default ``foot_spacing``) a crossing foot lies at least a sole width
    (0.08 m) beyond it. No level-sole ankle pose there is reachable at any height from straight
    legs to the deepest crouch (ankle 0.29–0.20 m below the torso), 12 cm fore and aft, yaw
    ±0.8 rad; the same grid at the walk's own ±a reaches. (Measured: the ankle gets at most
    5.2 cm across the midline, HipYawPitch at its limit.) The capture bounds J* and J₂ of
    sim/balance/bench.py rest on this."""
    s = 1.0 if side == "left" else -1.0  # the swing side; the stance foot is at −s·a
    a, width = 0.5 * GaitParams().foot_spacing, SOLE_SIZE[1]
    grid = [
        (x, z, yaw)
        for x in np.arange(-0.12, 0.121, 0.03)
        for z in np.arange(-0.29, -0.199, 0.01)
        for yaw in np.arange(-0.8, 0.81, 0.2)
    ]

    def reachable(y: float, x: float, z: float, yaw: float) -> bool:
        pose = np.eye(4)
        pose[:3, :3] = rot_z(yaw)[:3, :3]
        pose[:3, 3] = (x, y, z)
        try:
            leg_ik(side, pose)
        except UnreachablePose:
            return False
        return True

    crossing = np.arange(a + width, a + width + 0.041, 0.01)
    assert not any(reachable(-s * y, *g) for y in crossing for g in grid)
    assert sum(reachable(s * a, *g) for g in grid) > 0.1 * len(grid)


@settings(max_examples=300, deadline=None)
@given(
    side=SIDES,
    joint=st.sampled_from(["HipRoll", "AnkleRoll"]),
    excess=st.floats(0.02, 0.4),
    outward=st.booleans(),
    knee=st.floats(0.2, 1.2),
)
def test_pose_beyond_a_roll_limit_is_refused_naming_that_joint(
    side: str, joint: str, excess: float, outward: bool, knee: float
) -> None:
    """A leg rolled past its HipRoll or AnkleRoll limit is refused naming that joint.

    The closed form has two branches at the ankle (AnkleRoll and AnkleRoll + π) and two at the
    hip (Y–X–Y Euler angles, HipYawPitch and HipYawPitch + π). When the pose is out of reach the
    IK keeps the branch nearer zero, so the message names the joint that limits the pose, not a
    HipYawPitch of ±π (before: 37 of 50 random-gait refusals read ``HipYawPitch = ±3.1416``).
    """
    lo, hi = _limits(side)
    k = {name: j for j, name in enumerate(LEG_JOINT_SUFFIXES)}
    q = np.zeros(6)
    q[k["KneePitch"]] = knee
    q[k["HipPitch"]] = -knee / 2.0
    q[k["AnklePitch"]] = -knee / 2.0
    i = k[joint]
    q[i] = hi[i] + excess if outward else lo[i] - excess
    with pytest.raises(UnreachablePose, match=joint) as err:
        leg_ik(side, leg_fk(side, q))
    assert "HipYawPitch" not in str(err.value)


@settings(max_examples=200, deadline=None)
@given(
    side=SIDES,
    joint=st.sampled_from(["KneePitch", "AnklePitch", "HipPitch"]),
    excess=st.floats(1e-6, 0.02),
    below=st.booleans(),
)
def test_limit_slack_clamps_onto_the_limit_only_within_it(
    side: str, joint: str, excess: float, below: bool
) -> None:
    """``slack`` puts an angle at most that far past its limit onto the limit and refuses one
    further past; without slack (the plan's check) every overshoot is refused. (A knee below
    its lower limit bends the other way, which the closed form's q4 ≥ 0 branch cannot express:
    only its upper limit is tried.)"""
    below = below and joint != "KneePitch"
    lo, hi = _limits(side)
    k = {name: j for j, name in enumerate(LEG_JOINT_SUFFIXES)}
    q = np.array([0.0, 0.0, -0.5, 1.0, -0.5, 0.0])
    i = k[joint]
    q[i] = lo[i] - excess if below else hi[i] + excess
    pose = leg_fk(side, q)
    rot, pos = pose[:3, :3].ravel().tolist(), pose[:3, 3].tolist()
    slack = 0.005
    with pytest.raises(UnreachablePose, match=joint):
        leg_ik_floats(side, rot, pos)
    if excess > slack + 1e-9:
        with pytest.raises(UnreachablePose, match=joint):
            leg_ik_floats(side, rot, pos, slack)
        return
    if excess < slack - 1e-9:
        got = np.array(leg_ik_floats(side, rot, pos, slack))
        want = np.clip(q, lo, hi)
        assert np.all((got >= lo) & (got <= hi))
        np.testing.assert_allclose(got, want, atol=1e-9)  # only that joint moved, onto its limit


def test_limit_slack_changes_nothing_inside_the_limits() -> None:
    q = np.array([0.1, 0.05, -0.4, 0.9, -0.45, -0.03])
    pose = leg_fk("left", q)
    rot, pos = pose[:3, :3].ravel().tolist(), pose[:3, 3].tolist()
    assert leg_ik_floats("left", rot, pos, 0.005) == leg_ik_floats("left", rot, pos)


def test_bad_input_gives_value_error() -> None:
    with pytest.raises(RobotError, match="side"):
        leg_ik("middle", np.eye(4))
    with pytest.raises(RobotError, match="4x4"):
        leg_ik("left", np.eye(3))
    bad = np.eye(4)
    bad[0, 3] = math.nan
    with pytest.raises(RobotError, match="finite"):
        leg_ik("left", bad)
    with pytest.raises(RobotError, match="6 finite"):
        leg_fk("left", [0.0] * 5)


def test_zero_pose_is_the_nominal_leg() -> None:
    """q = 0: ankle straight below the hip, HipOffsetY/Z + thigh + tibia (NAO docs)."""
    for side, s in (("left", 1.0), ("right", -1.0)):
        t = leg_fk(side, np.zeros(6))
        np.testing.assert_allclose(t[:3, 3], [0.0, s * 0.05, -(0.085 + 0.100 + 0.1029)], atol=1e-12)
        np.testing.assert_allclose(t[:3, :3], np.eye(3), atol=1e-12)


def test_hip_yaw_pitch_axis_is_tilted_45_degrees_and_mirrored() -> None:
    """Same HipYawPitch angle on both legs yaws the feet symmetrically inwards (real NAO motor)."""
    q = np.zeros(6)
    q[0] = 0.3
    left, right = leg_fk("left", q), leg_fk("right", q)
    yaw_l = math.atan2(left[1, 0], left[0, 0])
    yaw_r = math.atan2(right[1, 0], right[0, 0])
    assert yaw_l < 0.0 < yaw_r
    assert yaw_l == pytest.approx(-yaw_r, abs=1e-12)
    for side, uz in (("left", -1.0), ("right", 1.0)):
        axis = NAO.joint(LEG_JOINTS[side][0]).axis
        np.testing.assert_allclose(axis, [0.0, math.sqrt(0.5), uz * math.sqrt(0.5)], atol=1e-12)


def test_fast_com_equals_full_com() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = {k: v for k, v in REST_POSTURE.items()}
        ql, qr = rng.uniform(-0.3, 0.3, 6), rng.uniform(-0.3, 0.3, 6)
        q.update(zip(LEG_JOINTS["left"], ql, strict=True))
        q.update(zip(LEG_JOINTS["right"], qr, strict=True))
        np.testing.assert_allclose(legs_com(ql, qr), com_position(q), atol=1e-12)


def test_posture_places_model_com_on_the_lip_com() -> None:
    com = np.array([0.4, -0.2, NAO_WALK_COM_HEIGHT])
    yaw = 1.0
    r = rot_z(yaw)
    lf = np.r_[com[:2] + (r @ [0.03, 0.06, 0.0])[:2], 0.015, yaw + 0.2]
    rf = np.r_[com[:2] + (r @ [-0.02, -0.05, 0.0])[:2], 0.0, yaw - 0.2]
    p = solve_posture(com, lf, rf)
    assert p.com_error <= 1e-6
    assert p.base_yaw == pytest.approx(yaw, abs=1e-12)
    # independent check through the generic FK of every link
    torso = np.eye(4)
    torso[:3, :3] = rot_z(p.base_yaw)
    torso[:3, 3] = p.base_position
    q = {n: float(v) for n, v in zip(NAO.joint_names, p.joint_angles, strict=True)}
    np.testing.assert_allclose(torso[:3, :3] @ com_position(q) + torso[:3, 3], com, atol=1e-6)
    for side, f in (("left", lf), ("right", rf)):
        sole = torso @ link_poses(q)[f"{side[0].upper()}Foot"]
        np.testing.assert_allclose(sole[:3, 3], [f[0], f[1], f[2] + FOOT_HEIGHT], atol=1e-6)
        assert math.atan2(sole[1, 0], sole[0, 0]) == pytest.approx(f[3], abs=1e-6)
    assert set(LEG_INDEX) == {"left", "right"}


def test_posture_with_tilted_soles_places_the_ankle_frames_exactly() -> None:
    """The float fast path of the posture solver (tilted soles: Rz·Ry·Rx written out) agrees
    with the 4x4 ankle frames of ``ankle_pose`` through the generic FK of every link."""
    com = np.array([0.1, 0.05, NAO_WALK_COM_HEIGHT])
    lf = np.array([0.12, 0.1, 0.01, 0.3])
    rf = np.array([0.08, 0.0, 0.0, 0.1])
    tilt = np.array([[0.04, -0.06], [-0.03, 0.05]])
    p = solve_posture(com, lf, rf, foot_tilt=tilt, tol=1e-9, max_iterations=10)
    assert p.com_error <= 1e-9
    torso = np.eye(4)
    torso[:3, :3] = rot_z(p.base_yaw)
    torso[:3, 3] = p.base_position
    q = {n: float(v) for n, v in zip(NAO.joint_names, p.joint_angles, strict=True)}
    for k, (side, f) in enumerate((("left", lf), ("right", rf))):
        ankle = torso @ link_poses(q)[f"{side[0].upper()}Foot"]
        np.testing.assert_allclose(ankle, ankle_pose(f, tuple(tilt[k])), atol=1e-12)


def test_float_foot_frame_matches_ankle_pose() -> None:
    """The posture solver's written-out ankle frame (and ``ankle_pose``, its 4x4 form) equals
    the matrix product Rz(yaw)·Ry(pitch)·Rx(roll) with the ankle FOOT_HEIGHT above the sole to
    1e-12 (numpy's products fuse multiply-adds: 1 ulp apart) on random feet and sole tilts,
    exactly for flat soles; malformed feet are refused alike."""
    rng = np.random.default_rng(5)
    for k in range(2000):
        foot = rng.uniform(-3.0, 3.0, 4)
        tilt = (0.0, 0.0) if k % 4 == 0 else tuple(rng.uniform(-0.5, 0.5, 2))
        cr, sr, cp, sp = (f(a) for a in tilt for f in (math.cos, math.sin))
        ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        want = rot_z(foot[3]) if k % 4 == 0 else rot_z(foot[3]) @ ry @ rx
        want_pos = (foot[0], foot[1], foot[2] + FOOT_HEIGHT)
        rot, pos = _foot_frame(foot, tilt)
        t = ankle_pose(foot, tilt)
        for r, p in ((np.array(rot).reshape(3, 3), pos), (t[:3, :3], t[:3, 3])):
            if k % 4 == 0:
                np.testing.assert_array_equal(r, want)
            np.testing.assert_allclose(r, want, rtol=0, atol=1e-12)
            np.testing.assert_allclose(p, want_pos, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(t[3], (0.0, 0.0, 0.0, 1.0))
    for bad in (np.array([0.0, 0.0, math.nan, 0.0]), np.zeros(3), "foot"):
        with pytest.raises(RobotError, match="finite"):
            _foot_frame(bad, (0.0, 0.0))
        with pytest.raises(RobotError, match="finite"):
            ankle_pose(bad)
