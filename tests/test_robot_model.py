"""NAO description and URDF: generator output, masses, PyBullet agreement with the model FK."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
import yourdfpy

from sim.robot.errors import RobotError, UnreachablePose
from sim.robot.kinematics import JOINT_INDEX, leg_fk, link_poses
from sim.robot.model import FOOT_HEIGHT, NAO, NAO_WALK_COM_HEIGHT, REST_POSTURE
from sim.robot.posture import solve_posture
from sim.robot.urdf_gen import URDF_PATH, urdf_text

#: Aldebaran V4 masses [kg] (ARCHITECTURE.md reference numbers), forearm = forearm + hand.
EXPECTED_MASSES = {
    "torso": 1.0496,
    "LPelvis": 0.07118,
    "LHip": 0.13053,
    "LThigh": 0.38976,
    "LTibia": 0.29163,
    "LAnklePitch": 0.13415,
    "LFoot": 0.16171,
    "Head": 0.60533,
    "Neck": 0.07842,
    "LForeArm": 0.07778 + 0.18533,
}


def test_checked_in_urdf_equals_generator_output() -> None:
    assert URDF_PATH.read_text(encoding="utf-8") == urdf_text()


def test_model_masses() -> None:
    for name, m in EXPECTED_MASSES.items():
        assert NAO.link(name).mass == pytest.approx(m, abs=1e-9)
        mirror = "R" + name[1:] if name[0] == "L" else name
        assert NAO.link(mirror).mass == pytest.approx(m, abs=1e-9)
    assert NAO.total_mass == pytest.approx(5.21311, abs=1e-6)


@pytest.fixture(scope="module")
def bullet():
    cid = pb.connect(pb.DIRECT)
    body = pb.loadURDF(str(URDF_PATH), flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    yield cid, body
    pb.disconnect(cid)


def test_urdf_loads_in_pybullet_with_model_masses(bullet) -> None:
    cid, body = bullet
    n = pb.getNumJoints(body, physicsClientId=cid)
    assert n == len(NAO.joints)
    assert pb.getDynamicsInfo(body, -1, physicsClientId=cid)[0] == pytest.approx(1.0496)
    total = pb.getDynamicsInfo(body, -1, physicsClientId=cid)[0]
    for i in range(n):
        info = pb.getJointInfo(body, i, physicsClientId=cid)
        child = info[12].decode()
        mass = pb.getDynamicsInfo(body, i, physicsClientId=cid)[0]
        assert mass == pytest.approx(NAO.link(child).mass, abs=1e-9), child
        total += mass
        jt = NAO.joint(info[1].decode())
        assert (info[8], info[9]) == pytest.approx((jt.lower, jt.upper), abs=1e-9)
    assert total == pytest.approx(NAO.total_mass, abs=1e-9)


def test_pybullet_link_frames_match_model_fk(bullet) -> None:
    """The URDF and the FK come from one description: link frames agree to < 1 µm."""
    cid, body = bullet
    rng = np.random.default_rng(7)
    q = rng.uniform(-0.3, 0.3, len(NAO.joints))
    pb.resetBasePositionAndOrientation(body, [0, 0, 0], [0, 0, 0, 1], physicsClientId=cid)
    names = []
    for i in range(pb.getNumJoints(body, physicsClientId=cid)):
        name = pb.getJointInfo(body, i, physicsClientId=cid)[1].decode()
        names.append(name)
        pb.resetJointState(body, i, q[JOINT_INDEX[name]], physicsClientId=cid)
    # resetBasePosition uses the inertial frame: shift by the base COM to put the link at 0
    com = np.array(pb.getDynamicsInfo(body, -1, physicsClientId=cid)[3])
    pb.resetBasePositionAndOrientation(body, com, [0, 0, 0, 1], physicsClientId=cid)
    poses = link_poses(q)
    for i, name in enumerate(names):
        st = pb.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=cid)
        t = poses[NAO.joint(name).child]
        np.testing.assert_allclose(st[4], t[:3, 3], atol=1e-6)
        rot = np.array(pb.getMatrixFromQuaternion(st[5])).reshape(3, 3)
        np.testing.assert_allclose(rot, t[:3, :3], atol=1e-6)


def test_urdf_is_viser_compatible() -> None:
    """yourdfpy (ViserUrdf's loader) reads it: primitives only, every visual coloured."""
    u = yourdfpy.URDF.load(str(URDF_PATH))
    assert tuple(u.actuated_joint_names) == NAO.joint_names
    for link in u.robot.links:
        for v in link.visuals:
            g = v.geometry
            assert g.mesh is None
            assert (g.box, g.cylinder, g.sphere) != (None, None, None)
            assert v.material is not None and v.material.color is not None


def test_straight_leg_com_height_bounds_walk_height() -> None:
    """With NAO's masses the straight-leg COM is ~0.28 m: 0.30 is out of reach, 0.26 is not."""
    q = dict(REST_POSTURE)
    from sim.robot.kinematics import com_position

    com = com_position(q)
    sole = leg_fk("left", np.zeros(6))[2, 3] - FOOT_HEIGHT
    straight = com[2] - sole
    assert 0.27 < straight < 0.29
    assert NAO_WALK_COM_HEIGHT < straight - 0.01
    p = solve_posture(
        np.array([0.0, 0.0, NAO_WALK_COM_HEIGHT]),
        np.array([0.0, 0.05, 0.0, 0.0]),
        np.array([0.0, -0.05, 0.0, 0.0]),
    )
    assert p.com_error < 1e-6
    with pytest.raises(UnreachablePose, match="hip-ankle distance"):
        solve_posture(
            np.array([0.0, 0.0, 0.30]),
            np.array([0.0, 0.05, 0.0, 0.0]),
            np.array([0.0, -0.05, 0.0, 0.0]),
        )


def test_gait_walk_height_default_is_the_models_and_its_range_is_where_it_stands() -> None:
    """``GaitParams.walk_height`` defaults to the model's walk height, and the model can stand at
    both ends of its range (and not 1 cm below, past the knee limit, nor 5 mm above, past the
    legs' length)."""
    from sim.gait.params import PARAM_RANGES, GaitParams
    from sim.physics.world import World

    assert GaitParams().walk_height == NAO_WALK_COM_HEIGHT
    lo, hi = PARAM_RANGES["walk_height"]
    for h in (lo, hi):
        with World(GaitParams(com_height=0.32, walk_height=h), mode="kinematic") as w:
            assert w.reset().com[2] == pytest.approx(h, abs=1e-4)
    feet = (np.array([0.0, 0.05, 0.0, 0.0]), np.array([0.0, -0.05, 0.0, 0.0]))
    for h in (lo - 0.01, hi + 0.005):
        with pytest.raises(RobotError):
            solve_posture(np.array([0.0, 0.0, h]), *feet)
