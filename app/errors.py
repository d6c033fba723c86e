"""Named errors of the application layer; the UI and the runner turn them into messages."""

from __future__ import annotations

import signal

from planner.errors import PlannerError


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


class UiInputError(ValueError):
    """A user action that cannot become a command; the message is shown as is."""


class BrowserMissing(RuntimeError):
    """``/usr/bin/chromium`` is not installed."""


class PlanningWorkerDied(PlannerError):
    """The planning worker process ended while it had work (``app.planning`` module docstring,
    "A dead worker")."""


class WorkerLost(AppError):
    """A task's worker process died while it ran, twice (``app.optimise.backends``)."""


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived in the main process while tasks were running."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    def __reduce__(self):
        return (type(self), (self.signum,))  # rebuilt from the signal number, not its name
