"""OMPL path planning on the field: ``plan_path`` → ``Path``.

Problem set-up (one function call builds and tears down every OMPL object, so nothing OMPL lives
at module level and the call runs unchanged in a worker process with plain arguments):

* State space: ``RealVectorStateSpace(2)`` over the robot centre (x, y), bounded by the planning
  area shrunk by the robot radius (``planner.field``). Heading is not planned: the path's yaw comes
  from the direction of travel and the request decomposition chooses how to turn
  (``planner.decompose``). Planning in R² keeps the distance metric the Euclidean path length
  (SE2 would add 0.5 × yaw change to the cost, LIBRARY_NOTES.md).
* Validity: ``Scene.point_free`` (grid-accelerated exact point test). Motions: a Python
  ``MotionValidator`` whose ``checkMotion`` is the *analytic* segment test ``Scene.segment_free``,
  so no resolution is involved and no path can cut through a disc. The discrete-check resolution is
  still set explicitly to 1 cm (``setStateValidityCheckingResolution(0.01 / extent)``) for any OMPL
  code path that samples motions itself.
* Objective: ``PathLengthOptimizationObjective``. After each run, ``og.PathSimplifier.simplify``
  (vertex reduction, shortcuts) runs for at most 5 % of the run's slot; at the end ``tighten``
  pulls the best candidates taut with the exact segment test (string pulling, a few ms each).

Restarts: the optimising planners (RRT*, InformedRRT*, BIT*, PRM*) run ``RESTARTS`` independent
times (a fresh planner, tree/roadmap and RNG stream each) in equal slots of the budget, and the
shortest result is returned. Tightening makes every path locally shortest, so what is left of the
excess over the exact shortest path is the homotopy class (which side of each robot the path
passes); a single 0.45 s run commits to one class (measured worst ratios over 20 fields: RRT*
1.060, InformedRRT* 1.080, PRM* 1.087, BIT* 1.050), while the best of 8 shorter runs samples
several classes (worst 1.016, 1.005, 1.020, 1.019). The runs' simplified lengths rank the
classes; the ``TIGHTEN_CANDIDATES`` shortest are tightened and the shortest taut one is kept.
(OMPL's ``PathHybridization`` would combine runs segment-wise but is not in these bindings.)
RRTConnect (the default, ``planner.limits.DEFAULT_PLANNER``) runs ``RESTARTS`` times too, each run
stopping at its first solution: one run alone was 1.10 × the exact shortest path on one of 20
seeded 22-robot fields and up to 1.43 × on 20 random legs among 12 robots (its first solution
commits to whichever class it grew into); 4 runs with the 1 m range, tightened, gave ≤ 1.005 and
≤ 1.012 (≤ 1.013 over 200 such legs) in 1–25 ms. Any planner stops restarting once a run has
found the straight segment (nothing is shorter).

Budget: the runs share ``(1 − FINISH_SHARE) × time_limit``; a run solves for ``SOLVE_SHARE`` (90 %)
of its slot and simplifies in the rest; the final tightening uses the remaining ``FINISH_SHARE``.
RRTConnect, RRT* and InformedRRT* use a 1 m extension range (``TREE_RANGE``). An
iteration-bounded call stops after ``ITERATION_TIME_CAP`` (60 s, the largest budget) in all.

Time to first solution: each run solves in two phases. Phase 1 sets the objective's cost threshold
to infinity, so any solution satisfies it and every planner returns at its first solution (or at
the slot's end); the first run's phase-1 wall time is ``time_to_first_solution``. Phase 2
(optimising planners only) restores the threshold to 0 and calls ``solve`` again: OMPL planners
keep their tree/roadmap between calls, so this resumes the same search until the slot ends. (The
intermediate-solution callback cannot be set from these bindings; ``bestCost`` is missing on PRM*.)

Cancellation (latest wins, issue 15): ``cancel`` is a cheap Python predicate (the app's planning
client compares a shared ``multiprocessing.Value`` holding the newest request number with its own).
It is or-ed into every termination condition, so a running solve ends at its next iteration
check, and it is also checked between runs; a cancelled call returns status ``cancelled`` with
no waypoints. PRM*'s wall-clock solves cannot poll it (see "Seeding" below): PRM* is cancelled
only between runs, i.e. after at most one slot (``time_limit / RESTARTS``); its
iteration-bounded runs poll it while they grow the roadmap. ``first_solution``
makes a single run of phase 1 only (its first solution, then tightened): the fast preview shown
during a drag before the full budget's result.

Seeding: ``ou.RNG.setSeed(seed)`` is called at the start of every call (a fresh random seed is
drawn when ``seed`` is None and reported in ``Path.seed``). OMPL seeds each RNG instance from a
generator reset by ``setSeed``; all RNGs a plan uses are created inside the call, so with an
iteration bound (``max_iterations`` per run, counted by the termination condition; the simplifier
then gets a fixed count of condition checks too) the same seed gives the same path, in a fresh
process and also between calls in one process (tested both ways). PRM*'s ``solve`` grows the
roadmap in the calling thread while a second thread checks it for a solution; a Python
termination condition would deadlock that second thread on the GIL, so its time-bounded runs use
OMPL's own wall-clock condition (and are not reproducible, being timed). With ``max_iterations``
a PRM* run (``_run_roadmap``) never lets those threads decide: a zero-time ``solve`` adds start
and goal as milestones, ``growRoadmapPtc`` grows the roadmap in this thread for
``max_iterations`` termination checks (a Python condition is safe there: no second thread), and
a last ``solve`` queries it *frozen*: the validity checker and motion validator answer "invalid"
while it runs, so its roadmap loop adds nothing (its samples are drawn after the growth, so they
change nothing after it either) and its solution thread returns the roadmap's shortest path at
its first check, the objective's threshold being infinite (``ROADMAP_QUERY_TIME`` caps a query
that finds start and goal unconnected). The same seed then gives the same path, under load too
(measured: 20 fields, 100 checks per run, equal to the bit beside two busy loops); such a run's
time to first solution is the whole run's. Wall-clock-bounded solves are never reproducible.
Reseeding after OMPL created RNGs makes it log "Random number generation already started"; the
seed generator is reset all the same (that is what the in-process test checks), so the call is
made with OMPL's log level at ``LOG_NONE``; planning then runs at the caller's level or
``LOG_ERROR``, whichever is quieter (OMPL's default ``LOG_DEBUG`` prints every solve's chatter).
"""

from __future__ import annotations

import math
import secrets
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np

from planner.collision import Scene
from planner.errors import InvalidPlanRequest, UnknownPlanner
from planner.field import Field
from planner.limits import (
    DEFAULT_CLEARANCE,
    DEFAULT_PLANNER,
    DEFAULT_ROBOT_RADIUS,
    DEFAULT_TIME_LIMIT,
    PLAN_LIMITS,
    PlannerName,
    parse_pose,
)
from planner.obstacles import Box, Disc

#: Planner names accepted by ``plan_path``.
PLANNERS: tuple[PlannerName, ...] = tuple(PlannerName)
#: The asymptotically optimal planners: all but RRTConnect.
OPTIMIZING: frozenset[PlannerName] = frozenset(PLANNERS) - {PlannerName.RRT_CONNECT}
#: Planners that run OMPL threads: their timed runs get OMPL's wall-clock termination, their
#: iteration-bounded runs grow and query the roadmap themselves (``_run_roadmap``).
THREADED: frozenset[PlannerName] = frozenset({PlannerName.PRM_STAR})
#: Planners whose planner data is never read: OMPL's BIT*::getPlannerData puts every sample into
#: a function-static set that lives until the process exits (ImplicitGraph::getGraphAsPlannerData,
#: "liveStates"), and each sample holds the space information, hence the motion validator, the
#: validity checker and the scene: about 1 MB more per plan, and nanobind's "leaked instances"
#: report at exit. Their ``states`` are the valid states their solves checked instead.
NO_PLANNER_DATA: frozenset[PlannerName] = frozenset({PlannerName.BIT_STAR})
#: Share of ``time_limit`` that optimising planners spend solving (the rest simplifies).
SOLVE_SHARE = 0.9
#: Extension range [m] of the ``RANGED`` planners. OMPL's default (0.2 × extent ≈ 7 m here) left
#: RRT*/InformedRRT* in poor homotopy classes after 0.5 s on the shipped fields (worst ratio
#: 1.09); 1 m gave ≤ 1.03 for both (measured over 8 seeded 22-robot fields). For RRTConnect's
#: first solutions 1 m beat 0.5, 2 and 4 m (worst of 4 tightened runs over 80 random legs: 1.012,
#: 1.035, 1.013, 1.058).
TREE_RANGE = 1.0
#: Largest share of ``time_limit`` given to OMPL's path simplifier.
SIMPLIFY_SHARE = 0.05
#: Condition checks granted to the simplifier in iteration-bounded (reproducible) mode.
SIMPLIFY_CHECKS = 400
#: Hard cap [s] on an iteration-bounded call (all runs together): the largest budget allowed.
ITERATION_TIME_CAP = PLAN_LIMITS["time_limit"].hi
#: Wall-clock cap [s] of an iteration-bounded roadmap run's frozen query, which returns at its
#: first check when the roadmap connects start and goal (``_run_roadmap``).
ROADMAP_QUERY_TIME = 0.05
#: Independent runs (restarts) per query; the budget is split evenly between them and the
#: shortest tightened solution is returned (module docstring, "Restarts").
RESTARTS: dict[PlannerName, int] = {p: 8 for p in OPTIMIZING} | {PlannerName.RRT_CONNECT: 4}
#: Planners whose extension range is set to ``TREE_RANGE``.
RANGED: frozenset[PlannerName] = frozenset(
    {PlannerName.RRT_CONNECT, PlannerName.RRT_STAR, PlannerName.INFORMED_RRT_STAR}
)
#: Share of ``time_limit`` kept after the runs for tightening the best candidates.
FINISH_SHARE = 0.06
#: Number of shortest simplified candidates that are pulled taut.
TIGHTEN_CANDIDATES = 3


class PathStatus(StrEnum):
    """Outcome of a planning query."""

    EXACT = "exact"
    APPROXIMATE = "approximate"
    NO_PATH = "no_path"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    #: ``cancel()`` turned true before a solution was kept (a newer request superseded it)
    CANCELLED = "cancelled"


@dataclass(frozen=True)
class Path:
    """A planned path in the field frame.

    ``waypoints`` (N, 3): x, y [m], yaw [rad]; the first yaw is the start yaw, the last the goal
    yaw, intermediate ones the direction of travel of the outgoing segment. Empty (0, 3) unless the
    status is exact or approximate (an approximate path ends short of the goal). ``length`` [m] is
    the polyline length (inf without a path). Times in s; ``iterations`` counts termination
    condition checks during the solves of all runs; ``states`` the planner-data vertices (tree
    or roadmap states) of all runs together (for ``NO_PLANNER_DATA`` planners, BIT*, the states
    their solves found valid: samples, start and goal). ``exit_note`` says how the path first
    leaves an obstacle's margin its start lay in (``plan_path``'s ``escape``; '' when it did
    not).
    """

    waypoints: np.ndarray
    status: PathStatus
    length: float
    time_to_first_solution: float
    total_time: float
    planner: str
    seed: int | None
    message: str
    iterations: int = 0
    states: int = 0
    exit_note: str = ""

    @property
    def ok(self) -> bool:
        """True if the path is usable (exact or approximate)."""
        return self.status in (PathStatus.EXACT, PathStatus.APPROXIMATE)

    def __repr__(self) -> str:
        return (
            f"Path({self.planner} {self.status.value} n={len(self.waypoints)} "
            f"len={self.length:.3f}m first={1e3 * self.time_to_first_solution:.1f}ms "
            f"total={1e3 * self.total_time:.1f}ms states={self.states} seed={self.seed} "
            f"{self.message!r})"
        )


def _metres(v: float) -> str:
    """A coordinate [m] in a message: mm below a km, else 6 digits (1e300 printed 301)."""
    return f"{v:.3f}" if abs(v) < 1e3 else f"{v:.6g}"


def _check_pose(scene: Scene, name: str, pose: tuple[float, float, float] | None) -> str | None:
    """A message in words if ``pose`` cannot be planned from/to, else None."""
    if pose is None:
        return f"{name} is not a finite number"
    x, y, _ = pose
    x0, x1, y0, y1 = scene.bounds
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        return (
            f"{name} ({_metres(x)}, {_metres(y)}) is off the field: the robot centre must stay "
            f"within x ∈ [{x0:.2f}, {x1:.2f}], y ∈ [{y0:.2f}, {y1:.2f}] m"
        )
    if not scene.point_free(x, y):
        c = float(scene.points_clearance(np.array([[x, y]]))[0])
        return (
            f"{name} ({x:.3f}, {y:.3f}) is inside an obstacle "
            f"({-c:.3f} m too close, robot radius + clearance included)"
        )
    return None


def _make_planner(name: str, si):  # noqa: ANN001, ANN202 - OMPL types
    from ompl import geometric as og

    cls = {
        PlannerName.RRT_CONNECT: og.RRTConnect,
        PlannerName.RRT_STAR: og.RRTstar,
        PlannerName.INFORMED_RRT_STAR: og.InformedRRTstar,
        PlannerName.BIT_STAR: og.BITstar,
        PlannerName.PRM_STAR: og.PRMstar,
    }[name]
    return cls(si)


def _invalid(status: PathStatus, name: str, seed: int | None, message: str, t0: float) -> Path:
    return Path(
        waypoints=np.zeros((0, 3)),
        status=status,
        length=math.inf,
        time_to_first_solution=math.nan,
        total_time=time.perf_counter() - t0,
        planner=name,
        seed=seed,
        message=message,
    )


def with_yaws(xy: np.ndarray, start_yaw: float, goal_yaw: float) -> np.ndarray:
    """(N, 3) waypoints from (N, 2) points: first yaw ``start_yaw``, last ``goal_yaw``, the others
    the heading [rad] of their outgoing segment."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    n = len(xy)
    yaw = np.empty(n)
    if n > 1:
        d = np.diff(xy, axis=0)
        yaw[:-1] = np.arctan2(d[:, 1], d[:, 0])
    yaw[0] = start_yaw
    yaw[-1] = goal_yaw
    out = np.column_stack([xy, yaw])
    out.setflags(write=False)
    return out


def _dedupe(xy: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    keep = [0]
    for i in range(1, len(xy)):
        if np.hypot(*(xy[i] - xy[keep[-1]])) > tol:
            keep.append(i)
    if len(keep) == 1 and len(xy) > 1:
        keep.append(len(xy) - 1)
    return xy[keep]


def plan_path(
    field: Field,
    obstacles: Sequence[Disc | Box],
    start: Sequence[float],
    goal: Sequence[float],
    *,
    planner: str = DEFAULT_PLANNER,
    time_limit: float = DEFAULT_TIME_LIMIT,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    clearance: float = DEFAULT_CLEARANCE,
    seed: int | None = None,
    max_iterations: int | None = None,
    avoid_ball: bool = True,
    cancel: Callable[[], bool] | None = None,
    first_solution: bool = False,
    escape: bool = False,
) -> Path:
    """Plan a collision-free path for the robot centre from ``start`` to ``goal``.

    ``start``/``goal`` are (x, y) or (x, y, yaw) in the field frame [m, rad]. ``obstacles`` are
    grown by ``robot_radius + clearance`` [m]; the field's goal posts and nets are added. A NaN,
    off-field or in-obstacle start/goal returns status ``invalid_start``/``invalid_goal`` with a
    message. Arguments of the wrong type or outside ``planner.limits.PLAN_LIMITS`` raise before
    any planning, all as ``ValueError`` subclasses naming the value and its range: an unknown
    planner name ``UnknownPlanner``; a bad field, obstacle list, pose, budget, radius,
    clearance, seed or iteration count ``InvalidPlanRequest``; a bad obstacle
    ``InvalidObstacle``. ``time_limit`` [s] bounds all runs' solves and simplification plus the
    final tightening (module docstring, "Budget"); ``max_iterations`` bounds each run's solve by
    planner iterations instead, and every run is made (with ``seed`` this makes the result
    reproducible, see "Seeding"); iteration-bounded calls still stop after
    ``PLAN_LIMITS["time_limit"].hi`` seconds in all. ``cancel`` (module docstring,
    "Cancellation") is polled with the termination condition: once it returns True the solve ends
    and the status is ``cancelled``. ``first_solution`` makes one run that stops at its first
    solution (tightened), the fast preview of an optimising planner. ``escape`` plans from a
    start that lies inside an obstacle's margin but not inside the obstacle itself (a walking
    or pushed robot ended there): the path first leaves the margin straight to the nearest point
    ``planner.collision.ESCAPE_KEEP`` clear of it that it reaches without going deeper
    (``Scene.escape``) and goes on from there; its message says so.
    """
    t0 = time.perf_counter()
    if not isinstance(planner, str) or planner not in PLANNERS:
        raise UnknownPlanner(f"unknown planner {planner!r}; choose one of {', '.join(PLANNERS)}")
    planner = PlannerName(planner)
    budget = PLAN_LIMITS["time_limit"].check("time_limit", time_limit, InvalidPlanRequest)
    if max_iterations is not None:
        max_iterations = int(
            PLAN_LIMITS["max_iterations"].check(
                "max_iterations", max_iterations, InvalidPlanRequest
            )
        )
    if seed is not None:
        seed = int(PLAN_LIMITS["seed"].check("seed", seed, InvalidPlanRequest))
    s = parse_pose("start", start)
    g = parse_pose("goal", goal)
    scene = Scene.build(field, obstacles, robot_radius, clearance, avoid_ball=avoid_ball)
    used_seed = seed if seed is not None else secrets.randbelow(2**31 - 2) + 1
    msg = _check_pose(scene, "start", s)
    exit_to = None
    if msg and escape and s is not None:
        exit_to = scene.escape(s[0], s[1])
    if msg and exit_to is None:
        return _invalid(PathStatus.INVALID_START, planner, used_seed, msg, t0)
    msg = _check_pose(scene, "goal", g)
    if msg:
        return _invalid(PathStatus.INVALID_GOAL, planner, used_seed, msg, t0)
    assert s is not None and g is not None
    origin = s if exit_to is None else (exit_to[0], exit_to[1], s[2])
    if math.hypot(g[0] - origin[0], g[1] - origin[1]) < 1e-9:
        wp = with_yaws(np.array([origin[:2], g[:2]]), s[2], g[2])
        dt = time.perf_counter() - t0
        p = Path(wp, PathStatus.EXACT, 0.0, dt, dt, planner, used_seed, "already at the goal")
    else:
        p = _solve(
            scene, origin, g, name=planner, time_limit=budget, seed=used_seed,
            max_iterations=max_iterations, t0=t0, cancel=cancel or _never,
            first_solution=first_solution,
        )  # fmt: skip
    return p if exit_to is None or not p.ok else _with_exit(scene, s, p)


def _never() -> bool:
    return False


def _with_exit(scene: Scene, s: tuple[float, float, float], p: Path) -> Path:
    """Path ``p``, planned from the escape point of a start ``s`` inside the clearance margin,
    with the straight exit from ``s`` put in front (``plan_path``'s ``escape``)."""
    c = float(scene.points_clearance(np.array([s[:2]]))[0])
    wp = with_yaws(np.vstack([np.array([s[:2]]), p.waypoints[:, :2]]), s[2], p.waypoints[-1, 2])
    exit_len = float(np.hypot(*(wp[1, :2] - wp[0, :2])))
    where = (
        "inside the clearance margin"
        if -c <= scene.clearance
        else "too close to an obstacle or the field's edge (the robot's disc overlaps it)"
    )
    note = f"start {-c * 1000:.0f} mm {where}: the path leaves it first ({exit_len * 100:.1f} cm)"
    msg = f"{note}; {p.message}" if p.message else note
    return replace(p, waypoints=wp, length=p.length + exit_len, message=msg, exit_note=note)


@dataclass
class _Tally:
    """What every result of one :func:`_solve` reports: planner ``name``, ``seed``, the clock's
    start ``t0`` [s, ``perf_counter``], the first run's time to its first solution [s] and the
    iterations and planner states of all runs."""

    name: str
    seed: int
    t0: float
    t_first: float = math.nan
    iterations: int = 0
    states: int = 0

    def result(
        self,
        status: PathStatus,
        message: str,
        *,
        waypoints: np.ndarray | None = None,
        length: float = math.inf,
        t_first: float | None = None,
    ) -> Path:
        return Path(
            waypoints=np.zeros((0, 3)) if waypoints is None else waypoints,
            status=status,
            length=length,
            time_to_first_solution=self.t_first if t_first is None else t_first,
            total_time=time.perf_counter() - self.t0,
            planner=self.name,
            seed=self.seed,
            message=message,
            iterations=self.iterations,
            states=self.states,
        )


def _seed_ompl(seed: int) -> None:
    """Seed OMPL's RNGs (module docstring, "Seeding") without its log chatter."""
    from ompl import util as ou

    # OMPL logs an error when reseeding after RNGs were created; reseeding still resets the seed
    # generator that every RNG created afterwards draws from (module docstring, "Seeding").
    quiet = ou.LogLevel.LOG_ERROR  # OMPL's default (LOG_DEBUG) prints per-solve chatter
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level if level.value >= quiet.value else quiet)


@dataclass
class _Problem:
    """The OMPL problem of one solve: space information ``si``, ``setup``, ``objective``, and the
    state space and motion validator, kept here so that they live as long as the problem does;
    ``frozen[0]`` True makes every state and motion invalid (a roadmap query that may not grow the
    roadmap: module docstring, "Seeding"); ``valid[0]`` counts the valid states when built with
    ``count_valid``."""

    si: object
    setup: object
    objective: object
    space: object
    validator: object
    frozen: list[bool]
    valid: list[int]


def _problem(
    scene: Scene, s: tuple[float, ...], g: tuple[float, ...], *, count_valid: bool = False
) -> _Problem:
    """The (x, y) space of ``scene`` with its exact point and segment tests, start ``s`` and goal
    ``g``, and the path-length objective; ``count_valid`` counts the states found valid."""
    from ompl import base as ob
    from ompl import geometric as og

    frozen = [False]
    valid = [0]

    class SegmentValidator(ob.MotionValidator):
        def checkMotion(self, a, b, *rest):  # noqa: ANN001, ANN202 - OMPL callback
            return not frozen[0] and scene.segment_free(a[0], a[1], b[0], b[1])

    sp = ob.RealVectorStateSpace(2)
    x0, x1, y0, y1 = scene.bounds
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, x0)
    bounds.setHigh(0, x1)
    bounds.setLow(1, y0)
    bounds.setHigh(1, y1)
    sp.setBounds(bounds)
    si = ob.SpaceInformation(sp)
    point_free = scene.point_free
    if count_valid:

        def state_free(st) -> bool:  # noqa: ANN001 - OMPL callback
            ok = not frozen[0] and point_free(st[0], st[1])
            valid[0] += ok
            return ok

        si.setStateValidityChecker(state_free)
    else:
        si.setStateValidityChecker(lambda st: not frozen[0] and point_free(st[0], st[1]))
    validator = SegmentValidator(si)
    si.setMotionValidator(validator)
    si.setStateValidityCheckingResolution(0.01 / sp.getMaximumExtent())
    si.setup()
    ss = og.SimpleSetup(si)
    a, b = sp.allocState(), sp.allocState()
    a[0], a[1], b[0], b[1] = s[0], s[1], g[0], g[1]
    ss.setStartAndGoalStates(a, b, 1e-6)
    objective = ob.PathLengthOptimizationObjective(si)
    ss.setOptimizationObjective(objective)
    return _Problem(si, ss, objective, sp, validator, frozen, valid)


def _simplified(
    problem: _Problem,
    *,
    max_iterations: int | None,
    end: float,
    cancel: Callable[[], bool],
) -> np.ndarray:
    """The solution path of ``problem``'s last run simplified, as (N, 2) points: until ``end``
    (``perf_counter`` time) or ``cancel()``, or for ``SIMPLIFY_CHECKS`` termination checks when
    the solve is bounded by iterations."""
    from ompl import base as ob
    from ompl import geometric as og

    path = og.PathGeometric(problem.setup.getSolutionPath())
    simplifier = og.PathSimplifier(problem.si)
    if max_iterations is None:

        def stop_simplify() -> bool:
            return time.perf_counter() >= end or cancel()

    else:
        checks = [0]

        def stop_simplify() -> bool:
            checks[0] += 1
            return checks[0] > SIMPLIFY_CHECKS

    simplifier.simplify(path, ob.PlannerTerminationCondition(stop_simplify), True)
    xy = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
    return _dedupe(xy)


def _tightest(
    candidates: list[tuple[float, np.ndarray]], scene: Scene, cancel: Callable[[], bool]
) -> np.ndarray:
    """Pull the shortest ``TIGHTEN_CANDIDATES`` exact solutions taut (the simplified lengths
    rank the homotopy classes well) and return the shortest; stop early once ``cancel()``."""
    best = None
    for _, cand in candidates[:TIGHTEN_CANDIDATES]:
        if best is not None and cancel():
            break  # superseded: the best tightened so far is returned, and then dropped
        taut = _dedupe(tighten(cand, scene))
        length = float(np.hypot(*np.diff(taut, axis=0).T).sum())
        if best is None or length < best[0]:
            best = (length, taut)
    assert best is not None
    return best[1]


def _solve(
    scene: Scene,
    s: tuple[float, float, float],
    g: tuple[float, float, float],
    *,
    name: str,
    time_limit: float,
    seed: int,
    max_iterations: int | None,
    t0: float,
    cancel: Callable[[], bool],
    first_solution: bool,
) -> Path:
    from ompl import base as ob

    _seed_ompl(seed)
    problem = _problem(scene, s, g, count_valid=name in NO_PLANNER_DATA)
    si, ss = problem.si, problem.setup
    # The budget starts here: the first call in a process pays OMPL's import (~50 ms) before it.
    t0 = time.perf_counter()
    tally = _Tally(name, seed, t0)
    n_runs = 1 if first_solution else RESTARTS.get(name, 1)
    end_runs = t0 + time_limit * (1.0 - FINISH_SHARE if n_runs > 1 else 1.0)
    count = [0]
    cancelled = False
    results: list[str] = []
    candidates: list[tuple[float, np.ndarray]] = []  # (length, xy) of exact solutions
    approx: tuple[float, np.ndarray] | None = None  # (distance to goal, xy)
    hard_end = t0 + ITERATION_TIME_CAP
    straight = math.hypot(g[0] - s[0], g[1] - s[1])
    for run in range(n_runs):
        now = time.perf_counter()
        if run > 0 and now >= (end_runs if max_iterations is None else hard_end):
            break
        if candidates and candidates[0][0] <= straight + 1e-9:
            break  # the straight segment is free: no run can do better
        if cancel():
            cancelled = True
            break
        slot = max(end_runs - now, 1e-4) / (n_runs - run)
        pl = _make_planner(name, si)
        if name in RANGED:
            pl.setRange(TREE_RANGE)
        ss.setPlanner(pl)
        ss.getProblemDefinition().clearSolutionPaths()
        valid_before = problem.valid[0]
        if name in THREADED and max_iterations is not None:
            found = _run_roadmap(
                pl, problem, max_iterations=max_iterations, count=count, hard_end=hard_end,
                cancel=cancel,
            )  # fmt: skip
        else:
            found = _run_once(
                ss, problem.objective, name=name, slot=slot, max_iterations=max_iterations,
                count=count, hard_end=hard_end, ob=ob, cancel=cancel,
                first_solution=first_solution,
            )  # fmt: skip
        results.append(found.status)
        if run == 0:
            tally.t_first = found.t_first
        if name in NO_PLANNER_DATA:
            tally.states += problem.valid[0] - valid_before
        else:
            data = ob.PlannerData(si)
            pl.getPlannerData(data)
            tally.states += int(data.numVertices())
        if cancel():
            cancelled = True
            break
        if not ss.haveSolutionPath():
            continue
        exact = bool(ss.haveExactSolutionPath())
        end = min(end_runs, time.perf_counter() + SIMPLIFY_SHARE * slot)
        xy = _simplified(problem, max_iterations=max_iterations, end=end, cancel=cancel)
        if exact:
            candidates.append((float(np.hypot(*np.diff(xy, axis=0).T).sum()), xy))
            candidates.sort(key=lambda c: c[0])
        else:
            gap = math.hypot(xy[-1, 0] - g[0], xy[-1, 1] - g[1])
            if approx is None or gap < approx[0]:
                approx = (gap, xy)
    tally.iterations = count[0]
    if cancelled:
        return tally.result(
            PathStatus.CANCELLED, "cancelled: a newer plan request superseded this one"
        )
    if not candidates and approx is None:
        return tally.result(
            PathStatus.NO_PATH,
            f"no path found within the budget ({', '.join(sorted(set(results)))})",
            t_first=math.nan,
        )
    exact = bool(candidates)
    if exact:
        xy = _tightest(candidates, scene, cancel)
    else:
        assert approx is not None
        xy = approx[1]
    # The simplifier only keeps valid shortcuts; re-check with the exact test all the same.
    for p, q in zip(xy[:-1], xy[1:], strict=True):
        if not scene.segment_free(p[0], p[1], q[0], q[1]):
            return tally.result(
                PathStatus.NO_PATH, "internal: the solution failed the exact segment check"
            )
    length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
    if exact:
        msg = "path found" if n_runs == 1 else f"path found (best of {len(candidates)} runs)"
        if first_solution:
            msg = "first solution"
    else:
        gap = math.hypot(xy[-1, 0] - g[0], xy[-1, 1] - g[1])
        # in mm below a centimetre: PRM*'s roadmap can end a fraction of a millimetre short of
        # the goal (beyond the 1e-6 m goal threshold), which read "ends 0.000 m short"
        short = f"{gap:.3f} m" if gap >= 0.01 else f"{gap * 1e3:.2g} mm"
        msg = f"approximate path: ends {short} short of the goal"
    return tally.result(
        PathStatus.EXACT if exact else PathStatus.APPROXIMATE,
        msg,
        waypoints=with_yaws(xy, s[2], g[2]),
        length=length,
    )


@dataclass
class _Run:
    status: str
    t_first: float


def _run_once(
    ss,
    objective,
    *,
    name: str,
    slot: float,
    max_iterations,
    count,
    hard_end,
    ob,  # noqa: ANN001
    cancel: Callable[[], bool],
    first_solution: bool,
) -> _Run:
    """One solve of the planner set on ``ss`` within ``slot`` [s] (``SOLVE_SHARE`` of it for
    optimising planners), or of ``max_iterations`` iterations but not past ``hard_end``
    (``perf_counter`` time), in the two phases of the module docstring (phase 1 only with
    ``first_solution``); ``count`` accumulates termination-condition checks; ``cancel()`` ends
    either phase at once."""
    t_start = time.perf_counter()
    deadline = t_start + slot * (SOLVE_SHARE if name in OPTIMIZING else 1.0)
    if max_iterations is None:

        def stop() -> bool:
            count[0] += 1
            return time.perf_counter() >= deadline or cancel()

    else:
        limit = count[0] + max_iterations

        def stop() -> bool:
            count[0] += 1
            return count[0] > limit or time.perf_counter() >= hard_end or cancel()

    def solve() -> object:
        if name in THREADED:
            # A Python termination condition deadlocks PRM*'s roadmap thread on the GIL.
            return ss.solve(max(deadline - time.perf_counter(), 1e-4))
        return ss.solve(ob.PlannerTerminationCondition(stop))

    # Phase 1: any solution satisfies the objective, so every planner returns at its first one.
    objective.setCostThreshold(ob.Cost(math.inf))
    result = solve()
    t_first = time.perf_counter() - t_start
    # Phase 2: optimising planners resume their tree/roadmap and improve until the slot ends.
    if not first_solution and name in OPTIMIZING and ss.haveExactSolutionPath() and not stop():
        count[0] -= 1
        objective.setCostThreshold(ob.Cost(0.0))
        result = solve()
    return _Run(str(result), t_first)


def _run_roadmap(
    pl,  # noqa: ANN001
    problem: _Problem,
    *,
    max_iterations: int,
    count: list[int],
    hard_end: float,
    cancel: Callable[[], bool],
) -> _Run:
    """One iteration-bounded run of a roadmap planner (PRM*) whose own threads do not decide when
    to stop (module docstring, "Seeding"): start and goal become milestones, the roadmap grows in
    this thread for ``max_iterations`` termination checks, then one frozen query returns its
    shortest path from start to goal. The time to first solution is the whole run's."""
    from ompl import base as ob

    ss = problem.setup
    t_start = time.perf_counter()
    limit = count[0] + max_iterations

    def stop() -> bool:
        count[0] += 1
        return count[0] > limit or time.perf_counter() >= hard_end or cancel()

    problem.objective.setCostThreshold(ob.Cost(math.inf))
    ss.solve(0.0)  # adds start and goal as milestones, grows nothing
    pl.growRoadmapPtc(ob.PlannerTerminationCondition(stop))
    # Every state and motion invalid while the query runs: the solve's roadmap loop adds
    # nothing, and its solution thread returns the roadmap's shortest path at its first check
    # (any solution meets the infinite threshold), or nothing after ROADMAP_QUERY_TIME.
    problem.frozen[0] = True
    try:
        result = ss.solve(ROADMAP_QUERY_TIME)
    finally:
        problem.frozen[0] = False
    return _Run(str(result), time.perf_counter() - t_start)


def _visibility(scene: Scene, xs: list[float], ys: list[float]) -> Callable[[int, int], bool]:
    """``free(i, k)``: ``scene.segment_free`` from sample i to sample k of (xs, ys), with each
    sample's own ``point_free`` computed once (string pulling tests many segments from one
    kept point, and each sample's end test again in every scan)."""
    known: dict[int, bool] = {}
    point, between = scene.point_free, scene.between_free

    def ok(i: int) -> bool:
        v = known.get(i)
        if v is None:
            v = known[i] = point(xs[i], ys[i])
        return v

    def free(i: int, k: int) -> bool:
        return ok(i) and ok(k) and between(xs[i], ys[i], xs[k], ys[k])

    return free


def tighten(xy: np.ndarray, scene: Scene, spacing: float = 0.2, rounds: int = 10) -> np.ndarray:
    """Pull a valid polyline taut within its homotopy class (string pulling), deterministic.

    Round k resamples the polyline every ``spacing / 2^k`` [m] and, from each kept point, jumps
    to a far sample still reachable by a free straight segment (exact test; a coarse scan of 32
    candidates from the far end, then a galloping search forward). Every output segment is free
    and the length never grows; the resampling lets vertices slide towards the tangent points, so
    the path converges to the locally shortest one (within O(spacing²)). Stops once a round
    below 2 cm spacing gains < 10 µm.
    """
    pts = np.asarray(xy, dtype=float)
    best = float(np.hypot(*np.diff(pts, axis=0).T).sum())
    h = spacing
    for _ in range(rounds):
        dense = [pts[:1]]
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            n = max(1, math.ceil(float(np.hypot(*(b - a))) / h))
            dense.append(a + np.arange(1, n + 1)[:, None] / n * (b - a))
        d = np.vstack(dense)
        free = _visibility(scene, d[:, 0].tolist(), d[:, 1].tolist())
        last = len(d) - 1
        out = [d[0]]
        i = 0
        while i < last:
            # coarse scan from the far end first: visibility is not monotone along the path, and a
            # far visible point may skip a detour (even change the homotopy class for the better)
            j = i + 1
            stride = max(1, (last - i) // 32)
            for k in range(last, i + 1, -stride):
                if free(i, k):
                    j = k
                    break
            step = 1
            while j + step <= last and free(i, j + step):
                j += step
                step *= 2
            while step > 1:
                step //= 2
                if j + step <= last and free(i, j + step):
                    j += step
            out.append(d[j])
            i = j
        cand = np.array(out)
        length = float(np.hypot(*np.diff(cand, axis=0).T).sum())
        gain = best - length
        if gain >= 0.0:
            pts, best = cand, length
        if gain < 1e-5 and h < 0.02:
            break
        h *= 0.5
    return pts
