"""Named errors of the walking engine."""


class GaitError(ValueError):
    """Base class: every gait error is a ``ValueError`` with a message naming the culprit."""


class InfeasibleStep(GaitError):
    """A requested step cannot be executed as a valid LIP pattern (LIP_MATH §2.4, §4.4)."""


class NotAtBoundary(GaitError):
    """A pattern was asked to re-plan between stepping boundaries (check ``can_replan()`` first)."""
