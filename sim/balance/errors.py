"""Named errors of the balance room."""


class BalanceError(ValueError):
    """Base class: every balance error is a ``ValueError`` naming the culprit."""
