"""Evaluation harness: play a course with one gait and score it.

A *course* is a tuple of :class:`CourseItem`: either a walk (robot-relative requests chained from
the origin, played by ``sim.physics.walk``: what the engine and the robot do, without a planner)
or a scenario (TOML text played by the session, as ``playground run`` plays it: planning,
decomposition, re-planning, timed events). Every item is one task: :func:`evaluate_item` takes
plain arguments (item, gait field values, mode, seed) so any backend can run it, and returns a
:class:`ItemResult`; :func:`course_cost` sums the item costs in course order.

Cost
----
Per item, in seconds of simulated time (so the terms add up and their weights read as
"this much error is worth this much walking time")::

    J = T + W_fall·[fell] + W_pos·(e_pos − c_pos)⁺ + W_yaw·(e_yaw − c_yaw)⁺ + W_cop·(1 − f_cop)

* T [s]: walk items, the time from the first request to standing again (start and stop
  included); scenario items, the time to reach the last goal, or the scenario's time limit when
  it is not reached;
* [fell] 1 when the robot fell; W_fall = 30 s (longer than any training item takes);
* e_pos [m], e_yaw [rad]: measured final pose against the target (walks: the requests' exact
  end pose; scenarios: the last goal); (x)⁺ = max(x, 0): errors up to c_pos = 5 cm and
  c_yaw = 5° are free (half the 10 cm / 10° a walk must end within), so the optimiser trades
  accuracy inside that margin for speed instead of walking slower for millimetres; beyond it
  W_pos = 50 s/m (10 cm cost 2.5 s) and W_yaw = 20 s/rad (10° cost 1.7 s);
* f_cop: the share of single-support samples whose measured COP lies inside the support sole
  (sim/physics/walk.py); W_cop = 10 s (a walk rolling on a sole edge half the time costs 5 s).

A gait the engine or the leg IK cannot execute (a named ``GaitError``, ``RobotError`` or
``PhysicsError`` while walking) is a result too: the item costs ``INFEASIBLE_COST``. So is a gait
that the session's gait check refuses (``app.gaitcheck.gait_refusal``: the kinematic dry run of
a chain at the gait's limits the UI and the session run before applying a gait): a preset the
session would refuse to walk is no result, however well it walks the course's own requests.
That check is stricter than the course walks: a forward walk chained into a full side step
needs more leg reach than a long straight walk (default preset, T_st 0.18 s: the check passes
up to l_x 0.08 m, a straight 4 m walk is reachable up to l_x 0.10 m; at T_st 0.20 s, 0.085 m and
0.12 m).

Determinism: nothing reads the wall clock (``wall_time`` is reported, never scored); PyBullet is
deterministic for the same call sequence and a fresh world per item; scenarios plan inline with
``seed`` (the scenario's planner seed is replaced). Checked: the same gait and seed give the same
cost, bit for bit, in one process, in a spawned process pool and in Ray workers
(tests/test_optimise_backends.py).

Balance
-------
In physics mode every item is played, by default, with the balance stabiliser closing the loop
(``stabilise=True``): walk items pass ``sim.balance.controller.balance_controller(params,
feedback=True)`` (the stabiliser and the capture-step reflex) to ``sim.physics.walk.walk`` as
its tick controller, the controller ``app/session.py`` builds for a physics session
(``Session._new_balance``); scenario items are
played by that session with its switch (``C.SetBalance``) left on. A candidate's balance
overrides (app/optimise/space.py, "Candidates": a preset's ``[balance]``, searched gains) go
over ``StabiliserGains()`` in walk items and over the scenario's gains (``SESSION_GAINS``, path
hold off) in scenario items. ``stabilise=False`` plays
them open loop (the engine's samples sent unchanged), as the first ``fast`` preset was tuned.
Kinematic mode has no balance: the switch changes nothing there. The switch is part of a run's
settings (the checkpoint, the report and the preset's header record it).

Spread
------
Fast gaits walk at the edge of chaos: their end errors change by decimetres with changes at the
rounding level (sim/balance/bench.py), so one play of an item is one sample of an outcome
distribution, not the gait's answer. ``jitter`` k > 0 plays an item from a start offset by
a uniform draw of at most ``JITTER_POSITION`` = 1 mm in x and y and ``JITTER_YAW`` = 1 mrad
(0.057°) in yaw (numpy's generator seeded with k): physically the same task (errors and speeds
are measured from that start; a scenario's goals stay where they are, 1 mm away), another sample
of its outcome. k = 0 is the nominal start, what the optimiser scores. Checked: in the kinematic
world, where nothing is chaotic, a jittered walk's time, errors and speed equal the nominal
one's to 1e-9 (tests/test_optimise.py); ``playground bench optimise`` plays the unseen course
at ``SPREAD`` jitters and reports how often each goal holds.

Speeds reported (never scored separately): forward [m/s] = distance along the start heading of
the measured final pose / T; turning [rad/s] = unwrapped measured yaw change / T, as
``playground bench physics`` measures them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from sim.gait.errors import GaitError
from sim.gait.frames import relative
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Translate, WalkRequest
from sim.physics.errors import PhysicsError
from sim.physics.world import Mode
from sim.robot.errors import RobotError

if TYPE_CHECKING:
    from app.scenario import Preset

#: Largest start offsets of a jittered play (module docstring, "Spread"): [m] and [rad].
JITTER_POSITION = 0.001
JITTER_YAW = 0.001
#: Cost weights (module docstring, "Cost"): fall [s], position [s/m], yaw [s/rad], COP [s].
W_FALL = 30.0
W_POS = 50.0
W_YAW = 20.0
W_COP = 10.0
#: Free position [m] and heading [rad] error (module docstring, "Cost").
POS_FREE = 0.05
YAW_FREE = math.radians(5.0)
#: Cost of an item the gait cannot execute at all [s].
INFEASIBLE_COST = 200.0


class ItemKind(StrEnum):
    WALK = "walk"
    SCENARIO = "scenario"


class Measure(StrEnum):
    """The speed an item reports (module docstring, last paragraph); NONE reports none."""

    FORWARD = "forward"
    TURN = "turn"
    NONE = ""


@dataclass(frozen=True)
class CourseItem:
    """One task of a course: ``requests`` chained from the origin (WALK) or ``scenario`` TOML
    text (SCENARIO). ``measure`` names the speed it reports."""

    name: str
    kind: ItemKind
    requests: tuple[WalkRequest, ...] = ()
    scenario: str = ""
    measure: Measure = Measure.NONE


@dataclass(frozen=True)
class ItemResult:
    """What one item did with one gait: its cost [s] and the measurements it is made of."""

    name: str
    cost: float
    time: float
    fell: bool
    position_error: float
    yaw_error_deg: float
    cop_inside: float
    speed: float
    measure: str
    error: str = ""

    def __repr__(self) -> str:
        what = f" {self.error}" if self.error else ""
        return (
            f"ItemResult({self.name}: J={self.cost:.3f} T={self.time:.2f}s fell={self.fell} "
            f"{100 * self.position_error:.1f}cm {self.yaw_error_deg:.1f}deg "
            f"cop={self.cop_inside:.3f} v={self.speed:.3f}{what})"
        )


def item_cost(
    t: float, fell: bool, position_error: float, yaw_error: float, cop_inside: float
) -> float:
    """J of one item (module docstring, "Cost"); ``yaw_error`` in radians; a NaN COP share (no
    single support) counts as inside."""
    cop = 1.0 if math.isnan(cop_inside) else cop_inside
    pos = max(position_error - POS_FREE, 0.0)
    yaw = max(yaw_error - YAW_FREE, 0.0)
    return float(t + W_FALL * fell + W_POS * pos + W_YAW * yaw + W_COP * (1.0 - cop))


def _label(item: CourseItem, jitter: int) -> str:
    return item.name if jitter == 0 else f"{item.name} (start {jitter})"


def jitter_pose(k: int) -> tuple[float, float, float]:
    """The start (x, y, yaw) [m, m, rad] of jitter ``k`` (module docstring, "Spread")."""
    if k == 0:
        return (0.0, 0.0, 0.0)
    rng = np.random.default_rng(k)
    x, y = rng.uniform(-JITTER_POSITION, JITTER_POSITION, 2)
    return (float(x), float(y), float(rng.uniform(-JITTER_YAW, JITTER_YAW)))


def candidate_refusal(values: dict) -> str | None:
    """Why the session's gait check (``app.gaitcheck``) refuses the gait of candidate
    ``values`` (:func:`split_candidate`); None: the legs walk it."""
    from app.gaitcheck import gait_refusal

    try:
        params = GaitParams(**split_candidate(values)[0])
    except GaitError as e:  # the fields' ranges hold, their combination does not
        return str(e)
    return gait_refusal(params)


def split_candidate(values: dict) -> tuple[dict, dict]:
    """A candidate (app/optimise/space.py, "Candidates") as (``GaitParams`` field values,
    balance overrides: ``StabiliserGains`` field → value)."""
    from app.optimise.space import BALANCE_PREFIX

    gait = {k: v for k, v in values.items() if not k.startswith(BALANCE_PREFIX)}
    n = len(BALANCE_PREFIX)
    return gait, {k[n:]: v for k, v in values.items() if k.startswith(BALANCE_PREFIX)}


def _walk_item(
    item: CourseItem, params: GaitParams, mode: str, *, stabilise: bool, jitter: int, gains
) -> ItemResult:  # noqa: ANN001 - gains: StabiliserGains
    from sim.balance.controller import balance_controller
    from sim.physics.walk import walk

    # the session's controller in physics (app/session.py, Session._new_balance): the
    # stabiliser and the capture-step reflex, at the default gains with the candidate's over them
    ctl = None
    if mode == Mode.PHYSICS and stabilise:
        ctl = balance_controller(params, feedback=True, gains=gains)
    start = jitter_pose(jitter)
    r = walk(list(item.requests), mode=mode, params=params, chain=True, controller=ctl, pose=start)
    t = r.walk_time
    speed = math.nan
    match item.measure:
        case Measure.FORWARD if t > 0:
            speed = relative(start, tuple(float(v) for v in r.final_pose))[0] / t
        case Measure.TURN if t > 0:
            yaws = np.unwrap(np.array([m.pose[2] for m in r.measurements]))
            speed = abs(float(yaws[-1] - yaws[0])) / t
    cost = item_cost(t, r.fell, r.position_error, r.yaw_error, r.cop_inside_fraction)
    return ItemResult(
        _label(item, jitter), cost, t, r.fell, r.position_error, math.degrees(r.yaw_error),
        r.cop_inside_fraction, speed, item.measure,
    )  # fmt: skip


def _scenario_item(
    item: CourseItem,
    params: GaitParams,
    mode: str,
    *,
    seed: int,
    stabilise: bool,
    jitter: int,
    balance: dict,
) -> ItemResult:
    from app.runner import simulate
    from app.scenario import Goal, parse_scenario

    sc = parse_scenario(item.scenario, f"<course {item.name}>", item.name)
    dx, dy, dyaw = jitter_pose(jitter)
    start = Goal(sc.start.x + dx, sc.start.y + dy, sc.start.yaw + dyaw)
    sc = replace(sc, gait=params, mode=mode, planner=replace(sc.planner, seed=seed), start=start)
    sc = replace(sc, balance=replace(sc.balance, **balance))  # over the session's gains
    m = simulate(sc, stabilise=stabilise).metrics
    reached = bool(m["reached"])
    t = m["time_to_reach"] if reached else sc.time_limit
    pos = m["final_position_error"]
    yaw = math.radians(m["final_heading_error_deg"])
    pos = 10.0 if math.isnan(pos) else pos
    yaw = math.pi if math.isnan(yaw) else yaw
    speed = m["mean_speed"] if item.measure == Measure.FORWARD else math.nan
    cop = m["cop_inside_fraction"]
    cost = item_cost(t, bool(m["fell"]), pos, yaw, cop)
    return ItemResult(
        _label(item, jitter), cost, t, bool(m["fell"]), pos, math.degrees(yaw), cop, speed,
        item.measure,
        "" if reached else f"not reached: {m['verdict']}",
    )  # fmt: skip


def evaluate_item(
    item: CourseItem,
    gait: dict,
    mode: str,
    seed: int = 1,
    stabilise: bool = True,
    jitter: int = 0,
) -> ItemResult:
    """Play ``item`` with candidate ``gait`` (``GaitParams`` field values and balance
    overrides, :func:`split_candidate`) in ``mode``; plain arguments, so a backend's worker can
    run it. ``stabilise``: the balance stabiliser closes the loop in physics mode (module
    docstring, "Balance"); ``jitter`` k > 0 starts from :func:`jitter_pose` (module docstring,
    "Spread"). A gait the engine, the IK or the world refuses costs INFEASIBLE_COST; so do
    balance overrides ``StabiliserGains`` refuses."""
    from app.gaitcheck import gait_refusal
    from sim.balance.errors import BalanceError
    from sim.balance.stabiliser import StabiliserGains

    try:
        values, balance = split_candidate(gait)
        params = GaitParams(**values)
        walk_gains = replace(StabiliserGains(), **balance)  # checked before anything is played
        refusal = gait_refusal(params)
        if refusal is not None:
            return _infeasible(item, f"gait check: {refusal}", jitter)
        match item.kind:
            case ItemKind.WALK:
                return _walk_item(
                    item, params, mode, stabilise=stabilise, jitter=jitter, gains=walk_gains
                )
            case ItemKind.SCENARIO:
                return _scenario_item(
                    item, params, mode, seed=seed, stabilise=stabilise, jitter=jitter,
                    balance=balance,
                )  # fmt: skip
    except (GaitError, RobotError, PhysicsError, BalanceError) as e:
        return _infeasible(item, f"{type(e).__name__}: {e}", jitter)


def _infeasible(item: CourseItem, msg: str, jitter: int = 0) -> ItemResult:
    nan = math.nan
    label = _label(item, jitter)
    return ItemResult(label, INFEASIBLE_COST, nan, False, nan, nan, nan, nan, item.measure, msg)


def gait_values(params: GaitParams) -> dict:
    """The plain field values of ``params`` (a candidate without balance overrides)."""
    return {f.name: getattr(params, f.name) for f in fields(params)}


def preset_values(preset: Preset) -> dict:
    """The candidate of a preset (what :func:`evaluate_item` takes): its gait's field values
    and its ``[balance]`` overrides."""
    from app.optimise.space import BALANCE_PREFIX

    balance = {BALANCE_PREFIX + n: v for n, v in preset.balance.items()}
    return gait_values(preset.gait) | balance


@dataclass(frozen=True)
class Evaluation:
    """A course played with one gait: the items' results in course order and their total."""

    items: tuple[ItemResult, ...]
    #: starts per item (the items come item by item, each ``spread`` times; "Spread")
    spread: int = 1
    cost: float = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "cost", course_cost(self.items) / self.spread)

    def speed(self, measure: Measure) -> float:
        """The first item's speed of kind ``measure`` (forward or turn), its mean over its
        starts; NaN if none."""
        k = next((i for i, r in enumerate(self.items) if r.measure == measure), None)
        if k is None:
            return math.nan
        return float(np.mean([r.speed for r in self.items[k : k + self.spread]]))


def course_cost(results: Sequence[ItemResult]) -> float:
    """Sum of the items' costs, in course order (a fixed order: floating-point sums are not
    associative, and the backends return results in task order)."""
    total = 0.0
    for r in results:
        total += r.cost
    return total


# ------------------------------------------------------------------------------------ courses


def _scenario_text(name: str, goals: Sequence[tuple[float, float, float]], limit: float) -> str:
    lines = [f'name = "{name}"', f"time_limit = {limit}", "", "[robot]", "x = -4.0", "y = 0.0"]
    for x, y, yaw in goals:
        lines += ["", "[[goals]]", f"x = {x}", f"y = {y}", f"yaw_deg = {yaw}"]
    return "\n".join(lines) + "\n"


def _walk(name: str, *requests: WalkRequest, measure: Measure = Measure.NONE) -> CourseItem:
    return CourseItem(name, ItemKind.WALK, requests=tuple(requests), measure=measure)


def _tour(name: str, goals: Sequence[tuple[float, float, float]], limit: float) -> CourseItem:
    return CourseItem(name, ItemKind.SCENARIO, scenario=_scenario_text(name, goals, limit))


#: The courses, by name. "train" is what ``playground optimise`` tunes on; "unseen" is the bench's
#: check of a preset on walks the optimiser did not see; "cheap" is a short kinematic course for
#: tests and quick runs (seconds); "validate" is ``playground optimise --validate``'s second
#: course (none of its walks is in "train" or "unseen"). "train" walks forward three times
#: (4 m, 3 m, 2 + 2 m chained): the end error of a fast walk changes by decimetres with small
#: changes of the walk (sideways drift, sim/balance/bench.py), so one forward walk rewards luck.
#: Measured: CMA-ES on the course with the 4 m walk alone (20 generations of 8, the ``fast``
#: space) returned a gait that walks it at 0.610 m/s 5.7 cm off, but the unseen 4 m 19.1 cm off
#: and 5 of 8 forward walks of 3-5 m more than 10 cm off, where its hand-picked start ends all 8
#: within 10 cm.
COURSES: dict[str, tuple[CourseItem, ...]] = {
    "train": (
        _walk("forward 4 m", Translate(4.0), measure=Measure.FORWARD),
        _walk("forward 3 m", Translate(3.0)),
        _walk("forward 2 + 2 m chained", Translate(2.0), Translate(2.0)),
        _walk("sideways 1 m", Translate(0.0, 1.0)),
        _walk("turn 360 deg", Rotate(2.0 * math.pi), measure=Measure.TURN),
        _tour("tour", ((-1.0, 1.0, 90.0), (-1.0, 3.0, 180.0)), 40.0),
    ),
    "unseen": (
        _walk("forward 4 m chained", Translate(1.5), Translate(2.5), measure=Measure.FORWARD),
        _walk("sidestep 1.5 m", Translate(0.0, -1.5)),
        _walk("turn 540 deg", Rotate(-3.0 * math.pi), measure=Measure.TURN),
        _tour("tour 10 m", ((-1.0, 0.0, 0.0), (0.0, 3.0, 90.0), (3.5, 4.0, -90.0)), 90.0),
    ),
    "validate": (
        _walk("forward 5 m", Translate(5.0), measure=Measure.FORWARD),
        _walk("forward 0.5 + 3.5 m chained", Translate(0.5), Translate(3.5)),
        _walk("forward 2.5 + 1.5 m chained", Translate(2.5), Translate(1.5)),
        _walk("sideways 1 m right", Translate(0.0, -1.0)),
        _walk("turn 360 deg clockwise", Rotate(-2.0 * math.pi), measure=Measure.TURN),
    ),
    "cheap": (
        _walk("forward 1 m", Translate(1.0), measure=Measure.FORWARD),
        _walk("turn 90 deg", Rotate(0.5 * math.pi), measure=Measure.TURN),
    ),
}
