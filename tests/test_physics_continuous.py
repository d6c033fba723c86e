"""Walking without stopping in PyBullet (open loop): an arc and a chained T→R→T sequence.

Same set-up as tests/test_physics_walks.py (paper parameters, the model's pendulum height).
Acceptance: no fall, final pose within 10 cm / 10°, measured COP inside the support sole in
≥ 95 % of single support.
"""

from __future__ import annotations

import math

import pytest

from sim.gait.bench import course_requests
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Translate
from sim.physics.walk import WalkResult, walk
from sim.robot.model import NAO_LIP_HEIGHT

PARAMS = GaitParams(com_height=NAO_LIP_HEIGHT, max_step_turn=math.radians(30.0))
R = 2.0 / (math.pi / 2)  # a quarter circle 2 m long
WALKS = {
    "arc 2 m, +90 deg": ([Translate(R, R, turn=math.pi / 2)], False),
    "chain T-R-T": ([Translate(0.6), Rotate(-math.pi / 2), Translate(0.5, 0.1)], True),
    "5 m course, rounded": (course_requests("rounded", PARAMS), True),
    "chain arc-arc": (
        [Translate(0.8, 0.2, turn=0.5), Translate(0.8, -0.2, turn=-0.8)],
        True,
    ),
}


@pytest.fixture(scope="module")
def results() -> dict[str, WalkResult]:
    out = {
        name: walk(reqs, mode="physics", params=PARAMS, chain=chain)
        for name, (reqs, chain) in WALKS.items()
    }
    print("\nwalk               fell  pos err   yaw err  COP in sole  walk time")
    for name, r in out.items():
        print(
            f"{name:18s} {r.fell!s:5s} {100 * r.position_error:6.2f} cm "
            f"{math.degrees(r.yaw_error):6.2f} deg  {r.cop_inside_fraction:7.3f}  "
            f"{r.walk_time:6.2f} s"
        )
    return out


@pytest.mark.physics
@pytest.mark.parametrize("name", list(WALKS))
def test_continuous_walk_in_physics(results, name) -> None:
    r = results[name]
    assert not r.fell, r
    assert r.position_error <= 0.10, r
    assert r.yaw_error <= math.radians(10.0), r
    assert r.cop_inside_fraction >= 0.95, r


@pytest.mark.physics
def test_chain_never_stands_still_in_physics(results) -> None:
    r = results["chain T-R-T"]
    phases = [s.phase for s in r.samples]
    while phases and phases[-1] == "stand":
        phases.pop()
    assert "stand" not in phases
    assert sum(1 for a, b in zip(phases, phases[1:], strict=False) if b == "end-shift" != a) == 1
