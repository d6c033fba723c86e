"""Commands a user face (browser UI, runner) puts on the session's queue.

UI callbacks never touch the engine or PyBullet: they build one of these frozen values and call
``Session.submit(cmd)``; the session applies it between ticks. A command that cannot be applied
(goal off the field, inside an obstacle, NaN, bad gait value) changes nothing and produces an
``error`` event with a message in words.
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.limits import DEFAULT_OBSTACLE_RADIUS
from sim.balance.stabiliser import StabiliserGains
from sim.gait.params import GaitParams

#: Real-time speed factors the session's ticking thread accepts (``SetSpeed``).
PLAYBACK_RANGE: tuple[float, float] = (0.25, 8.0)


@dataclass(frozen=True)
class SetTarget:
    """Move the target to (x, y) [m] field frame, heading ``yaw`` [rad]."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class MoveObstacle:
    """Move obstacle number ``index`` (position in ``Telemetry.obstacles``) to (x, y) [m];
    optionally also change its shape: ``radius`` [m] of a disc, ``size_x``, ``size_y`` [m] and
    ``yaw`` [rad] of a box (None keeps the current value)."""

    index: int
    x: float
    y: float
    radius: float | None = None
    size_x: float | None = None
    size_y: float | None = None
    yaw: float | None = None

    def shape(self) -> dict[str, float]:
        """The shape fields to change (those that are not None)."""
        fields = {
            "radius": self.radius,
            "size_x": self.size_x,
            "size_y": self.size_y,
            "yaw": self.yaw,
        }
        return {k: float(v) for k, v in fields.items() if v is not None}


@dataclass(frozen=True)
class AddObstacle:
    """Add a robot-sized disc obstacle at (x, y) [m] with ``radius`` [m]."""

    x: float
    y: float
    radius: float = DEFAULT_OBSTACLE_RADIUS


@dataclass(frozen=True)
class RemoveObstacle:
    index: int


@dataclass(frozen=True)
class SetGait:
    """New gait parameters; they take effect at the next walk start (an info event says so).
    ``balance``: the stabiliser gains to walk them with (a preset's, app/presets.py), in force
    from the next engine start (the next walk start, or now when standing); None keeps them."""

    params: GaitParams
    balance: StabiliserGains | None = None


@dataclass(frozen=True)
class SetPlanner:
    """Planner name (e.g. "RRTConnect", "RRT*", "InformedRRT*", "BIT*", "PRM*"), budget [s],
    clearance [m]; ``None`` keeps the current value."""

    name: str | None = None
    time_limit: float | None = None
    clearance: float | None = None
    auto_replan: bool | None = None


@dataclass(frozen=True)
class ReplanNow:
    pass


@dataclass(frozen=True)
class Play:
    pass


@dataclass(frozen=True)
class Pause:
    pass


@dataclass(frozen=True)
class StepOnce:
    """Advance exactly one sample time while paused."""


@dataclass(frozen=True)
class Reset:
    """Back to the scenario's initial state."""


@dataclass(frozen=True)
class SetSpeed:
    """Real-time factor of the ticking thread, 0.25 .. 8."""

    factor: float


@dataclass(frozen=True)
class SetMode:
    """'kinematic' or 'physics' (resets the robot at its current pose)."""

    mode: str


@dataclass(frozen=True)
class LoadScenario:
    """Load a shipped scenario by name (file stem in static/scenarios/)."""

    name: str


@dataclass(frozen=True)
class Push:
    """Push the robot's torso with (fx, fy, fz) [N], field frame, for ``duration`` [s]
    (physics mode; the ranges are ``sim.physics.world.PUSH_FORCE_MAX``/``PUSH_DURATION_RANGE``)."""

    fx: float
    fy: float
    duration: float
    fz: float = 0.0


@dataclass(frozen=True)
class SetBalance:
    """Switch the balance stabiliser on or off (physics mode; the estimate and the
    loss-of-balance flag run either way)."""

    enabled: bool


@dataclass(frozen=True)
class SelectRobot:
    """Show robot ``index``'s telemetry, plots and requests (a soccer match)."""

    index: int


Command = (
    SetTarget
    | MoveObstacle
    | AddObstacle
    | RemoveObstacle
    | SetGait
    | SetPlanner
    | ReplanNow
    | Play
    | Pause
    | StepOnce
    | Reset
    | SetSpeed
    | SetMode
    | LoadScenario
    | Push
    | SetBalance
    | SelectRobot
)
