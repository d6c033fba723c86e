"""Seeded ball positions for the "score from midfield" check and bench.

``ball_positions(seed, n)``: ``n`` ball positions drawn uniformly (numpy ``default_rng(seed)``)
in the SPL field's box x ∈ [−1.5, 2.5], y ∈ [−2, 2] m around a robot at the centre spot, at
least ``MIN_BALL_DISTANCE`` from it, so the robot has to go round the ball for some of them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from app.scenario import Scenario

BALL_BOX = ((-1.5, 2.5), (-2.0, 2.0))
#: The ball is at least this far from the robot's start [m].
MIN_BALL_DISTANCE = 0.6


def ball_positions(seed: int, n: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    out: list[tuple[float, float]] = []
    (x0, x1), (y0, y1) = BALL_BOX
    while len(out) < n:
        x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
        if np.hypot(x, y) >= MIN_BALL_DISTANCE:
            out.append((round(x, 3), round(y, 3)))
    return out


def with_ball(scenario: Scenario, ball: tuple[float, float], seed: int = 1) -> Scenario:
    """``scenario`` with its ball at ``ball`` and planner seed ``seed``."""
    assert scenario.soccer is not None
    soccer = replace(scenario.soccer, ball=ball)
    return replace(scenario, soccer=soccer, planner=replace(scenario.planner, seed=seed))
