"""Path planning on the soccer field and decomposition into walk requests (issue #4).

Public API: ``Field``, ``Disc``, ``Box``, ``plan_path`` → ``Path`` (``PathStatus``, ``PLANNERS``),
``shortest_path`` / ``shortest_path_length`` (exact reference), ``decompose``, ``integrate``,
``estimate_time``. Input ranges and the default planner configuration live in
``planner.limits`` (``FIELD_LIMITS``, ``OBSTACLE_LIMITS``, ``PLAN_LIMITS``, ``DEFAULT_PLANNER``,
``DEFAULT_TIME_LIMIT``, …). Only ``sim.gait`` is imported from the rest of the project.
"""

from planner.decompose import decompose, estimate_time, integrate
from planner.errors import (
    EmptyPath,
    InvalidField,
    InvalidObstacle,
    InvalidPlanRequest,
    PlannerError,
    UnknownPlanner,
)
from planner.field import Field, FieldKind
from planner.limits import (
    DEFAULT_CLEARANCE,
    DEFAULT_PLANNER,
    DEFAULT_ROBOT_RADIUS,
    DEFAULT_TIME_LIMIT,
    FIELD_LIMITS,
    MAX_OBSTACLES,
    OBSTACLE_LIMITS,
    PLAN_LIMITS,
    Bound,
    PlannerName,
)
from planner.obstacles import Box, Disc, Obstacle, ObstacleKind
from planner.ompl_planner import PLANNERS, Path, PathStatus, plan_path
from planner.reference import shortest_path, shortest_path_length

__all__ = [
    "DEFAULT_CLEARANCE",
    "DEFAULT_PLANNER",
    "DEFAULT_ROBOT_RADIUS",
    "DEFAULT_TIME_LIMIT",
    "FIELD_LIMITS",
    "MAX_OBSTACLES",
    "OBSTACLE_LIMITS",
    "PLANNERS",
    "PlannerName",
    "PLAN_LIMITS",
    "Bound",
    "Box",
    "Disc",
    "EmptyPath",
    "Field",
    "FieldKind",
    "InvalidField",
    "InvalidObstacle",
    "InvalidPlanRequest",
    "Obstacle",
    "ObstacleKind",
    "Path",
    "PathStatus",
    "PlannerError",
    "UnknownPlanner",
    "shortest_path",
    "shortest_path_length",
    "decompose",
    "estimate_time",
    "integrate",
    "plan_path",
]
