"""Named errors of the robot model and its kinematics."""


class RobotError(ValueError):
    """Base class: every robot-model error is a ``ValueError`` naming the culprit."""


class UnreachablePose(RobotError):
    """A foot pose lies outside the leg's workspace or needs a joint beyond its limits.

    ``side`` is 'left' or 'right'; ``reason`` says which condition failed (distance, joint name
    and value against its limits).
    """

    def __init__(self, side: str, reason: str) -> None:
        super().__init__(f"{side} foot pose unreachable: {reason}")
        self.side = side
        self.reason = reason

    def __reduce__(self):
        # rebuilt from its own fields: a process pool or Ray worker sends it back pickled
        return (type(self), (self.side, self.reason))
