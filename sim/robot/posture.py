"""Whole-body posture from a gait sample: torso placement so the model COM equals the LIP COM.

The walking engine plans the COM, not the torso. Given the planned COM and the two ankle poses
(field frame), the torso is kept upright with yaw = circular mean of the feet yaws, and its
position p is found by the fixed-point iteration

    q_k = leg_ik(T_torso(p_k)⁻¹ · T_feet),   p_{k+1} = p_k + (G − (p_k + R c(q_k)))

where c(q) is the whole-body COM in the torso frame (:func:`sim.robot.kinematics.legs_com`) and
G the LIP COM, preconditioned by the inverse of J = ∂(model COM)/∂p (≈ 0.77·I: the legs lag behind
the torso), computed once from the model at the standing posture. Two to four iterations reach
1e-6 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.robot.errors import RobotError
from sim.robot.kinematics import (
    LEG_INDEX,
    joint_vector,
    leg_ik,
    leg_ik_floats,
    legs_com,
    legs_com_floats,
)
from sim.robot.model import (
    FOOT_HEIGHT,
    HIP_OFFSET_Y,
    NAO_WALK_COM_HEIGHT,
    REST_POSTURE,
    SIDES,
)
from sim.sides import Side

_REST = joint_vector(REST_POSTURE)
_REST_LIST = _REST.tolist()
#: positions of the left and right leg joints in the joint vector
_LEG_SLOTS = tuple(tuple(LEG_INDEX[side].tolist()) for side in SIDES)


def _finite(values: list[float]) -> bool:
    return all(math.isfinite(v) for v in values)


@dataclass(frozen=True)
class Posture:
    """A full-body configuration in the field frame.

    ``base_position`` (3,) [m] torso origin, ``base_yaw`` [rad] (torso upright),
    ``joint_angles`` (22,) [rad] in :data:`sim.robot.kinematics.JOINT_NAMES` order, ``com`` (3,)
    [m] the model COM, ``com_error`` [m] its distance from the requested COM, ``iterations``.
    """

    base_position: np.ndarray
    base_yaw: float
    joint_angles: np.ndarray
    com: np.ndarray
    com_error: float
    iterations: int

    def __repr__(self) -> str:
        p = self.base_position
        return (
            f"Posture(torso=({p[0]:+.4f},{p[1]:+.4f},{p[2]:.4f}) "
            f"yaw={math.degrees(self.base_yaw):+.2f}deg com_err={self.com_error:.1e}m "
            f"it={self.iterations})"
        )


def rot_z(yaw: float) -> np.ndarray:
    """3×3 rotation about z by ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _foot_frame(foot: np.ndarray, tilt: tuple[float, float]) -> tuple[list[float], list[float]]:
    """(rotation (9,) row-major, ankle position (3,)) of :func:`ankle_pose`, as plain floats
    (what the posture solver uses; ``ankle_pose`` is its 4×4 form): Rz(yaw)·Ry(pitch)·Rx(roll)
    written out (equal to the matrix product within 1e-12, exactly for flat soles:
    tests/test_robot_kinematics.py)."""
    try:
        x, y, z, yaw = (float(v) for v in foot)
    except (TypeError, ValueError):
        raise RobotError(f"a foot is (x, y, z, yaw) finite, got {foot!r}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z) and math.isfinite(yaw)):
        raise RobotError(f"a foot is (x, y, z, yaw) finite, got {foot!r}")
    c, s = math.cos(yaw), math.sin(yaw)
    roll, pitch = float(tilt[0]), float(tilt[1])
    if roll == 0.0 and pitch == 0.0:
        rot = [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]
    else:
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        # Rz·Ry = [[c cp, −s, c sp], [s cp, c, s sp], [−sp, 0, cp]], then ·Rx(roll) turns
        # columns 1 and 2: (a0, a1 cr + a2 sr, −a1 sr + a2 cr)
        a0, a1, a2 = c * cp, -s, c * sp
        b0, b1, b2 = s * cp, c, s * sp
        rot = [
            a0, a1 * cr + a2 * sr, a2 * cr - a1 * sr,
            b0, b1 * cr + b2 * sr, b2 * cr - b1 * sr,
            -sp, cp * sr, cp * cr,
        ]  # fmt: skip
    return rot, [x, y, z + FOOT_HEIGHT]


def ankle_pose(foot: np.ndarray, tilt: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """4×4 ankle frame in the field frame of a gait foot (x, y, z, yaw): z is the sole height.

    ``tilt`` (roll, pitch) [rad] turns the sole about its own x then y axis after the yaw:
    R = Rz(yaw)·Ry(pitch)·Rx(roll) (0: sole parallel to the upright torso's ground plane).
    """
    rot, pos = _foot_frame(foot, tilt)
    t = np.eye(4)
    t[:3, :3] = np.array(rot).reshape(3, 3)
    t[:3, 3] = pos
    return t


def mean_yaw(a: float, b: float) -> float:
    """Circular mean of two angles [rad] (the torso yaw between the feet)."""
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


def _com_of_torso(p: np.ndarray, feet: dict[str, np.ndarray]) -> np.ndarray:
    q = _REST.copy()
    for side in SIDES:
        local = feet[side].copy()
        local[:3, 3] -= p
        q[LEG_INDEX[side]] = leg_ik(side, local)
    return p + legs_com(q[LEG_INDEX[Side.LEFT]], q[LEG_INDEX[Side.RIGHT]])


def _com_jacobian_inverse() -> np.ndarray:
    """Inverse of ∂(model COM)/∂(torso position), standing walk posture, central differences."""
    feet = {side: ankle_pose(np.array([0.0, side.sign * HIP_OFFSET_Y, 0.0, 0.0])) for side in SIDES}
    p = np.array([-0.016, 0.0, NAO_WALK_COM_HEIGHT + 0.048])
    jac = np.zeros((3, 3))
    for i in range(3):
        d = np.zeros(3)
        d[i] = 1e-4
        jac[:, i] = (_com_of_torso(p + d, feet) - _com_of_torso(p - d, feet)) / 2e-4
    return np.linalg.inv(jac)


_J_INV = _com_jacobian_inverse()


def solve_posture(
    com: np.ndarray,
    left_foot: np.ndarray,
    right_foot: np.ndarray,
    *,
    com_offset: np.ndarray | None = None,
    max_iterations: int = 6,
    tol: float = 1e-6,
    foot_tilt: np.ndarray | None = None,
    yaw_offset: float = 0.0,
    limit_slack: float = 0.0,
) -> Posture:
    """Torso pose and joint angles whose model COM equals ``com`` (3,) [m], field frame.

    ``left_foot``/``right_foot`` are gait feet (x, y, z, yaw); ``com_offset`` (3,), the COM in
    the torso frame from the previous sample, warm-starts the iteration; ``foot_tilt`` (2, 2)
    (roll, pitch) [rad] of the left and right sole (:func:`ankle_pose`; None: flat);
    ``yaw_offset`` [rad] turns the torso from the feet's mean yaw (the gait sample's
    ``torso_yaw_offset``, sim/gait/segments.py "Torso yaw"); ``limit_slack`` [rad] the joint
    angles put on their limits instead of refused (:func:`sim.robot.kinematics.leg_ik_floats`;
    0: none, the plan's check). Raises
    :class:`sim.robot.errors.UnreachablePose` when a foot cannot be reached, ``RobotError`` on
    malformed input.

    The iteration runs on plain floats (:func:`sim.robot.kinematics.leg_ik_floats`,
    :func:`~sim.robot.kinematics.legs_com_floats`): the same arithmetic as the 3×3/4×4 numpy
    form, which agrees with it to 1e-14 rad / m, at a fifth of its cost.
    """
    g = np.asarray(com, dtype=float)
    if g.shape != (3,) or not _finite(gl := g.tolist()):
        raise RobotError(f"com must be a finite (3,) vector, got {com!r}")
    gx, gy, gz = gl
    if foot_tilt is None:
        tilts = ((0.0, 0.0), (0.0, 0.0))
    else:
        ft = np.asarray(foot_tilt, dtype=float)
        if ft.shape != (2, 2) or not _finite(tl := ft.ravel().tolist()):
            raise RobotError(f"foot_tilt must be a finite (2, 2) array, got {foot_tilt!r}")
        tilts = ((tl[0], tl[1]), (tl[2], tl[3]))
    frames = (_foot_frame(left_foot, tilts[0]), _foot_frame(right_foot, tilts[1]))
    yaw = mean_yaw(float(left_foot[3]), float(right_foot[3]))
    if yaw_offset:
        if not math.isfinite(yaw_offset):
            raise RobotError(f"yaw_offset must be finite, got {yaw_offset!r}")
        yaw += yaw_offset
    co, si = math.cos(yaw), math.sin(yaw)
    # the feet in the upright torso's yaw frame: Rᵀ·R_foot (R = Rz(yaw)), positions Rᵀ·(t − p)
    local_rot = []
    for rf, _ in frames:
        a = rf
        local_rot.append(
            [co * a[k] + si * a[3 + k] for k in range(3)]
            + [-si * a[k] + co * a[3 + k] for k in range(3)]
            + a[6:9]
        )
    if com_offset is None:
        cx, cy, cz = 0.006, 0.0, -0.05
    else:
        cx, cy, cz = np.asarray(com_offset, float).tolist()
    px, py, pz = gx - (co * cx - si * cy), gy - (si * cx + co * cy), gz - cz
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = _J_INV.tolist()
    legs: list[tuple[float, ...]] = [(), ()]
    err = math.inf
    it = 0
    for it in range(1, max_iterations + 1):
        for k, (_, tf) in enumerate(frames):
            dx, dy, dz = tf[0] - px, tf[1] - py, tf[2] - pz
            local = (co * dx + si * dy, -si * dx + co * dy, dz)
            legs[k] = leg_ik_floats(SIDES[k], local_rot[k], local, limit_slack)
        cx, cy, cz = legs_com_floats(legs[0], legs[1])
        rx, ry, rz = gx - (px + co * cx - si * cy), gy - (py + si * cx + co * cy), gz - (pz + cz)
        err = math.sqrt(rx * rx + ry * ry + rz * rz)
        if err <= tol or it == max_iterations:
            break
        # p ← p + R·J⁻¹·Rᵀ·res
        lx, ly = co * rx + si * ry, -si * rx + co * ry
        dx, dy = j00 * lx + j01 * ly + j02 * rz, j10 * lx + j11 * ly + j12 * rz
        px, py = px + co * dx - si * dy, py + si * dx + co * dy
        pz = pz + j20 * lx + j21 * ly + j22 * rz
    q = _REST_LIST.copy()
    for k in range(2):
        for i, v in zip(_LEG_SLOTS[k], legs[k], strict=True):
            q[i] = v
    com_m = np.array((px + co * cx - si * cy, py + si * cx + co * cy, pz + cz))
    return Posture(np.array((px, py, pz)), yaw, np.array(q), com_m, err, it)
