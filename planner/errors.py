"""Named errors of the planner package (ARCHITECTURE.md: one ``errors.py`` per package)."""


class PlannerError(ValueError):
    """Base class: every planner error is a ``ValueError`` whose message names the culprit."""


class UnknownPlanner(PlannerError):
    """The planner name is not one of ``planner.PLANNERS``."""


class InvalidObstacle(PlannerError):
    """An obstacle has a non-finite or non-positive dimension."""


class EmptyPath(PlannerError):
    """A path with no waypoints was given where one is needed (e.g. ``decompose``)."""
