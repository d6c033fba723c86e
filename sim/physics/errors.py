"""Named errors of the physics world."""


class PhysicsError(ValueError):
    """Base class: every physics-world error is a ``ValueError`` naming the culprit."""


class WorldClosed(PhysicsError):
    """The world was closed (its PyBullet client disconnected) and cannot be used any more."""
