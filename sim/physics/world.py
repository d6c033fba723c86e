"""The NAO in PyBullet, driven open loop by gait samples; and its kinematic twin.

Pipeline of one :meth:`World.tick` (every ``GaitParams.sample_time``):
gait sample (COM, feet; plan frame) → :func:`sim.robot.posture.solve_posture` (torso placed so the
model COM equals the LIP COM, torso upright, yaw = mean feet yaw) → leg IK → joint targets,
linearly interpolated from the previous sample's targets to every physics sub-step with the
matching target velocity fed forward (LIBRARY_NOTES: held 50 Hz targets knock the robot over) →
PyBullet sub-steps → :class:`Measurement`.

Frames. The gait samples are in the *plan frame* of the engine that produced them. The physics
world is open loop on the plan: only the joint angles — the feet relative to the planned torso —
reach the robot, so the absolute plan frame never matters to the control, the measured robot
drifts freely, and a new engine built at the measured pose (a new plan frame) can feed the same
world without any call. For the kinematic world and for reporting, the world keeps the rigid
transform plan → field (``plan_to_field``, (x, y, yaw)) that maps the plan torso onto the robot:
set by :meth:`World.reset`, re-anchored by :meth:`World.rebase` and automatically whenever
consecutive samples' planned torsos jump by more than ``REBASE_JUMP`` (a new engine; no 20 ms
sample of a real walk moves the torso 5 cm or 0.2 rad), so that the robot continues from where it
stands.

Back-ends. The world owns what both modes share (the frame above, the walk height, the posture
solve, the joint targets' rate, the clock); what its robot lives in is a
:class:`sim.physics.backends.WorldBackend`: PyBullet (:class:`~sim.physics.backends.PhysicsBackend`,
the client and model of sim/physics/client.py) or the kinematic twin
(:class:`~sim.physics.backends.KinematicBackend`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
import pybullet as pb

from sim.gait.frames import compose, relative, wrap_angle
from sim.gait.params import PARAM_RANGES, GaitParams
from sim.gait.types import GaitSample, Phase
from sim.physics.backends import KinematicBackend, PhysicsBackend, WorldBackend
from sim.physics.client import SharedClient, WorldConfig
from sim.physics.errors import PhysicsError, WorldClosed
from sim.physics.sensing import Measurement, plan_to_field_map
from sim.reals import show
from sim.robot.kinematics import JOINT_NAMES
from sim.robot.model import NAO_LIP_HEIGHT
from sim.robot.posture import Posture, mean_yaw, rot_z, solve_posture
from sim.sides import Support


class Mode(StrEnum):
    """How the world moves the robot: PyBullet dynamics, or the plan's posture set kinematically."""

    PHYSICS = "physics"
    KINEMATIC = "kinematic"


#: The modes' names (the scenario loader, the session and the UI's dropdown take them from here).
MODES = tuple(m.value for m in Mode)


def as_mode(mode: object) -> Mode:
    """``mode`` (a :class:`Mode` or its name) as a Mode; PhysicsError naming the choices."""
    if not isinstance(mode, str) or mode not in MODES:
        raise PhysicsError(f"mode must be one of {MODES}, got {mode!r}")
    return Mode(mode)


#: A planned-torso jump between consecutive samples beyond this (m, rad) means a new plan frame.
REBASE_JUMP = (0.05, 0.2)
#: Posture-solver COM tolerance [m] per mode: the kinematic world *is* the plan (its COM is
#: measured from the posture, 0.01 mm); the physics robot runs open loop and tracks the plan to
#: millimetres, so 0.1 mm saves a fixed-point iteration in most samples (2.5 → 1.9 on average).
POSTURE_TOL = {Mode.KINEMATIC: 1e-5, Mode.PHYSICS: 1e-4}
#: Joint-limit slack [rad] per mode (``solve_posture(limit_slack=…)``): the kinematic world
#: *is* the plan's check (``app/gaitcheck.py``), so it refuses any angle past a limit; the
#: physics robot's samples carry the stabiliser's corrections and its plan frame is rebased on
#: measured feet, which can ask a joint a few mrad past its limit where the plan itself did
#: not (the `fast` preset's cross_field: RAnklePitch 1.2 mrad past −1.1895 rad on a lifting
#: swing foot). Such angles go onto the limit (PyBullet enforces the URDF limits anyway): 5 mrad
#: moves the ankle at most 5 mrad × 0.20 m (thigh + tibia) = 1 mm or tilts the sole 0.29°.
LIMIT_SLACK = {Mode.KINEMATIC: 0.0, Mode.PHYSICS: 0.005}
#: Largest push force [N] and duration [s] :meth:`World.push` accepts (20 × the robot's weight,
#: and longer than any step: beyond these a "push" is not a disturbance of a walk any more).
PUSH_FORCE_MAX = 1000.0
PUSH_DURATION_RANGE = (0.001, 2.0)
#: Fastest change [m/s] of the height the world holds the COM at when a gait with another
#: ``walk_height`` takes over (:meth:`World.set_walk_height`): 1 mm per 20 ms sample, so the
#: 2 cm between the shipped presets take 0.4 s, slow against the ~1.3 s knee-bend settling of a
#: standing robot's pendulum (a step change would drop or lift the torso in one sample).
WALK_HEIGHT_RATE = 0.05


@dataclass(frozen=True)
class Push:
    """A push at the torso: ``force`` (fx, fy, fz) [N] in the field frame from ``t`` [s] for
    ``duration`` [s] (see :meth:`World.push` for the accepted ranges)."""

    t: float
    force: tuple[float, float, float]
    duration: float

    @property
    def impulse(self) -> float:
        """|force| × duration [N s]."""
        return float(np.linalg.norm(self.force)) * self.duration


def _plan_to_field(here: np.ndarray, plan_torso: np.ndarray) -> np.ndarray:
    """The SE(2) map taking the plan-frame torso pose onto the field pose ``here``: here ∘ t⁻¹."""
    inv = relative(tuple(plan_torso), (0.0, 0.0, 0.0))
    return np.array(compose(tuple(here), *inv))


#: The gait a world, an arena and ``walk`` default to: the paper's, with the LIP at the NAO
#: model's effective COM height (``NAO_LIP_HEIGHT``).
NAO_GAIT = GaitParams(com_height=NAO_LIP_HEIGHT)


def standing_sample(
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0), params: GaitParams | None = None
) -> GaitSample:
    """A standing gait sample at ``pose``: feet ±a beside the torso, COM above the ankle line."""
    prm = params or NAO_GAIT
    x, y, yaw = (float(v) for v in pose)
    r = rot_z(yaw)
    a = prm.half_spacing
    lf = np.r_[np.array([x, y]) + (r @ [0.0, a, 0.0])[:2], 0.0, yaw]
    rf = np.r_[np.array([x, y]) + (r @ [0.0, -a, 0.0])[:2], 0.0, yaw]
    com = np.array([x, y, prm.com_height])
    zmp = np.array([x, y])
    return GaitSample(0.0, Phase.STAND, Support.DOUBLE, com, np.zeros(3), zmp, zmp, lf, rf, None)


class World:
    """A NAO world: PyBullet physics (``mode='physics'``, own DIRECT client) or kinematic.

    ``params`` are the gait parameters of the samples to come (only ``sample_time``, the
    standing COM height and ``walk_height`` are used here). The model's COM is held at
    ``walk_height`` above the ground whatever the samples' z (the LIP is planned at
    ``com_height``, see :data:`sim.robot.model.NAO_LIP_HEIGHT`); :meth:`set_walk_height` moves
    it to another gait's at ``WALK_HEIGHT_RATE``. Several worlds may coexist in one process
    (``gui=True`` opens PyBullet's own window instead and needs a display). Use as a context
    manager or call :meth:`close`.

    ``shared`` puts the robot into an existing PyBullet client (:class:`SharedClient`: its
    ground plane and physics settings), e.g. one of several robots of an
    :class:`sim.physics.arena.Arena`; such a world never steps the simulation itself (the owner
    calls :meth:`prepare_tick`, :meth:`drive_substep` for every robot before each
    ``stepSimulation``, then :meth:`finish_tick`) and :meth:`close` leaves the client connected.

    Standing still. A robot in a client of its own may sleep as an arena's do (Bullet
    deactivation after its 2 s timeout, ``WorldConfig.sleep_when_standing``). Every tick whose
    joint targets differ from the last tick's wakes it (a walk, a gait's new walk height, a
    stabiliser's sole tilt), and so do a push and a reset. Awake, a NAO standing still used to
    turn on the spot: at (1, −2, 0.7) it yawed 1.3° in 10 s and 4.9° in 60 s, and after the
    session's 90° turn (``paper_fig5_turn90``) 19° in the next 200 s. The stiff legs hold a
    twist between the soles, 1.3–1.8 N m on each (left and right opposite, from the ankle
    force-torque sensors), more than a sole's contacts hold (spinning friction
    ``WorldConfig.spinning_friction`` × 25 N ≈ 1 N m, μ·N·r ≈ 1.2 N m), so the soles keep
    slipping. Integral action on the joint targets took the joints' sag to 0.1 mrad and the yaw
    still wandered by ±7°, so the legs' sag is not what twists them; Bullet's friction anchors,
    set once the robot stands, held only the contact points made after them.
    Asleep, it holds its pose to the bit from about 2 s after it stands still (0.0–0.4° of yaw
    before that, at four poses), and its soles' forces are the last ones solved (within the
    ±5 % per-step jitter of an awake reading). A walk never sleeps (its joint targets change
    every tick, and :func:`sim.physics.walk.walk` settles for 0.5 s), so every walk is the same
    sample for sample with or without sleeping (tests/test_physics_world.py).
    """

    def __init__(
        self,
        params: GaitParams | None = None,
        *,
        mode: Mode = Mode.PHYSICS,
        config: WorldConfig | None = None,
        gui: bool = False,
        shared: SharedClient | None = None,
    ) -> None:
        self.mode = as_mode(mode)
        self.params = params or NAO_GAIT
        self.config = config or WorldConfig()
        sub = self.params.sample_time / self.config.time_step
        self.substeps = round(sub)
        if abs(sub - self.substeps) > 1e-6 or self.substeps < 1:
            step = self.config.time_step
            near = sorted({max(1, math.floor(sub)), max(1, math.ceil(sub))})
            raise PhysicsError(
                f"sample_time {show(self.params.sample_time)} s is not a multiple of the physics "
                f"step {step:g} s (e.g. {' or '.join(f'{k * step:g}' for k in near)} s)"
            )
        self._closed = False
        self.time = 0.0
        self.plan_to_field = np.zeros(3)
        self._q_prev = np.zeros(len(JOINT_NAMES))
        self._com_offset: np.ndarray | None = None
        self._last_plan_torso: np.ndarray | None = None
        self._height_target = self.params.walk_height
        self._height = self._height_target
        self.shared = shared
        self.backend: WorldBackend
        match self.mode:
            case Mode.PHYSICS:
                self.backend = PhysicsBackend(self.config, shared=shared, gui=gui)
            case Mode.KINEMATIC:
                self.backend = KinematicBackend(self._field_view)
        self.reset()

    @property
    def body(self) -> int:
        """The robot's PyBullet body id (-1 in kinematic mode)."""
        return self.backend.body

    def _check(self) -> None:
        if self._closed:
            raise WorldClosed("this World was closed")

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if not self._closed:
            self.backend.close()
        self._closed = True

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- frames -------------------------------------------------------------------------
    @staticmethod
    def _plan_torso(sample: GaitSample) -> np.ndarray:
        return np.array(
            (
                float(sample.com[0]),
                float(sample.com[1]),
                mean_yaw(float(sample.left_foot[3]), float(sample.right_foot[3])),
            )
        )

    def rebase(self, sample: GaitSample) -> None:
        """Declare that ``sample`` starts a new plan frame: map its torso onto the robot's."""
        self._check()
        here = self.measure_pose()
        self.plan_to_field = _plan_to_field(here, self._plan_torso(sample))
        self._last_plan_torso = self._plan_torso(sample)

    def _maybe_rebase(self, sample: GaitSample) -> None:
        t = self._plan_torso(sample)
        last = self._last_plan_torso
        if last is not None:
            x, y, yaw = t.tolist()
            x0, y0, yaw0 = last.tolist()
            d = math.hypot(x - x0, y - y0)
            dyaw = abs(wrap_angle(yaw - yaw0))
            if d > REBASE_JUMP[0] or dyaw > REBASE_JUMP[1]:
                self.rebase(sample)
        self._last_plan_torso = t

    def to_field(self, xy: np.ndarray) -> np.ndarray:
        """Plan-frame point(s) (..., 2) to the field frame through ``plan_to_field``."""
        return plan_to_field_map(self.plan_to_field)(xy)

    # ---- reset and tick -----------------------------------------------------------------
    @property
    def walk_height(self) -> float:
        """The height [m] the COM is held at now (moving to :meth:`set_walk_height`'s target)."""
        return self._height

    def set_walk_height(self, height: float) -> None:
        """Hold the COM at ``height`` [m] from now on, reached at ``WALK_HEIGHT_RATE`` (a gait
        with another ``GaitParams.walk_height`` takes over); a reset jumps to it. Raises
        ``PhysicsError`` (changing nothing) outside ``PARAM_RANGES['walk_height']``."""
        lo, hi = PARAM_RANGES["walk_height"]
        ok = isinstance(height, (int, float)) and not isinstance(height, bool)
        if not (ok and math.isfinite(height) and lo <= height <= hi):
            raise PhysicsError(f"walk height must lie in [{lo}, {hi}] m, got {height!r}")
        self._height_target = float(height)

    def _next_height(self) -> float:
        dz = WALK_HEIGHT_RATE * self.params.sample_time
        return self._height + min(max(self._height_target - self._height, -dz), dz)

    def _posture(
        self, sample: GaitSample, foot_tilt: np.ndarray | None = None, height: float | None = None
    ) -> Posture:
        z = self._height if height is None else height
        com = np.array([sample.com[0], sample.com[1], z])
        tol = POSTURE_TOL[self.mode]
        p = solve_posture(
            com,
            sample.left_foot,
            sample.right_foot,
            com_offset=self._com_offset,
            tol=tol,
            foot_tilt=foot_tilt,
            yaw_offset=sample.torso_yaw_offset if self.config.steady_torso_yaw else 0.0,
            limit_slack=LIMIT_SLACK[self.mode],
        )
        # the COM in the torso's yaw frame, Rz(yaw)ᵀ·(com − base), the next solve's warm start
        c, s = math.cos(p.base_yaw), math.sin(p.base_yaw)
        (gx, gy, gz), (bx, by, bz) = p.com.tolist(), p.base_position.tolist()
        dx, dy = gx - bx, gy - by
        self._com_offset = np.array((c * dx + s * dy, -s * dx + c * dy, gz - bz))
        return p

    def reset(
        self,
        pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        sample: GaitSample | None = None,
    ) -> Measurement:
        """Place the robot standing at ``pose`` (x, y, yaw) in the posture of ``sample``.

        ``sample`` defaults to :func:`standing_sample` at ``pose``; its plan frame is mapped so
        that its torso lands on ``pose``. The soles start 0.1 mm above the ground, joints at the
        sample's IK and at rest. Time restarts at 0.
        """
        self._check()
        pose_a = np.array(pose, dtype=float)
        if pose_a.shape != (3,) or not np.all(np.isfinite(pose_a)):
            raise PhysicsError(f"pose must be finite (x, y, yaw), got {pose!r}")
        sample = sample if sample is not None else standing_sample(tuple(pose_a), self.params)
        self._com_offset = None
        self._height = self._height_target
        posture = self._posture(sample)
        self.plan_to_field = _plan_to_field(pose_a, self._plan_torso(sample))
        self._last_plan_torso = self._plan_torso(sample)
        self._q_prev = posture.joint_angles.copy()
        self.time = 0.0
        self.backend.place(posture, *self._field_base(posture))
        return self._measure(sample, posture)

    def _field_view(self, posture: Posture) -> tuple[np.ndarray, tuple[float, ...], np.ndarray]:
        """The kinematic twin's field frame (sim/physics/backends.py ``FieldView``)."""
        return (*self._field_base(posture), self.plan_to_field)

    def _field_base(self, posture: Posture) -> tuple[np.ndarray, tuple[float, ...]]:
        xy = self.to_field(posture.base_position[:2])
        yaw = posture.base_yaw + self.plan_to_field[2]
        orn = pb.getQuaternionFromEuler([0.0, 0.0, yaw])
        return np.array([xy[0], xy[1], posture.base_position[2]]), orn

    def push(self, force: np.ndarray, duration: float) -> float:
        """Push the torso with ``force`` (fx, fy, fz) [N], field frame, for ``duration`` [s].

        Starts at the next physics sub-step and replaces a push still acting. Returns the impulse
        [N s] that will be applied (force × the sub-steps it covers). The kinematic world has no
        dynamics: it accepts the push and ignores it (returns 0). Raises ``PhysicsError`` (and
        changes nothing) for a non-finite force, one above ``PUSH_FORCE_MAX`` or a duration
        outside ``PUSH_DURATION_RANGE``.
        """
        self._check()
        f = np.asarray(force, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise PhysicsError(f"push force must be finite (fx, fy, fz) [N], got {force!r}")
        mag = math.hypot(*f)
        if not mag <= PUSH_FORCE_MAX:
            raise PhysicsError(f"push force {mag:.3g} N is above {PUSH_FORCE_MAX:g} N")
        lo, hi = PUSH_DURATION_RANGE
        if not (isinstance(duration, (int, float)) and lo <= duration <= hi):
            raise PhysicsError(f"push duration must lie in [{lo}, {hi}] s, got {duration!r}")
        return self.backend.push(f, duration)

    def tick(self, sample: GaitSample, foot_tilt: np.ndarray | None = None) -> Measurement:
        """Advance one sample period under ``sample`` and measure (see the module docstring).

        ``foot_tilt`` (2, 2) (roll, pitch) [rad] of the left and right sole relative to the
        upright torso (:func:`sim.robot.posture.ankle_pose`; a balance controller's levelling).
        """
        if self.shared is not None:
            raise PhysicsError("a world in a shared client is ticked by its owner (Arena.tick)")
        posture = self.prepare_tick(sample, foot_tilt)
        self.backend.advance(self.substeps)
        return self.finish_tick(sample, posture)

    def prepare_tick(self, sample: GaitSample, foot_tilt: np.ndarray | None = None) -> Posture:
        """First part of a tick: the posture of ``sample`` (with the soles' ``foot_tilt``, see
        :meth:`tick`) and the joint targets' rate."""
        self._check()
        if not isinstance(sample, GaitSample):
            raise PhysicsError(f"tick needs a GaitSample, got {type(sample).__name__}")
        height = self._next_height()
        posture = self._posture(sample, foot_tilt, height)  # UnreachablePose: nothing changed
        self._height = height
        self._maybe_rebase(sample)
        if self.shared is None and not np.array_equal(posture.joint_angles, self._q_prev):
            self.backend.wake()  # new motor targets: an arena wakes its robots itself
        self._q_new = posture.joint_angles.copy()
        self._qd = (self._q_new - self._q_prev) / self.params.sample_time
        self.backend.begin_tick(self._q_prev, self._qd)
        return posture

    def drive_substep(self, k: int) -> None:
        """Motor targets and the running push of physics sub-step ``k`` (1..substeps) of the
        prepared tick."""
        self.backend.substep(k)

    def finish_tick(self, sample: GaitSample, posture: Posture) -> Measurement:
        """Last part of a tick (after the sub-steps): advance the clock and measure."""
        self._q_prev = self._q_new
        self.time += self.params.sample_time
        return self._measure(sample, posture)

    def repeat_tick(self) -> Measurement:
        """A tick of a robot its owner knows did not move at all (a sleeping body in a shared
        client, standing under the same sample: :class:`sim.physics.arena.Arena`): the clock
        advances and the last measurement comes back with the new time, nothing re-solved or
        re-read (its state is bit for bit the one measured)."""
        self._check()
        if self._last_measurement is None:
            raise PhysicsError("repeat_tick needs a measured tick first")
        self.backend.invalidate()  # the client stepped (its ankle sensors read anew)
        self.time += self.params.sample_time
        self._last_measurement = replace(self._last_measurement, t=self.time)
        return self._last_measurement

    _last_measurement: Measurement | None = None

    # ---- measurement --------------------------------------------------------------------
    def foot_wrenches(self) -> np.ndarray:
        """(2, 6) ankle force [N] and moment [N m] per foot, field frame
        (:meth:`sim.physics.sensing.PhysicsSensors.foot_wrenches`); zeros in the kinematic
        world and at the first call, which switches the sensors on."""
        return self.backend.wrenches()

    def measure_pose(self) -> np.ndarray:
        """Current torso pose on the ground (x, y, yaw), field frame."""
        self._check()
        pose = self.backend.pose()
        if pose is not None:
            return pose
        if self._last_measurement is None:  # the kinematic twin: where it was last measured
            return self.plan_to_field.copy()
        return self._last_measurement.pose.copy()

    def _measure(self, sample: GaitSample, posture: Posture) -> Measurement:
        m = self.backend.measure(self.time, sample, posture)
        self._last_measurement = m
        return m


class KinematicWorld(World):
    """The kinematic twin: the robot sits exactly at the IK solution of each sample.

    Measured COM = model COM, COP = the LIP ZMP, per-foot COP = the loaded ankle, feet with
    z ≤ 1 µm are in contact, the weight is split between the feet by the lever rule of the ZMP
    along the ankle line. Same interface as :class:`World`.
    """

    def __init__(self, params: GaitParams | None = None, *, config: WorldConfig | None = None):
        super().__init__(params, mode=Mode.KINEMATIC, config=config)
