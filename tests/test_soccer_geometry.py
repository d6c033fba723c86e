"""Soccer geometry of the planner (planner/approach.py): the approach pose behind the ball, the
goal rule, the aim past robots and moving robots as obstacles."""

from __future__ import annotations

import math

import pytest

from planner import Field
from planner.approach import (
    aim_point,
    approach_pose,
    ball_in_robot_frame,
    choose_aim,
    is_goal,
    moving_obstacle,
    segment_distance,
)
from planner.errors import InvalidPlanRequest

SPL = Field.spl()


@pytest.mark.parametrize("ball", [(1.0, 0.5), (-2.0, -2.5), (4.0, 0.9), (0.0, 0.0)])
@pytest.mark.parametrize("side", [1, -1])
def test_approach_pose_has_the_ball_ahead_of_one_foot_and_faces_the_aim(ball, side) -> None:
    aim = aim_point(SPL, 1)
    pose = approach_pose(ball, aim, 0.45, 0.05, side)
    fwd, left = ball_in_robot_frame(pose, ball)
    assert fwd == pytest.approx(0.45, abs=1e-9)
    assert left == pytest.approx(side * 0.05, abs=1e-9)
    # the aim point lies straight ahead of the ball as seen from the pose
    afwd, aleft = ball_in_robot_frame(pose, aim)
    assert afwd > fwd and aleft == pytest.approx(side * 0.05, abs=1e-9)


def test_goal_only_when_wholly_across_the_line_between_the_posts() -> None:
    r, line = 0.05, 0.5 * SPL.length
    assert not is_goal(SPL, (line, 0.0), r)  # on the line
    assert not is_goal(SPL, (line + r - 1e-6, 0.0), r)  # still touching it
    assert is_goal(SPL, (line + r + 1e-6, 0.0), r)
    assert is_goal(SPL, (line + 0.2, 0.74), r)  # inside the post
    assert not is_goal(SPL, (line + 0.2, 0.76), r)  # outside it
    assert not is_goal(SPL, (line + SPL.goal_depth + 0.01, 0.0), r)  # behind the net
    assert not is_goal(SPL, (line + 0.2, 0.0), r, direction=-1)  # the other team's goal
    assert is_goal(SPL, (-line - 0.2, 0.3), r, direction=-1)


def test_choose_aim_takes_a_clear_line_or_a_detour_beside_the_robot_in_the_way() -> None:
    aims = [(4.7, 0.0), (4.7, 0.45), (4.7, -0.45)]
    assert choose_aim(SPL, (1.0, 0.0), aims, [], clear=0.55, detour=0.75) == (4.7, 0.0)
    assert choose_aim(SPL, (1.0, 0.0), aims, [(3.0, -1.0)], clear=0.55, detour=0.75) == (4.7, 0.0)
    wall = [(2.5, 0.0), (2.5, 0.45), (2.5, -0.45)]
    aim = choose_aim(SPL, (1.0, 0.0), aims, [(2.5, -0.45)], clear=0.55, detour=0.75)
    assert aim == (4.7, 0.45)  # the off-centre aim away from the robot passes it
    detour = choose_aim(SPL, (1.0, 0.0), aims, wall, clear=0.55, detour=0.75)
    assert detour not in aims
    assert all(segment_distance(r, (1.0, 0.0), detour) > 0.55 for r in wall)


def test_moving_robot_obstacle_grows_with_speed_and_is_capped() -> None:
    still = moving_obstacle((1.0, 2.0), (0.0, 0.0), 0.15, 1.0)
    assert (still.x, still.y, still.radius) == (1.0, 2.0, 0.15)
    walking = moving_obstacle((1.0, 2.0), (0.3, -0.4), 0.15, 1.0, lead=0.5)
    assert walking.radius == pytest.approx(0.65)
    assert (walking.x, walking.y) == pytest.approx((1.15, 1.8))
    assert moving_obstacle((0.0, 0.0), (1e6, 0.0), 0.15, 1.0).radius == 3.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, 1e300 * 1e300])
def test_bad_geometry_input_is_refused_by_name(bad) -> None:
    with pytest.raises(InvalidPlanRequest, match="approach_pose"):
        approach_pose((bad, 0.0), (4.7, 0.0), 0.45)
    with pytest.raises(InvalidPlanRequest, match="moving_obstacle"):
        moving_obstacle((0.0, 0.0), (bad, 0.0), 0.15, 1.0)
    with pytest.raises(InvalidPlanRequest, match="direction"):
        aim_point(SPL, 0)
