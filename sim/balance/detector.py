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

The flag rises when both hold for ``hold`` consecutive ticks, or, in single support, at once
when the required ZMP lies more than ``deep_margin`` outside (a hard push puts it that far out
two to four samples after its start, and a tick of the capture step's time matters,
:mod:`sim.balance.reflex`), and falls again after the margin has been back above ``release``
for ``release_ticks`` ticks. In double support (a walk's start and end quintics, standing) the
hold always applies: there the plan's own quintic can move the required ZMP by 21 cm from one
tick to the next (below).

Thresholds (``margin`` 2 cm, ``hold`` 2 ticks, ``deep_margin`` 2.5 cm), measured against what
they must separate, with the support polygon made of each sole's measured corners
(:mod:`sim.physics.sensing`):

- **Walks that stand** (false positives). In every shipped scenario at its own gait and with
  the ``default`` and ``paper`` presets (physics, stabiliser on) the flag stays low. The least
  margins with the COP at the edge there are two landings in soccer matches, which the
  robots walk on: in ``soccer_crossing`` a sole lands with 31 N, both soles leave the ground
  for two ticks and the robot comes down on the new stance sole, the required ZMP 1.4-1.9 cm
  outside it for 7 ticks (the DCM error stays at 3.3 cm instead of growing ×2.2 as it would
  with the ZMP truly saturated); in ``soccer_2v2`` it drifts from 0.6 to 1.8 cm outside over
  8 ticks until the swing foot lands. Two ticks beyond 2 cm leave 3.7 mm to the worst pair of
  these (−16.3 and −17.7 mm, in the 2v2), one tick beyond 2.5 cm 6.2 mm to the worst tick
  (−18.8 mm, in the crossing). The 1 cm threshold before flagged both.
- **Open-loop falls** (lead time). 392 pushed 2 m walks with the paper's gait, 50 ms pushes
  at 14 instants 0.03 s apart over a whole step of each foot (1.57-1.96 s), ±x and ±y, 1.5 to
  6 N s: 300 fall. The flag rises after the push in all 300, a median 0.36 s before the fall;
  in 8 less than 0.2 s before (0.16-0.18 s), all 6 N s pushes (sagittal, and lateral to the
  right) after which the robot is down 0.21-0.25 s from the push's start. A push starts with
  the first tick at or after its time and shows first in that tick's measurement; a flag there
  would lead by at most 0.18-0.22 s, but that measurement shows the push only as a required ZMP
  still inside the soles or at most 2.4 mm outside (walks that stand reach 19 mm, above); the
  flag rises 0.04-0.07 s after the push, at the first sample with the required
  ZMP 2.5 cm outside (or 2 cm outside at two in a row). The 1 cm, 2-tick rule led by less
  than 0.2 s in 30 (4-6 N s, least 0.14 s); with the soles flat under the ankles, as the
  polygon was made before, it also missed one fall (4 N s leftwards at 1.75 s: the required ZMP
  6.3 cm outside for one tick, then the COP 0.6-3.4 cm inside the polygon while the robot
  tipped over the left sole's edge; with the measured corners the COP lies on the edge).
- Also tried on the same recordings: 1.5 cm for 2 ticks or 2 cm at once (7 short leads, but
  both landings flagged with the measured corners), 2 cm for one tick (7 short, 1.2 mm to the
  worst landing tick), 1 cm with a 1-tick hold (7 short, 3 landing flags), a 3- to 8-tick hold
  (more short leads and misses), a hold that also asks the margin to shrink (35 short).

The ``fast`` preset raises it less (41 times over its 17 scenarios, 54 before; its 11 halts
from a 3 m walk 4 times, 8 before; none at the ends of its lone 1, 2 and 3 m walks, which all
raised it before). Its start and end quintics (T1 = 0.08 s) ask for a LIP ZMP up to 12 cm
outside the soles, and at the start of a walk the required ZMP swings from 13 cm outside the
soles to 8 cm inside and back from tick to tick: with the deep rule in double support too,
every ``fast`` walk raised the flag at 0.06 s (59 flags over the 17 scenarios).

Checked numerically (``tests/test_balance.py``, ``tests/test_balance_physics.py``): the landing
and push margins above raise the flag as stated; on the undisturbed 1 m forward walk the margin
stays above +32 mm, on every acceptance walk above +19 mm (least: 0.3 m sideways, open loop)
and the flag low; on 0.1 s, 3 N s pushes at mid-walk that topple the open-loop walk the flag
rises 0.46 s (forward) and 0.74 s (rightward) before the torso tilt passes the fall limit, and
on the 4 N s leftward push above 0.46 s before; no shipped soccer match raises it
(``tests/test_soccer_match.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.balance.errors import BalanceError
from sim.balance.estimate import BalanceState
from sim.sides import Support


@dataclass(frozen=True)
class DetectorConfig:
    """Thresholds of :class:`LossDetector` [m, ticks] (see the module docstring); ``deep_margin``
    ≥ ``margin``."""

    margin: float = 0.02
    deep_margin: float = 0.025
    cop_edge: float = 0.01
    hold: int = 2
    release: float = 0.01
    release_ticks: int = 10

    def __post_init__(self) -> None:
        for name in ("margin", "deep_margin", "cop_edge", "release"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= 0.2):
                raise BalanceError(f"DetectorConfig.{name} must lie in [0, 0.2] m, got {v!r}")
        if self.deep_margin < self.margin:
            raise BalanceError(
                f"DetectorConfig.deep_margin ({self.deep_margin!r} m) must be at least margin "
                f"({self.margin!r} m): it is the depth that needs no hold"
            )
        for name in ("hold", "release_ticks"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 1000):
                raise BalanceError(f"DetectorConfig.{name} must be an int in [1, 1000], got {v!r}")


class LossDetector:
    """Latched loss-of-balance flag from a stream of :class:`BalanceState`."""

    def __init__(self, config: DetectorConfig | None = None) -> None:
        self.config = DetectorConfig() if config is None else config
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
        if bad and margin < -c.deep_margin and st.support != Support.DOUBLE:
            self._bad = max(self._bad, c.hold)
        if not self.raised and self._bad >= c.hold:
            self.raised = True
            self.raised_at.append(st.t)
            self._good = 0
        elif self.raised:
            self._good = self._good + 1 if margin > c.release else 0
            if self._good >= c.release_ticks:
                self.raised = False
        return self.raised
