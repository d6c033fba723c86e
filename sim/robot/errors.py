"""Named errors of the robot model and its kinematics."""

from sim.sides import Side


class RobotError(ValueError):
    """Base class: every robot-model error is a ``ValueError`` naming the culprit."""


class UnreachablePose(RobotError):
    """A foot pose lies outside the leg's workspace or needs a joint beyond its limits.

    ``side`` is the leg's :class:`~sim.sides.Side`; ``reason`` says which condition failed
    (distance, joint name and value against its limits).
    """

    def __init__(self, side: Side, reason: str) -> None:
        super().__init__(f"{side} foot pose unreachable: {reason}")
        self.side = Side(side)
        self.reason = reason

    def __reduce__(self):
        # rebuilt from its own fields: a process pool or Ray worker sends it back pickled
        return (type(self), (self.side, self.reason))
