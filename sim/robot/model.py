"""NAO description: the one source of truth for the URDF, the kinematics and the COM.

Dimensions, masses, link COM positions and joint limits are Aldebaran's published NAO H25
(V3.3+/V4) figures as quoted in ARCHITECTURE.md ("Reference numbers"); the arm/head COMs and
masses come from the same Aldebaran "masses" table. The hand and wrist are lumped into the forearm
(no wrist joints). Right-side links are the mirror image (y → −y) of the left ones.

Inertias: Aldebaran's tensors are not reproduced here. Each link's inertia is that of a solid
primitive (box, cylinder or sphere, ``Link.inertia_shape``) of the link's mass, centred on the link
COM, computed by :func:`primitive_inertia`. They are of the right order, not the real tensors.

HipYawPitch: built as SimSpark's NAO does, with an **independent** joint per leg. Each axis is
tilted 45° in the y–z plane, left (0, 1/√2, −1/√2), right (0, 1/√2, 1/√2), so that the same angle on
both legs yaws both feet inwards as the real robot's single shared motor would.

Frames: every joint frame is parallel to the torso frame at q = 0 (NAO convention: x forward,
y left, z up); a joint is a translation ``xyz`` from its parent link frame and a rotation about
``axis``. The foot link frame is the ankle frame; its sole is ``FOOT_HEIGHT`` below it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from sim.robot.errors import RobotError
from sim.sides import SIDES, Side  # SIDES re-exported: the robot room names its legs

# ---- Kinematic dimensions [m] (Kouretes NAOKinematics / Aldebaran docs) -----------------------
HIP_OFFSET_Y = 0.050
HIP_OFFSET_Z = 0.085
THIGH_LENGTH = 0.100
TIBIA_LENGTH = 0.1029
FOOT_HEIGHT = 0.04519
NECK_OFFSET_Z = 0.1265
SHOULDER_OFFSET_Y = 0.098
SHOULDER_OFFSET_Z = 0.100
UPPER_ARM_LENGTH = 0.105
ELBOW_OFFSET_Y = 0.015
LOWER_ARM_LENGTH = 0.05595
#: Sole box [m]: length (x), width (y), thickness (z). Centred under the ankle.
SOLE_SIZE = (0.16, 0.08, 0.015)

#: Tilt of the HipYawPitch axis from the y axis in the y–z plane [rad].
HIP_YAW_PITCH_TILT = math.pi / 4.0

#: Whole-body COM height above the ground [m] the model walks at. With these masses the COM is
#: only ~0.28 m above the soles with straight legs (see ``tests/test_robot_model.py``), so the
#: paper's z_G = 0.30 m is out of reach; 0.26 m leaves ~2 cm of knee bend in reserve.
NAO_WALK_COM_HEIGHT = 0.26
#: Pendulum height [m] to plan the LIP with for this model, while its COM is placed at
#: ``NAO_WALK_COM_HEIGHT``. The stance leg hardly moves, so the lateral COM acceleration the LIP
#: asks for is carried by the upper body, high above the COM: the multibody ZMP of the planned
#: motion is p = y_G − (z_eff/g)·ÿ_G with z_eff ≈ 0.32–0.33 m (measured from the planned motion:
#: a 9–12 mm outward bias for 40–43 mm of |y_G − p|), not z_G. Planning with T_C = √(z_eff/g)
#: puts the multibody ZMP back on the planned one (see sim/physics/bench.py for the walks).
NAO_LIP_HEIGHT = 0.32

LEG_JOINT_SUFFIXES = ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")


class GeomKind(StrEnum):
    """Primitive shape by size [m]: box (x, y, z), cylinder (radius, length; axis z), sphere (r)."""

    BOX = "box"
    CYLINDER = "cylinder"
    SPHERE = "sphere"


@dataclass(frozen=True)
class Geom:
    """A primitive shape in its link frame.

    ``kind`` 'box' (size = (x, y, z) [m]), 'cylinder' (size = (radius, length) [m], axis along
    the shape's z) or 'sphere' (size = (radius,)), a :class:`GeomKind` (its plain string value is
    accepted); ``xyz`` [m] and ``rpy`` [rad] place it; ``material`` names an entry of
    :data:`MATERIALS`.
    """

    kind: GeomKind
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    material: str = "white"

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "kind", GeomKind(self.kind))
        except ValueError:
            raise RobotError(f"unknown primitive kind {self.kind!r}") from None


@dataclass(frozen=True)
class Link:
    """A rigid link: ``mass`` [kg], ``com`` [m] in the link frame, shapes, inertia primitive."""

    name: str
    mass: float
    com: tuple[float, float, float]
    visuals: tuple[Geom, ...]
    collisions: tuple[Geom, ...] = ()
    inertia_shape: Geom | None = None

    @property
    def inertia(self) -> np.ndarray:
        """3×3 inertia tensor [kg m²] about the COM, link axes (see :func:`primitive_inertia`)."""
        shape = self.inertia_shape or self.visuals[0]
        return primitive_inertia(shape, self.mass)


@dataclass(frozen=True)
class Joint:
    """A revolute joint: ``parent`` → ``child`` at ``xyz`` [m], rotation about unit ``axis``.

    ``lower``/``upper`` [rad], ``effort`` [N m], ``velocity`` [rad/s].
    """

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass(frozen=True)
class RobotDescription:
    """Links and joints of the robot; ``joints`` are ordered parents-before-children."""

    name: str
    base: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    _by_link: dict[str, Link] = field(init=False, repr=False, compare=False)
    _by_joint: dict[str, Joint] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_link", {lk.name: lk for lk in self.links})
        object.__setattr__(self, "_by_joint", {j.name: j for j in self.joints})
        seen = {self.base}
        for j in self.joints:
            if j.parent not in seen:
                raise RobotError(f"joint {j.name}: parent {j.parent} not defined before it")
            if j.child not in self._by_link:
                raise RobotError(f"joint {j.name}: unknown child link {j.child}")
            seen.add(j.child)

    def link(self, name: str) -> Link:
        """The link called ``name``; ``KeyError`` if absent."""
        return self._by_link[name]

    def joint(self, name: str) -> Joint:
        """The joint called ``name``; ``KeyError`` if absent."""
        return self._by_joint[name]

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of all actuated joints, in description order."""
        return tuple(j.name for j in self.joints)

    @property
    def total_mass(self) -> float:
        """Sum of the link masses [kg]."""
        return float(sum(lk.mass for lk in self.links))


def primitive_inertia(shape: Geom, mass: float) -> np.ndarray:
    """Inertia tensor [kg m²] of a solid ``shape`` of ``mass`` [kg], rotated into the link axes.

    Box: m/12 (b² + c²) etc.; cylinder (radius r, length h, axis z): m(3r² + h²)/12 across,
    m r²/2 along; sphere: 2 m r²/5. The rotation is the shape's ``rpy`` (R = Rz Ry Rx).
    """
    match shape.kind:
        case GeomKind.BOX:
            a, b, c = shape.size
            d = np.array([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 12.0
        case GeomKind.CYLINDER:
            r, h = shape.size
            across = mass * (3.0 * r * r + h * h) / 12.0
            d = np.array([across, across, 0.5 * mass * r * r])
        case GeomKind.SPHERE:
            (r,) = shape.size
            d = np.full(3, 0.4 * mass * r * r)
        case _:
            raise RobotError(f"unknown primitive kind {shape.kind!r}")
    rot = rpy_matrix(shape.rpy)
    return rot @ np.diag(d) @ rot.T


def rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF roll-pitch-yaw [rad] to a rotation matrix, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


#: RGBA colours of the visual materials.
MATERIALS: dict[str, tuple[float, float, float, float]] = {
    "white": (0.92, 0.92, 0.90, 1.0),
    "grey": (0.35, 0.36, 0.40, 1.0),
    "orange": (0.95, 0.50, 0.10, 1.0),
    "blue": (0.15, 0.35, 0.80, 1.0),
}

_ALONG_X = (0.0, math.pi / 2.0, 0.0)  # rpy turning a cylinder's z axis onto x
_ALONG_Y = (math.pi / 2.0, 0.0, 0.0)  # rpy turning a cylinder's z axis onto y


def _mirror(v: tuple[float, float, float]) -> tuple[float, float, float]:
    return (v[0], -v[1], v[2])


def _leg(side: Side) -> tuple[list[Link], list[Joint]]:
    s = float(side.sign)
    p = side.letter
    mir = (lambda v: v) if side == Side.LEFT else _mirror
    sole_z = -FOOT_HEIGHT + 0.5 * SOLE_SIZE[2]
    sole = Geom(GeomKind.BOX, SOLE_SIZE, (0.0, 0.0, sole_z), material="blue")
    links = [
        Link(
            f"{p}Pelvis",
            0.07118,
            mir((-0.00781, -0.01114, 0.02661)),
            (Geom(GeomKind.SPHERE, (0.022,), material="grey"),),
        ),
        Link(
            f"{p}Hip",
            0.13053,
            mir((-0.01549, 0.00029, -0.00515)),
            (Geom(GeomKind.CYLINDER, (0.022, 0.05), rpy=_ALONG_X, material="grey"),),
        ),
        Link(
            f"{p}Thigh",
            0.38976,
            mir((0.00138, 0.00221, -0.05373)),
            (Geom(GeomKind.CYLINDER, (0.028, THIGH_LENGTH), (0.0, 0.0, -0.5 * THIGH_LENGTH)),),
        ),
        Link(
            f"{p}Tibia",
            0.29163,
            mir((0.00453, 0.00225, -0.04936)),
            (Geom(GeomKind.CYLINDER, (0.025, TIBIA_LENGTH), (0.0, 0.0, -0.5 * TIBIA_LENGTH)),),
        ),
        Link(
            f"{p}AnklePitch",
            0.13415,
            mir((0.00045, 0.00029, 0.00685)),
            (Geom(GeomKind.CYLINDER, (0.02, 0.05), rpy=_ALONG_Y, material="grey"),),
        ),
        Link(
            f"{p}Foot",
            0.16171,
            mir((0.02542, 0.0033, -0.03239)),
            (Geom(GeomKind.BOX, (0.06, 0.05, 0.03), (0.0, 0.0, -0.018), material="orange"), sole),
            collisions=(sole,),
            inertia_shape=Geom(GeomKind.BOX, (SOLE_SIZE[0], SOLE_SIZE[1], FOOT_HEIGHT)),
        ),
    ]
    l0, u0 = -1.1453, 0.7408  # HipYawPitch: the same limits on both legs (mirror-symmetric axes)
    roll_l = (-0.3794, 0.7904) if side == Side.LEFT else (-0.7904, 0.3794)
    aroll = (-0.3978, 0.769) if side == Side.LEFT else (-0.769, 0.3978)
    c = math.cos(HIP_YAW_PITCH_TILT)
    names = [f"{p}{x}" for x in LEG_JOINT_SUFFIXES]
    spec = [
        ("torso", (0.0, s * HIP_OFFSET_Y, -HIP_OFFSET_Z), (0.0, c, -s * c), (l0, u0), 10.0),
        (links[0].name, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), roll_l, 10.0),
        (links[1].name, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-1.7739, 0.484), 10.0),
        (links[2].name, (0.0, 0.0, -THIGH_LENGTH), (0.0, 1.0, 0.0), (-0.0923, 2.1125), 10.0),
        (links[3].name, (0.0, 0.0, -TIBIA_LENGTH), (0.0, 1.0, 0.0), (-1.1895, 0.9227), 10.0),
        (links[4].name, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), aroll, 10.0),
    ]
    joints = [
        Joint(n, parent, lk.name, xyz, axis, lim[0], lim[1], eff, 6.4)
        for n, (parent, xyz, axis, lim, eff), lk in zip(names, spec, links, strict=True)
    ]
    return links, joints


def _arm(side: Side) -> tuple[list[Link], list[Joint]]:
    s = float(side.sign)
    p = side.letter
    mir = (lambda v: v) if side == Side.LEFT else _mirror
    fore_len = LOWER_ARM_LENGTH + 0.058
    links = [
        Link(
            f"{p}Shoulder",
            0.07504,
            mir((-0.00165, -0.02663, 0.00014)),
            (Geom(GeomKind.SPHERE, (0.028,), material="grey"),),
        ),
        Link(
            f"{p}Bicep",
            0.15794,
            mir((0.02455, 0.00563, 0.0033)),
            (
                Geom(
                    GeomKind.CYLINDER,
                    (0.024, UPPER_ARM_LENGTH),
                    (0.5 * UPPER_ARM_LENGTH, 0.0, 0.0),
                    _ALONG_X,
                ),
            ),
        ),
        Link(
            f"{p}Elbow",
            0.06483,
            mir((-0.02744, 0.0, -0.00014)),
            (Geom(GeomKind.SPHERE, (0.02,), material="grey"),),
        ),
        # forearm + wrist + hand lumped (0.07778 + 0.18533 kg); COM of the pair
        Link(
            f"{p}ForeArm",
            0.26311,
            mir((0.07115, 0.00021, 0.00239)),
            (Geom(GeomKind.CYLINDER, (0.021, fore_len), (0.5 * fore_len, 0.0, 0.0), _ALONG_X),),
        ),
    ]
    roll = (-0.3142, 1.3265) if side == Side.LEFT else (-1.3265, 0.3142)
    eroll = (-1.5446, -0.0349) if side == Side.LEFT else (0.0349, 1.5446)
    spec = [
        (
            "ShoulderPitch",
            "torso",
            (0.0, s * SHOULDER_OFFSET_Y, SHOULDER_OFFSET_Z),
            (0.0, 1.0, 0.0),
            (-2.0857, 2.0857),
        ),
        ("ShoulderRoll", links[0].name, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), roll),
        (
            "ElbowYaw",
            links[1].name,
            (UPPER_ARM_LENGTH, s * ELBOW_OFFSET_Y, 0.0),
            (1.0, 0.0, 0.0),
            (-2.0857, 2.0857),
        ),
        ("ElbowRoll", links[2].name, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), eroll),
    ]
    joints = [
        Joint(p + n, parent, lk.name, xyz, axis, lim[0], lim[1], 5.0, 8.3)
        for (n, parent, xyz, axis, lim), lk in zip(spec, links, strict=True)
    ]
    return links, joints


def _build() -> RobotDescription:
    torso_box = Geom(GeomKind.BOX, (0.085, 0.14, 0.16), (-0.005, 0.0, 0.035))
    torso = Link(
        "torso",
        1.0496,
        (-0.00413, 0.0, 0.04342),
        (torso_box, Geom(GeomKind.BOX, (0.06, 0.13, 0.03), (-0.01, 0.0, -0.06), material="grey")),
        collisions=(torso_box,),
        inertia_shape=torso_box,
    )
    head_ball = Geom(GeomKind.SPHERE, (0.062,), (0.0, 0.0, 0.058))
    links = [
        torso,
        Link(
            "Neck",
            0.07842,
            (-1e-05, 0.0, -0.02742),
            (Geom(GeomKind.CYLINDER, (0.018, 0.04), (0.0, 0.0, -0.02), material="grey"),),
        ),
        Link(
            "Head",
            0.60533,
            (-0.00112, 0.0, 0.05258),
            (head_ball, Geom(GeomKind.SPHERE, (0.012,), (0.055, 0.0, 0.07), material="orange")),
            collisions=(head_ball,),
            inertia_shape=head_ball,
        ),
    ]
    joints = [
        Joint(
            "HeadYaw",
            "torso",
            "Neck",
            (0.0, 0.0, NECK_OFFSET_Z),
            (0.0, 0.0, 1.0),
            -2.0857,
            2.0857,
            5.0,
            8.3,
        ),
        Joint(
            "HeadPitch", "Neck", "Head", (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), -0.6720, 0.5149, 5.0, 7.2
        ),
    ]
    for side in SIDES:
        lk, jt = _arm(side)
        links += lk
        joints += jt
    for side in SIDES:
        lk, jt = _leg(side)
        links += lk
        joints += jt
    return RobotDescription("nao", "torso", tuple(links), tuple(joints))


#: The NAO description every other module reads.
NAO = _build()

#: Leg joint names per side, hip to ankle.
LEG_JOINTS: dict[str, tuple[str, ...]] = {
    side: tuple(side.letter + x for x in LEG_JOINT_SUFFIXES) for side in SIDES
}
#: Foot (ankle) link per side.
FOOT_LINKS = {side: f"{side.letter}Foot" for side in SIDES}

#: Arm and head posture held while walking [rad]: arms hanging slightly forward and out.
REST_POSTURE: dict[str, float] = {
    "HeadYaw": 0.0,
    "HeadPitch": 0.0,
    "LShoulderPitch": 1.45,
    "LShoulderRoll": 0.15,
    "LElbowYaw": -1.2,
    "LElbowRoll": -0.45,
    "RShoulderPitch": 1.45,
    "RShoulderRoll": -0.15,
    "RElbowYaw": 1.2,
    "RElbowRoll": 0.45,
}
