"""The runner's field figure frames what a run is about."""

from __future__ import annotations

import numpy as np
import pytest

from app.figures import view_limits


def inside(limits, p) -> bool:
    (x0, x1), (y0, y1) = limits
    return x0 < p[0] < x1 and y0 < p[1] < y1


def test_a_run_without_a_path_shows_its_start_and_target():
    """goal_in_obstacle has no trajectory and no plan: the view was a 1.2 m square about the
    field's centre, without the robot's start or the refused target."""
    lim = view_limits(np.zeros((0, 15)), [], (-5.0, 3.0), (4.0, -2.0))
    assert inside(lim, (-5.0, 3.0)) and inside(lim, (4.0, -2.0))
    (x0, x1), (y0, y1) = lim
    assert (y1 - y0) == pytest.approx(0.75 * (x1 - x0), rel=1e-12)  # the figure's 4:3


def test_a_tall_walk_is_not_cut_off():
    """The y range was 0.75 of the larger extent: a walk 6 m in y and 1 m in x lost its ends."""
    traj = np.zeros((3, 15))
    traj[:, 1:3] = [(0.0, -3.0), (1.0, 0.0), (0.0, 3.0)]
    plan = np.array([[0.0, -3.0, 0.0], [0.0, 3.5, 0.0]])
    lim = view_limits(traj, [plan], (0.0, -3.0), (0.0, 3.5))
    for p in (*traj[:, 1:3], *plan[:, :2]):
        assert inside(lim, p), (p, lim)
