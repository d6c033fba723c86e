"""Engine + IK + PyBullet: the acceptance walks, open loop, with the paper's parameters.

Paper parameters (GaitParams defaults) except the pendulum height, which the model dictates: the
LIP is planned at ``NAO_LIP_HEIGHT`` (the effective height of the accelerated mass) and the world
places the model's COM at ``NAO_WALK_COM_HEIGHT``. Each walk runs once per module and serves
several assertions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.gait.errors import GaitError
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Stop, Translate, end_pose
from sim.physics.errors import PhysicsError
from sim.physics.walk import WalkResult, is_single_support, walk
from sim.robot.model import NAO_LIP_HEIGHT, NAO_WALK_COM_HEIGHT

PARAMS = GaitParams(com_height=NAO_LIP_HEIGHT)
WALKS = {
    "forward 1 m": Translate(1.0),
    "backward 0.5 m": Translate(-0.5),
    "left 0.3 m": Translate(0.0, 0.3),
    "right 0.3 m": Translate(0.0, -0.3),
    "turn 90 deg": Rotate(math.pi / 2),
    "turn 180 deg": Rotate(math.pi),
}


@pytest.fixture(scope="module")
def results() -> dict[str, WalkResult]:
    out = {name: walk([req], mode="physics", params=PARAMS) for name, req in WALKS.items()}
    print("\nwalk              fell  pos err   yaw err  COP in sole (single support)  COP-ZMP rms")
    for name, r in out.items():
        print(
            f"{name:16s} {r.fell!s:5s} {100 * r.position_error:6.2f} cm "
            f"{math.degrees(r.yaw_error):6.2f} deg  {r.cop_inside_fraction:7.3f} "
            f"(interior {r.cop_interior_fraction:.3f})         {1e3 * r.cop_rms_error:5.1f} mm"
        )
    return out


@pytest.mark.physics
@pytest.mark.parametrize("name", list(WALKS))
def test_walk_completes_without_falling(results, name) -> None:
    r = results[name]
    assert not r.fell
    assert r.samples[-1].phase == "stand"


@pytest.mark.physics
@pytest.mark.parametrize("name", list(WALKS))
def test_final_pose_within_10cm_10deg(results, name) -> None:
    r = results[name]
    assert r.position_error <= 0.10, r
    assert r.yaw_error <= math.radians(10.0), r


@pytest.mark.physics
@pytest.mark.parametrize("name", list(WALKS))
def test_cop_inside_support_sole_in_single_support(results, name) -> None:
    r = results[name]
    n_single = sum(is_single_support(s) for s in r.samples)
    assert n_single >= 10  # the walk really had single-support phases
    assert r.cop_inside_fraction >= 0.95, r


@pytest.mark.physics
def test_measured_com_tracks_the_plan(results) -> None:
    """Open loop the measured COM stays within a few cm of the plan (no drift blow-up)."""
    for name, r in results.items():
        err = np.linalg.norm(r.com[:, :2] - r.com_plan[:, :2], axis=1)
        assert err.max() < 0.05, (name, err.max())


def test_kinematic_walk_ends_exactly_on_target() -> None:
    """The kinematic world is the plan: the final pose equals the request to 1 mm / 0.1°."""
    for req in (Translate(0.3, 0.1), Rotate(math.radians(60.0))):
        r = walk([req], mode="kinematic", params=PARAMS, pose=(1.0, 2.0, 0.5))
        assert r.position_error < 1e-3, r
        assert r.yaw_error < math.radians(0.1), r
        err = np.linalg.norm(r.com[:, :2] - r.com_plan[:, :2], axis=1)
        assert err.max() < 1e-4
        np.testing.assert_allclose(r.com[:, 2], NAO_WALK_COM_HEIGHT, atol=1e-4)


def test_request_end_pose_composition() -> None:
    t = end_pose((1.0, 0.0, math.pi / 2), [Translate(1.0, 0.5), Rotate(math.pi / 2, 0.2), Stop()])
    # after the translation: (0.5, 1.0, 90°); turning about (0.5, 1.2) by 90° gives (0.7, 1.2)
    np.testing.assert_allclose(t, (0.7, 1.2, math.pi), atol=1e-12)
    with pytest.raises(GaitError, match="expected a walk request"):
        end_pose((0.0, 0.0, 0.0), [Translate(1.0), "forward"])
    with pytest.raises(PhysicsError, match="at least one request"):
        walk([], mode="kinematic")
    with pytest.raises(PhysicsError, match="not a walk request"):
        walk([Translate(0.1), 0.5], mode="kinematic")


@pytest.mark.physics
def test_new_engine_at_the_measured_pose_drives_the_same_world() -> None:
    """The session replans: a second engine built at the measured pose feeds the same world."""
    from sim.gait.engine import WalkEngine
    from sim.physics.world import World

    with World(PARAMS) as w:
        w.reset((0.2, -0.1, 0.3))
        first = walk([Translate(0.3)], params=PARAMS, pose=(0.2, -0.1, 0.3), world=w, settle=0.2)
        assert not first.fell
        here = w.measure_pose()
        q_before = first.measurements[-1].posture.joint_angles
        engine = WalkEngine(PARAMS, pose=tuple(here))
        engine.request(Rotate(math.pi / 2))
        ms = []
        while True:
            ms.append(w.tick(engine.step()))
            if engine.is_standing or ms[-1].fell:
                break
        assert not any(m.fell for m in ms)
        # the joint targets do not jump at the plan switch (same standing posture, new frame)
        assert np.max(np.abs(ms[0].posture.joint_angles - q_before)) < 0.02
        target = end_pose(here, [Rotate(math.pi / 2)])
        end = w.measure_pose()
        print(
            f"\nreplanned turn: {100 * np.hypot(*(end[:2] - target[:2])):.1f} cm, "
            f"{math.degrees(abs(end[2] - target[2])):.1f} deg from target"
        )
        assert np.hypot(*(end[:2] - target[:2])) < 0.10
        assert abs(end[2] - target[2]) < math.radians(10.0)
