"""Named errors of the application layer; the UI and the runner turn them into messages."""


class AppError(Exception):
    """Base class of application errors."""


class InvalidScenario(AppError, ValueError):
    """A scenario file is malformed: the message names the file, the key and, if known, the line."""

    def __init__(self, path: str, key: str, problem: str, line: int | None = None) -> None:
        self.path = path
        self.key = key
        self.problem = problem
        self.line = line
        where = f"{path}:{line}" if line is not None else path
        super().__init__(f"{where}: [{key}] {problem}")

    def __reduce__(self):
        # rebuilt from its own fields: a process pool or Ray worker sends it back pickled
        return (type(self), (self.path, self.key, self.problem, self.line))


class InvalidCommand(AppError, ValueError):
    """A user command cannot be applied; the message says why in words."""


class NoWalkableGait(AppError):
    """A gait search ended without a gait the session's gait check accepts: no preset written."""


class InvalidArgument(AppError, ValueError):
    """A component of the app (session, UI pieces, benches) was built with a value it cannot use."""
