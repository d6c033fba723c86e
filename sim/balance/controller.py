"""The balance room's one face: estimate → detect → stabilise, per tick (a ``TickController``).

``BalanceController(params)`` estimates and detects only (open loop: the samples pass
unchanged); ``BalanceController(params, gains=StabiliserGains())`` also corrects them, and with
``reflex=ReflexGains()`` takes a capture-step reflex when the flag rises
(:mod:`sim.balance.reflex`); :func:`balance_controller` makes the default pair. It keeps
one :class:`BalanceState` per tick and the detector's flag, for telemetry, the runner's CSV and
the tests.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from sim.balance.detector import DetectorConfig, LossDetector
from sim.balance.errors import BalanceError
from sim.balance.estimate import BalanceState, Estimator
from sim.balance.reflex import ReflexEvent, ReflexGains
from sim.balance.stabiliser import Stabiliser, StabiliserGains
from sim.gait.engine import WalkEngine
from sim.gait.params import GaitParams
from sim.gait.types import GaitSample
from sim.physics.world import Measurement, World

#: Ticks of :class:`BalanceState` the controller keeps (60 s at the 50 Hz sample rate): a live
#: session runs for hours, so the history is bounded; :meth:`BalanceController.summary` reads
#: running aggregates over the whole walk instead.
HISTORY_TICKS = 3000


@dataclass(frozen=True)
class BalanceSummary:
    """Over a walk: least ``margin`` [m], times [s] the flag rose, largest position [m] and yaw
    [rad] slip of any stance, and the share of ticks with the flag up."""

    min_margin: float
    flag_times: tuple[float, ...]
    max_slip: float
    max_yaw_slip: float
    flagged_fraction: float


class BalanceController:
    """Estimator + :class:`LossDetector` + optional :class:`Stabiliser` (``gains``)."""

    def __init__(
        self,
        params: GaitParams,
        gains: StabiliserGains | None = None,
        detector: DetectorConfig | None = None,
        reflex: ReflexGains | None = None,
    ) -> None:
        for name, value, kind in (
            ("params", params, GaitParams),
            ("gains", gains, StabiliserGains),
            ("detector", detector, DetectorConfig),
            ("reflex", reflex, ReflexGains),
        ):  # a wrong type failed deep inside (or, a detector, at the first tick)
            if not (isinstance(value, kind) or (value is None and name != "params")):
                raise BalanceError(
                    f"BalanceController {name} must be {kind.__name__}, got {value!r:.60}"
                )
        if reflex is not None and reflex.enabled and gains is None:
            raise BalanceError("the capture-step reflex needs the stabiliser (gains)")
        self.estimator = Estimator(params.com_height)
        self.detector = LossDetector(detector)
        self.stabiliser = (
            Stabiliser(gains, params.com_height, params.sample_time, reflex)
            if gains is not None
            else None
        )
        self.state: BalanceState | None = None
        #: the last HISTORY_TICKS states
        self.history: deque[BalanceState] = deque(maxlen=HISTORY_TICKS)
        self._reset_aggregates()

    def _reset_aggregates(self) -> None:
        self._min_margin = math.inf
        self._ticks = 0
        self._flagged = 0

    @property
    def flag(self) -> bool:
        """The loss-of-balance flag after the last tick."""
        return self.detector.raised

    def reset(self) -> None:
        """Forget the walk (a new engine or a reset world)."""
        self.estimator.reset()
        self.detector.reset()
        if self.stabiliser is not None:
            self.stabiliser.reset()
        self.state = None
        self.history.clear()
        self._reset_aggregates()

    def command(self, sample: GaitSample, engine: WalkEngine) -> GaitSample:
        if self.stabiliser is None:
            return sample
        return self.stabiliser.command(sample, engine, self.state, self.flag)

    @property
    def reflexes(self) -> list[ReflexEvent]:
        """Capture-step reflexes since the last :meth:`reset` (empty without the stabiliser)."""
        return [] if self.stabiliser is None else self.stabiliser.reflexes

    def foot_tilt(self) -> np.ndarray | None:
        if self.stabiliser is None or not np.any(self.stabiliser.tilt):
            return None
        return self.stabiliser.tilt.copy()

    def relax(self, sample: GaitSample) -> GaitSample:
        if self.stabiliser is None:
            return sample
        return self.stabiliser.relax(sample)

    def observe(self, sample: GaitSample, m: Measurement, world: World) -> None:
        st = self.estimator.update(sample, m, world.plan_to_field)
        self.state = st
        self.history.append(st)
        raised = self.detector.update(st)
        self._ticks += 1
        self._flagged += raised
        if math.isfinite(st.margin):
            self._min_margin = min(self._min_margin, st.margin)

    def summary(self) -> BalanceSummary:
        est = self.estimator
        est.finish()
        return BalanceSummary(
            min_margin=self._min_margin if math.isfinite(self._min_margin) else math.nan,
            flag_times=tuple(self.detector.raised_at),
            max_slip=est.max_slip,
            max_yaw_slip=est.max_yaw_slip,
            flagged_fraction=self._flagged / self._ticks if self._ticks else 0.0,
        )


def balance_controller(
    params: GaitParams,
    feedback: bool,
    kind: type[BalanceController] | None = None,
    *,
    gains: StabiliserGains | None = None,
    reflex: ReflexGains | None = None,
    detector: DetectorConfig | None = None,
) -> BalanceController:
    """The balance room as the session and the bench run it: the estimate and the flag, and
    with ``feedback`` the stabiliser and the capture-step reflex at ``gains`` and ``reflex``
    (default ``StabiliserGains()`` and ``ReflexGains()``), the detector at ``detector`` (default
    ``DetectorConfig()``; ``kind``: a subclass to make instead,
    e.g. one that also records something). The session passes its scenario's gains, whose path
    hold is off unless the scenario's ``[balance]`` sets ``path_lookahead`` (app/scenario.py,
    ``SESSION_GAINS``): its plan follower corrects the drift from the plan itself."""
    cls = kind or BalanceController
    if feedback:
        g = StabiliserGains() if gains is None else gains
        return cls(params, g, detector, reflex=ReflexGains() if reflex is None else reflex)
    return cls(params, detector=detector)
