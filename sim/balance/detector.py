"""Loss-of-balance detector: the required ZMP leaves the support while the COP is at its edge.

Paper §VIII (4th item): detect loss of balance from the ZMP offset in both horizontal
directions. With the quantities of :mod:`sim.balance.estimate` (field frame, metres):

- the **capture condition** fails when the required ZMP p_req = ξ − R(ξ_p − p_p) lies more than
  ``margin`` outside the support polygon: no ZMP the soles can produce makes the measured DCM
  follow the plan's, the DCM error then grows as e^{ωt} (ω ≈ 5.5 1/s at z_c 0.32 m: ×2.7 in
  0.18 s);
- the **ankle saturation** condition holds when the measured COP is within ``cop_edge`` of the
  polygon's edge: the ZMP offset from the plan is as large as the sole allows, so the ankles are
  already doing all they can.

The flag rises when both hold for ``hold`` consecutive ticks and falls again after the margin
has been back above ``release`` for ``release_ticks`` ticks. Checked numerically
(``tests/test_balance_physics.py``): on the undisturbed 1 m forward walk the margin stays
above +32 mm, on every acceptance walk above +19 mm (least: 0.3 m sideways, open loop) and the
flag low; on 0.1 s, 3 N s pushes at mid-walk that topple the open-loop walk the flag rises
0.48 s (forward) and 0.72 s (rightward) before the torso tilt passes the fall limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.balance.errors import BalanceError
from sim.balance.estimate import BalanceState


@dataclass(frozen=True)
class DetectorConfig:
    """Thresholds of :class:`LossDetector` [m, ticks] (see the module docstring)."""

    margin: float = 0.01
    cop_edge: float = 0.01
    hold: int = 2
    release: float = 0.01
    release_ticks: int = 10

    def __post_init__(self) -> None:
        for name in ("margin", "cop_edge", "release"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= 0.2):
                raise BalanceError(f"DetectorConfig.{name} must lie in [0, 0.2] m, got {v!r}")
        for name in ("hold", "release_ticks"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 1000):
                raise BalanceError(f"DetectorConfig.{name} must be an int in [1, 1000], got {v!r}")


class LossDetector:
    """Latched loss-of-balance flag from a stream of :class:`BalanceState`."""

    def __init__(self, config: DetectorConfig | None = None) -> None:
        self.config = config or DetectorConfig()
        self.reset()

    def reset(self) -> None:
        self.raised = False
        #: times [s] at which the flag rose
        self.raised_at: list[float] = []
        self._bad = 0
        self._good = 0

    def update(self, st: BalanceState) -> bool:
        """Feed one estimate; returns the flag after it."""
        c = self.config
        margin = st.margin if math.isfinite(st.margin) else -math.inf
        cop = st.cop_margin if math.isfinite(st.cop_margin) else -math.inf
        bad = margin < -c.margin and cop < c.cop_edge
        self._bad = self._bad + 1 if bad else 0
        if not self.raised and self._bad >= c.hold:
            self.raised = True
            self.raised_at.append(st.t)
            self._good = 0
        elif self.raised:
            self._good = self._good + 1 if margin > c.release else 0
            if self._good >= c.release_ticks:
                self.raised = False
        return self.raised
