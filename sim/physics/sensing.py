"""What a :class:`sim.physics.world.World` measures after a tick: the :class:`Measurement`, read
from PyBullet (:class:`PhysicsSensors`) or from the plan in the kinematic twin
(:func:`kinematic_measurement`).

Physics readings (field frame, SI units), all from one tick's PyBullet state:

* torso pose: the torso link frame, from PyBullet's base frame (the base's inertial frame: its
  COM, and axes along its principal axes of inertia, which a folded upper body tilts away from
  the link's) times the inverse of that frame's pose in the link; ``pose`` is the ground
  projection of :data:`TORSO_POINT` and the torso yaw; ``tilt`` the angle of the torso z axis
  from vertical;
* COM and COM velocity: the link-mass-weighted mean of the link COM positions and velocities;
* ``gyro``: the base angular velocity in the torso frame (what an IMU's gyroscope reads);
* contacts: every contact point of a sole with the ground plane; per foot the summed normal
  force N_k and the centre of pressure Σ f_i p_i / N_k; a foot is loaded when N_k exceeds
  ``WorldConfig.contact_force``; the total COP over both feet when N_l + N_r does;
* feet: ankle frame position with z lowered by the sole thickness along the foot's z axis
  (the sole height), and the foot yaw;
* sole corners: the four bottom corners of each sole, from the foot link's full pose (the
  ankle lowered by the sole thickness along the foot's z axis, then ± half the sole's length
  and width along its x and y axes), projected on the ground; the support polygon is their hull
  over the loaded soles. For a flat foot these are the corners of the sole centred under the
  ankle; under a foot rolled 24° onto its edge the sole lies 1.8 cm beside the ankle's ground
  projection (FOOT_HEIGHT·sin 24°) and is 7 mm narrower (W·(1 − cos 24°));
* joint angles of the driven joints (a rigid upper body sits exactly at its rest angles);
* ``fell``: tilt above ``fall_tilt`` or torso origin below ``fall_height``.

The kinematic twin measures the plan itself: the posture's COM, the LIP ZMP as COP, the weight
split between two loaded feet by the lever rule of the ZMP along the ankle line.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from sim.gait.frames import compose, wrap_angle
from sim.gait.types import GaitSample
from sim.gravity import G
from sim.physics.geometry import corners_hull, flat_sole_corners, sole_corner_points
from sim.robot.kinematics import JOINT_NAMES
from sim.robot.model import FOOT_HEIGHT, NAO, NAO_WALK_COM_HEIGHT
from sim.robot.posture import Posture, solve_posture

#: The sole's corners (x, y) [m] in the foot frame about its centre, in ``sole_corners`` order.
SOLE_OFFSETS = tuple(sole_corner_points(0.0, 0.0, 0.0))


def _standing_com_offset() -> np.ndarray:
    """Standing whole-body COM in the torso frame [m] at the model's walk height."""
    z = NAO_WALK_COM_HEIGHT
    p = solve_posture(
        np.array([0.0, 0.0, z]), np.array([0.0, 0.05, 0.0, 0.0]), np.array([0.0, -0.05, 0.0, 0.0])
    )
    return p.com - p.base_position


#: The robot's reference point in the torso frame (x, y) [m]: where the standing COM sits, so
#: that the measured ``pose`` of a standing robot is the plan's pose (the engine's standing COM
#: is above the ankle midpoint, 1.6 cm ahead of the torso origin with this model).
TORSO_POINT = _standing_com_offset()[:2]
_TORSO_POINT = tuple(TORSO_POINT.tolist())


def plan_to_field_map(plan_to_field: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The map of plan-frame point(s) (..., 2) [m] to the field frame through the plan → field
    transform ``plan_to_field`` (x, y, yaw) (``sim.physics.world``, "plan_to_field"); its
    rotation is built once, for every point a measurement maps."""
    x, y, yaw = plan_to_field
    r_t = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]).T
    off = np.array([x, y])
    return lambda xy: np.asarray(xy, dtype=float) @ r_t + off


def _torso_xy(bx: float, by: float, yaw: float) -> tuple[float, float]:
    x, y, _ = compose((bx, by, yaw), *_TORSO_POINT[:2], 0.0)
    return x, y


def _rotate(m9: tuple[float, ...], x: float, y: float, z: float) -> tuple[float, float, float]:
    """R·(x, y, z) for PyBullet's row-major 3×3 ``m9`` (getMatrixFromQuaternion), on floats."""
    return (
        m9[0] * x + m9[1] * y + m9[2] * z,
        m9[3] * x + m9[4] * y + m9[5] * z,
        m9[6] * x + m9[7] * y + m9[8] * z,
    )


def _rotate_back(m9: tuple[float, ...], x: float, y: float, z: float) -> tuple[float, float, float]:
    """Rᵀ·(x, y, z) for PyBullet's row-major 3×3 ``m9``, on floats."""
    return (
        m9[0] * x + m9[3] * y + m9[6] * z,
        m9[1] * x + m9[4] * y + m9[7] * z,
        m9[2] * x + m9[5] * y + m9[8] * z,
    )


def quat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """Hamilton product a ⊗ b of quaternions (x, y, z, w), on floats (PyBullet's own
    ``multiplyTransforms`` rounds to single precision, ~1e-8)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def torso_point(base: np.ndarray, yaw: float) -> np.ndarray:
    """Field (x, y) [m] of :data:`TORSO_POINT` for a torso at ``base`` with ``yaw``."""
    return np.array(_torso_xy(float(base[0]), float(base[1]), yaw))


@dataclass(frozen=True)
class Measurement:
    """What the world measures after a tick (field frame, SI units).

    ``pose`` (3,) the torso reference point :data:`TORSO_POINT` projected on the ground, and the
    torso yaw (x, y, yaw); ``base_position`` (3,) and
    ``base_wxyz`` (4,) the torso link frame; ``com`` (3,) whole-body COM from the link states;
    ``cop`` (2,) total centre of pressure, ``cop_left``/``cop_right`` per sole (NaN without
    contact); ``contact_left``/``contact_right`` loaded flags, ``force_left``/``force_right``
    normal forces [N]; ``fell``; ``tilt`` [rad] of the torso z axis from vertical;
    ``joint_names``/``joint_angles`` (22,); ``support_polygon`` (K, 2) convex hull of the loaded
    soles (K = 0 airborne); ``feet`` (2, 4) measured (x, y, z, yaw) of the left and right ankle
    with z the sole height; ``sole_corners`` (2, 4, 2) each sole's bottom corners on the ground
    (module docstring; a flat foot's are those of its sole under the ankle); ``posture`` the
    planned whole-body posture (plan frame) sent to the motors; ``gyro`` (3,) torso angular
    velocity [rad/s] in the torso frame (an IMU's gyroscope; zero in the kinematic world);
    ``com_vel`` (3,) whole-body COM velocity [m/s] (the plan's in the kinematic world); ``push``
    (3,) the external force [N] acting at the torso during this tick's last sub-step (zero
    without a push).
    """

    t: float
    pose: np.ndarray
    base_position: np.ndarray
    base_wxyz: np.ndarray
    com: np.ndarray
    cop: np.ndarray
    cop_left: np.ndarray
    cop_right: np.ndarray
    contact_left: bool
    contact_right: bool
    force_left: float
    force_right: float
    fell: bool
    tilt: float
    joint_names: tuple[str, ...]
    joint_angles: np.ndarray
    support_polygon: np.ndarray
    feet: np.ndarray
    sole_corners: np.ndarray
    posture: Posture = field(repr=False)
    gyro: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    com_vel: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    push: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)

    def __repr__(self) -> str:
        x, y, yaw = self.pose
        return (
            f"Measurement(t={self.t:.3f} pose=({x:+.4f},{y:+.4f},{math.degrees(yaw):+.1f}deg) "
            f"cop=({self.cop[0]:+.4f},{self.cop[1]:+.4f}) F=({self.force_left:.1f},"
            f"{self.force_right:.1f})N tilt={math.degrees(self.tilt):.1f}deg fell={self.fell})"
        )


@dataclass(frozen=True)
class Contacts:
    """Sole loading of one tick: loaded flags, normal forces [N] and per-foot COPs (NaN when
    unloaded) of the left and right foot, and the total COP (NaN when airborne)."""

    on: tuple[bool, bool]
    forces: tuple[float, float]
    cops: tuple[np.ndarray, np.ndarray]
    cop: np.ndarray


@dataclass(frozen=True)
class Inertial:
    """IMU-like readings of one tick: ``gyro`` [rad/s] torso frame, ``com_vel`` [m/s] and the
    ``push`` force [N] acting at the torso (field frame)."""

    gyro: np.ndarray
    com_vel: np.ndarray
    push: np.ndarray


def make_measurement(
    *,
    t: float,
    base: np.ndarray,
    orn_xyzw: tuple[float, ...] | np.ndarray,
    yaw: float,
    com: np.ndarray,
    contacts: Contacts,
    tilt: float,
    q: np.ndarray,
    feet: np.ndarray,
    posture: Posture,
    inertial: Inertial,
    fell: bool = False,
    sole_corners: np.ndarray | None = None,
) -> Measurement:
    """The :class:`Measurement` of these readings; ``sole_corners`` default to flat soles at
    ``feet``; the support polygon is the hull of the loaded soles' corners."""
    on = contacts.on
    corners = flat_sole_corners(feet) if sole_corners is None else sole_corners
    poly = corners_hull(corners, [k for k in range(2) if on[k]])
    return Measurement(
        t=t,
        pose=np.array((*_torso_xy(float(base[0]), float(base[1]), yaw), wrap_angle(yaw))),
        base_position=np.asarray(base, dtype=float),
        base_wxyz=np.array((orn_xyzw[3], orn_xyzw[0], orn_xyzw[1], orn_xyzw[2])),
        com=np.asarray(com, dtype=float),
        cop=np.asarray(contacts.cop, dtype=float),
        cop_left=np.asarray(contacts.cops[0], dtype=float),
        cop_right=np.asarray(contacts.cops[1], dtype=float),
        contact_left=bool(on[0]),
        contact_right=bool(on[1]),
        force_left=float(contacts.forces[0]),
        force_right=float(contacts.forces[1]),
        fell=bool(fell),
        tilt=float(tilt),
        joint_names=JOINT_NAMES,
        joint_angles=q,
        support_polygon=poly,
        feet=feet,
        sole_corners=corners,
        posture=posture,
        gyro=np.asarray(inertial.gyro, dtype=float),
        com_vel=np.asarray(inertial.com_vel, dtype=float),
        push=np.asarray(inertial.push, dtype=float),
    )


def kinematic_measurement(
    *,
    t: float,
    sample: GaitSample,
    posture: Posture,
    base: np.ndarray,
    orn_xyzw: tuple[float, ...],
    plan_to_field: np.ndarray,
) -> Measurement:
    """The kinematic twin's measurement: the plan of ``sample`` at ``posture`` mapped to the
    field by ``plan_to_field`` (x, y, yaw); ``base``/``orn_xyzw`` the torso's field frame."""
    pyaw = plan_to_field[2]
    to_field = plan_to_field_map(plan_to_field)

    yaw = posture.base_yaw + pyaw
    com = np.r_[to_field(posture.com[:2]), posture.com[2]]
    feet = np.array(
        [np.r_[to_field(f[:2]), f[2], f[3] + pyaw] for f in (sample.left_foot, sample.right_foot)]
    )
    on = (bool(feet[0, 2] <= 1e-6), bool(feet[1, 2] <= 1e-6))
    zmp = to_field(sample.zmp_lip)
    weight = NAO.total_mass * G
    if on[0] and on[1]:
        # lever rule along the ankle line for the force split
        d = feet[1, :2] - feet[0, :2]
        lam = float(np.clip(np.dot(zmp - feet[0, :2], d) / max(np.dot(d, d), 1e-12), 0, 1))
        forces = (weight * (1.0 - lam), weight * lam)
    else:
        forces = (weight if on[0] else 0.0, weight if on[1] else 0.0)
    nan2 = np.full(2, np.nan)
    cops = (feet[0, :2].copy() if on[0] else nan2, feet[1, :2].copy() if on[1] else nan2)
    cop = zmp if any(on) else nan2
    vel = np.r_[to_field(sample.com_vel[:2]) - to_field(np.zeros(2)), 0.0]
    return make_measurement(
        t=t,
        base=base,
        orn_xyzw=np.array(orn_xyzw),
        yaw=yaw,
        com=com,
        contacts=Contacts(on=on, forces=forces, cops=cops, cop=cop),
        tilt=0.0,
        q=posture.joint_angles.copy(),
        feet=feet,
        posture=posture,
        inertial=Inertial(gyro=np.zeros(3), com_vel=vel, push=np.zeros(3)),
    )


@dataclass(frozen=True, eq=False)
class BodyLayout:
    """Where a loaded NAO is read in PyBullet: ``client``, ``body`` and ground ``plane`` ids; the
    link ids and masses [kg] (base first) of the COM sums; the base's inertial frame in the
    torso link frame, ``base_offset`` [m] (the COM) and ``base_orn`` (x, y, z, w; its principal
    axes); the left and right foot link ids; the driven joints' Bullet ids and their indices in
    :data:`sim.robot.kinematics.JOINT_NAMES`."""

    client: int
    body: int
    plane: int
    link_ids: list[int]
    masses: np.ndarray
    base_offset: np.ndarray
    base_orn: tuple[float, float, float, float]
    foot_pair: tuple[int, int]
    joint_ids: list[int]
    driven_index: np.ndarray

    @property
    def mass_sum(self) -> float:
        return float(self.masses.sum())


class PhysicsSensors:
    """The readings of one NAO in PyBullet (see the module docstring), with ``contact_force``
    [N] the loaded threshold and ``fall_tilt`` [rad] / ``fall_height`` [m] the fall limits.

    :meth:`measure` keeps the link and joint states it read, so that :meth:`foot_wrenches` in
    the same tick reads the ankle sensors from them instead of asking PyBullet again; the owner
    calls :meth:`invalidate` before it changes the simulation (a step, a reset)."""

    def __init__(
        self, layout: BodyLayout, *, contact_force: float, fall_tilt: float, fall_height: float
    ) -> None:
        self.layout = layout
        self.contact_force = contact_force
        self.fall_tilt = fall_tilt
        self.fall_height = fall_height
        self._mass_sum = layout.masses.sum()
        self._offset = tuple(float(v) for v in layout.base_offset)
        x, y, z, w = (float(v) for v in layout.base_orn)
        self._inv_orn = (-x, -y, -z, w)  # the link's axes in the base's inertial frame
        self._ft_on = False
        ids = list(layout.joint_ids)
        #: rows of the ankle-roll joints in :meth:`measure`'s joint states (None: not driven)
        self._ft_rows = (
            tuple(ids.index(f) for f in layout.foot_pair)
            if all(f in ids for f in layout.foot_pair)
            else None
        )
        self._tick_states: tuple[tuple, tuple] | None = None

    def invalidate(self) -> None:
        """Forget the states the last :meth:`measure` read (the simulation is about to move)."""
        self._tick_states = None

    def torso_frame(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """Torso link origin [m], orientation (x, y, z, w) and its row-major 3×3 matrix, field
        frame: PyBullet's base (inertial) frame times the link's pose in it."""
        lay = self.layout
        pos, orn = pb.getBasePositionAndOrientation(lay.body, physicsClientId=lay.client)
        return self._link_frame(pos, orn)

    def _link_frame(
        self, pos: tuple[float, ...], orn: tuple[float, ...]
    ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """The torso link frame from the base's inertial frame at ``pos`` with ``orn``:
        q_link = q ⊗ q_local⁻¹, origin = pos − R_link·offset."""
        lorn = quat_mul(orn, self._inv_orn)
        m9 = pb.getMatrixFromQuaternion(lorn)
        rx, ry, rz = _rotate(m9, *self._offset)
        return (pos[0] - rx, pos[1] - ry, pos[2] - rz), lorn, m9

    def pose(self) -> np.ndarray:
        """Current torso pose on the ground (x, y, yaw), field frame."""
        (bx, by, _), _, m9 = self.torso_frame()
        yaw = math.atan2(m9[3], m9[0])
        return np.array((*_torso_xy(bx, by, yaw), yaw))

    def foot_wrenches(self) -> np.ndarray:
        """(2, 6): force [N] and moment [N m] about the ankle (field frame) that the left and
        right leg exert on its foot, from Bullet's force-torque sensor at the ankle-roll joint.
        The sensors are switched on at the first call (a walk that never asks is unchanged), so
        the first call reads zeros."""
        out = np.zeros((2, 6))
        lay = self.layout
        b, c = lay.body, lay.client
        ids = list(lay.foot_pair)
        if not self._ft_on:
            for j in ids:
                pb.enableJointForceTorqueSensor(b, j, True, physicsClientId=c)
            self._ft_on = True
            return out
        if self._tick_states is not None and self._ft_rows is not None:
            links, joints = self._tick_states  # this tick's, read by measure()
            pairs = [(joints[r], links[f]) for r, f in zip(self._ft_rows, ids, strict=True)]
        else:
            states = pb.getLinkStates(b, ids, physicsClientId=c)
            pairs = list(zip(pb.getJointStates(b, ids, physicsClientId=c), states, strict=True))
        for k, (js, st) in enumerate(pairs):
            fx, fy, fz, mx, my, mz = js[2]
            r = pb.getMatrixFromQuaternion(st[5])
            out[k] = (*_rotate(r, fx, fy, fz), *_rotate(r, mx, my, mz))
        return out

    def _contacts(self) -> Contacts:
        lay = self.layout
        foot_ids = lay.foot_pair
        forces = [0.0, 0.0]
        mx, my = [0.0, 0.0], [0.0, 0.0]
        for cp in pb.getContactPoints(bodyA=lay.body, bodyB=lay.plane, physicsClientId=lay.client):
            link = cp[3]
            if link == foot_ids[0]:
                k = 0
            elif link == foot_ids[1]:
                k = 1
            else:
                continue
            f, at = cp[9], cp[6]
            forces[k] += f
            mx[k] += f * at[0]
            my[k] += f * at[1]
        thr = self.contact_force
        on = (forces[0] > thr, forces[1] > thr)
        nan2 = np.array((math.nan, math.nan))
        cops = tuple(
            np.array((mx[k] / forces[k], my[k] / forces[k])) if on[k] else nan2 for k in (0, 1)
        )
        tot = forces[0] + forces[1]
        cop = np.array(((mx[0] + mx[1]) / tot, (my[0] + my[1]) / tot)) if tot > thr else nan2
        return Contacts(on=on, forces=(forces[0], forces[1]), cops=cops, cop=cop)

    def measure(self, *, t: float, posture: Posture, push: np.ndarray) -> Measurement:
        """This tick's :class:`Measurement` at time ``t`` [s]; ``posture`` the one sent to the
        motors, ``push`` the torso force [N] of the last sub-step."""
        # plain floats from PyBullet's tuples where a value is only picked apart (the 3×3
        # products written out); the mass-weighted sums stay numpy products
        lay = self.layout
        c, b = lay.client, lay.body
        pos, orn_com = pb.getBasePositionAndOrientation(b, physicsClientId=c)
        base, orn, m9 = self._link_frame(pos, orn_com)
        yaw = math.atan2(m9[3], m9[0])
        tilt = math.acos(max(-1.0, min(1.0, m9[8])))
        states = pb.getLinkStates(b, lay.link_ids, computeLinkVelocity=1, physicsClientId=c)
        coms = np.array([pos] + [s[0] for s in states])
        com = lay.masses @ coms / self._mass_sum
        v_base, (wx, wy, wz) = pb.getBaseVelocity(b, physicsClientId=c)
        vels = np.array([v_base] + [s[6] for s in states])
        com_vel = lay.masses @ vels / self._mass_sum
        gyro = np.array(_rotate_back(m9, wx, wy, wz))
        feet, corners = np.zeros((2, 4)), np.zeros((2, 4, 2))
        h = FOOT_HEIGHT
        for k in range(2):
            st = states[lay.foot_pair[k]]
            fr = pb.getMatrixFromQuaternion(st[5])
            ax = st[4]
            feet[k] = (ax[0], ax[1], ax[2] - fr[8] * h, math.atan2(fr[3], fr[0]))
            cx, cy = ax[0] - fr[2] * h, ax[1] - fr[5] * h  # the sole centre, on the ground
            for i, (u, v) in enumerate(SOLE_OFFSETS):
                corners[k, i] = (cx + fr[0] * u + fr[1] * v, cy + fr[3] * u + fr[4] * v)
        contacts = self._contacts()
        js = pb.getJointStates(b, lay.joint_ids, physicsClientId=c)
        self._tick_states = (states, js)
        q = posture.joint_angles.copy()  # a rigid upper body sits exactly at its rest angles
        q[lay.driven_index] = [s[0] for s in js]
        fell = bool(tilt > self.fall_tilt or base[2] < self.fall_height)
        return make_measurement(
            t=t,
            base=np.array(base),
            orn_xyzw=orn,
            yaw=yaw,
            com=com,
            contacts=contacts,
            tilt=tilt,
            q=q,
            feet=feet,
            posture=posture,
            inertial=Inertial(gyro=gyro, com_vel=com_vel, push=push.copy()),
            fell=fell,
            sole_corners=corners,
        )
