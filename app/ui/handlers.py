"""Pure handlers of the browser playground: GUI values in, session commands out.

Nothing here touches viser, the engine or PyBullet. Each function validates what the user did and
either returns the ``app.commands`` value to submit or raises :class:`UiInputError` with a message
in words (shown in the GUI, the session is left unchanged). The thin viser binding lives in
``app.ui.gui`` / ``app.ui.scene``; that split keeps every decision testable without a browser.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
from viser.transforms import SO3

from app.commands import (
    PLAYBACK_RANGE,
    AddObstacle,
    Command,
    MoveObstacle,
    Push,
    RemoveObstacle,
    SetGait,
    SetMode,
    SetPlanner,
    SetSpeed,
    SetTarget,
)
from app.errors import InvalidArgument, UiInputError
from app.scenario import ObstacleSpec
from app.telemetry import EventKind
from app.words import count
from planner import PLANNERS, ObstacleKind
from planner.errors import PlannerError
from planner.limits import DEFAULT_ROBOT_RADIUS, OBSTACLE_LIMITS, PLAN_LIMITS
from sim.gait.errors import GaitError
from sim.gait.params import PARAM_RANGES, GaitParams
from sim.physics.world import MODES, Mode
from sim.reals import as_finite, show

#: Simulation modes.
#: Radius [m] of an obstacle added from the GUI: a robot (the planner's robot disc).
ROBOT_OBSTACLE_RADIUS = DEFAULT_ROBOT_RADIUS


@dataclass(frozen=True)
class Bounds:
    """Axis-aligned walkable area of the field frame [m] (where a target or obstacle may go)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def __post_init__(self) -> None:
        vals = (self.x_min, self.x_max, self.y_min, self.y_max)
        if not all(math.isfinite(v) for v in vals):
            raise InvalidArgument(f"Bounds must be finite, got {vals}")
        if self.x_min >= self.x_max or self.y_min >= self.y_max:
            raise InvalidArgument(f"Bounds must have x_min < x_max and y_min < y_max, got {vals}")

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """True when (x, y) lies inside the bounds shrunk by ``margin`` [m]."""
        return (
            self.x_min + margin <= x <= self.x_max - margin
            and self.y_min + margin <= y <= self.y_max - margin
        )


def yaw_from_wxyz(wxyz: Sequence[float]) -> float:
    """Heading [rad] of a quaternion (w, x, y, z): rotation about the field z axis (ZYX yaw)."""
    return float(SO3(np.asarray(wxyz, dtype=float).reshape(4)).compute_yaw_radians())


def wxyz_from_yaw(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a pure rotation by ``yaw`` [rad] about z."""
    return SO3.from_z_radians(float(yaw)).wxyz


def _m(v: float) -> str:
    """A length [m] for a message: centimetres, or 3 digits for absurd values (1e300)."""
    return f"{v:+.2f}" if abs(v) < 1e6 else f"{v:+.3g}"


def _finite_xy(x: float, y: float, what: str) -> tuple[float, float]:
    x, y = float(x), float(y)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise UiInputError(f"{what} position is not a number")
    return x, y


def target_command(
    position: Sequence[float],
    wxyz: Sequence[float],
    bounds: Bounds,
    obstacles: Sequence[ObstacleSpec] = (),
    *,
    robot_radius: float = ROBOT_OBSTACLE_RADIUS,
) -> SetTarget:
    """The ``SetTarget`` for a target gizmo at ``position`` (x, y, z [m]) turned by ``wxyz``.

    Only the plane position and the heading about z count (the gizmo may tilt a little in the
    browser). Raises ``UiInputError`` when the target is off the field or inside an obstacle.
    """
    x, y = _finite_xy(position[0], position[1], "target")
    yaw = yaw_from_wxyz(wxyz)
    if not math.isfinite(yaw):
        raise UiInputError("target heading is not a number")
    if not bounds.contains(x, y):
        raise UiInputError(
            f"target ({_m(x)}, {_m(y)}) m is off the field (x in "
            f"[{bounds.x_min:g}, {bounds.x_max:g}], y in [{bounds.y_min:g}, {bounds.y_max:g}])"
        )
    hit = obstacle_at(x, y, obstacles, robot_radius)
    if hit is not None:
        raise UiInputError(f"target ({_m(x)}, {_m(y)}) m is inside obstacle {hit}")
    return SetTarget(x=x, y=y, yaw=yaw)


def _obstacle_reach(ob: ObstacleSpec) -> float:
    """Radius [m] of the disc that covers an obstacle's footprint."""
    if ob.kind == ObstacleKind.BOX:
        return 0.5 * math.hypot(ob.size_x, ob.size_y)
    return ob.radius


def obstacle_at(
    x: float, y: float, obstacles: Sequence[ObstacleSpec], robot_radius: float = 0.0
) -> int | None:
    """Index of the first non-ball obstacle whose footprint, grown by ``robot_radius`` [m],
    contains (x, y) [m]; None when the point is free. Boxes count by their exact rectangle."""
    for i, ob in enumerate(obstacles):
        if ob.is_ball:
            continue
        dx, dy = x - ob.x, y - ob.y
        if ob.kind == ObstacleKind.BOX:
            c, s = math.cos(ob.yaw), math.sin(ob.yaw)
            lx, ly = abs(c * dx + s * dy), abs(-s * dx + c * dy)
            hx, hy = 0.5 * ob.size_x, 0.5 * ob.size_y
            ex, ey = max(lx - hx, 0.0), max(ly - hy, 0.0)
            if math.hypot(ex, ey) <= robot_radius:
                return i
        elif math.hypot(dx, dy) <= ob.radius + robot_radius:
            return i
    return None


KeepFree = Sequence[tuple[str, Sequence[float]]]


def keep_free(pose: Sequence[float], target: Sequence[float]) -> KeepFree:
    """The points an obstacle must not cover: the robot at ``pose`` and the ``target``."""
    return (("the robot", pose[:2]), ("the target", target[:2]))


def _check_keep_free(index: int, edited: ObstacleSpec, free: KeepFree, robot_radius: float) -> None:
    for name, point in free:
        if obstacle_at(float(point[0]), float(point[1]), (edited,), robot_radius) is not None:
            raise UiInputError(
                f"obstacle {index} at ({_m(edited.x)}, {_m(edited.y)}) m would cover {name} "
                f"({float(point[0]):+.2f}, {float(point[1]):+.2f}) m"
            )


def move_obstacle_command(
    index: int,
    position: Sequence[float],
    n_obstacles: int,
    bounds: Bounds,
    *,
    obstacle: ObstacleSpec | None = None,
    free: KeepFree = (),
    robot_radius: float = ROBOT_OBSTACLE_RADIUS,
) -> MoveObstacle:
    """The ``MoveObstacle`` for obstacle gizmo ``index`` dragged to ``position`` [m]; with the
    ``obstacle`` it moves, that must not cover a point of ``free`` (``keep_free``) by
    ``robot_radius`` [m] there, as a typed move must not (``obstacle_entry_command``)."""
    if not 0 <= index < n_obstacles:
        raise UiInputError(f"there is no obstacle number {index}")
    x, y = _finite_xy(position[0], position[1], "obstacle")
    if not bounds.contains(x, y):
        raise UiInputError(f"obstacle ({_m(x)}, {_m(y)}) m would be off the field")
    if obstacle is not None:
        _check_keep_free(index, replace(obstacle, x=x, y=y), free, robot_radius)
    return MoveObstacle(index=index, x=x, y=y)


#: Largest |heading| [deg] a typed pose may have: one turn either way (1e300° is a typo).
HEADING_ENTRY_DEG = 360.0


def typed_value(value: object) -> float | None:
    """``value`` typed in a text box (a string) or given as a number, as a finite float; None
    when it is no number ("abc", ""), not finite ("nan", "inf") or beyond a float ("1e400").

    The pose and push boxes are text boxes read here: viser's number box drops the "e" of
    "1e300" as it is typed and sends 1300 (its Mantine input takes digits, "." and "-" only).
    """
    if isinstance(value, str):
        try:
            v = float(value)
        except ValueError:
            return None
        return v if math.isfinite(v) else None
    return as_finite(value)


def as_typed(value: object) -> str:
    """``value`` for a message as the user typed it: a text that reads as a number bare
    ("1e300"), any other text quoted ("'abc'", "''"), both cut at 40 characters; a number
    short (``sim.reals.show``)."""
    if not isinstance(value, str):
        return show(value)
    text = value.strip()
    text = text if len(text) <= 40 else f"{text[:37]}..."
    try:
        float(value)
    except ValueError:
        return repr(text)
    return text


def _number(value: object, what: str) -> float:
    """``value`` (typed text or a number) as a finite float, else ``UiInputError`` naming
    ``what`` and the value as typed."""
    if isinstance(value, str) and not value.strip():
        raise UiInputError(f"{what} is empty: type a number")
    try:
        v = float(value)  # type: ignore[arg-type]
    except OverflowError:  # an integer beyond a float (10**400)
        v = math.inf
    except (TypeError, ValueError):
        raise UiInputError(f"{what} is not a number: {as_typed(value)}") from None
    if not math.isfinite(v):
        raise UiInputError(f"{what} is not a finite number: {as_typed(value)}")
    return v


def heading_entry(yaw_deg: object, what: str) -> float:
    """A typed heading [deg] as radians; |yaw| ≤ ``HEADING_ENTRY_DEG``."""
    v = _number(yaw_deg, f"{what} yaw")
    if abs(v) > HEADING_ENTRY_DEG:
        lim = HEADING_ENTRY_DEG
        raise UiInputError(f"{what} yaw must lie in [{-lim:g}, {lim:g}] deg, got {v:.6g}")
    return math.radians(v)


def target_entry_command(
    x: object,
    y: object,
    yaw_deg: object,
    bounds: Bounds,
    obstacles: Sequence[ObstacleSpec] = (),
    *,
    robot_radius: float = ROBOT_OBSTACLE_RADIUS,
) -> SetTarget:
    """The ``SetTarget`` for a typed target pose (x, y [m], yaw [deg]): the same checks as a
    dragged target (``target_command``) after the numbers themselves are checked."""
    xf, yf = _number(x, "target x"), _number(y, "target y")
    yaw = heading_entry(yaw_deg, "target")
    return target_command(
        (xf, yf, 0.0), wxyz_from_yaw(yaw), bounds, obstacles, robot_radius=robot_radius
    )


def obstacle_entry_command(
    index: int | None,
    obstacles: Sequence[ObstacleSpec],
    bounds: Bounds,
    values: dict[str, object],
    *,
    free: KeepFree = (),
    robot_radius: float = ROBOT_OBSTACLE_RADIUS,
) -> MoveObstacle:
    """The ``MoveObstacle`` for typed values of obstacle ``index``: ``x``, ``y`` [m] and, for a
    disc, ``radius`` [m] or, for a box, ``size_x``, ``size_y`` [m] and ``yaw`` [deg].

    The position gets a drag's checks (``move_obstacle_command``), the shape the planner's
    ranges (``OBSTACLE_LIMITS``); the obstacle must not cover any point of ``free``
    ((name, (x, y)) pairs, ``keep_free``: the robot and the target) by ``robot_radius`` [m].
    """
    if index is None:
        raise UiInputError("select an obstacle first (click it in the scene)")
    x, y = _number(values.get("x"), "obstacle x"), _number(values.get("y"), "obstacle y")
    move = move_obstacle_command(index, (x, y), len(obstacles), bounds)
    ob = obstacles[index]
    shape: dict[str, float] = {}
    try:
        if ob.kind == ObstacleKind.BOX:
            for key in ("size_x", "size_y"):
                v = _number(values.get(key), f"obstacle {key.replace('_', ' ')}")
                shape[key] = OBSTACLE_LIMITS[key].check(f"obstacle {key}", v, PlannerError)
            shape["yaw"] = heading_entry(values.get("yaw"), "obstacle")
        else:
            r = _number(values.get("radius"), "obstacle radius")
            shape["radius"] = OBSTACLE_LIMITS["radius"].check("obstacle radius", r, PlannerError)
    except PlannerError as e:
        raise UiInputError(str(e)) from None
    _check_keep_free(index, replace(ob, x=x, y=y, **shape), free, robot_radius)
    return replace(move, **shape)


def add_obstacle_command(
    pose: Sequence[float],
    target: Sequence[float],
    obstacles: Sequence[ObstacleSpec],
    bounds: Bounds,
    radius: float = ROBOT_OBSTACLE_RADIUS,
) -> AddObstacle:
    """An ``AddObstacle`` at a free spot ahead of the robot at ``pose`` (x, y, yaw).

    Candidates lie 1.0 .. 4.0 m ahead on the robot's heading, then fanned out ±15..60°; the
    first that is inside the field, clear of every obstacle, of the robot and of the target by
    ``2 * radius + 0.1`` m is taken. Raises ``UiInputError`` when there is no such spot.
    """
    try:
        OBSTACLE_LIMITS["radius"].check("obstacle radius", radius, PlannerError)
    except PlannerError as e:
        raise UiInputError(str(e)) from None
    px, py, yaw = (float(v) for v in pose[:3])
    tx, ty = float(target[0]), float(target[1])
    gap = 2.0 * radius + 0.1
    for dist in (1.0, 1.5, 2.0, 2.5, 3.0, 4.0):
        for fan_deg in (0, 15, -15, 30, -30, 45, -45, 60, -60):
            a = yaw + math.radians(fan_deg)
            x, y = px + dist * math.cos(a), py + dist * math.sin(a)
            if not bounds.contains(x, y, margin=radius):
                continue
            if math.hypot(x - tx, y - ty) < gap:
                continue
            if obstacle_at(x, y, obstacles, robot_radius=radius + 0.1) is not None:
                continue
            return AddObstacle(x=x, y=y, radius=radius)
    raise UiInputError("no free spot ahead of the robot for a new obstacle")


def remove_obstacle_command(selected: int | None, n_obstacles: int) -> RemoveObstacle:
    """Remove obstacle ``selected`` or, when None, the last one."""
    if n_obstacles <= 0:
        raise UiInputError("there are no obstacles to remove")
    index = n_obstacles - 1 if selected is None else int(selected)
    if not 0 <= index < n_obstacles:
        raise UiInputError(f"there is no obstacle number {index}")
    return RemoveObstacle(index=index)


def footprint_label(index: int, team: str) -> str:
    """The Layers checkbox of robot ``index``'s footprints in a match ("robot 2 · red")."""
    return f"robot {index} · {team}"


def footprints_hidden(
    hidden: frozenset[int], index: int, visible: bool, n_robots: int
) -> frozenset[int]:
    """The robots whose footprints are hidden once robot ``index``'s checkbox reads ``visible``.

    Raises :class:`UiInputError` (``hidden`` stays as it was) for a robot the match does not
    have (a checkbox left over from the last match).
    """
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < n_robots:
        raise UiInputError(
            f"there is no robot number {index} in this match ({count(n_robots, 'robot')})"
        )
    return hidden - {index} if visible else hidden | {index}


#: Gait sliders: GUI label -> (GaitParams field, min, max, step, scale GUI->SI). [min, max] is
#: the part of the field's range (``PARAM_RANGES``) a user picks from; a slider widens to show a
#: value of a scenario or preset beyond it, and a value typed in its number box must lie on the
#: slider as shown (``slider_entry``).
GAIT_SLIDERS: dict[str, tuple[str, float, float, float, float]] = {
    "z_G [m]": ("com_height", 0.15, 0.40, 0.005, 1.0),
    "T_st [s]": ("step_time", 0.10, 0.60, 0.01, 1.0),
    "turn T_st [s]": ("turn_step_time", 0.10, 0.60, 0.01, 1.0),
    "ℓx [m]": ("max_step_x", 0.01, 0.12, 0.005, 1.0),
    "ℓy [m]": ("max_step_y", 0.01, 0.12, 0.005, 1.0),
    "θmax [deg]": ("max_step_turn", 5.0, 60.0, 1.0, math.pi / 180.0),
    "α [1/m²]": ("alpha", 1.0, 200.0, 1.0, 1.0),
    "β [s²/m²]": ("beta", 0.05, 5.0, 0.05, 1.0),
    "swing height [m]": ("swing_height", 0.005, 0.06, 0.005, 1.0),
    "walk height [m]": ("walk_height", *PARAM_RANGES["walk_height"], 0.005, 1.0),
}


def gait_slider_values(params: GaitParams) -> dict[str, float]:
    """GUI values (GUI units, e.g. degrees) of ``params`` for each slider of ``GAIT_SLIDERS``."""
    # Rounded for people: 30° stored in radians reads back as 29.999999999999996 otherwise.
    return {
        label: round(getattr(params, name) / scale, 6)
        for label, (name, _lo, _hi, _st, scale) in GAIT_SLIDERS.items()
    }


def gait_command(base: GaitParams, values: dict[str, float]) -> SetGait:
    """A ``SetGait`` with ``base`` changed by the slider ``values`` (label -> GUI value).

    A value that reads as ``base`` does (``gait_slider_values``) leaves that field exactly as it
    is. Each other value must lie in its field's range (``PARAM_RANGES``, in GUI units); the
    combination must pass ``GaitParams``' validation (e.g. sample time not above the step times).
    Raises ``UiInputError`` otherwise.
    """
    shown = gait_slider_values(base)
    changes: dict[str, float] = {}
    for label, value in values.items():
        if label not in GAIT_SLIDERS:
            raise UiInputError(f"unknown gait slider {label!r}")
        name, _lo, _hi, _step, scale = GAIT_SLIDERS[label]
        lo, hi = (b / scale for b in PARAM_RANGES[name])
        v = float(value)
        if not math.isfinite(v) or not lo - 1e-9 <= v <= hi + 1e-9:
            raise UiInputError(f"{label} must lie in [{lo:g}, {hi:g}], got {as_typed(value)}")
        if v != shown[label]:
            changes[name] = v * scale
    try:
        params = replace(base, **changes)
    except GaitError as exc:
        raise UiInputError(f"invalid gait parameters: {exc}") from exc
    return SetGait(params=params)


def unclamped(previous: float, value: float, lo: float, hi: float) -> float:
    """The value a slider's number box was typed to, given the value it sent before ``value``.

    Viser's box clamps a typed value into the slider's [lo, hi] when it loses focus and sends
    that end as if chosen: "1e300" typed into z_G [0.15, 0.4] reached the server as 1300 and
    then 0.4, and 0.4 was applied. An end sent right after a value beyond it is that clamp: the
    value before it is the one typed, to be checked (and refused, or kept) like any other.
    """
    if (previous > hi and value == hi) or (previous < lo and value == lo):
        return previous
    return value


def slider_entry(label: str, value: float, lo: float, hi: float) -> float:
    """``value`` sent by slider ``label``'s number box, if it lies on the slider [lo, hi] as
    shown; else ``UiInputError`` naming it.

    The box keeps digits, "." and "-" only, so what it sends beyond its slider is mostly a
    mistyped exponent: "1e300" shows and arrives as 1300 (inside beta's range: applied), "1e5"
    in Budget as 15 s (applied). A value beyond the slider comes from a scenario or a preset,
    which stretch the slider to show it.
    """
    v = float(value)
    if not lo <= v <= hi:  # NaN too
        raise UiInputError(f"{label} must lie in [{lo:g}, {hi:g}] on its slider, got {show(v)}")
    return v


class TypedSliders:
    """The last two values each slider's number box sent, in the order they came (``seen``),
    until the slider's command is built: ``typed(label, value, lo, hi)`` is then the value the
    user typed (``unclamped``), and the slider's history starts afresh. Thread-safe (viser's
    event loop calls ``seen``, the scene loop ``typed``)."""

    def __init__(self) -> None:
        self._sent: dict[str, tuple[float | None, float]] = {}
        self._lock = threading.Lock()

    def seen(self, label: str, value: float) -> None:
        """The box of slider ``label`` sent ``value``."""
        with self._lock:
            last = self._sent.get(label)
            self._sent[label] = (None if last is None else last[1], float(value))

    def typing(self, label: str, value: float, lo: float, hi: float) -> bool:
        """Whether slider ``label``'s box is still being typed in: the box sent ``value`` last
        and it lies beyond [lo, hi], so the box will send its clamp when it loses focus (no
        track sends such a value). Checking before that refused "-1" of "-1e300" (or applied
        the "1" of "1e300" to z_G, inside the gait's range) and the slider's snap back then
        landed in the text being typed."""
        with self._lock:
            last = self._sent.get(label)
        return last is not None and last[1] == value and not lo <= value <= hi

    def typed(self, label: str, value: float, lo: float, hi: float) -> float:
        """The value slider ``label`` (now at ``value``, over [lo, hi]) was typed to."""
        with self._lock:
            previous, last = self._sent.pop(label, (None, None))
        if previous is None or last != value:  # the box did not send ``value`` last
            return value
        return unclamped(previous, value, lo, hi)


#: The planner sliders, planner setting -> (label, low, high, step): the part of the planner's
#: own ranges (``planner.limits.PLAN_LIMITS``) a user picks from; a scenario may set more.
PLANNER_SLIDERS: dict[str, tuple[str, float, float, float]] = {
    "time_limit": ("Budget [s]", 0.05, 2.0, 0.05),
    "clearance": ("Clearance [m]", 0.0, 0.5, 0.01),
}


def planner_command(
    name: str | None = None,
    time_limit: float | None = None,
    clearance: float | None = None,
    auto_replan: bool | None = None,
) -> SetPlanner:
    """A ``SetPlanner`` with the given settings (None keeps the session's current value)."""
    if name is not None and name not in PLANNERS:
        raise UiInputError(f"unknown planner {name!r}; choose one of {', '.join(PLANNERS)}")
    try:  # the planner owns the ranges (planner.limits)
        for key, value in (("time_limit", time_limit), ("clearance", clearance)):
            if value is not None:
                PLAN_LIMITS[key].check(key, value, PlannerError)
    except PlannerError as e:
        raise UiInputError(str(e)) from None
    return SetPlanner(
        name=name,
        time_limit=None if time_limit is None else float(time_limit),
        clearance=None if clearance is None else float(clearance),
        auto_replan=auto_replan,
    )


def speed_command(factor: float) -> SetSpeed:
    """A ``SetSpeed`` with real-time factor ``factor`` in [0.25, 8]."""
    lo, hi = PLAYBACK_RANGE
    f = float(factor)
    if not (math.isfinite(f) and lo <= f <= hi):
        raise UiInputError(f"speed factor must lie in [{lo:g}, {hi:g}], got {factor!r}")
    return SetSpeed(factor=f)


def mode_command(mode: str) -> SetMode:
    """A ``SetMode`` for 'physics' or 'kinematic'."""
    if not isinstance(mode, str) or mode not in MODES:
        raise UiInputError(f"unknown mode {mode!r}; choose one of {', '.join(MODES)}")
    return SetMode(mode=Mode(mode))


#: Push button: robot-relative directions (unit vector in the robot frame), the impulse range
#: of the strength slider [N s] and the push's duration [s] (force = impulse / duration).
PUSH_DIRECTIONS: dict[str, tuple[float, float]] = {
    "forward": (1.0, 0.0),
    "backward": (-1.0, 0.0),
    "left": (0.0, 1.0),
    "right": (0.0, -1.0),
}
PUSH_IMPULSE_RANGE = (0.25, 6.0)
#: The push strength [N s] the UI starts with.
PUSH_IMPULSE_DEFAULT = 1.0
PUSH_UI_DURATION = 0.05


def push_strength(impulse: object) -> float:
    """``impulse`` [N s] (typed text or a number) as a float; ``UiInputError`` naming it as
    typed unless it is a number in ``PUSH_IMPULSE_RANGE``."""
    lo, hi = PUSH_IMPULSE_RANGE
    j = typed_value(impulse)
    if j is None or not lo <= j <= hi:
        raise UiInputError(
            f"push strength must lie in [{lo:g}, {hi:g}] N s, got {as_typed(impulse)}"
        )
    return j


def push_command(yaw: float, direction: str, impulse: object) -> Push:
    """A ``Push`` of ``impulse`` [N s] (typed text or a number, ``push_strength``) in
    robot-relative ``direction`` at robot heading ``yaw``."""
    if direction not in PUSH_DIRECTIONS:
        raise UiInputError(f"unknown push direction {direction!r}")
    j = push_strength(impulse)
    dx, dy = PUSH_DIRECTIONS[direction]
    c, s = math.cos(yaw), math.sin(yaw)
    f = j / PUSH_UI_DURATION
    return Push(f * (c * dx - s * dy), f * (s * dx + c * dy), PUSH_UI_DURATION)


class DragThrottle:
    """Rate limit of commands produced while dragging, with a trailing edge.

    ``offer(cmd, now)`` returns ``cmd`` when at least ``interval`` [s] passed since the last one
    let through (leading edge), else keeps it pending; ``flush(now)`` returns the pending command
    once its interval is over (called from the scene loop, so the last pose of a drag that stops
    moving is never lost); ``release(cmd)`` ends a drag: it always returns ``cmd``.
    """

    def __init__(self, interval: float = 0.05) -> None:
        if not (math.isfinite(interval) and interval >= 0.0):
            raise InvalidArgument(
                f"DragThrottle.interval must be finite and >= 0, got {interval!r}"
            )
        self.interval = interval
        self._last_sent = -math.inf
        self._pending: Command | None = None

    def offer(self, cmd: Command, now: float) -> Command | None:
        """The command to submit now, or None when it is held back (pending)."""
        if now - self._last_sent >= self.interval:
            self._last_sent = now
            self._pending = None
            return cmd
        self._pending = cmd
        return None

    def flush(self, now: float) -> Command | None:
        """The pending command once ``interval`` has passed since the last one sent, else None."""
        if self._pending is not None and now - self._last_sent >= self.interval:
            cmd, self._pending = self._pending, None
            self._last_sent = now
            return cmd
        return None

    def release(self, cmd: Command, now: float) -> Command:
        """End of a drag: ``cmd`` is always submitted; nothing stays pending."""
        self._pending = None
        self._last_sent = now
        return cmd


class DragPhase(StrEnum):
    """Where a gizmo drag is (viser's ``TransformControlsEvent.phase``)."""

    START = "start"
    UPDATE = "update"
    END = "end"


class SnapBack:
    """Where a dragged gizmo belongs: with the session's pose, except during a drag and just
    after a release that was accepted but not yet applied by the session.

    ``start()`` begins a drag; ``end(released, now)`` ends it with the pose that was submitted,
    or None when the release was refused (the gizmo then snaps back at once to the pose the
    session holds: the last accepted one). ``follow(session_pose, now)`` says whether the gizmo
    should now be put at ``session_pose``: not while dragging, not while an accepted release
    waits for the session (until the session shows it, or ``settle`` [s] passed: then the
    session has refused it and its own pose is the truth).
    """

    def __init__(self, settle: float = 1.0, tol: float = 1e-4) -> None:
        if not (math.isfinite(settle) and settle >= 0.0):
            raise InvalidArgument(f"SnapBack.settle must be finite and >= 0, got {settle!r}")
        self.settle = settle
        self.tol = tol
        self.dragging = False
        self._waiting: tuple[np.ndarray, float] | None = None

    def start(self) -> None:
        """A drag began: leave the gizmo to the user."""
        self.dragging = True
        self._waiting = None

    def end(self, released: Sequence[float] | None, now: float) -> None:
        """The drag ended with ``released`` submitted (None: the release was refused)."""
        self.dragging = False
        self._waiting = None if released is None else (np.asarray(released, dtype=float), now)

    def follow(self, session_pose: Sequence[float], now: float) -> bool:
        """Whether the gizmo should be put at ``session_pose`` now."""
        if self.dragging:
            return False
        if self._waiting is None:
            return True
        released, t0 = self._waiting
        pose = np.asarray(session_pose, dtype=float)[: released.shape[0]]
        if np.allclose(pose, released, atol=self.tol) or now - t0 >= self.settle:
            self._waiting = None
            return True
        return False


#: Session event kinds shown in the message line, with their mark.
EVENT_MARKS: dict[EventKind, str] = {
    EventKind.ERROR: "❌",
    EventKind.NO_PATH: "❌",
    EventKind.FELL: "❌",
    EventKind.PLANNED: "✅",
    EventKind.REPLANNED: "✅",
    EventKind.REACHED: "✅",
    EventKind.INFO: "ℹ️",
    EventKind.BALANCE: "⚠️",
    EventKind.REFLEX: "🦶",
    EventKind.GOAL: "⚽",
}


#: Session events that do not replace a refusal of the user's last action.
ROUTINE_EVENTS = frozenset(
    {EventKind.PLANNED, EventKind.REPLANNED, EventKind.INFO, EventKind.BALANCE, EventKind.REFLEX}
)


class RateMeter:
    """The real-time factor the session achieves: simulated over wall time of the snapshots
    seen in the last ``window`` [s] (None until ``min_span`` [s] of them, after a pause, or
    when the simulated time went back: a reset or a load)."""

    def __init__(self, window: float = 2.0, min_span: float = 0.5) -> None:
        self.window, self.min_span = window, min_span
        self._seen: deque[tuple[float, float]] = deque()

    def add(self, wall: float, sim: float, playing: bool) -> float | None:
        """Record the snapshot of simulated time ``sim`` [s] seen at ``wall`` [s]."""
        if not playing or (self._seen and sim < self._seen[-1][1]):
            self._seen.clear()
            if not playing:
                return None
        self._seen.append((wall, sim))
        while wall - self._seen[0][0] > self.window:
            self._seen.popleft()
        w0, s0 = self._seen[0]
        return (sim - s0) / (wall - w0) if wall - w0 >= self.min_span else None


class MessageBoard:
    """The one message line of the GUI: the newest of the session's events, its notices and
    the UI's own refusals. A newer message replaces the shown one (a success replaces an
    error, an error a success); nothing stacks up. A refusal of the user's action stays until
    the user's next accepted action or a session event that is not routine (an error, a fall,
    the goal reached): replans every few seconds would otherwise hide it at once.

    ``refuse(text)`` records a refused user action; ``accepted()`` clears such a refusal once a
    later action went through; ``observe(tel_events, notice)`` takes the session's newest event
    and notice from a snapshot and returns the line to show.
    """

    def __init__(self) -> None:
        self.text = ""
        self._last_event: object | None = None
        self._notice = ""
        self._refusal = False

    def reset(self) -> None:
        """Another scenario was loaded: its session's events and notices start the line afresh
        (the last session's message stayed until the new one had news)."""
        self.text, self._last_event, self._notice, self._refusal = "", None, "", False

    def refuse(self, text: str) -> str:
        """A user action was refused with ``text``: it becomes the message."""
        self.text, self._refusal = f"⚠️ {text}", True
        return self.text

    def accepted(self) -> None:
        """A user action went through: a refusal shown before it is no longer true."""
        if self._refusal:
            self.text, self._refusal = "", False

    def observe(self, events: Sequence[object], notice: str = "") -> str:
        """The message after the session's ``events`` (oldest first; each with ``kind`` and
        ``message``) and its current ``notice``."""
        newest = events[-1] if events else None
        news = ""  # the text of a newest event that is not routine (a fall, an error)
        # by identity: paused, a replan logs an event equal to the last one (same t, same
        # words), and after a cleared refusal the line stayed blank
        if newest is not None and newest is not self._last_event:
            self._last_event = newest
            kind = getattr(newest, "kind", "")
            # Routine news (a replan, an info) does not hide the answer to what the user did.
            if not (self._refusal and kind in ROUTINE_EVENTS):
                mark = EVENT_MARKS.get(kind, "ℹ️")
                self.text, self._refusal = f"{mark} {getattr(newest, 'message', '')}", False
                if kind not in ROUTINE_EVENTS:
                    news = self.text
        if notice != self._notice:
            self._notice = notice
            if notice and not self._refusal:  # a notice is routine news too
                # but it does not hide the fall or error that came with it (the fall's
                # "❌ the robot fell" was never shown: its advice replaced it in the same tick)
                self.text = f"{news} · ℹ️ {notice}" if news else f"ℹ️ {notice}"
        return self.text
