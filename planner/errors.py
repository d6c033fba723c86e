"""Named errors of the planner package (ARCHITECTURE.md: one ``errors.py`` per package).

Every error is a ``ValueError`` whose message names the culprit and, for a value out of range, the
allowed range (``planner.limits``).
"""


class PlannerError(ValueError):
    """Base class: every planner error is a ``ValueError`` whose message names the culprit."""


class UnknownPlanner(PlannerError):
    """The planner name is not one of ``planner.PLANNERS``."""


class InvalidField(PlannerError):
    """A ``Field`` has an unknown kind or a dimension outside ``FIELD_LIMITS``."""


class InvalidObstacle(PlannerError):
    """An obstacle is not a ``Disc``/``Box`` or has a value outside ``OBSTACLE_LIMITS``."""


class InvalidPlanRequest(PlannerError):
    """A ``plan_path`` argument (field, obstacle list, pose, budget, radius, clearance, seed,
    iteration count) has the wrong type or lies outside ``PLAN_LIMITS``."""


class EmptyPath(PlannerError):
    """A path with no waypoints was given where one is needed (e.g. ``decompose``)."""
