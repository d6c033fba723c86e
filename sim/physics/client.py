"""A PyBullet client with NAOs in it: the simulation settings, the client's physics, the model.

:class:`WorldConfig` holds every setting of the simulation (time step, solver, motor gains and
limits, friction, fall criteria), :func:`configure_client` applies its physics to a client and
adds the ground plane, and :func:`load_nao` loads the model (the rigid-upper-body URDF of
:func:`rigid_upper_body_urdf` by default) with its motors and sensors. A
:class:`sim.physics.world.World` uses one client of its own; an :class:`sim.physics.arena.Arena`
puts several robots into one (:class:`SharedClient`).
"""

from __future__ import annotations

import hashlib
import math
import os
import pathlib
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from sim.gravity import G as _G
from sim.physics.errors import PhysicsError
from sim.physics.sensing import BodyLayout, PhysicsSensors
from sim.robot.kinematics import JOINT_INDEX, JOINT_NAMES, LEG_INDEX
from sim.robot.model import REST_POSTURE
from sim.robot.urdf_gen import URDF_PATH, urdf_text
from sim.sides import SIDES

#: PyBullet constraint solvers by :attr:`WorldConfig.solver` name.
SOLVERS = {"si": pb.CONSTRAINT_SOLVER_LCP_SI, "mlcp-pgs": pb.CONSTRAINT_SOLVER_LCP_PGS}
_RIGID_URDF: pathlib.Path | None = None


def rigid_upper_body_urdf() -> pathlib.Path:
    """The model's URDF with the arm and head joints fixed at :data:`REST_POSTURE` and their
    links folded into the torso link (:func:`sim.robot.urdf_gen.urdf_text`, ``merge_fixed``).

    PyBullet loads URDFs from files only, so the text is written to the system's temporary
    folder under a name carrying its content hash: every process (pool workers, Ray workers,
    test runs) shares the one file instead of leaving a folder of its own behind, and a changed
    model gets a new name. It is written atomically (a unique file, then ``os.replace``), so
    processes starting together never read a half-written file.
    The posture solver holds the arms and head at the rest posture anyway
    (:func:`sim.robot.kinematics.legs_com`), so the rigid upper body has the same kinematics
    and mass distribution as the motor-held one, with 10 fewer degrees of freedom and motor
    constraints per physics step. Folding the 10 fixed links into the torso (one rigid body of
    the same mass, COM and inertia) leaves PyBullet 12 links instead of 22 to visit in every
    step, which cuts a standing robot's step by about a quarter (PyBullet's own
    ``URDF_MERGE_FIXED_LINKS`` prints to stdout and put the folded COM 1.4 cm off).
    """
    global _RIGID_URDF
    if _RIGID_URDF is None or not _RIGID_URDF.exists():
        text = urdf_text(fixed=REST_POSTURE, merge_fixed=True)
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
    :class:`World`), not a world setting. ``steady_torso_yaw`` turns the torso at the constant
    rate the samples ask for during a swing (their ``torso_yaw_offset``, sim/gait/segments.py
    "Torso yaw"); False holds it at the feet's mean yaw, as before. ``sleep_when_standing``: a
    robot in a client of its own may sleep (Bullet deactivation) while its joint targets do not
    change, as an arena's standing robots do (:class:`sim.physics.world.World`, "Standing
    still"); False keeps it awake. The world has no feedback of its own: it runs the samples it
    is given open loop (``sim.balance`` corrects them before they get here).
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
    steady_torso_yaw: bool = True
    sleep_when_standing: bool = True

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise PhysicsError(
                f"WorldConfig.solver must be one of {sorted(SOLVERS)}, got {self.solver!r}"
            )
        for name in ("rigid_upper_body", "steady_torso_yaw", "sleep_when_standing"):
            if not isinstance(getattr(self, name), bool):
                raise PhysicsError(f"WorldConfig.{name} must be a bool")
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
    joints (names in :data:`JOINT_NAMES` order, their index there and their Bullet ids), the
    base's inertial frame in the torso link frame (``base_offset`` [m], ``base_orn``), per-motor
    torque limits and PD gains, and the sensors reading it."""

    body: int
    driven: list[str]
    driven_index: np.ndarray
    joint_ids: list[int]
    base_offset: np.ndarray
    base_orn: tuple[float, ...]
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
    base_info = pb.getDynamicsInfo(body, -1, physicsClientId=c)
    base_offset, base_orn = np.array(base_info[3]), tuple(base_info[4])
    driven_index = np.array([JOINT_INDEX[nm] for nm in driven])
    layout = BodyLayout(
        client=c, body=body, plane=plane, link_ids=link_ids, masses=masses,
        base_offset=base_offset, base_orn=base_orn, foot_pair=foot_pair, joint_ids=joint_ids,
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
        base_orn=base_orn,
        forces=[cfg.leg_force if nm in NAO_LEG_NAMES else cfg.arm_force for nm in driven],
        kp=[cfg.position_gain] * len(driven),
        kd=[cfg.velocity_gain] * len(driven),
        sensors=sensors,
    )


NAO_LEG_NAMES = frozenset(JOINT_NAMES[i] for s in SIDES for i in LEG_INDEX[s])
