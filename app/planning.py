"""The session's planner client: plan jobs, the worker process, latest-wins, plan statistics.

Jobs. ``PlannerClient.submit`` numbers every plan request (1, 2, … for the client's life, never
reset, so a job from before a Reset can never pass for a newer one) and runs it inline
(``PlanningMode.SYNC``: deterministic, the headless runner) or in a one-worker process pool
(``PlanningMode.ASYNC``: OMPL's solve holds the GIL, LIBRARY_NOTES.md). An async request of an
optimising planner is two jobs: ``PlanStage.FIRST`` (one run stopped at its first solution,
``plan_path(first_solution=True)``, a few ms) and ``PlanStage.FINAL`` (the budget). During a drag
the user sees the first solution at once and the improved one when the budget is spent. The
budget counts from the request: the FINAL stage gets ``time_limit`` minus what the FIRST stage
and the queue took (at least ``MIN_FINAL_SHARE`` of it), so the answer comes about
``time_limit`` after the request.

Latest wins. The newest request number lives in a shared ``multiprocessing.Value`` handed to the
worker at start-up (inheritance, not pickling). Every job's ``plan_path(cancel=...)`` polls
``newest > own number`` in OMPL's termination condition (planner/ompl_planner.py,
"Cancellation"), so a superseded job ends at its next iteration whether it is queued or already
running, and answers ``cancelled``. Queued futures are also ``cancel()``-ed.

Ordering. A result is handed back by ``poll`` only if its key ``(number, stage)`` is greater
than the key of the newest result handed back ("drawn"): a plan older than the drawn one can
never replace it. A result older than the newest *request* is handed back only if it is exact
on every leg (a usable intermediate plan during a drag); its failures are dropped, a newer
request is on its way. A final stage whose first stage found the start or the first goal
invalid is not handed back (it would only say so again). ``accepted`` logs (number, stage,
monotonic time) of every result handed back: the drag bench and the ordering test read it.

Statistics (``PlanStats``): per plan, the planned length of the tour against the exact shortest
route (planner.reference, tangent visibility graph), planning and first-solution times, the
planner-data states, and why it failed in words. Async, the exact shortest route of a successful
plan is computed by the worker after the plan is handed back, once ``REFERENCE_DELAY`` passed
without a newer request (``reference_update``): it cannot be cancelled and would delay a drag.
"Infeasible" versus "timeout" is decided by the exact reference (computed at once for a failed
plan): no route exists at all, or one exists that the planner did not find within its budget.

A dead worker. If the worker process ends while it has work (killed, out of memory, a crash
inside OMPL), its pool is broken for good and every later submit would fail: the client drops
that pool, reports ``PlanningWorkerDied`` (a ``PlannerError``: the session shows "planning
failed: …" and keeps walking what it has), starts a fresh worker and submits the newest request
again, once; a request that ends the fresh worker too is reported and not retried, and the next
request gets another fresh worker. Nothing needs a Reset.
"""

from __future__ import annotations

import math
import multiprocessing
import signal
import time
from collections import deque
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from enum import StrEnum

from app.errors import InvalidArgument, PlanningWorkerDied
from app.scenario import PlannerSettings
from app.telemetry import EventKind
from planner import Box, Disc, Field, Path, PathStatus, PlannerError, plan_path
from planner.limits import SEED_STRIDE, PlannerName, derive_seed
from planner.ompl_planner import OPTIMIZING
from planner.reference import shortest_path

#: Accepted-plan log kept for benches and tests.
MAX_ACCEPTED = 1000
#: The exact shortest route of a drawn plan is computed only after this long without a newer
#: request [s]: it cannot be stopped once running (100+ ms on a 22-robot field), and during a
#: drag (a request every 50 ms) it would delay the next plan.
REFERENCE_DELAY = 0.2
#: Least share of the budget a FINAL stage keeps after its FIRST stage and queueing.
MIN_FINAL_SHARE = 0.5
#: A FINAL plan replaces the FIRST one of the same request only if shorter by this much [m].
IMPROVEMENT_MIN = 0.01


class PlanningMode(StrEnum):
    ASYNC = "async"
    SYNC = "sync"


class PlanStage(StrEnum):
    """FIRST: the first solution of one run (preview); FINAL: the full-budget plan."""

    FIRST = "first"
    FINAL = "final"


_STAGE_RANK = {PlanStage.FIRST: 0, PlanStage.FINAL: 1}
#: Statuses no planning budget changes.
_INVALID_POSE = (PathStatus.INVALID_START, PathStatus.INVALID_GOAL)


@dataclass(frozen=True)
class PlanJob:
    """One plan request, plain data (it crosses to the worker process). ``goals`` is the tour;
    ``kind`` ('planned' | 'replanned') and ``previous_target`` are the session's, echoed back."""

    number: int
    stage: PlanStage
    field_kind: str
    obstacles: tuple[Disc | Box, ...]
    start: tuple[float, float, float]
    goals: tuple[tuple[float, float, float], ...]
    settings: PlannerSettings
    seed: int
    kind: EventKind = EventKind.PLANNED
    previous_target: tuple[float, float, float] | None = None
    #: ``time.monotonic()`` at submission (async): the FINAL stage's budget counts from here
    submitted: float = math.nan


@dataclass(frozen=True)
class PlanStats:
    """What one plan cost and how good it is. Lengths in m, times in s; ``failure`` is '' on
    success, else the reason in words (invalid start/goal, infeasible, timeout, cancelled)."""

    planner: PlannerName
    stage: PlanStage
    length: float  # planned tour length (exact legs), inf if none
    shortest: float  # exact shortest route through the same goals, inf if none exists
    planning_time: float  # all legs' total_time
    first_solution_time: float  # first leg's time to its first solution
    states: int  # planner-data vertices, all runs and legs
    failure: str = ""

    def telemetry_fields(self) -> dict:
        """These statistics as ``Telemetry``'s ``plan_*`` fields."""
        return {
            "plan_stage": self.stage,
            "plan_length": self.length,
            "plan_shortest": self.shortest,
            "plan_time": self.planning_time,
            "plan_first_solution_time": self.first_solution_time,
            "plan_states": self.states,
            "plan_failure": self.failure,
        }

    @property
    def ratio(self) -> float:
        """length / shortest (1.0 is optimal); nan without both."""
        if math.isfinite(self.length) and math.isfinite(self.shortest) and self.shortest > 0:
            return self.length / self.shortest
        return 1.0 if self.length == 0.0 == self.shortest else math.nan

    def __repr__(self) -> str:
        return (
            f"PlanStats({self.planner} {self.stage} {self.length:.2f}/{self.shortest:.2f} m "
            f"ratio={self.ratio:.3f} t={1e3 * self.planning_time:.0f} ms "
            f"first={1e3 * self.first_solution_time:.1f} ms states={self.states} "
            f"{self.failure!r})"
        )


@dataclass(frozen=True)
class PlanResult:
    """A job's paths and statistics; ``started``/``finished`` are ``time.monotonic()`` in the
    process that ran it (system-wide on Linux: comparable with the session's clock)."""

    job: PlanJob
    paths: tuple[Path, ...]
    stats: PlanStats
    started: float = math.nan
    finished: float = math.nan

    @property
    def key(self) -> tuple[int, int]:
        return (self.job.number, _STAGE_RANK[self.job.stage])

    @property
    def cancelled(self) -> bool:
        return not self.paths or any(p.status is PathStatus.CANCELLED for p in self.paths)

    @property
    def exact(self) -> bool:
        return bool(self.paths) and all(p.status is PathStatus.EXACT for p in self.paths)


def failure_reason(path: Path, reference_status: PathStatus, reference_length: float) -> str:
    """Why ``path`` is not an exact plan, in words ('' if it is)."""
    if path.status is PathStatus.EXACT:
        return ""
    if path.status is PathStatus.INVALID_START:
        return f"invalid start: {path.message}"
    if path.status is PathStatus.INVALID_GOAL:
        return f"invalid goal: {path.message}"
    if path.status is PathStatus.CANCELLED:
        return "cancelled: a newer plan request superseded it"
    if reference_status is PathStatus.NO_PATH:
        return "infeasible: no collision-free route exists (exact visibility graph)"
    if not math.isfinite(reference_length):
        return f"timeout: {path.planner} found no path within {path.total_time:.2f} s"
    return (
        f"timeout: {path.planner} found no path within {path.total_time:.2f} s, "
        f"though a {reference_length:.2f} m route exists"
    )


#: The worker's view of the newest request number (set by ``_init_worker``).
_NEWEST = None


def _init_worker(newest) -> None:  # noqa: ANN001 - a multiprocessing shared value
    """Planning worker: Ctrl-C to the process group is the parent's to handle."""
    global _NEWEST
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _NEWEST = newest


def _warm_up() -> int:
    import ompl  # noqa: F401 - import cost paid at start-up, not on the first drag

    return 0


def run_job(job: PlanJob, reference: bool = True) -> PlanResult:
    """Plan every leg of the tour (stopping after the first leg without an exact path), then the
    statistics. Runs in the worker (async) or inline (sync). Without ``reference`` the exact
    shortest route is left out of a successful plan's statistics (nan): it can cost 100+ ms on a
    22-robot field, and the async client computes it after handing the plan back
    (``reference_stats``); a failed plan always gets it (infeasible or timeout)."""
    newest = _NEWEST
    started = time.monotonic()

    def superseded() -> bool:
        return newest is not None and newest.value > job.number

    field = Field.by_kind(job.field_kind)
    s = job.settings
    if superseded():  # queued behind the running job (the pool pre-fetches one): skip it all
        return PlanResult(job, (), _stats(job, field, [], True), started, time.monotonic())
    paths: list[Path] = []
    here = job.start
    for i, goal in enumerate(job.goals):
        budget = s.time_limit
        if i == 0 and job.stage is PlanStage.FINAL and math.isfinite(job.submitted):
            # the budget is the user's wait from the request: the FIRST stage and the queue
            # spent part of it (at least MIN_FINAL_SHARE of it is left to improve)
            spent = time.monotonic() - job.submitted
            budget = max(MIN_FINAL_SHARE * s.time_limit, s.time_limit - spent)
        path = plan_path(
            field,
            job.obstacles,
            here,
            goal,
            planner=s.name,
            time_limit=budget,
            robot_radius=s.robot_radius,
            clearance=s.clearance,
            seed=derive_seed(job.seed, SEED_STRIDE * i),
            cancel=superseded,
            first_solution=job.stage is PlanStage.FIRST,
            escape=i == 0,  # the robot may have drifted into a margin; the goals are checked
        )
        paths.append(path)
        if path.status is not PathStatus.EXACT:
            break
        here = goal
    skip = superseded() or (not reference and all(p.status is PathStatus.EXACT for p in paths))
    stats = _stats(job, field, paths, skip)
    return PlanResult(job, tuple(paths), stats, started, time.monotonic())


def reference_stats(res: PlanResult) -> PlanResult:
    """``res`` with the exact shortest route in its statistics (worker side; skipped when a newer
    request exists, the statistics then stay nan)."""
    newest = _NEWEST
    if newest is not None and newest.value > res.job.number:
        return res
    field = Field.by_kind(res.job.field_kind)
    return replace(res, stats=_stats(res.job, field, list(res.paths), False))


def _stats(job: PlanJob, field: Field, paths: list[Path], superseded: bool) -> PlanStats:
    s = job.settings
    exact = [p for p in paths if p.status is PathStatus.EXACT]
    failure, shortest = "", 0.0
    here = job.start
    for path, goal in zip(paths, job.goals, strict=False):
        if superseded:  # a newer job waits (or no reference wanted): save the worker's time
            shortest = math.nan
            failure = failure or failure_reason(path, "", math.nan)
            break
        ref = shortest_path(
            field, job.obstacles, here, goal, robot_radius=s.robot_radius, clearance=s.clearance
        )
        shortest += ref.length
        if path.status is not PathStatus.EXACT:
            failure = failure_reason(path, ref.status, ref.length)
        here = goal
    return PlanStats(
        planner=s.name,
        stage=job.stage,
        length=float(sum(p.length for p in exact)) if exact else math.inf,
        shortest=shortest,
        planning_time=float(sum(p.total_time for p in paths)),
        first_solution_time=paths[0].time_to_first_solution if paths else math.nan,
        states=int(sum(p.states for p in paths)),
        failure=failure,
    )


class PlannerClient:
    """Submits plan jobs and hands back the results that may be drawn (module docstring)."""

    def __init__(self, mode: str) -> None:
        if mode not in tuple(PlanningMode):
            raise InvalidArgument(f"planning must be 'async' or 'sync', got {mode!r}")
        self.mode = PlanningMode(mode)
        self._ctx = multiprocessing.get_context("forkserver")
        self._newest = self._ctx.Value("q", 0, lock=False)
        self._executor: ProcessPoolExecutor | None = None
        self._futures: list[Future] = []
        self._reference: Future | None = None
        self._reference_due: tuple[PlanResult, float] | None = None
        self._done: list[PlanResult] = []
        self._errors: list[PlannerError] = []
        self._number = 0
        #: the newest request's job fields, and the number of the last request resubmitted
        #: after its worker died (each is retried once)
        self._last_job: dict | None = None
        self._retried = 0
        #: the request whose first stage found its start or first goal invalid (its final
        #: stage would say the same again)
        self._settled = 0
        self._drawn: tuple[int, int] = (0, 0)
        self.accepted: deque[tuple[int, str, float]] = deque(maxlen=MAX_ACCEPTED)

    @property
    def newest(self) -> int:
        """Number of the newest request."""
        return self._number

    @property
    def busy(self) -> bool:
        """A job is queued or running (sync: never)."""
        return bool(self._futures or self._done or self._errors)

    def start(self) -> None:
        """Start the worker now, so the first drag does not pay for the process and OMPL import."""
        if self.mode is PlanningMode.ASYNC and self._executor is None:
            self._newest.value = self._number  # undo a shutdown's "all superseded"
            self._executor = ProcessPoolExecutor(
                max_workers=1,
                mp_context=self._ctx,
                initializer=_init_worker,
                initargs=(self._newest,),
            )
            self._executor.submit(_warm_up)

    def shutdown(self) -> None:
        """Stop the worker; a solve under way ends at its next termination check."""
        self._newest.value = 2**62  # every job is superseded
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
        self._futures.clear()

    def forget(self) -> None:
        """Drop every job in flight (a reload): their results will never be handed back."""
        self._newest.value = self._number + 1  # running jobs see themselves superseded
        self._number += 1
        self._drawn = (self._number, _STAGE_RANK[PlanStage.FINAL])
        for f in self._futures:
            f.cancel()
        self._futures.clear()
        self._done.clear()
        self._reference = None
        self._reference_due = None

    def submit(self, **job) -> int:  # noqa: ANN003 - PlanJob's fields but number and stage
        """Request a plan (``PlanJob`` fields except ``number``/``stage``); returns its number.
        Every older job is superseded (cancelled if queued, stopped if running)."""
        self._number += 1
        number = self._number
        self._newest.value = number
        for f in self._futures:
            f.cancel()  # queued ones never start; the running one polls ``_newest``
        if self.mode is PlanningMode.ASYNC:
            job = job | {"submitted": time.monotonic()}
        final = PlanJob(number=number, stage=PlanStage.FINAL, **job)
        if self.mode is PlanningMode.SYNC:
            try:
                self._done.append(run_job(final))
            except PlannerError as e:
                self._errors.append(e)
            return number
        self._last_job = job
        stages = [final]
        if final.settings.name in OPTIMIZING:
            stages.insert(0, PlanJob(number=number, stage=PlanStage.FIRST, **job))
        self._futures = [f for f in self._futures if not f.done() or not f.cancelled()]
        for attempt in range(2):
            self.start()
            assert self._executor is not None
            try:
                self._futures += [self._executor.submit(run_job, j, False) for j in stages]
                break
            except BrokenProcessPool:  # it died while idle: a fresh worker takes the job
                self._drop_worker()
                if attempt:
                    raise PlanningWorkerDied("the planning worker cannot be started") from None
        return number

    def _drop_worker(self) -> None:
        """Forget a broken pool (its process is gone) and everything it was doing."""
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
        self._futures.clear()
        self._reference = None
        self._reference_due = None

    def _worker_died(self, errors: list[PlannerError]) -> None:
        """The worker ended with work in hand: report it, and plan the newest request again on
        a fresh worker unless that request already had its retry."""
        self._drop_worker()
        again = self._last_job is not None and self._retried != self._number
        tail = "a new worker plans the newest request again" if again else "plan again"
        errors.append(PlanningWorkerDied(f"the planning worker process ended unexpectedly; {tail}"))
        if again:
            self._retried = self._number + 1  # the resubmitted request's number
            self.submit(**{k: v for k, v in self._last_job.items() if k != "submitted"})

    def poll(self) -> tuple[list[PlanResult], list[PlannerError]]:
        """Finished results that may be drawn, oldest first, and the planner's errors."""
        ready, errors = list(self._done), list(self._errors)
        self._done.clear()
        self._errors.clear()
        still: list[Future] = []
        died = False
        for f in self._futures:
            if not f.done():
                still.append(f)
            elif not f.cancelled():
                try:
                    ready.append(f.result())
                except PlannerError as e:
                    errors.append(e)
                except BrokenProcessPool:
                    died = True
        self._futures = still
        if died:
            self._worker_died(errors)
        out = []
        for res in sorted(ready, key=lambda r: r.key):
            if res.key <= self._drawn or res.cancelled:
                continue
            if res.job.number < self._number and not res.exact:
                continue  # a newer request is on its way: an old failure is noise
            if res.job.stage is PlanStage.FINAL and res.job.number == self._settled:
                continue  # its first stage already said: no budget changes an invalid pose
            if res.job.stage is PlanStage.FIRST and res.paths[0].status in _INVALID_POSE:
                self._settled = res.job.number
            self._drawn = res.key
            self.accepted.append((res.job.number, res.job.stage.value, time.monotonic()))
            out.append(res)
            final = res.job.stage is PlanStage.FINAL and res.exact
            if self._executor is not None and final and math.isnan(res.stats.shortest):
                self._reference_due = (res, time.monotonic() + REFERENCE_DELAY)
        self._start_reference()
        return out, errors

    def _start_reference(self) -> None:
        """Submit the due reference job once the worker is idle and no newer request came."""
        due = self._reference_due
        if due is None or self._executor is None or self._futures:
            return
        res, t_due = due
        if res.job.number != self._number:
            self._reference_due = None  # superseded: its statistics will never be shown
        elif time.monotonic() >= t_due:
            self._reference_due = None
            try:
                self._reference = self._executor.submit(reference_stats, res)
            except BrokenProcessPool:  # died while idle: the next request starts a fresh one
                self._drop_worker()

    def reference_update(self) -> PlanStats | None:
        """The statistics of the newest drawn plan completed with the exact shortest route, once
        the worker has computed it (async only; None until then or if superseded)."""
        f = self._reference
        if f is None or not f.done():
            return None
        self._reference = None
        if f.cancelled():
            return None
        try:
            res = f.result()
        except PlannerError:
            return None
        except BrokenProcessPool:  # the next request starts a fresh worker
            self._drop_worker()
            return None
        if res.key != self._drawn or math.isnan(res.stats.shortest):
            return None
        return res.stats
