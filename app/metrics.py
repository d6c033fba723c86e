"""The session's metrics recorder: ``Metrics`` (what the runner writes to metrics.json) and the
per-tick bookkeeping behind it (ZMP error, centre of pressure inside the sole, re-entry delays,
stops, COM trail and plot history, planning statistics).

Definitions (README, "Headless scenario runner"): ``max_zmp_error`` is the largest
|LIP ZMP − desired ZMP| [m] outside double support; ``cop_inside_fraction`` the share of
single-support samples (``sim.physics.walk.is_single_support``) whose measured centre of pressure
lies inside the support sole within ``COP_EDGE_TOLERANCE``; a re-entry delay [s] runs from a
request handed over while walking to the first sample of its own motion; ``stops`` counts
standstills between the first step and reaching the goal. Planning: every plan handed to the
session adds its ``PlanStats`` (app/planning.py): count, worst and mean planning time, worst
first-solution time, the last plan's length ratio to the exact shortest route, and the failure
reasons in words.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from app.planning import PlanStats
from sim.gait.types import GaitSample, Phase
from sim.physics.walk import COP_EDGE_TOLERANCE, cop_margin, is_single_support
from sim.sides import Support

#: Plot history kept in telemetry [s] and COM trail length [samples].
HISTORY_SECONDS = 10.0
TRAIL_SAMPLES = 1500
#: Failure reasons kept in the metrics.
MAX_PLAN_FAILURES = 50


@dataclass
class Metrics:
    """Running metrics of one session (what the runner writes to metrics.json)."""

    reached: bool = False
    goals_reached: int = 0
    fell: bool = False
    falls: int = 0
    no_path: bool = False
    sim_time: float = 0.0
    path_length: float = 0.0
    distance_walked: float = 0.0
    final_position_error: float = math.nan
    final_heading_error_deg: float = math.nan
    replans: int = 0
    reentry_delays: list[float] = field(default_factory=list)
    max_zmp_error: float = 0.0
    single_support_samples: int = 0
    cop_inside_samples: int = 0
    requests_executed: int = 0
    stops: int = 0
    time_to_reach: float = math.nan
    shortest_length: float = math.nan
    path_efficiency: float = math.nan
    plans: int = 0
    planning_time_total: float = 0.0
    planning_time_max: float = 0.0
    first_solution_time_max: float = 0.0
    plan_length_ratio: float = math.nan
    plan_states: int = 0
    plan_failures: list[str] = field(default_factory=list)
    gait_refusals: int = 0
    #: times [s] the loss-of-balance flag rose (physics mode, sim.balance)
    balance_flags: list[float] = field(default_factory=list)
    #: times [s] a capture-step reflex started (sim.balance.reflex)
    reflexes: list[float] = field(default_factory=list)
    #: the scenario's timed events the session refused when their time came, in words
    refused_events: list[str] = field(default_factory=list)

    @property
    def cop_inside_fraction(self) -> float:
        if self.single_support_samples == 0:
            return math.nan
        return self.cop_inside_samples / self.single_support_samples

    @property
    def mean_speed(self) -> float:
        return self.distance_walked / self.sim_time if self.sim_time > 0 else 0.0

    @property
    def planning_time_mean(self) -> float:
        return self.planning_time_total / self.plans if self.plans else math.nan


class MetricsRecorder:
    """Owns ``metrics`` and the COM trail the telemetry shows (the plot history is
    :class:`app.telemetry.TelemetryRecorder`'s)."""

    def __init__(self) -> None:
        self.metrics = Metrics()
        self.trail: deque[np.ndarray] = deque(maxlen=TRAIL_SAMPLES)
        self._was_moving = False
        self._moved_once = False
        self._issued_id: int | None = None
        self._issued_at = 0.0
        self._issued_started = False
        self._issued_while_walking = False

    def issued(self, rid: int | None, t: float, while_walking: bool) -> None:
        """Request ``rid`` was handed to the engine at session time ``t`` [s] (None: nothing)."""
        self._issued_id = rid
        self._issued_at = t
        self._issued_started = False
        self._issued_while_walking = while_walking

    @property
    def awaiting_start(self) -> bool:
        """A request was handed over and its own motion has not begun yet."""
        return self._issued_id is not None and not self._issued_started

    def record(
        self, t: float, sample: GaitSample, m, started: Callable[[int], float | None]
    ) -> None:  # noqa: ANN001 - a World measurement
        """One tick: ``sample`` as planned, ``m`` as measured; ``started(rid)`` is the session
        time at which request ``rid``'s own motion began (None: not yet)."""
        mt = self.metrics
        zerr = float(np.hypot(*(sample.zmp_lip - sample.zmp_desired)))
        if sample.support != Support.DOUBLE:
            mt.max_zmp_error = max(mt.max_zmp_error, zerr)
        if is_single_support(sample):  # the same definition as sim.physics.walk
            mt.single_support_samples += 1
            if np.all(np.isfinite(m.cop)):
                mt.cop_inside_samples += cop_margin(m, sample.support) >= -COP_EDGE_TOLERANCE
        self.trail.append(np.array(m.com, dtype=float))
        if self._issued_id is not None and not self._issued_started:
            t_started = started(self._issued_id)
            if t_started is not None:
                self._issued_started = True
                if self._issued_while_walking:
                    mt.reentry_delays.append(max(0.0, t_started - self._issued_at))
        moving = sample.phase != Phase.STAND
        if moving and not self._was_moving and self._moved_once and not mt.reached:
            mt.stops += 1
        self._moved_once |= moving
        self._was_moving = moving

    def plan(self, stats: PlanStats) -> None:
        """A plan was handed to the session (accepted or failed)."""
        mt = self.metrics
        mt.plans += 1
        mt.planning_time_total += stats.planning_time
        mt.planning_time_max = max(mt.planning_time_max, stats.planning_time)
        if math.isfinite(stats.first_solution_time):
            mt.first_solution_time_max = max(mt.first_solution_time_max, stats.first_solution_time)
        mt.plan_states += stats.states
        if stats.failure:
            mt.plan_failures.append(stats.failure)
            del mt.plan_failures[:-MAX_PLAN_FAILURES]
        else:
            mt.plan_length_ratio = stats.ratio

    def reference(self, stats: PlanStats) -> None:
        """The last plan's statistics completed with the exact shortest route (async planning)."""
        if not stats.failure:
            self.metrics.plan_length_ratio = stats.ratio

    def trail_array(self) -> np.ndarray:
        return np.array(self.trail, dtype=float).reshape(-1, 3)
