"""Gait parameters of the 3D-LIP walking engine (paper Sec. VII, LIP_MATH §0)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class GaitParams:
    """Walking-pattern parameters, SI units.

    Defaults are the paper's (LIP_MATH §0): z_G 0.30 m, T_st 0.24 s for translations and 0.18 s
    for rotations, ℓx = ℓy = 0.07 m, θmax 40°, T_s 0.02 s, α 80 1/m², β 0.8 s²/m².
    ``foot_spacing`` is 2a = 2 × HipOffsetY; ``phase1_time`` is T1 of the start quintic (§2.2).
    ``turn_foot_spacing`` is the widest stance 2w a turn may open to (LIP_MATH §4.1 with
    L0 = (0, w), R0 = (0, −w)); the turn uses the narrowest 5 mm step of width that fits. At
    2a = 0.10 m the 0.16 × 0.08 m soles collide above ~10° per step; a θmax = 40° step about the
    mid-point needs 2w = 0.18 m, because the opening leader step lands next to the follower
    still at −a (sim/gait/rotation.py).
    Every field must be finite and strictly positive; otherwise ``ValueError`` names the field;
    ``turn_foot_spacing`` must also be >= ``foot_spacing``.
    """

    com_height: float = 0.30
    step_time: float = 0.24
    turn_step_time: float = 0.18
    max_step_x: float = 0.07
    max_step_y: float = 0.07
    max_step_turn: float = math.radians(40.0)
    sample_time: float = 0.02
    alpha: float = 80.0
    beta: float = 0.8
    foot_spacing: float = 0.10
    turn_foot_spacing: float = 0.18
    phase1_time: float = 0.24
    swing_height: float = 0.02
    sole_length: float = 0.16
    sole_width: float = 0.08
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"GaitParams.{f.name} must be a number, got {v!r}")
            if not math.isfinite(v) or v <= 0.0:
                raise ValueError(f"GaitParams.{f.name} must be finite and > 0, got {v!r}")
        if self.max_step_turn > math.radians(90.0):
            raise ValueError(
                "GaitParams.max_step_turn must be <= 90 deg, "
                f"got {math.degrees(self.max_step_turn):.1f} deg"
            )
        if self.turn_foot_spacing < self.foot_spacing:
            raise ValueError(
                f"GaitParams.turn_foot_spacing ({self.turn_foot_spacing}) must be >= "
                f"foot_spacing ({self.foot_spacing})"
            )
        if self.sample_time > min(self.step_time, self.turn_step_time):
            raise ValueError(
                f"GaitParams.sample_time ({self.sample_time}) must not exceed the step times"
            )

    @property
    def half_spacing(self) -> float:
        """a = HipOffsetY [m]: lateral distance of each ankle from the mid-line (LIP_MATH §0)."""
        return 0.5 * self.foot_spacing

    @property
    def turn_half_spacing(self) -> float:
        """w: lateral distance of each ankle from the mid-line in a turn's cruise [m] (§4.1)."""
        return 0.5 * self.turn_foot_spacing

    @property
    def tc(self) -> float:
        """T_C = sqrt(z_G / g) [s] (LIP_MATH §0)."""
        return math.sqrt(self.com_height / self.gravity)
