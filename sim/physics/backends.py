"""What a :class:`sim.physics.world.World`'s robot lives in: PyBullet physics or the kinematic twin.

The world (sim/physics/world.py) owns what both modes share — the plan → field frame, the walk
height, the posture solve and the joint targets' rate, the clock — and hands the rest to its
back-end through :class:`WorldBackend`, as pink hands a task's residual to each task class:

* ``place(posture, base, orn)``: put the robot standing in ``posture``, its torso at ``base``
  [m] with orientation ``orn`` (x, y, z, w) in the field frame, at rest (a reset);
* ``begin_tick(q_prev, qd)``: a tick starts from the joint targets ``q_prev`` [rad] moving at
  ``qd`` [rad/s] (all ``JOINT_NAMES``); ``substep(k)`` drives physics sub-step k (1..substeps):
  the targets q_prev + qd·k·Δt with qd fed forward, and a running push; ``advance(substeps)``
  drives and steps a client of its own (a shared client is stepped by its owner, the arena);
* ``push(force, duration)``: a torso push from the next sub-step (checked by the world), the
  impulse [N s] it will apply (``pushing`` while it has sub-steps left);
  ``measure(t, sample, posture)``: the :class:`Measurement` of the tick (the kinematic twin
  reads the world's field frame through the ``FieldView`` it was given);
  ``pose()``: the measured torso pose (None: the kinematic twin has none of its own);
  ``wrenches()``: the ankles' force-torque readings; ``invalidate()``: the client stepped
  without a measurement (a sleeping robot's repeated tick); ``wake()``: a sleeping robot (Bullet
  deactivation) takes part in the next step again; ``close()``.

:class:`PhysicsBackend` runs the NAO in PyBullet (sim/physics/client.py loads it);
:class:`KinematicBackend` is the robot sitting exactly at each sample's IK, measured by
:func:`sim.physics.sensing.kinematic_measurement`. Checked: splitting the world into these two
changed no result by one bit (physics and kinematic walks, a pushed walk with the stabiliser, a
2 v 2 match: the same measurements, ball and sleep counts).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
import pybullet as pb

from sim.gait.types import GaitSample
from sim.physics.client import SharedClient, WorldConfig, configure_client, load_nao
from sim.physics.sensing import Measurement, kinematic_measurement, quat_mul
from sim.robot.kinematics import JOINT_INDEX
from sim.robot.model import NAO
from sim.robot.posture import Posture

#: The push force [N] of a sub-step without a push (read only: the measurement copies it).
NO_PUSH = np.zeros(3)
NO_PUSH.flags.writeable = False
#: Where a push acts [m], torso link frame: the torso's own COM (not the whole rigid upper
#: body's, which the physics model folds into the torso link).
PUSH_POINT = np.array(NAO.link("torso").com)


#: The world's view of a posture in the field frame, for the kinematic twin: (torso base position
#: [m], orientation (x, y, z, w), plan → field transform (x, y, yaw)).
FieldView = Callable[[Posture], tuple[np.ndarray, tuple[float, ...], np.ndarray]]


@runtime_checkable
class WorldBackend(Protocol):
    """A world's robot in one mode (module docstring)."""

    @property
    def body(self) -> int: ...

    def place(self, posture: Posture, base: np.ndarray, orn: tuple[float, ...]) -> None: ...

    def begin_tick(self, q_prev: np.ndarray, qd: np.ndarray) -> None: ...

    def substep(self, k: int) -> None: ...

    def advance(self, substeps: int) -> None: ...

    @property
    def pushing(self) -> bool: ...

    def push(self, force: np.ndarray, duration: float) -> float: ...

    def measure(self, t: float, sample: GaitSample, posture: Posture) -> Measurement: ...

    def pose(self) -> np.ndarray | None: ...

    def wrenches(self) -> np.ndarray: ...

    def invalidate(self) -> None: ...

    def wake(self) -> None: ...

    def close(self) -> None: ...


class PhysicsBackend:
    """The NAO in PyBullet: a DIRECT (or GUI) client of its own, or a robot in ``shared``."""

    def __init__(self, config: WorldConfig, *, shared: SharedClient | None, gui: bool) -> None:
        self.config = config
        self.shared = shared
        if shared is None:
            self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
            self.plane = configure_client(self.client, config)
        else:
            self.client, self.plane = shared.client, shared.plane
        nao = load_nao(self.client, self.plane, config)
        self._body, self.driven, self.driven_index = nao.body, nao.driven, nao.driven_index
        self.joint_ids, self.sensors = nao.joint_ids, nao.sensors
        self._offset, self._local_orn = nao.base_offset, nao.base_orn
        self._forces, self._kp, self._kd = nao.forces, nao.kp, nao.kd
        if shared is None and config.sleep_when_standing:  # an arena sets its robots' own
            pb.changeDynamics(self._body, -1, activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING,
                              physicsClientId=self.client)  # fmt: skip
        self._clear_push()

    @property
    def body(self) -> int:
        return self._body

    def _clear_push(self) -> None:
        self._push_force = np.zeros(3)
        self._push_last = np.zeros(3)
        self._push_steps = 0

    def place(self, posture: Posture, base: np.ndarray, orn: tuple[float, ...]) -> None:
        """The soles 0.1 mm above the ground, joints at the posture's angles and at rest."""
        self._clear_push()
        self.sensors.invalidate()
        self.wake()
        c = self.client
        base[2] += 1e-4
        rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        pb.resetBasePositionAndOrientation(
            self._body, base + rot @ self._offset, quat_mul(orn, self._local_orn),
            physicsClientId=c,
        )  # fmt: skip
        pb.resetBaseVelocity(self._body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for nm, j in zip(self.driven, self.joint_ids, strict=True):
            pb.resetJointState(
                self._body, j, posture.joint_angles[JOINT_INDEX[nm]], 0.0, physicsClientId=c
            )
        self._drive(posture.joint_angles[self.driven_index].tolist(), [0.0] * len(self.driven))

    def _drive(self, q: list[float], qd: list[float]) -> None:
        """Motor targets ``q``/``qd`` of the driven joints (``self.driven`` order)."""
        pb.setJointMotorControlArray(
            self._body,
            self.joint_ids,
            pb.POSITION_CONTROL,
            targetPositions=q,
            targetVelocities=qd,
            forces=self._forces,
            positionGains=self._kp,
            velocityGains=self._kd,
            physicsClientId=self.client,
        )

    def begin_tick(self, q_prev: np.ndarray, qd: np.ndarray) -> None:
        self.sensors.invalidate()
        idx = self.driven_index  # the driven joints' share, for the sub-steps that follow
        self._drv_prev = q_prev[idx].tolist()
        self._drv_qd_list = qd[idx].tolist()

    def substep(self, k: int) -> None:
        h = k * self.config.time_step
        q = [p + v * h for p, v in zip(self._drv_prev, self._drv_qd_list, strict=True)]
        self._drive(q, self._drv_qd_list)
        self._apply_push()

    def advance(self, substeps: int) -> None:
        for k in range(1, substeps + 1):
            self.substep(k)
            pb.stepSimulation(physicsClientId=self.client)

    @property
    def pushing(self) -> bool:
        """Is a push still to act on the coming sub-steps?"""
        return self._push_steps > 0

    def push(self, force: np.ndarray, duration: float) -> float:
        self.wake()  # a sleeping body leaves the solver: the push would be lost
        self._push_steps = max(1, round(duration / self.config.time_step))
        self._push_force = force
        return math.hypot(*force) * self._push_steps * self.config.time_step

    def _apply_push(self) -> None:
        if self._push_steps <= 0:
            self._push_last = NO_PUSH
            return
        self._push_last = self._push_force
        pos, _, m9 = self.sensors.torso_frame()
        at = np.asarray(pos) + np.reshape(m9, (3, 3)) @ PUSH_POINT
        pb.applyExternalForce(
            self._body,
            -1,
            self._push_force.tolist(),
            list(at),
            pb.WORLD_FRAME,
            physicsClientId=self.client,
        )
        self._push_steps -= 1

    def measure(self, t: float, sample: GaitSample, posture: Posture) -> Measurement:
        return self.sensors.measure(t=t, posture=posture, push=self._push_last)

    def pose(self) -> np.ndarray:
        return self.sensors.pose()

    def wrenches(self) -> np.ndarray:
        return self.sensors.foot_wrenches()

    def invalidate(self) -> None:
        self.sensors.invalidate()

    def wake(self) -> None:
        pb.changeDynamics(self._body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP,
                          physicsClientId=self.client)  # fmt: skip

    def close(self) -> None:
        """Disconnect a client of its own (a shared client stays connected)."""
        if self.client >= 0 and self.shared is None:
            pb.disconnect(self.client)


class KinematicBackend:
    """The kinematic twin: no dynamics; the robot is where its posture puts it, in the field
    frame the world's ``view`` gives."""

    body = -1
    client = -1

    def __init__(self, view: FieldView) -> None:
        self._view = view

    def place(self, posture: Posture, base: np.ndarray, orn: tuple[float, ...]) -> None:
        pass

    def begin_tick(self, q_prev: np.ndarray, qd: np.ndarray) -> None:
        pass

    def substep(self, k: int) -> None:
        pass

    def advance(self, substeps: int) -> None:
        pass

    pushing = False  # a push is accepted and ignored

    def push(self, force: np.ndarray, duration: float) -> float:
        return 0.0  # accepted and ignored: nothing to push

    def measure(self, t: float, sample: GaitSample, posture: Posture) -> Measurement:
        base, orn, plan_to_field = self._view(posture)
        return kinematic_measurement(
            t=t, sample=sample, posture=posture, base=base, orn_xyzw=orn,
            plan_to_field=plan_to_field,
        )  # fmt: skip

    def pose(self) -> None:
        return None

    def wrenches(self) -> np.ndarray:
        return np.zeros((2, 6))

    def invalidate(self) -> None:
        pass

    def wake(self) -> None:
        pass  # never asleep

    def close(self) -> None:
        pass
