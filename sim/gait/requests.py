"""Robot-relative walk requests (LIP_MATH §5): translations, rotations and stop.

A request is expressed in the robot frame at the moment it starts executing: ``forward`` along the
robot's x, ``sideways`` along its y (left positive), ``angle`` anticlockwise positive about a centre
``center_x`` on the robot's longitudinal axis. Constructors validate: NaN, inf, non-positive step
times and absurd magnitudes raise ``GaitError`` (a ``ValueError``) naming the field.

Each request's ``motion`` is its robot-relative SE(2) displacement (dx [m], dy [m], dyaw [rad]);
``end_pose`` composes them onto a field pose with the one SE(2) compose (``frames.compose``), so
the engine, the planner's decomposition and the physics walk agree on where a request ends.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from sim.gait.errors import GaitError
from sim.gait.frames import Pose, compose
from sim.gait.params import PARAM_RANGES
from sim.reals import as_finite, show

#: Largest translation one request may ask for [m] (the field diagonal is 36 m).
MAX_DISTANCE = 50.0
#: Largest rotation one request may ask for [rad] (two full turns).
MAX_ANGLE = 4.0 * math.pi
#: Largest |center_x| of a rotation [m]: beyond this a turn is better walked as an arc of steps.
MAX_CENTER_X = 1.0
#: Accepted step-time override range [s]: the gait's own step-time range.
STEP_TIME_RANGE = PARAM_RANGES["step_time"]
#: Largest heading change one translation (arc) may ask for [rad].
MAX_TURN = 2.0 * math.pi
#: Accepted speed-fraction range of a translation (scales the step limits ℓx, ℓy).
SPEED_RANGE = (0.05, 1.0)


def _finite(name: str, value: float) -> float:
    v = as_finite(value)
    if v is None:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise GaitError(f"{name} must be a number, got {show(value)}")
        raise GaitError(f"{name} must be finite, got {show(value)}")
    return v


def _as_floats(obj: object, names: Sequence[str]) -> None:
    """Store the (checked) numeric fields of a frozen request as floats: a numpy scalar stays
    no numpy scalar in the request (``as_finite``)."""
    for name in names:
        v = getattr(obj, name)
        if v is not None:
            object.__setattr__(obj, name, float(v))


def _step_time(name: str, value: float | None) -> None:
    if value is None:
        return
    v = _finite(name, value)
    lo, hi = STEP_TIME_RANGE
    if not lo <= v <= hi:
        raise GaitError(f"{name} must lie in [{lo}, {hi}] s, got {v!r}")


@dataclass(frozen=True)
class Translate:
    """Walk to the robot-relative pose (``forward`` [m], ``sideways`` [m], ``turn`` [rad]).

    With ``turn`` = 0 this is the paper's straight translation; otherwise the walk is an arc
    (constant-twist path, sim/gait/stepping.py "Arcs") ending at heading ``turn`` (anticlockwise
    > 0), the yaw being added on the steps of the foot that opens in that sense. ``speed`` ∈
    ``SPEED_RANGE`` scales the step limits ℓx, ℓy (variable step length); optional step time T_st.
    """

    forward: float
    sideways: float = 0.0
    step_time: float | None = None
    turn: float = 0.0
    speed: float = 1.0

    def __post_init__(self) -> None:
        for name in ("forward", "sideways"):
            v = _finite(f"Translate.{name}", getattr(self, name))
            if abs(v) > MAX_DISTANCE:
                raise GaitError(f"Translate.{name} = {v} m exceeds {MAX_DISTANCE} m")
        t = _finite("Translate.turn", self.turn)
        if abs(t) > MAX_TURN:
            raise GaitError(f"Translate.turn = {t} rad exceeds {MAX_TURN:.3f} rad")
        sp = _finite("Translate.speed", self.speed)
        if not SPEED_RANGE[0] <= sp <= SPEED_RANGE[1]:
            raise GaitError(f"Translate.speed must lie in {list(SPEED_RANGE)}, got {sp!r}")
        _step_time("Translate.step_time", self.step_time)
        _as_floats(self, ("forward", "sideways", "step_time", "turn", "speed"))

    @property
    def motion(self) -> Pose:
        """Robot-relative displacement (dx [m], dy [m], dyaw [rad]): (forward, sideways, turn)."""
        return (self.forward, self.sideways, self.turn)

    @property
    def is_arc(self) -> bool:
        """True if the translation turns (or walks slower than full speed): a stepping walk."""
        return abs(self.turn) > 1e-9 or self.speed < 1.0

    def __repr__(self) -> str:
        st = "" if self.step_time is None else f", T_st={self.step_time:.3f}s"
        tu = "" if abs(self.turn) <= 1e-9 else f", turn={math.degrees(self.turn):+.2f}deg"
        sp = "" if self.speed == 1.0 else f", speed={self.speed:.2f}"
        return f"Translate(fwd={self.forward:+.4f}m, side={self.sideways:+.4f}m{tu}{sp}{st})"


@dataclass(frozen=True)
class Rotate:
    """Turn by ``angle`` [rad] (anticlockwise > 0) about (center_x, 0) in the robot frame."""

    angle: float
    center_x: float = 0.0
    step_time: float | None = None

    def __post_init__(self) -> None:
        a = _finite("Rotate.angle", self.angle)
        if abs(a) > MAX_ANGLE:
            raise GaitError(f"Rotate.angle = {a} rad exceeds {MAX_ANGLE:.3f} rad")
        c = _finite("Rotate.center_x", self.center_x)
        if abs(c) > MAX_CENTER_X:
            raise GaitError(f"Rotate.center_x = {c} m exceeds {MAX_CENTER_X} m")
        _step_time("Rotate.step_time", self.step_time)
        _as_floats(self, ("angle", "center_x", "step_time"))

    @property
    def motion(self) -> Pose:
        """Robot-relative displacement (dx [m], dy [m], dyaw [rad]) of the turn (LIP_MATH §4.1).

        The origin circles the centre c = (x_c, 0) by θ: R(θ)·(0 − c) + c = (x_c − x_c cos θ,
        −x_c sin θ), heading θ; x_c = 0 is a turn in place.
        """
        c, a = self.center_x, self.angle
        return (c - math.cos(a) * c, -math.sin(a) * c, a)

    def __repr__(self) -> str:
        st = "" if self.step_time is None else f", T_st={self.step_time:.3f}s"
        return f"Rotate({math.degrees(self.angle):+.2f}deg, xc={self.center_x:+.3f}m{st})"


@dataclass(frozen=True)
class Stop:
    """Halt as soon as the engine's rules allow (LIP_MATH §3.4, §4.5 item 4)."""

    @property
    def motion(self) -> Pose:
        """Stop moves nothing."""
        return (0.0, 0.0, 0.0)

    def __repr__(self) -> str:
        return "Stop()"


WalkRequest = Translate | Rotate | Stop


def end_pose(pose: Sequence[float], requests: Iterable[WalkRequest]) -> Pose:
    """Field pose (x, y, yaw) [m, m, rad] after executing ``requests`` exactly from ``pose``:
    each request's ``motion`` composed in turn (yaw not wrapped; ``frames.wrap_angle`` it)."""
    out: Pose = (float(pose[0]), float(pose[1]), float(pose[2]))
    for r in requests:
        if not isinstance(r, (Translate, Rotate, Stop)):
            raise GaitError(f"end_pose: expected a walk request, got {r!r}")
        out = compose(out, *r.motion)
    return out
