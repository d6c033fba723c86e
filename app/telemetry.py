"""Immutable telemetry snapshots: everything a user face may read about the running session."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.gait.params import GaitParams
from sim.gait.types import Footstep, GaitSample


@dataclass(frozen=True)
class Event:
    """``kind`` is one of: planned, replanned, reached, fell, no_path, error, info."""

    t: float
    kind: str
    message: str


@dataclass(frozen=True)
class ObstacleView:
    """An obstacle as drawn: kind 'disc' (radius) or 'box' (size_x, size_y, yaw); ball flag."""

    kind: str
    x: float
    y: float
    radius: float = 0.0
    size_x: float = 0.0
    size_y: float = 0.0
    yaw: float = 0.0
    is_ball: bool = False


@dataclass(frozen=True)
class RobotView:
    """One robot of a soccer match as drawn: index, team, role, behaviour state, measured pose
    (x, y, yaw), torso position (3,) and orientation (4,), joint angles (JOINT_NAMES order), and
    its latest executed footholds."""

    index: int
    team: str
    role: str
    state: str
    pose: np.ndarray
    base_position: np.ndarray
    base_wxyz: np.ndarray
    joint_angles: np.ndarray
    footsteps: tuple[Footstep, ...] = ()


@dataclass(frozen=True)
class Telemetry:
    """One snapshot. Arrays are read-only copies; times in s, lengths in m, angles in rad.

    ``history`` holds the last few seconds for plots: columns
    t, com_x, com_y, zmp_des_x, zmp_des_y, zmp_lip_x, zmp_lip_y, cop_x, cop_y (NaN when no contact).
    """

    t: float
    mode: str  # 'kinematic' | 'physics'
    playing: bool
    speed_factor: float
    scenario: str
    field_kind: str  # 'robocup3d' | 'spl'
    pose: np.ndarray  # (3,) measured x, y, yaw
    base_position: np.ndarray  # (3,) torso link origin, field frame
    base_wxyz: np.ndarray  # (4,) torso orientation quaternion
    joint_names: tuple[str, ...]
    joint_angles: np.ndarray  # (len(joint_names),) rad
    gait: GaitSample | None
    com_measured: np.ndarray  # (3,)
    cop: np.ndarray  # (2,) total measured centre of pressure, NaN if airborne
    support_polygon: np.ndarray  # (K, 2) convex hull of loaded soles
    target: np.ndarray  # (3,) x, y, yaw
    obstacles: tuple[ObstacleView, ...]
    path: np.ndarray  # (N, 3) planned waypoints, field frame
    path_status: str
    plan_requests: tuple[str, ...]  # repr of each request of the current plan
    plan_estimated_time: float
    current_request_index: int  # index into plan_requests, -1 if none
    footsteps_executed: tuple[Footstep, ...]
    footsteps_planned: tuple[Footstep, ...]
    com_trail: np.ndarray  # (M, 3)
    history: np.ndarray  # (H, 9), see class docstring
    events: tuple[Event, ...]  # most recent last, bounded
    speed: float  # m/s, smoothed
    distance_to_goal: float
    replans: int
    falls: int
    last_error: str
    notice: str  # e.g. "gait change takes effect at the next walk start"
    planner_name: str
    planner_time_limit: float
    clearance: float
    auto_replan: bool
    #: (2, 3) poses (x, y, yaw) before and after the request being executed, field frame, as
    #: the plan expects them; (0, 3) when no request is running.
    current_request_span: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #: The gait parameters in force (a change made while walking shows here at the next start).
    gait_params: GaitParams | None = None
    #: A soccer match (app/soccer/live.py): every robot, the one the rest of the snapshot shows,
    #: and the score line; empty for a one-robot session.
    robots: tuple[RobotView, ...] = ()
    shown_robot: int = -1
    score: str = ""
