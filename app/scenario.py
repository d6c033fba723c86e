"""TOML scenarios: schema, strict validation and the shipped scenarios in ``static/scenarios/``.

A scenario is one world and a mission. Every key is checked: unknown keys, missing keys, wrong
types, non-finite numbers, goals or obstacles off the field and bad gait values raise
``InvalidScenario`` naming the file, the key and, where it can be found, the line. Angles in the
file are in degrees (keys ending in ``_deg``); in code they are radians. The full schema, with an
example, is in README.md ("Scenario files").
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from app.errors import InvalidScenario
from sim.gait.params import GaitParams
from sim.robot.model import NAO_LIP_HEIGHT

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "static" / "scenarios"
DEFAULT_SCENARIO = "cross_field"

#: Where the scenarios' default gait departs from the paper's, and why:
#: * ``com_height``: the NAO model's effective pendulum height (the world keeps the model's COM at
#:   its own 0.26 m whatever the plan says; see sim/robot/model.py);
#: * ``max_step_turn``: 30 deg. In PyBullet the open-loop NAO keeps up with 30 deg turn steps
#:   (360 deg in 12 steps ends 1 deg off) but not with the paper's 40 deg (360 deg in 9 steps
#:   ends ~100 deg short: the support foot slips); ``playground bench physics`` shows both.
DEFAULT_GAIT_OVERRIDES: dict[str, float] = {
    "com_height": NAO_LIP_HEIGHT,
    "max_step_turn": math.radians(30.0),
}
DEFAULT_GAIT = GaitParams(**DEFAULT_GAIT_OVERRIDES)

FIELD_KINDS = ("robocup3d", "spl")
#: Half length and half width [m] of each field kind (RoboCup 3D 30 x 20 m, SPL 9 x 6 m).
FIELD_HALF_SIZE = {"robocup3d": (15.0, 10.0), "spl": (4.5, 3.0)}
MODES = ("kinematic", "physics")
EXPECTS = ("reached", "no_path")
ACTIONS = ("retarget", "move_obstacle", "add_obstacle", "remove_obstacle")


@dataclass(frozen=True)
class Goal:
    """A target pose in the field frame: x, y [m], yaw [rad]."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class ObstacleSpec:
    """An obstacle as written in a scenario: 'disc' (radius) or 'box' (size_x, size_y, yaw)."""

    kind: str
    x: float
    y: float
    radius: float = 0.2
    size_x: float = 0.0
    size_y: float = 0.0
    yaw: float = 0.0
    is_ball: bool = False


@dataclass(frozen=True)
class TimedEvent:
    """At simulation time ``t`` [s]: retarget (x, y, yaw), move/remove obstacle ``index``, add."""

    t: float
    action: str
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    index: int = -1
    radius: float = 0.2


@dataclass(frozen=True)
class PlannerSettings:
    """OMPL planner name, time budget [s], clearance and robot radius [m], replan thresholds."""

    name: str = "RRTConnect"
    time_limit: float = 0.2
    clearance: float = 0.05
    robot_radius: float = 0.2
    replan_drift: float = 0.15
    replan_heading_deg: float = 10.0
    seed: int = 1


@dataclass(frozen=True)
class SuccessCriteria:
    """What counts as success: the expected outcome and the final-pose tolerances."""

    expect: str = "reached"
    position_tol: float = 0.10
    heading_tol_deg: float = 10.0
    allow_fall: bool = False


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source: str
    field_kind: str
    start: Goal
    goals: tuple[Goal, ...]
    obstacles: tuple[ObstacleSpec, ...] = ()
    events: tuple[TimedEvent, ...] = ()
    gait: GaitParams = DEFAULT_GAIT
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    mode: str = "kinematic"
    time_limit: float = 120.0
    success: SuccessCriteria = field(default_factory=SuccessCriteria)

    def with_mode(self, mode: str) -> Scenario:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        return replace(self, mode=mode)


# --------------------------------------------------------------------------- parsing helpers


class _Reader:
    """Typed access to one TOML table, recording the keys used so unknown ones can be rejected."""

    def __init__(self, path: str, text: str, table: dict, where: str, header: str | None, nth=0):
        self.path, self.text, self.table, self.where = path, text, table, where
        self.header, self.nth = header, nth
        self.used: set[str] = set()

    def key_name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, problem: str) -> InvalidScenario:
        return InvalidScenario(self.path, self.key_name(key), problem, _find_line(self, key))

    def has(self, key: str) -> bool:
        return key in self.table

    def get(self, key: str, kind: type, default=..., *, positive=False, nonneg=False):
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.fail(key, "missing required key")
            return default
        v = self.table[key]
        if kind is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.fail(key, f"expected a number, got {type(v).__name__} {v!r}")
            v = float(v)
            if not math.isfinite(v):
                raise self.fail(key, f"must be finite, got {v!r}")
            if positive and v <= 0:
                raise self.fail(key, f"must be > 0, got {v!r}")
            if nonneg and v < 0:
                raise self.fail(key, f"must be >= 0, got {v!r}")
            return v
        if kind is int:
            if isinstance(v, bool) or not isinstance(v, int):
                raise self.fail(key, f"expected an integer, got {type(v).__name__} {v!r}")
            return v
        if kind is bool:
            if not isinstance(v, bool):
                raise self.fail(key, f"expected true or false, got {v!r}")
            return v
        if kind is str:
            if not isinstance(v, str):
                raise self.fail(key, f"expected a string, got {type(v).__name__} {v!r}")
            return v
        if kind is list:
            if not isinstance(v, list):
                raise self.fail(key, f"expected an array, got {type(v).__name__} {v!r}")
            return v
        if kind is dict:
            if not isinstance(v, dict):
                raise self.fail(key, f"expected a table, got {type(v).__name__} {v!r}")
            return v
        raise TypeError(kind)

    def choice(self, key: str, options: tuple[str, ...], default=...) -> str:
        v = self.get(key, str, default)
        if v not in options:
            raise self.fail(key, f"must be one of {', '.join(options)}; got {v!r}")
        return v

    def finish(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise self.fail(unknown[0], f"unknown key {unknown[0]!r}")


def _find_line(reader: _Reader, key: str) -> int | None:
    """Best-effort 1-based line of ``key`` inside the reader's table (tomllib gives no lines)."""
    lines = reader.text.splitlines()
    start = 0
    if reader.header is not None:
        pat = re.compile(r"^\s*\[\[?\s*" + re.escape(reader.header) + r"\s*\]\]?\s*(#.*)?$")
        hits = [i for i, ln in enumerate(lines) if pat.match(ln)]
        if len(hits) <= reader.nth:
            return None
        start = hits[reader.nth] + 1
    key_pat = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
    for i in range(start, len(lines)):
        if reader.header is None and lines[i].lstrip().startswith("["):
            break
        if i > start and reader.header is not None and lines[i].lstrip().startswith("["):
            break
        if key_pat.match(lines[i]):
            return i + 1
    return start if reader.header is not None else None


def _check_on_field(r: _Reader, kind: str, x: float, y: float, key: str = "x") -> None:
    hx, hy = FIELD_HALF_SIZE[kind]
    if abs(x) > hx or abs(y) > hy:
        raise r.fail(
            key, f"({x:.2f}, {y:.2f}) is off the {kind} field (|x| <= {hx}, |y| <= {hy} m)"
        )


def _pose(r: _Reader, kind: str) -> Goal:
    x, y = r.get("x", float), r.get("y", float)
    yaw = math.radians(r.get("yaw_deg", float, 0.0))
    _check_on_field(r, kind, x, y)
    return Goal(x, y, yaw)


def _gait(r: _Reader) -> GaitParams:
    """Gait parameters: the paper's, except ``DEFAULT_GAIT_OVERRIDES``."""
    values: dict[str, float] = dict(DEFAULT_GAIT_OVERRIDES)
    for f in fields(GaitParams):
        if f.name == "max_step_turn":
            if r.has("max_step_turn_deg"):
                values[f.name] = math.radians(r.get("max_step_turn_deg", float, positive=True))
        elif r.has(f.name):
            values[f.name] = r.get(f.name, float, positive=True)
    r.finish()
    try:
        return GaitParams(**values)
    except ValueError as e:
        raise InvalidScenario(r.path, "gait", str(e), _find_line(r, "")) from None


def parse_scenario(text: str, path: str = "<string>", name: str | None = None) -> Scenario:
    """Parse and validate scenario TOML ``text``; ``path`` is only used in messages."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise InvalidScenario(path, "<syntax>", str(e), int(m.group(1)) if m else None) from None

    top = _Reader(path, text, doc, "", None)
    name = top.get("name", str, name or Path(path).stem)
    description = top.get("description", str, "")
    mode = top.choice("mode", MODES, "kinematic")
    time_limit = top.get("time_limit", float, 120.0, positive=True)

    fr = _Reader(path, text, top.get("field", dict, {}), "field", "field")
    kind = fr.choice("kind", FIELD_KINDS, "robocup3d")
    fr.finish()

    rr = _Reader(path, text, top.get("robot", dict), "robot", "robot")
    start = _pose(rr, kind)
    rr.finish()

    goals = []
    for i, g in enumerate(top.get("goals", list)):
        if not isinstance(g, dict):
            raise top.fail("goals", "each goal must be a table [[goals]]")
        gr = _Reader(path, text, g, f"goals[{i}]", "goals", i)
        goals.append(_pose(gr, kind))
        gr.finish()
    if not goals:
        raise top.fail("goals", "at least one goal is required")

    obstacles = []
    for i, o in enumerate(top.get("obstacles", list, [])):
        if not isinstance(o, dict):
            raise top.fail("obstacles", "each obstacle must be a table [[obstacles]]")
        orr = _Reader(path, text, o, f"obstacles[{i}]", "obstacles", i)
        okind = orr.choice("kind", ("disc", "box"), "disc")
        x, y = orr.get("x", float), orr.get("y", float)
        _check_on_field(orr, kind, x, y)
        is_ball = orr.get("ball", bool, False)
        if okind == "disc":
            radius = orr.get("radius", float, 0.042 if is_ball else 0.2, positive=True)
            if radius > 3.0:
                raise orr.fail("radius", f"{radius} m is not a robot-sized obstacle (max 3 m)")
            obstacles.append(ObstacleSpec("disc", x, y, radius=radius, is_ball=is_ball))
        else:
            sx = orr.get("size_x", float, positive=True)
            sy = orr.get("size_y", float, positive=True)
            yaw = math.radians(orr.get("yaw_deg", float, 0.0))
            obstacles.append(ObstacleSpec("box", x, y, size_x=sx, size_y=sy, yaw=yaw))
        orr.finish()

    events = []
    for i, ev in enumerate(top.get("events", list, [])):
        if not isinstance(ev, dict):
            raise top.fail("events", "each event must be a table [[events]]")
        er = _Reader(path, text, ev, f"events[{i}]", "events", i)
        t = er.get("t", float, nonneg=True)
        action = er.choice("action", ACTIONS)
        if action == "retarget":
            g = _pose(er, kind)
            events.append(TimedEvent(t, action, g.x, g.y, g.yaw))
        elif action in ("move_obstacle", "remove_obstacle"):
            idx = er.get("index", int)
            if not 0 <= idx < len(obstacles):
                raise er.fail("index", f"no obstacle number {idx} (there are {len(obstacles)})")
            if action == "move_obstacle":
                x, y = er.get("x", float), er.get("y", float)
                _check_on_field(er, kind, x, y)
                events.append(TimedEvent(t, action, x, y, index=idx))
            else:
                events.append(TimedEvent(t, action, index=idx))
        else:
            x, y = er.get("x", float), er.get("y", float)
            _check_on_field(er, kind, x, y)
            radius = er.get("radius", float, 0.2, positive=True)
            events.append(TimedEvent(t, action, x, y, radius=radius))
        er.finish()
    events.sort(key=lambda e: e.t)

    gait = _gait(_Reader(path, text, top.get("gait", dict, {}), "gait", "gait"))

    pr = _Reader(path, text, top.get("planner", dict, {}), "planner", "planner")
    d = PlannerSettings()
    planner = PlannerSettings(
        name=pr.get("name", str, d.name),
        time_limit=pr.get("time_limit", float, d.time_limit, positive=True),
        clearance=pr.get("clearance", float, d.clearance, nonneg=True),
        robot_radius=pr.get("robot_radius", float, d.robot_radius, positive=True),
        replan_drift=pr.get("replan_drift", float, d.replan_drift, positive=True),
        replan_heading_deg=pr.get("replan_heading_deg", float, d.replan_heading_deg, positive=True),
        seed=pr.get("seed", int, d.seed),
    )
    from planner.ompl_planner import PLANNERS  # late import: planner pulls in OMPL

    if planner.name not in PLANNERS:
        raise pr.fail("name", f"unknown planner {planner.name!r}; one of {', '.join(PLANNERS)}")
    if planner.time_limit > 30:
        raise pr.fail("time_limit", f"{planner.time_limit} s is more than the 30 s allowed")
    pr.finish()

    sr = _Reader(path, text, top.get("success", dict, {}), "success", "success")
    ds = SuccessCriteria()
    success = SuccessCriteria(
        expect=sr.choice("expect", EXPECTS, ds.expect),
        position_tol=sr.get("position_tol", float, ds.position_tol, positive=True),
        heading_tol_deg=sr.get("heading_tol_deg", float, ds.heading_tol_deg, positive=True),
        allow_fall=sr.get("allow_fall", bool, ds.allow_fall),
    )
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
        planner=planner,
        mode=mode,
        time_limit=time_limit,
        success=success,
    )


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario from a path, or a shipped one by name (file stem in static/scenarios/)."""
    p = Path(path_or_name)
    if not p.suffix and not p.exists():
        p = SCENARIO_DIR / f"{p.name}.toml"
    if not p.is_file():
        known = ", ".join(list_scenarios())
        problem = f"no such scenario file (shipped: {known})"
        raise InvalidScenario(str(path_or_name), "<file>", problem)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InvalidScenario(str(p), "<file>", f"cannot read: {e}") from None
    return parse_scenario(text, str(p), p.stem)


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
