"""TOML scenarios: schema, strict validation and the shipped scenarios in ``static/scenarios/``.

A scenario is one world and a mission. Every key is checked: unknown keys, missing keys, wrong
types, non-finite numbers, values out of range and goals or obstacles off the field raise
``InvalidScenario`` naming the file, the line and the key, with the allowed range; nothing else
escapes the loader (syntax errors, bad encodings and values nested too deeply included). Angles in
the file are in degrees (keys ending in ``_deg``); in code they are radians. The full schema, with
an example, is in README.md ("Scenario files").

Ranges live once, in the package that owns them: obstacles are checked by building their
``planner`` ``Disc``/``Box``, the ``[gait]`` table by building ``GaitParams``, and the planner keys
by a trivial ``plan_path`` query (start = goal, no OMPL call), each one's named error (a
``ValueError``) becoming ``InvalidScenario`` on the key that causes it. ``SCENARIO_BOUNDS`` holds
the ranges of the keys the scenario itself owns (time limit, tolerances, replan thresholds).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from enum import StrEnum
from pathlib import Path

from app.errors import InvalidScenario
from app.soccer.spec import Role, SoccerSpec, check_starts, parse_soccer
from planner import PLANNERS, Box, Disc, Field, PlannerName, plan_path
from planner.errors import PlannerError
from planner.field import KINDS as FIELD_KINDS
from planner.field import FieldKind
from planner.limits import (
    DEFAULT_CLEARANCE,
    DEFAULT_OBSTACLE_RADIUS,
    DEFAULT_PLANNER,
    DEFAULT_ROBOT_RADIUS,
    DEFAULT_TIME_LIMIT,
    PLAN_LIMITS,
)
from planner.obstacles import ObstacleKind, obstacle_of_kind
from sim.balance.errors import BalanceError
from sim.balance.stabiliser import GAIN_SWITCHES, StabiliserGains
from sim.gait.errors import GaitError
from sim.gait.params import GaitParams
from sim.physics.ball import BALLS
from sim.physics.world import MODES, PUSH_DURATION_RANGE, PUSH_FORCE_MAX, Mode
from sim.robot.model import NAO_LIP_HEIGHT

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "static" / "scenarios"
DEFAULT_SCENARIO = "cross_field"

#: Where the scenarios' default gait departs from the paper's, and why:
#: * ``com_height``: the NAO model's effective pendulum height (the world keeps the model's COM at
#:   its own 0.26 m whatever the plan says; see sim/robot/model.py);
#: * ``max_step_turn``: 30 deg, chosen when the open-loop NAO in PyBullet kept up with 30 deg
#:   turn steps and slipped on the paper's 40 deg (360 deg in 9 steps ended ~100 deg short).
#:   With the steady torso the paper's 40 deg turn 366 deg open loop and 360 with the
#:   stabiliser (``playground bench physics`` / ``balance``); the shipped scenarios were not
#:   re-run with 40 deg, so they keep 30.
DEFAULT_GAIT_OVERRIDES: dict[str, float] = {
    "com_height": NAO_LIP_HEIGHT,
    "max_step_turn": math.radians(30.0),
}
DEFAULT_GAIT = GaitParams(**DEFAULT_GAIT_OVERRIDES)
#: ``GaitParams`` fields written in degrees in files (key + "_deg"); the others in SI units.
DEGREE_FIELDS = ("max_step_turn",)
#: ``StabiliserGains`` fields in radians, written in degrees in a scenario's ``[balance]``.
BALANCE_DEGREE_FIELDS = ("tilt_deadband", "max_tilt", "yaw_deadband", "max_yaw_offset", "max_steer")
#: The key of every ``StabiliserGains`` field in a scenario's ``[balance]`` table.
BALANCE_FILE_KEYS: dict[str, str] = {
    f.name: f"{f.name}_deg" if f.name in BALANCE_DEGREE_FIELDS else f.name
    for f in fields(StabiliserGains)
}
#: The session's stabiliser without a ``[balance]`` table: the default gains, the path hold off
#: (the plan follower corrects the drift from the plan itself, app/session.py).
SESSION_GAINS = StabiliserGains(path_lookahead=0.0)
#: The key of every ``GaitParams`` field in a file's ``[gait]`` table (presets, search spaces).
GAIT_FILE_KEYS: dict[str, str] = {
    f.name: f.name + "_deg" if f.name in DEGREE_FIELDS else f.name for f in fields(GaitParams)
}

#: Half length and half width [m] of each field kind (RoboCup 3D 30 x 20 m, SPL 9 x 6 m): goals,
#: obstacles and the start lie inside the field lines.
FIELD_HALF_SIZE = {k: Field.by_kind(k).half_size for k in FIELD_KINDS}


class Expect(StrEnum):
    """The outcome a scenario expects (``[success] expect = ...``): every robot at its goal, a
    clean "no path" report, or a goal scored (soccer)."""

    REACHED = "reached"
    NO_PATH = "no_path"
    GOAL = "goal"


class Action(StrEnum):
    """What a timed scenario event does (``[[events]] action = ...``)."""

    RETARGET = "retarget"
    MOVE_OBSTACLE = "move_obstacle"
    ADD_OBSTACLE = "add_obstacle"
    REMOVE_OBSTACLE = "remove_obstacle"
    PUSH = "push"


#: The actions' names, for the loader's choice and its messages.
ACTIONS = tuple(a.value for a in Action)

#: (low, high, unit) of the keys the scenario owns. The time limit bounds a headless run; the
#: tolerances and replan thresholds are compared with measured poses by the session.
SCENARIO_BOUNDS: dict[str, tuple[float, float, str]] = {
    "time_limit": (0.02, 3600.0, "s"),
    "yaw_deg": (-360.0, 360.0, "deg"),
    "replan_drift": (0.01, 10.0, "m"),
    "replan_heading_deg": (0.5, 180.0, "deg"),
    "position_tol": (0.001, 10.0, "m"),
    "heading_tol_deg": (0.01, 180.0, "deg"),
}
#: Larger files are refused before parsing [bytes].
MAX_FILE_BYTES = 1_000_000
#: TOML integers are 64-bit.
INT_RANGE = (-(2**63), 2**63 - 1)
#: A scenario's name names its output folder: no path separators, no leading dot.
NAME_PATTERN = re.compile(r"[^\x00-\x1f/\\.][^\x00-\x1f/\\]{0,63}")


@dataclass(frozen=True)
class Goal:
    """A target pose in the field frame: x, y [m], yaw [rad]."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class ObstacleSpec:
    """An obstacle as written in a scenario and as the session and the UI show it: a disc
    (radius) or a box (size_x, size_y, yaw); ``is_ball`` marks the ball. ``number`` is its
    number in the scenario, which the timed events' ``index`` names: the ``[[obstacles]]`` in
    file order 0, 1, …, then each ``add_obstacle`` event's disc the next number in time order
    (None for an obstacle added in the browser)."""

    kind: ObstacleKind
    x: float
    y: float
    radius: float = DEFAULT_OBSTACLE_RADIUS
    size_x: float = 0.0
    size_y: float = 0.0
    yaw: float = 0.0
    is_ball: bool = False
    number: int | None = None

    def planner_obstacle(self) -> Disc | Box:
        """The ``planner`` obstacle this spec describes (``InvalidObstacle`` out of range)."""
        return obstacle_of_kind(self.kind, self.x, self.y, radius=self.radius,
                                size_x=self.size_x, size_y=self.size_y, yaw=self.yaw,
                                is_ball=self.is_ball)  # fmt: skip


@dataclass(frozen=True)
class TimedEvent:
    """At simulation time ``t`` [s]: retarget (x, y, yaw), move/remove the obstacle numbered
    ``index`` (``ObstacleSpec.number``), add a disc (which takes the number ``index``); or push
    the torso with ``force`` (fx, fy, fz) [N, field frame] for ``duration`` [s]."""

    t: float
    action: Action
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    index: int = -1
    radius: float = DEFAULT_OBSTACLE_RADIUS
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    duration: float = 0.0


@dataclass(frozen=True)
class PlannerSettings:
    """OMPL planner name, time budget [s], clearance and robot radius [m], replan thresholds."""

    name: PlannerName = DEFAULT_PLANNER
    time_limit: float = DEFAULT_TIME_LIMIT
    clearance: float = DEFAULT_CLEARANCE
    robot_radius: float = DEFAULT_ROBOT_RADIUS
    replan_drift: float = 0.15
    replan_heading_deg: float = 10.0
    seed: int = 1


@dataclass(frozen=True)
class SuccessCriteria:
    """What counts as success: the expected outcome and the final-pose tolerances."""

    expect: Expect = Expect.REACHED
    position_tol: float = 0.10
    heading_tol_deg: float = 10.0
    allow_fall: bool = False


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source: str
    field_kind: FieldKind
    start: Goal
    goals: tuple[Goal, ...]
    obstacles: tuple[ObstacleSpec, ...] = ()
    events: tuple[TimedEvent, ...] = ()
    gait: GaitParams = DEFAULT_GAIT
    #: the stabiliser's gains in a physics session (``[balance]``; ``SESSION_GAINS`` without one)
    balance: StabiliserGains = SESSION_GAINS
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    mode: Mode = Mode.KINEMATIC
    time_limit: float = 120.0
    success: SuccessCriteria = field(default_factory=SuccessCriteria)
    #: ``[ball]`` and ``[[robots]]`` (app/soccer/spec.py); None for a one-robot scenario
    soccer: SoccerSpec | None = None

    def with_mode(self, mode: str) -> Scenario:
        if not isinstance(mode, str) or mode not in MODES:
            raise InvalidScenario(self.name, "mode", f"must be one of {MODES}, got {mode!r}")
        return replace(self, mode=Mode(mode))


# --------------------------------------------------------------------------- parsing helpers


def _show(v: object) -> str:
    """``v`` as a message shows it: short, whatever its size (1e300, a 5000-digit integer, a long
    string or a deeply nested array)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v) if v.bit_length() <= 64 else f"an integer of {v.bit_length()} bits"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, str):
        return repr(v) if len(v) <= 40 else repr(v[:37]) + "..."
    if isinstance(v, list):
        return f"an array of {len(v)}"
    if isinstance(v, dict):
        return "a table"
    return f"a {type(v).__name__}"


def _short(e: Exception) -> str:
    """An owning package's error message, at most 200 characters."""
    msg = str(e)
    return msg if len(msg) <= 200 else msg[:197] + "..."


class _Reader:
    """Typed access to one TOML table, recording the keys used so unknown ones can be rejected."""

    def __init__(
        self, path: str, text: str, table: dict, where: str, header: str | None, *, nth: int = 0
    ):
        self.path, self.text, self.table, self.where = path, text, table, where
        self.header, self.nth = header, nth
        self.used: set[str] = set()

    def key_name(self, key: str) -> str:
        key = key if len(key) <= 40 else key[:37] + "..."  # a file's own (unknown) key
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, problem: str) -> InvalidScenario:
        return InvalidScenario(self.path, self.key_name(key), problem, _find_line(self, key))

    def has(self, key: str) -> bool:
        return key in self.table

    def get(self, key: str, kind: type, default=..., *, within: tuple | None = None):
        """The value of ``key`` as ``kind`` (``default`` if absent; required without one).

        Numbers must be finite and, with ``within`` = (low, high, unit), inside that range.
        """
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.fail(key, "missing required key")
            return default
        v = self.table[key]
        if kind in (float, int) and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise self.fail(key, f"expected {_NUMBER_NAMES[kind]}, got {_show(v)}")
        if kind is int and not isinstance(v, int):
            raise self.fail(key, f"expected an integer, got {_show(v)}")
        if isinstance(v, int) and not INT_RANGE[0] <= v <= INT_RANGE[1]:
            raise self.fail(key, f"{_show(v)} is outside TOML's 64-bit integers (±9.22e18)")
        if kind is float:
            v = float(v)
            if not math.isfinite(v):
                raise self.fail(key, f"must be finite, got {_show(v)}")
        if kind in (float, int):
            if within is not None and not within[0] <= v <= within[1]:
                lo, hi, unit = within
                raise self.fail(
                    key, f"must be within {_show(lo)} .. {_show(hi)} {unit}, got {_show(v)}"
                )
            return v
        names = {bool: "true or false", str: "a string", list: "an array", dict: "a table"}
        if kind not in names:
            raise TypeError(kind)
        if not isinstance(v, kind):
            raise self.fail(key, f"expected {names[kind]}, got {_show(v)}")
        return v

    def choice(self, key: str, options: tuple[str, ...], default=...) -> str:
        v = self.get(key, str, default)
        if v not in options:
            raise self.fail(key, f"must be one of {', '.join(options)}; got {_show(v)}")
        return v

    def finish(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise self.fail(unknown[0], f"unknown key {_show(unknown[0])}")


def _lines(text: str) -> list[str]:
    """TOML's lines: split at "\\n" only (``str.splitlines`` also splits at U+0085, U+2028, ...)."""
    lines = text.split("\n")
    return lines[:-1] if len(lines) > 1 and lines[-1] == "" else lines


_HEADER = re.compile(r"^\s*\[\[?[^\[\],=#]+\]\]?\s*(#.*)?$")


def _in_strings(lines: list[str]) -> list[bool]:
    """Per line: does it start inside a multi-line string (\"\"\"…\"\"\" or '''…''')? Such a line
    holds no key or header, whatever it reads like. Best effort, as the line search."""
    inside: list[bool] = []
    quote = ""  # the open multi-line delimiter
    for line in lines:
        inside.append(bool(quote))
        i = 0
        while i < len(line):
            if quote:
                j = line.find(quote, i)
                if j < 0:
                    break
                quote, i = "", j + 3
                continue
            c = line[i]
            if c == "#":
                break
            if line.startswith(('"""', "'''"), i):
                quote, i = line[i : i + 3], i + 3
            elif c in "\"'":  # a one-line string: skip to its end
                j = i + 1
                while j < len(line) and line[j] != c:
                    j += 2 if c == '"' and line[j] == "\\" else 1
                i = j + 1
            else:
                i += 1
    return inside


def _key_line(lines: list[str], key: str, start: int = 0, stop_at_header: bool = True) -> int:
    """1-based line of ``key = ...`` from ``start`` to the next table header; 0 if absent."""
    pat = re.compile(r"^\s*[\"']?" + re.escape(key) + r"[\"']?\s*[=.]")
    in_string = _in_strings(lines)
    for i in range(start, len(lines)):
        if in_string[i]:
            continue
        if stop_at_header and _HEADER.match(lines[i]):
            break
        if pat.match(lines[i]):
            return i + 1
    return 0


def _header_line(lines: list[str], *names: str) -> int:
    """1-based line of the first table header ``[a.b…]`` or ``[[a.b…]]`` that starts with the
    dotted ``names`` (``[gait.extra]`` for "gait", "extra"); 0 if absent."""
    dotted = r"\s*\.\s*".join(r"[\"']?" + re.escape(n) + r"[\"']?" for n in names)
    pat = re.compile(r"^\s*\[\[?\s*" + dotted + r"\s*[\].]")
    in_string = _in_strings(lines)
    return next((i + 1 for i, ln in enumerate(lines) if not in_string[i] and pat.match(ln)), 0)


def _find_line(reader: _Reader, key: str) -> int:
    """Line of ``key`` in the reader's table, else of the table's header, else 1.

    Best effort: tomllib reports no lines. A table written inline (``robot = {...}``,
    ``goals = [{...}]``) is located by its own key.
    """
    lines = _lines(reader.text)
    if reader.header is None:
        return _key_line(lines, key) or _header_line(lines, key) or 1
    sub = _header_line(lines, reader.header, key)  # the key written as [header.key]
    pat = re.compile(r"^\s*\[\[?\s*" + re.escape(reader.header) + r"\s*\]\]?\s*(#.*)?$")
    in_string = _in_strings(lines)
    hits = [i for i, ln in enumerate(lines) if not in_string[i] and pat.match(ln)]
    if len(hits) <= reader.nth:
        return sub or _key_line(lines, reader.header, stop_at_header=False) or 1
    start = hits[reader.nth] + 1
    return _key_line(lines, key, start) or sub or start


def key_line(text: str, key: str) -> int:
    """1-based line of the top-level ``key`` in scenario ``text`` (1 if not found)."""
    return _key_line(_lines(text), key) or 1


def _syntax_line(message: str, text: str) -> int:
    """The line of a ``TOMLDecodeError``: "(at line N, ...)" or the last one at end of document."""
    m = re.search(r"at line (\d+)", message)
    if m:
        return int(m.group(1))
    return max(1, len(_lines(text)))


def _deepest(text: str, limit: int = 64) -> tuple[int, str]:
    """(line, key) where brackets in a value first nest deeper than ``limit`` (1, "<syntax>" if
    not found); strings and comments are skipped, roughly."""
    depth, key, quote = 0, "<syntax>", ""
    for n, line in enumerate(_lines(text), 1):
        if depth == 0:
            m = re.match(r"\s*([\"']?[A-Za-z0-9_.-]+[\"']?)\s*=", line)
            if m:
                key = m.group(1).strip("\"'")
            elif _HEADER.match(line):
                continue
        i = 0
        while i < len(line):
            c = line[i]
            if quote:
                if c == "\\" and quote == '"':
                    i += 1
                elif c == quote:
                    quote = ""
            elif c in "\"'":
                quote = c
            elif c == "#":
                break
            elif c in "[{":
                depth += 1
                if depth > limit:
                    return n, key
            elif c in "]}":
                depth = max(0, depth - 1)
            i += 1
    return 1, key


def _construct(r: _Reader, build: Callable[[dict], object], values: dict, keys: dict) -> object:
    """``build(values)`` with the owning package's constructor; its named error (``PlannerError``
    and ``GaitError`` are ``ValueError``) becomes ``InvalidScenario`` on the key that causes it:
    the first, in file order, whose value added to the defaults makes ``build`` fail.

    ``keys`` maps each of ``values``' names to its key in the file (``yaw`` → ``yaw_deg``).
    """
    try:
        return build(values)
    except (GaitError, PlannerError, BalanceError) as e:
        error = e
    order = list(r.table)
    names = sorted(values, key=lambda n: order.index(keys[n]) if keys[n] in order else len(order))
    trial: dict = {}
    for name in names:
        trial[name] = values[name]
        try:
            build(trial)
        except (GaitError, PlannerError, BalanceError) as e:
            raise r.fail(keys[name], _short(e)) from None
    raise r.fail(keys[names[0]] if names else "", _short(error))


def _coordinate(r: _Reader, kind: str, key: str) -> float:
    """``key`` (an x key such as "x", "goal_x", or a y key) [m], inside the ``kind`` field."""
    half = FIELD_HALF_SIZE[kind][0 if key.endswith("x") else 1]
    v = r.get(key, float)
    if abs(v) > half:
        raise r.fail(key, f"{_show(v)} m is off the {kind} field: must be within ±{half:g} m")
    return v


def _yaw(r: _Reader, key: str = "yaw_deg") -> float:
    return math.radians(r.get(key, float, 0.0, within=SCENARIO_BOUNDS["yaw_deg"]))


def _pose(r: _Reader, kind: str) -> Goal:
    x, y = _coordinate(r, kind, "x"), _coordinate(r, kind, "y")
    return Goal(x, y, _yaw(r))


def _disc(r: _Reader, x: float, y: float, default_radius: float, is_ball: bool = False) -> Disc:
    """A disc obstacle, checked by building ``planner.Disc``."""
    radius = r.get("radius", float, default_radius)
    keys = {"x": "x", "y": "y", "radius": "radius"}
    values = {"x": x, "y": y, "radius": radius}
    return _construct(r, lambda v: Disc(**{"x": 0.0, "y": 0.0, "radius": 0.2, **v}), values, keys)


def _obstacle(r: _Reader, kind: str) -> ObstacleSpec:
    okind = ObstacleKind(r.choice("kind", tuple(ObstacleKind), ObstacleKind.DISC))
    x, y = _coordinate(r, kind, "x"), _coordinate(r, kind, "y")
    if okind == ObstacleKind.DISC:
        is_ball = r.get("ball", bool, False)
        d = _disc(r, x, y, BALLS[kind].radius if is_ball else DEFAULT_OBSTACLE_RADIUS, is_ball)
        return ObstacleSpec(ObstacleKind.DISC, d.x, d.y, radius=d.radius, is_ball=is_ball)
    values = {"x": x, "y": y, "size_x": r.get("size_x", float), "size_y": r.get("size_y", float)}
    values["yaw"] = _yaw(r)
    keys = {"x": "x", "y": "y", "size_x": "size_x", "size_y": "size_y", "yaw": "yaw_deg"}
    base = {"x": 0.0, "y": 0.0, "size_x": 0.2, "size_y": 0.2, "yaw": 0.0}
    b = _construct(r, lambda v: Box(**{**base, **v}), values, keys)
    return ObstacleSpec(ObstacleKind.BOX, b.x, b.y, size_x=b.size_x, size_y=b.size_y, yaw=b.yaw)


def _push(r: _Reader, t: float) -> TimedEvent:
    """A ``push`` event: fx, fy (fz) [N] in the field frame and duration [s] (World.push's)."""
    lim = (-PUSH_FORCE_MAX, PUSH_FORCE_MAX, "N")
    force = tuple(r.get(k, float, 0.0, within=lim) for k in ("fx", "fy", "fz"))
    if math.hypot(*force) > PUSH_FORCE_MAX:
        raise r.fail("fx", f"the push force is above {_show(PUSH_FORCE_MAX)} N")
    lo, hi = PUSH_DURATION_RANGE
    duration = r.get("duration", float, within=(lo, hi, "s"))
    return TimedEvent(t, Action.PUSH, force=force, duration=duration)


def _event(r: _Reader, kind: str, time_limit: float) -> TimedEvent:
    t = r.get("t", float, within=(0.0, time_limit, "s (the time limit)"))
    action = Action(r.choice("action", ACTIONS))
    match action:
        case Action.RETARGET:
            g = _pose(r, kind)
            return TimedEvent(t, action, g.x, g.y, g.yaw)
        case Action.PUSH:
            return _push(r, t)
        case Action.ADD_OBSTACLE:
            x, y = _coordinate(r, kind, "x"), _coordinate(r, kind, "y")
            d = _disc(r, x, y, DEFAULT_OBSTACLE_RADIUS)
            return TimedEvent(t, action, d.x, d.y, radius=d.radius)
    idx = r.get("index", int)  # checked against the obstacles at time t by _number_obstacles
    if action == Action.REMOVE_OBSTACLE:
        return TimedEvent(t, action, index=idx)
    x, y = _coordinate(r, kind, "x"), _coordinate(r, kind, "y")
    return TimedEvent(t, action, x, y, index=idx)


def _check_event_times(
    events: list[tuple[TimedEvent, _Reader]], time_limit: float, dt: float, mode: Mode
) -> None:
    """Each event must be played: the session plays an event at the first tick that starts at or
    after its ``t``, and the last tick starts at the largest multiple of ``dt`` (the gait's
    sample time) below ``time_limit`` (an event at the time limit was dropped in silence). A push
    needs physics mode (in a kinematic run it was refused when its time came)."""
    last = (math.ceil((time_limit - 1e-9) / dt) - 1) * dt
    for ev, r in events:
        if ev.t > last + 1e-9:
            raise r.fail(
                "t",
                f"{_show(ev.t)} s is after the last tick, which starts at {last:.6g} s (the "
                f"time limit {_show(time_limit)} s less one {dt:g} s sample): it would never play",
            )
        if ev.action is Action.PUSH and mode is Mode.KINEMATIC:
            raise r.fail("action", 'a push needs physics mode (mode = "physics")')


def _number_obstacles(
    n_obstacles: int, events: list[tuple[TimedEvent, _Reader]]
) -> list[TimedEvent]:
    """``events`` in time order (file order among equal times), each added disc given its number
    (``ObstacleSpec.number``); a move or removal of a number not on the field at its time (never
    there, or removed before) is refused on its ``index``."""
    alive, numbered, out = set(range(n_obstacles)), n_obstacles, []
    for ev, r in sorted(events, key=lambda pair: pair[0].t):
        match ev.action:
            case Action.ADD_OBSTACLE:
                ev = replace(ev, index=numbered)
                alive.add(numbered)
                numbered += 1
            case Action.MOVE_OBSTACLE | Action.REMOVE_OBSTACLE if ev.index not in alive:
                gone = " (removed by an earlier event)" if 0 <= ev.index < numbered else ""
                raise r.fail(
                    "index",
                    f"no obstacle number {_show(ev.index)} at t = {ev.t:g} s{gone}: the file's "
                    f"{n_obstacles} [[obstacles]] are numbered from 0 in file order, then each "
                    "added disc takes the next number",
                )
            case Action.REMOVE_OBSTACLE:
                alive.discard(ev.index)
        out.append(ev)
    return out


def _check_obstacle_count(
    path: str, text: str, kind: str, obstacles: list[ObstacleSpec], events: list[TimedEvent]
) -> None:
    """The session plans with the file's obstacles and every disc its events add: ``plan_path``
    must take that many. Refused on the last ``[[obstacles]]`` (or ``[[events]]``) table."""
    added = [Disc(e.x, e.y, e.radius) for e in events if e.action == Action.ADD_OBSTACLE]
    at = (0.0, 0.0, 0.0)
    for header, n, extra in (("obstacles", len(obstacles), []), ("events", len(events), added)):
        try:
            plan_path(
                Field.by_kind(kind), [o.planner_obstacle() for o in obstacles] + extra, at, at
            )
        except PlannerError as e:
            where = _Reader(path, text, {}, header, header, nth=max(0, n - 1))
            count = f" (the session may plan with {len(obstacles) + len(extra)})"
            raise InvalidScenario(path, header, _short(e) + count, _find_line(where, "")) from None


def _gait(r: _Reader) -> tuple[GaitParams, dict]:
    """The paper's gait, except ``DEFAULT_GAIT_OVERRIDES``, or the gait of ``preset = "<name>"``
    (static/gaits/<name>.toml, ``read_preset``); the table's other keys override it. Checked by
    building ``GaitParams``, then by the session's gait check (``app.gaitcheck``: a gait the legs
    cannot walk loaded before, and the session then refused every slider change made from it).
    Also the preset's ``[balance]`` overrides (empty without a preset): the scenario's own
    ``[balance]`` keys go on top of them (:func:`_balance`)."""
    keys = dict(GAIT_FILE_KEYS)
    base: dict[str, float] = dict(DEFAULT_GAIT_OVERRIDES)
    balance: dict = {}
    if r.has("preset"):
        from app.presets import list_presets

        name = r.get("preset", str)
        known = list_presets()
        if name not in known:
            raise r.fail("preset", f"unknown preset {_show(name)}; one of {', '.join(known)}")
        preset = read_preset(name)
        base = {f.name: getattr(preset.gait, f.name) for f in fields(GaitParams)}
        balance = dict(preset.balance)
    values: dict[str, float] = {}
    for name, key in keys.items():
        if r.has(key):
            v = r.get(key, float)
            values[name] = math.radians(v) if name in DEGREE_FIELDS else v
    r.finish()

    def build(v: dict) -> GaitParams:
        try:
            return GaitParams(**{**base, **v})
        except GaitError as e:
            if "max_step_turn " not in str(e):
                raise
            raise type(e)(f"{e} rad (the file's max_step_turn_deg is in degrees)") from None

    gait = _construct(r, build, values, keys)
    if values or r.has("preset"):
        from app.gaitcheck import gait_refusal

        reason = gait_refusal(gait)
        if reason is not None:

            def refused(v: dict) -> bool:
                try:
                    return gait_refusal(build(v)) is not None
                except GaitError:  # a part of the keys that needs a later one to build
                    return False

            key = _refused_key(r, values, keys, refused)
            raise r.fail(key, f"the NAO cannot walk this gait: {reason[:160]}")
    return gait, balance


def _refused_key(r: _Reader, values: dict, keys: dict, refused: Callable[[dict], bool]) -> str:
    """The key to blame for a refusal of ``values`` as a whole: the first, in file order, whose
    value added to those before it (on the defaults) is refused, as :func:`_construct` blames;
    ``"preset"`` when the preset alone is refused."""
    order = list(r.table)
    names = sorted(values, key=lambda n: order.index(keys[n]) if keys[n] in order else len(order))
    if not names or refused({}):
        return "preset" if r.has("preset") or not names else keys[names[0]]
    trial: dict = {}
    for name in names:
        trial[name] = values[name]
        if refused(trial):
            return keys[name]
    return keys[names[-1]]


def _balance_values(r: _Reader) -> dict:
    """The ``StabiliserGains`` fields a ``[balance]`` table sets (angles read in degrees, stored
    in radians), unchecked: :func:`_balance_gains` checks them on a base."""
    values: dict = {}
    for name, key in BALANCE_FILE_KEYS.items():
        if r.has(key):
            kind = bool if name in GAIN_SWITCHES else float
            v = r.get(key, kind)
            values[name] = math.radians(v) if name in BALANCE_DEGREE_FIELDS else v
    r.finish()
    return values


def _balance_gains(r: _Reader, base: StabiliserGains, values: dict) -> StabiliserGains:
    """``base`` with ``values`` (:func:`_balance_values` of ``r``), checked by building
    ``StabiliserGains``: a bad value is an ``InvalidScenario`` on its key."""

    def build(v: dict) -> StabiliserGains:
        try:
            return replace(base, **v)
        except BalanceError as e:
            name = str(e).split()[0].removeprefix("StabiliserGains.")
            if name not in BALANCE_DEGREE_FIELDS:
                raise
            raise BalanceError(f"{e} rad (the file's {name}_deg is in degrees)") from None

    return _construct(r, build, values, BALANCE_FILE_KEYS)


def _balance(r: _Reader, preset: dict) -> StabiliserGains:
    """``[balance]``: the session's stabiliser gains (``SESSION_GAINS``, then the gait preset's
    ``[balance]`` overrides ``preset``, then the table's keys, angles in degrees), checked by
    building ``StabiliserGains``. ``path_lookahead`` > 0 switches the path hold on in the
    session, on top of the plan follower."""
    return _balance_gains(r, replace(SESSION_GAINS, **preset), _balance_values(r))


def _planner(r: _Reader, kind: str) -> PlannerSettings:
    """``[planner]``: name, budget, radius, clearance and seed as ``plan_path`` accepts them (the
    session plans with ``seed + plan number``, from 1); replan thresholds in ``SCENARIO_BOUNDS``."""
    d = PlannerSettings()
    types = {"name": str, "time_limit": float, "clearance": float, "robot_radius": float}
    values = {k: r.get(k, t) for k, t in types.items() if r.has(k)}
    if r.has("seed"):
        # the session plans with seed + 1, seed + 2, ...: the planner's range shifted by one
        seeds = PLAN_LIMITS["seed"]
        within = (seeds.lo - 1, seeds.hi - 1, "(plans use seed + 1, seed + 2, ...)")
        values["seed"] = r.get("seed", int, within=within)
    for k in ("replan_drift", "replan_heading_deg"):
        if r.has(k):
            values[k] = r.get(k, float, within=SCENARIO_BOUNDS[k])
    r.finish()
    if values.get("name", d.name) not in PLANNERS:
        raise r.fail(
            "name", f"unknown planner {_show(values['name'])}; one of {', '.join(PLANNERS)}"
        )
    if "name" in values:
        values["name"] = PlannerName(values["name"])
    fld = Field.by_kind(kind)

    def build(v: dict) -> PlannerSettings:
        s = replace(d, **v)
        at = (0.0, 0.0, 0.0)
        plan_path(
            fld, [], at, at, planner=s.name, time_limit=s.time_limit,
            robot_radius=s.robot_radius, clearance=s.clearance, seed=s.seed + 1,
        )  # fmt: skip
        return s

    return _construct(r, build, values, {k: k for k in values})


def _toml(text: str, path: str) -> dict:
    """``tomllib.loads`` whose every failure is ``InvalidScenario`` with a line."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InvalidScenario(path, "<syntax>", str(e), _syntax_line(str(e), text)) from None
    except RecursionError:
        line, key = _deepest(text)
        raise InvalidScenario(path, key, "arrays or tables nested too deeply", line) from None
    except ValueError as e:  # an integer literal beyond Python's 4300-digit conversion limit
        m = re.search(r"\d{4000,}", text)
        line = text.count("\n", 0, m.start()) + 1 if m else 1
        raise InvalidScenario(path, "<syntax>", _short(e), line) from None


#: What a numeric key expects, in a message.
_NUMBER_NAMES = {float: "a number", int: "an integer"}
#: The name ``playground run`` reads as every shipped scenario: no scenario may take it.
ALL_SCENARIOS = "all"


def parse_scenario(text: str, path: str = "<string>", name: str | None = None) -> Scenario:
    """Parse and validate scenario TOML ``text``; ``path`` is only used in messages."""
    doc = _toml(text, path)
    top = _Reader(path, text, doc, "", None)
    name = top.get("name", str, name or Path(path).stem)
    if not (NAME_PATTERN.fullmatch(name) and name.isprintable() and name == name.strip()):
        problem = (
            "must be 1-64 printable characters, no '/' or '\\\\', not starting '.' and no "
            "space at either end (it names the output folder)"
        )
        raise top.fail("name", f"{problem}; got {_show(name)}")
    if name == ALL_SCENARIOS:
        raise top.fail(
            "name", f"{_show(name)} is reserved: `playground run all` runs every shipped scenario"
        )
    description = top.get("description", str, "")
    mode = Mode(top.choice("mode", MODES, Mode.KINEMATIC))
    time_limit = top.get("time_limit", float, 120.0, within=SCENARIO_BOUNDS["time_limit"])

    fr = _Reader(path, text, top.get("field", dict, {}), "field", "field")
    kind = FieldKind(fr.choice("kind", FIELD_KINDS, FieldKind.ROBOCUP3D))
    fr.finish()

    soccer = parse_soccer(top, path, text, kind)
    if soccer is not None:  # the first robot is the session's
        start = Goal(*soccer.robots[0].start)
    else:
        if not top.has("robot"):
            raise top.fail("robot", "missing required table [robot] (the start pose)")
        rr = _Reader(path, text, top.get("robot", dict), "robot", "robot")
        start = _pose(rr, kind)
        rr.finish()

    goals = []
    if soccer is not None:  # in front of the goal the first robot attacks
        hx = FIELD_HALF_SIZE[kind][0]
        goals.append(Goal(soccer.robots[0].team.direction * (hx - 1.0), 0.0, start.yaw))
    for i, g in enumerate(top.get("goals", list, [])):
        if not isinstance(g, dict):
            raise top.fail("goals", "each goal must be a table [[goals]]")
        gr = _Reader(path, text, g, f"goals[{i}]", "goals", nth=i)
        goals.append(_pose(gr, kind))
        gr.finish()
    if not goals:
        raise top.fail("goals", "at least one goal is required")

    obstacles = []
    for i, o in enumerate(top.get("obstacles", list, [])):
        if not isinstance(o, dict):
            raise top.fail("obstacles", "each obstacle must be a table [[obstacles]]")
        orr = _Reader(path, text, o, f"obstacles[{i}]", "obstacles", nth=i)
        obstacles.append(replace(_obstacle(orr, kind), number=i))
        if obstacles[-1].is_ball and any(ob.is_ball for ob in obstacles[:-1]):
            raise orr.fail("ball", "the field has one ball: another obstacle is marked ball")
        orr.finish()

    read = []
    for i, ev in enumerate(top.get("events", list, [])):
        if not isinstance(ev, dict):
            raise top.fail("events", "each event must be a table [[events]]")
        er = _Reader(path, text, ev, f"events[{i}]", "events", nth=i)
        read.append((_event(er, kind, time_limit), er))
        er.finish()
    events = _number_obstacles(len(obstacles), read)
    _check_obstacle_count(path, text, kind, obstacles, events)

    gait, preset_balance = _gait(_Reader(path, text, top.get("gait", dict, {}), "gait", "gait"))
    _check_event_times(read, time_limit, gait.sample_time, mode)
    br = _Reader(path, text, top.get("balance", dict, {}), "balance", "balance")
    balance = _balance(br, preset_balance)
    pr = _Reader(path, text, top.get("planner", dict, {}), "planner", "planner")
    planner = _planner(pr, kind)
    if soccer is not None:  # starts clear of the ball, the goals and the obstacles
        check_starts(soccer, kind, obstacles, path, text, robot_radius=planner.robot_radius)

    sr = _Reader(path, text, top.get("success", dict, {}), "success", "success")
    ds = SuccessCriteria()
    goto = soccer is not None and any(r.role is Role.GOTO for r in soccer.robots)
    # a match without a robot sent to a goal pose plays for a goal
    default_expect = Expect.GOAL if soccer is not None and not goto else ds.expect
    # a match is judged by a goal or by robots at their goal poses: only those are offered
    expects = tuple(Expect) if soccer is None else (Expect.GOAL, Expect.REACHED)
    if soccer is not None and sr.has("expect") and sr.table["expect"] == Expect.NO_PATH:
        raise sr.fail("expect", "'no_path' is not a soccer outcome: one of goal, reached")
    success = SuccessCriteria(
        expect=Expect(sr.choice("expect", expects, default_expect)),
        position_tol=sr.get(
            "position_tol", float, ds.position_tol, within=SCENARIO_BOUNDS["position_tol"]
        ),
        heading_tol_deg=sr.get(
            "heading_tol_deg", float, ds.heading_tol_deg, within=SCENARIO_BOUNDS["heading_tol_deg"]
        ),
        allow_fall=sr.get("allow_fall", bool, ds.allow_fall),
    )
    match success.expect:
        case Expect.GOAL if soccer is None:
            raise sr.fail("expect", "'goal' needs a [ball] and [[robots]]")
        case Expect.REACHED if soccer is not None and not goto:
            raise sr.fail("expect", "'reached' needs a robot with a goal (goal_x, goal_y)")
    sr.finish()
    top.finish()

    return Scenario(
        name=name,
        description=description,
        source=path,
        field_kind=kind,
        start=start,
        goals=tuple(goals),
        obstacles=tuple(obstacles),
        events=tuple(events),
        gait=gait,
        balance=balance,
        planner=planner,
        mode=mode,
        time_limit=time_limit,
        success=success,
        soccer=soccer,
    )


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario from a path, or a shipped one by name (file stem in static/scenarios/)."""
    p = Path(path_or_name)
    if not p.suffix and not p.exists() and p.name == str(path_or_name):
        p = SCENARIO_DIR / f"{p.name}.toml"  # a bare name (some/dir/cross_field is a path)
    if p.exists() and not p.is_file():
        kind = "a folder" if p.is_dir() else "not a regular file"
        raise InvalidScenario(str(path_or_name), "<file>", f"{kind}, not a scenario file")
    if not p.is_file():
        known = ", ".join(list_scenarios())
        problem = f"no such scenario file (shipped: {known})"
        raise InvalidScenario(str(path_or_name), "<file>", problem)
    return parse_scenario(_read_text(p), str(p), p.stem)


def _read_text(p: Path, what: str = "scenario") -> str:
    """The UTF-8 text of the file ``p``: every failure (missing, unreadable, too large, not
    UTF-8) is ``InvalidScenario`` naming the file."""
    if not p.is_file():
        raise InvalidScenario(str(p), "<file>", f"no such {what} file")
    try:
        data = p.read_bytes()
    except OSError as e:
        raise InvalidScenario(str(p), "<file>", f"cannot read: {e.strerror or e}", 1) from None
    if len(data) > MAX_FILE_BYTES:
        problem = f"{len(data)} bytes: larger than the {MAX_FILE_BYTES} allowed"
        raise InvalidScenario(str(p), "<file>", problem, 1)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        column = e.start - data.rfind(b"\n", 0, e.start)
        problem = f"not UTF-8: byte 0x{data[e.start]:02x} at column {column}"
        raise InvalidScenario(str(p), "<encoding>", problem, line) from None


@dataclass(frozen=True)
class Preset:
    """A gait preset file (app/presets.py): its ``gait`` and its ``[balance]`` overrides, the
    ``StabiliserGains`` fields it sets (radians; empty: the preset leaves the gains alone), which
    go over the gains of whatever plays the gait (a session's ``SESSION_GAINS``, a harness walk's
    ``StabiliserGains()``)."""

    gait: GaitParams
    balance: dict = field(default_factory=dict)
    description: str = ""

    def gains(self, base: StabiliserGains) -> StabiliserGains:
        """``base`` with this preset's ``[balance]`` overrides."""
        return replace(base, **self.balance)


def parse_preset_file(text: str, path: str = "<string>") -> Preset:
    """A gait preset file: an optional ``description``, a ``[gait]`` table whose keys (those of
    a scenario's ``[gait]``, no ``preset``) override the paper's values (``GaitParams()``) and an
    optional ``[balance]`` table with the keys of a scenario's ``[balance]`` (checked on the
    default ``StabiliserGains()``)."""
    doc = _toml(text, path)
    top = _Reader(path, text, doc, "", None)
    description = top.get("description", str, "")
    gr = _Reader(path, text, top.get("gait", dict, {}), "gait", "gait")
    br = _Reader(path, text, top.get("balance", dict, {}), "balance", "balance")
    top.finish()
    keys = dict(GAIT_FILE_KEYS)
    values = {}
    for name, key in keys.items():
        if gr.has(key):
            v = gr.get(key, float)
            values[name] = math.radians(v) if name in DEGREE_FIELDS else v
    gr.finish()
    gait = _construct(gr, lambda v: GaitParams(**v), values, keys)
    balance = _balance_values(br)
    _balance_gains(br, StabiliserGains(), balance)
    return Preset(gait, balance, description)


def parse_preset(text: str, path: str = "<string>") -> GaitParams:
    """The gait of a preset file (:func:`parse_preset_file`)."""
    return parse_preset_file(text, path).gait


def read_preset(name: str, folder: Path | None = None) -> Preset:
    """The preset ``name``: ``folder``/<name>.toml (default folder: static/gaits/)."""
    from app.presets import PRESET_DIR, preset_path

    p = preset_path(name, PRESET_DIR if folder is None else folder)
    return parse_preset_file(_read_text(p, "preset"), str(p))


def load_preset(name: str, folder: Path | None = None) -> GaitParams:
    """The gait of preset ``name`` (:func:`read_preset`)."""
    return read_preset(name, folder).gait


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
