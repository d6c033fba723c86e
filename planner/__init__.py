"""Path planning on the soccer field and decomposition into walk requests (issue #4).

Public API: ``Field``, ``Disc``, ``Box``, ``plan_path`` → ``Path`` (``PathStatus``, ``PLANNERS``),
``shortest_path`` / ``shortest_path_length`` (exact reference), ``decompose``, ``integrate``,
``estimate_time``. Only ``sim.gait`` is imported from the rest of the project.
"""

from planner.decompose import decompose, estimate_time, integrate
from planner.errors import EmptyPath, InvalidObstacle, PlannerError, UnknownPlanner
from planner.field import Field
from planner.obstacles import Box, Disc, Obstacle
from planner.ompl_planner import PLANNERS, Path, PathStatus, plan_path

__all__ = [
    "PLANNERS",
    "Box",
    "Disc",
    "EmptyPath",
    "Field",
    "InvalidObstacle",
    "Obstacle",
    "Path",
    "PathStatus",
    "PlannerError",
    "UnknownPlanner",
    "decompose",
    "estimate_time",
    "integrate",
    "plan_path",
]
