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
"""

from __future__ import annotations

import hashlib
import math
import os
import pathlib
import tempfile
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import pybullet as pb

from sim.gait.frames import compose, relative, wrap_angle
from sim.gait.params import PARAM_RANGES, GaitParams
from sim.gait.types import GaitSample
from sim.physics.errors import PhysicsError, WorldClosed
from sim.physics.sensing import (
    BodyLayout,
    Measurement,
    PhysicsSensors,
    kinematic_measurement,
)
from sim.physics.sensing import G as _G
from sim.robot.kinematics import JOINT_INDEX, JOINT_NAMES, LEG_INDEX
from sim.robot.model import NAO_LIP_HEIGHT, REST_POSTURE
from sim.robot.posture import Posture, mean_yaw, rot_z, solve_posture
from sim.robot.urdf_gen import URDF_PATH, urdf_text

Mode = Literal["physics", "kinematic"]
#: A planned-torso jump between consecutive samples beyond this (m, rad) means a new plan frame.
REBASE_JUMP = (0.05, 0.2)
#: Posture-solver COM tolerance [m] per mode: the kinematic world *is* the plan (its COM is
#: measured from the posture, 0.01 mm); the physics robot runs open loop and tracks the plan to
#: millimetres, so 0.1 mm saves a fixed-point iteration in most samples (2.5 → 1.9 on average).
POSTURE_TOL = {"kinematic": 1e-5, "physics": 1e-4}
#: Largest push force [N] and duration [s] :meth:`World.push` accepts (20 × the robot's weight,
#: and longer than any step: beyond these a "push" is not a disturbance of a walk any more).
PUSH_FORCE_MAX = 1000.0
PUSH_DURATION_RANGE = (0.001, 2.0)
#: Fastest change [m/s] of the height the world holds the COM at when a gait with another
#: ``walk_height`` takes over (:meth:`World.set_walk_height`): 1 mm per 20 ms sample, so the
#: 2 cm between the shipped presets take 0.4 s, slow against the ~1.3 s knee-bend settling of a
#: standing robot's pendulum (a step change would drop or lift the torso in one sample).
WALK_HEIGHT_RATE = 0.05
#: PyBullet constraint solvers by :attr:`WorldConfig.solver` name.
SOLVERS = {"si": pb.CONSTRAINT_SOLVER_LCP_SI, "mlcp-pgs": pb.CONSTRAINT_SOLVER_LCP_PGS}
_RIGID_URDF: pathlib.Path | None = None
#: The push force [N] of a sub-step without a push (read only: the measurement copies it).
_NO_PUSH = np.zeros(3)
_NO_PUSH.flags.writeable = False


def rigid_upper_body_urdf() -> pathlib.Path:
    """The model's URDF with the arm and head joints fixed at :data:`REST_POSTURE`.

    PyBullet loads URDFs from files only, so the text is written to the system's temporary
    folder under a name carrying its content hash: every process (pool workers, Ray workers,
    test runs) shares the one file instead of leaving a folder of its own behind, and a changed
    model gets a new name. It is written atomically (a unique file, then ``os.replace``), so
    processes starting together never read a half-written file.
    The posture solver holds the arms and head at the rest posture anyway
    (:func:`sim.robot.kinematics.legs_com`), so the rigid upper body has the same kinematics
    and mass distribution as the motor-held one, with 10 fewer degrees of freedom and motor
    constraints per physics step.
    """
    global _RIGID_URDF
    if _RIGID_URDF is None or not _RIGID_URDF.exists():
        text = urdf_text(fixed=REST_POSTURE)
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
        path = pathlib.Path(tempfile.gettempdir()) / f"nao_rigid_upper_body_{digest}.urdf"
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            fd, tmp = tempfile.mkstemp(prefix=path.stem, suffix=".tmp", dir=path.parent)
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            os.replace(tmp, path)
        _RIGID_URDF = path
    return _RIGID_URDF


@dataclass(frozen=True)
class WorldConfig:
    """Simulation settings (SI units).

    ``time_step`` [s] physics step; ``solver`` the PyBullet constraint solver (``"si"`` sequential
    impulse, PyBullet's default, or ``"mlcp-pgs"`` its MLCP solver with projected Gauss-Seidel:
    faster, but it prints to stdout when selected and turned 1.4–2.4° short on the turns);
    ``solver_iterations``; ``solver_residual`` lets the solver stop early once its residual is
    below it (PyBullet's ``solverResidualThreshold``; 0 keeps PyBullet's default).
    ``rigid_upper_body`` loads :func:`rigid_upper_body_urdf` (arms and head fixed at the rest
    posture the planner holds them at; only the 12 leg joints are motors), halving the cost of a
    physics step. The defaults (4 ms, SI, 100 iterations, residual 1e-3, rigid upper body, gain
    0.3) walk every acceptance walk as well as the earlier 2 ms / SI / 22-motor set-up at under
    half its cost (the measurements are in :data:`sim.physics.bench.TUNING`);
    ``WorldConfig(time_step=0.002, rigid_upper_body=False)`` is that earlier set-up. Motor
    ``position_gain``/``velocity_gain`` (PyBullet's, per step: retune them with the step) and
    torque limits ``leg_force``/``arm_force`` [N m]; ``friction`` μ of soles and ground (Bullet
    multiplies them: μ_eff = friction²); ``contact_force`` [N] above which a foot counts as loaded;
    a fall is a torso tilt above ``fall_tilt`` [rad] or a torso origin below ``fall_height`` [m].
    ``spinning_friction`` [m] adds torsional friction at the sole contacts (Bullet combines it as
    s_sole·μ_ground, the ground's own being 0): a 16 × 8 cm patch under uniform pressure resists
    about μ·N·0.04 m of yaw torque, which Bullet's few corner contact points under-represent
    (without it the support foot spins on faster walks). ``contact_stiffness``/``contact_damping``
    > 0 soften the sole contacts (0: Bullet's rigid default, which walked best). The height the
    world places the model's COM at is the gait's (``GaitParams.walk_height``, see
    :class:`World`), not a world setting. The world has no feedback of its own: it runs the
    samples it is given open loop (``sim.balance`` corrects them before they get here).
    """

    time_step: float = 0.004
    solver_iterations: int = 100
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    leg_force: float = 10.0
    arm_force: float = 5.0
    friction: float = 1.0
    contact_force: float = 1.0
    fall_tilt: float = math.radians(45.0)
    fall_height: float = 0.18
    solver_residual: float = 1e-3
    spinning_friction: float = 0.04
    contact_stiffness: float = 0.0
    contact_damping: float = 0.0
    solver: str = "si"
    rigid_upper_body: bool = True

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise PhysicsError(
                f"WorldConfig.solver must be one of {sorted(SOLVERS)}, got {self.solver!r}"
            )
        if not isinstance(self.rigid_upper_body, bool):
            raise PhysicsError("WorldConfig.rigid_upper_body must be a bool")
        for name in (
            "time_step",
            "position_gain",
            "velocity_gain",
            "leg_force",
            "arm_force",
            "friction",
            "contact_force",
            "fall_tilt",
            "fall_height",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise PhysicsError(f"WorldConfig.{name} must be finite and > 0, got {v!r}")
        if not 0.0002 <= self.time_step <= 0.005:
            raise PhysicsError(
                f"WorldConfig.time_step must lie in [0.2, 5] ms, got {self.time_step}"
            )
        for name in (
            "solver_residual",
            "spinning_friction",
            "contact_stiffness",
            "contact_damping",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise PhysicsError(f"WorldConfig.{name} must be finite and >= 0, got {v!r}")
        if not isinstance(self.solver_iterations, int) or self.solver_iterations < 1:
            raise PhysicsError("WorldConfig.solver_iterations must be a positive int")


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


def standing_sample(
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0), params: GaitParams | None = None
) -> GaitSample:
    """A standing gait sample at ``pose``: feet ±a beside the torso, COM above the ankle line."""
    prm = params or GaitParams(com_height=NAO_LIP_HEIGHT)
    x, y, yaw = (float(v) for v in pose)
    r = rot_z(yaw)
    a = prm.half_spacing
    lf = np.r_[np.array([x, y]) + (r @ [0.0, a, 0.0])[:2], 0.0, yaw]
    rf = np.r_[np.array([x, y]) + (r @ [0.0, -a, 0.0])[:2], 0.0, yaw]
    com = np.array([x, y, prm.com_height])
    zmp = np.array([x, y])
    return GaitSample(0.0, "stand", "double", com, np.zeros(3), zmp, zmp, lf, rf, None)


@dataclass(frozen=True)
class SharedClient:
    """A PyBullet client several worlds share: its id and its ground plane's body id."""

    client: int
    plane: int


def configure_client(client: int, config: WorldConfig) -> int:
    """Gravity, time step and solver of ``config`` on ``client``; returns its new ground plane."""
    c = client
    if config.solver_residual > 0.0:
        pb.setPhysicsEngineParameter(
            solverResidualThreshold=config.solver_residual, physicsClientId=c
        )
    pb.setGravity(0.0, 0.0, -_G, physicsClientId=c)
    pb.setTimeStep(config.time_step, physicsClientId=c)
    pb.setPhysicsEngineParameter(
        numSolverIterations=config.solver_iterations,
        constraintSolverType=SOLVERS[config.solver],
        physicsClientId=c,
    )
    plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
    body = pb.createMultiBody(0.0, plane, physicsClientId=c)
    pb.changeDynamics(body, -1, lateralFriction=config.friction, physicsClientId=c)
    return body


@dataclass(frozen=True)
class LoadedNao:
    """A NAO loaded into a PyBullet client (:func:`load_nao`): its body id, the motor-driven
    joints (names in :data:`JOINT_NAMES` order, their index there and their Bullet ids), the base
    frame's offset from the COM of the base link, per-motor torque limits and PD gains, and the
    sensors reading it."""

    body: int
    driven: list[str]
    driven_index: np.ndarray
    joint_ids: list[int]
    base_offset: np.ndarray
    forces: list[float]
    kp: list[float]
    kd: list[float]
    sensors: PhysicsSensors


def load_nao(client: int, plane: int, cfg: WorldConfig) -> LoadedNao:
    """Load the model (``cfg.rigid_upper_body``: arms and head fixed) into ``client`` with the
    soles' friction and contact settings of ``cfg``."""
    c = client
    urdf = rigid_upper_body_urdf() if cfg.rigid_upper_body else URDF_PATH
    body = pb.loadURDF(
        str(urdf), [0.0, 0.0, 0.5], flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c
    )
    n = pb.getNumJoints(body, physicsClientId=c)
    bullet_index: dict[str, int] = {}
    link_index: dict[str, int] = {}
    for i in range(n):
        info = pb.getJointInfo(body, i, physicsClientId=c)
        bullet_index[info[1].decode()] = i
        link_index[info[12].decode()] = i
    # the motor-driven joints (all 22, or the 12 leg joints with a rigid upper body)
    driven = [nm for nm in JOINT_NAMES if not (cfg.rigid_upper_body and nm in REST_POSTURE)]
    joint_ids = [bullet_index[nm] for nm in driven]
    foot_pair = (link_index["LFoot"], link_index["RFoot"])
    for i in foot_pair:
        pb.changeDynamics(
            body, i, lateralFriction=cfg.friction, spinningFriction=cfg.spinning_friction,
            physicsClientId=c,
        )  # fmt: skip
        if cfg.contact_stiffness > 0.0:
            pb.changeDynamics(
                body, i, contactStiffness=cfg.contact_stiffness,
                contactDamping=cfg.contact_damping, physicsClientId=c,
            )  # fmt: skip
    link_ids = list(range(n))
    masses = np.array([pb.getDynamicsInfo(body, i, physicsClientId=c)[0] for i in [-1, *link_ids]])
    base_offset = np.array(pb.getDynamicsInfo(body, -1, physicsClientId=c)[3])
    driven_index = np.array([JOINT_INDEX[nm] for nm in driven])
    layout = BodyLayout(
        client=c, body=body, plane=plane, link_ids=link_ids, masses=masses,
        base_offset=base_offset, foot_pair=foot_pair, joint_ids=joint_ids,
        driven_index=driven_index,
    )  # fmt: skip
    sensors = PhysicsSensors(
        layout,
        contact_force=cfg.contact_force,
        fall_tilt=cfg.fall_tilt,
        fall_height=cfg.fall_height,
    )
    return LoadedNao(
        body=body,
        driven=driven,
        driven_index=driven_index,
        joint_ids=joint_ids,
        base_offset=base_offset,
        forces=[cfg.leg_force if nm in NAO_LEG_NAMES else cfg.arm_force for nm in driven],
        kp=[cfg.position_gain] * len(driven),
        kd=[cfg.velocity_gain] * len(driven),
        sensors=sensors,
    )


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
    """

    def __init__(
        self,
        params: GaitParams | None = None,
        *,
        mode: Mode = "physics",
        config: WorldConfig | None = None,
        gui: bool = False,
        shared: SharedClient | None = None,
    ) -> None:
        if mode not in ("physics", "kinematic"):
            raise PhysicsError(f"mode must be 'physics' or 'kinematic', got {mode!r}")
        self.params = params or GaitParams(com_height=NAO_LIP_HEIGHT)
        self.config = config or WorldConfig()
        self.mode: Mode = mode
        sub = self.params.sample_time / self.config.time_step
        self.substeps = round(sub)
        if abs(sub - self.substeps) > 1e-6 or self.substeps < 1:
            raise PhysicsError(
                f"sample_time {self.params.sample_time} s is not a multiple of the physics step "
                f"{self.config.time_step} s"
            )
        self._closed = False
        self._client = -1
        self.time = 0.0
        self.plan_to_field = np.zeros(3)
        self._q_prev = np.zeros(len(JOINT_NAMES))
        self._com_offset: np.ndarray | None = None
        self._last_plan_torso: np.ndarray | None = None
        self._push_force = np.zeros(3)
        self._push_last = np.zeros(3)
        self._push_steps = 0
        self._height_target = self.params.walk_height
        self._height = self._height_target
        self.shared = shared
        if mode == "physics":
            if shared is None:
                self._connect(gui)
            else:
                self._client, self._plane = shared.client, shared.plane
            self._load_robot()
        self.reset()

    # ---- set-up -------------------------------------------------------------------------
    def _connect(self, gui: bool) -> None:
        """Own DIRECT (or GUI) client with the configured physics and a ground plane."""
        self._client = pb.connect(pb.GUI if gui else pb.DIRECT)
        self._plane = configure_client(self._client, self.config)

    def _load_robot(self) -> None:
        nao = load_nao(self._client, self._plane, self.config)
        self._body, self._driven, self._driven_index = nao.body, nao.driven, nao.driven_index
        self._joint_ids, self._base_offset, self._sensors = (
            nao.joint_ids, nao.base_offset, nao.sensors,
        )  # fmt: skip
        self._forces, self._kp, self._kd = nao.forces, nao.kp, nao.kd

    @property
    def body(self) -> int:
        """The robot's PyBullet body id (-1 in kinematic mode)."""
        return getattr(self, "_body", -1)

    def _check(self) -> None:
        if self._closed:
            raise WorldClosed("this World was closed")

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if not self._closed and self._client >= 0 and self.shared is None:
            pb.disconnect(self._client)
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
        x, y, yaw = self.plan_to_field
        r = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        return np.asarray(xy, dtype=float) @ r.T + np.array([x, y])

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
        self._push_force = np.zeros(3)
        self._push_last = np.zeros(3)
        self._push_steps = 0
        if self.mode == "physics":
            self._sensors.invalidate()
            c = self._client
            base, orn = self._field_base(posture)
            base[2] += 1e-4
            rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
            pb.resetBasePositionAndOrientation(
                self._body, base + rot @ self._base_offset, orn, physicsClientId=c
            )
            pb.resetBaseVelocity(self._body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
            for nm, j in zip(self._driven, self._joint_ids, strict=True):
                pb.resetJointState(
                    self._body, j, posture.joint_angles[JOINT_INDEX[nm]], 0.0, physicsClientId=c
                )
            self._drive(
                posture.joint_angles[self._driven_index].tolist(), [0.0] * len(self._driven)
            )
        return self._measure(sample, posture)

    def _field_base(self, posture: Posture) -> tuple[np.ndarray, tuple[float, ...]]:
        xy = self.to_field(posture.base_position[:2])
        yaw = posture.base_yaw + self.plan_to_field[2]
        orn = pb.getQuaternionFromEuler([0.0, 0.0, yaw])
        return np.array([xy[0], xy[1], posture.base_position[2]]), orn

    def _drive(self, q: list[float], qd: list[float]) -> None:
        """Motor targets ``q``/``qd`` of the driven joints (``self._driven`` order)."""
        pb.setJointMotorControlArray(
            self._body,
            self._joint_ids,
            pb.POSITION_CONTROL,
            targetPositions=q,
            targetVelocities=qd,
            forces=self._forces,
            positionGains=self._kp,
            velocityGains=self._kd,
            physicsClientId=self._client,
        )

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
        if self.mode != "physics":
            return 0.0
        self._push_steps = max(1, round(duration / self.config.time_step))
        self._push_force = f
        return mag * self._push_steps * self.config.time_step

    def _apply_push(self) -> None:
        if self._push_steps <= 0:
            self._push_last = _NO_PUSH
            return
        self._push_last = self._push_force
        pos, _ = pb.getBasePositionAndOrientation(self._body, physicsClientId=self._client)
        pb.applyExternalForce(
            self._body,
            -1,
            self._push_force.tolist(),
            list(pos),
            pb.WORLD_FRAME,
            physicsClientId=self._client,
        )
        self._push_steps -= 1

    def tick(self, sample: GaitSample, foot_tilt: np.ndarray | None = None) -> Measurement:
        """Advance one sample period under ``sample`` and measure (see the module docstring).

        ``foot_tilt`` (2, 2) (roll, pitch) [rad] of the left and right sole relative to the
        upright torso (:func:`sim.robot.posture.ankle_pose`; a balance controller's levelling).
        """
        if self.shared is not None:
            raise PhysicsError("a world in a shared client is ticked by its owner (Arena.tick)")
        posture = self.prepare_tick(sample, foot_tilt)
        if self.mode == "physics":
            for k in range(1, self.substeps + 1):
                self.drive_substep(k)
                pb.stepSimulation(physicsClientId=self._client)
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
        self._q_new = posture.joint_angles.copy()
        self._qd = (self._q_new - self._q_prev) / self.params.sample_time
        if self.mode == "physics":  # the driven joints' share, for the sub-steps that follow
            self._sensors.invalidate()
            idx = self._driven_index
            self._drv_prev = self._q_prev[idx].tolist()
            self._drv_qd_list = self._qd[idx].tolist()
        return posture

    def drive_substep(self, k: int) -> None:
        """Motor targets and the running push of physics sub-step ``k`` (1..substeps) of the
        prepared tick."""
        h = k * self.config.time_step
        q = [p + v * h for p, v in zip(self._drv_prev, self._drv_qd_list, strict=True)]
        self._drive(q, self._drv_qd_list)
        self._apply_push()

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
        if self.mode == "physics":
            self._sensors.invalidate()  # the client stepped (its ankle sensors read anew)
        self.time += self.params.sample_time
        self._last_measurement = replace(self._last_measurement, t=self.time)
        return self._last_measurement

    _last_measurement: Measurement | None = None

    # ---- measurement --------------------------------------------------------------------
    def foot_wrenches(self) -> np.ndarray:
        """(2, 6) ankle force [N] and moment [N m] per foot, field frame
        (:meth:`sim.physics.sensing.PhysicsSensors.foot_wrenches`); zeros in the kinematic
        world and at the first call, which switches the sensors on."""
        if self.body < 0:
            return np.zeros((2, 6))
        return self._sensors.foot_wrenches()

    def measure_pose(self) -> np.ndarray:
        """Current torso pose on the ground (x, y, yaw), field frame."""
        self._check()
        if self.mode == "kinematic":
            if self._last_measurement is None:
                return self.plan_to_field.copy()
            return self._last_measurement.pose.copy()
        return self._sensors.pose()

    def _measure(self, sample: GaitSample, posture: Posture) -> Measurement:
        if self.mode == "physics":
            m = self._sensors.measure(t=self.time, posture=posture, push=self._push_last)
        else:
            base, orn = self._field_base(posture)
            m = kinematic_measurement(
                t=self.time,
                sample=sample,
                posture=posture,
                base=base,
                orn_xyzw=orn,
                plan_to_field=self.plan_to_field,
            )
        self._last_measurement = m
        return m


NAO_LEG_NAMES = frozenset(JOINT_NAMES[i] for s in ("left", "right") for i in LEG_INDEX[s])


class KinematicWorld(World):
    """The kinematic twin: the robot sits exactly at the IK solution of each sample.

    Measured COM = model COM, COP = the LIP ZMP, per-foot COP = the loaded ankle, feet with
    z ≤ 1 µm are in contact, the weight is split between the feet by the lever rule of the ZMP
    along the ankle line. Same interface as :class:`World`.
    """

    def __init__(self, params: GaitParams | None = None, *, config: WorldConfig | None = None):
        super().__init__(params, mode="kinematic", config=config)
