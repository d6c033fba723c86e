"""Gait parameters of the 3D-LIP walking engine (paper Sec. VII, LIP_MATH §0)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from functools import lru_cache

from sim.gait.errors import GaitError
from sim.gravity import G
from sim.reals import as_finite, show

#: Physical range [lo, hi] of every ``GaitParams`` field, SI units (one table: the scenario loader
#: and the UI import it). Outside these the closed forms overflow (cosh of T/T_C), the step count
#: explodes or the pendulum is not a NAO any more.
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "com_height": (0.1, 1.0),
    "step_time": (0.08, 2.0),
    "turn_step_time": (0.08, 2.0),
    "max_step_x": (0.005, 0.25),
    "max_step_y": (0.005, 0.25),
    "max_step_turn": (math.radians(1.0), math.radians(90.0)),
    "max_step_arc_turn": (math.radians(0.5), math.radians(45.0)),
    "sample_time": (0.001, 0.1),
    "alpha": (1e-3, 1e6),
    "beta": (1e-3, 1e6),
    "foot_spacing": (0.05, 0.4),
    "turn_foot_spacing": (0.05, 0.6),
    "phase1_time": (0.08, 2.0),
    "turn_phase1_time": (0.08, 2.0),
    "swing_height": (0.001, 0.15),
    "sole_length": (0.02, 0.4),
    "sole_width": (0.02, 0.3),
    "gravity": (1.0, 30.0),
    "walk_height": (0.21, 0.275),
}


#: Largest LIP step time in pendulum time constants, T/T_C (``check_step_time``). The closed
#: forms amplify round-off by up to e^{2T/T_C}: a primitive's ZMP is solved from COM states that
#: grow as e^{T/T_C} and is then propagated by that growth again, so at 13 a step keeps
#: ε·e^{26} = 4e-5 of its coordinates (measured: the same walks from (0, 0) and from (14, 9) m
#: agree to 1e-7 m at 13 and 2e-5 m at 18). Measured (2026-12-25, the engine on fuzzed gaits and
#: requests): up to 14 every walk kept its COM within 12 cm of the feet's mid-point; from 14.5 an
#: arc (0.5 m turning −2.5 rad) and a diagonal start under the paper's halts put it 1e163 m away,
#: and a later re-plan then asked for 1e19 steps. The NAO's T_C of 0.163 s allows 2.12 s, more
#: than any step time's range; only low pendulums under strong gravity reach the bound.
MAX_STEP_TIME_CONSTANTS = 13.0


def check_step_time(name: str, step_time: float, params: GaitParams) -> None:
    """Raise ``GaitError`` when ``step_time`` [s] exceeds ``MAX_STEP_TIME_CONSTANTS`` pendulum
    time constants T_C of ``params``; ``name`` is the field it came from."""
    tc = params.tc
    if step_time > MAX_STEP_TIME_CONSTANTS * tc:
        raise GaitError(
            f"{name} = {step_time:.4g} s is {step_time / tc:.3g} pendulum time constants "
            f"(T_C = sqrt(com_height / gravity) = {tc:.4g} s); at most "
            f"{MAX_STEP_TIME_CONSTANTS:g} (= {MAX_STEP_TIME_CONSTANTS * tc:.4g} s here), beyond "
            "which the LIP's closed forms lose their precision"
        )


@lru_cache(maxsize=64)
def arc_turn_limit(foot_spacing: float, sole_length: float, sole_width: float) -> float:
    """Largest relative yaw Δ [rad] of two side-by-side soles that keeps ``FOOT_CLEARANCE``.

    See sim/gait/stepping.py, "Arcs": the opened sole's inner heel corner is the closest point,
    2a − (w/2)(1 + cos Δ) − (l/2) sin Δ ≥ c. The bound returned is the one of the engine's own
    test (footsteps.soles_overlap, rectangles grown by c/2), found by bisection: the gap shrinks
    monotonically with Δ on [0, π/2].
    """
    from sim.gait.footsteps import FOOT_CLEARANCE, soles_overlap

    a = 0.5 * foot_spacing

    def clear(d: float) -> bool:
        return not soles_overlap(
            (0.0, a, d), (0.0, -a, 0.0), sole_length, sole_width, FOOT_CLEARANCE
        )

    if not clear(0.0):
        return 0.0
    lo, hi = 0.0, 0.5 * math.pi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if clear(mid) else (lo, mid)
    return lo


@lru_cache(maxsize=256)
def stance_for_yaw(delta: float, sole_length: float, sole_width: float) -> float:
    """Smallest half stance a' [m] at which two side-by-side soles whose yaws differ by ``delta``
    [rad] keep ``FOOT_CLEARANCE`` (footsteps.soles_overlap; bisection on a', monotone)."""
    from sim.gait.footsteps import FOOT_CLEARANCE, soles_overlap

    def clear(a: float) -> bool:
        return not soles_overlap(
            (0.0, a, delta), (0.0, -a, 0.0), sole_length, sole_width, FOOT_CLEARANCE
        )

    lo, hi = 0.0, sole_length + sole_width
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if clear(mid) else (mid, hi)
    return hi


@dataclass(frozen=True)
class GaitParams:
    """Walking-pattern parameters, SI units.

    Defaults are the paper's (LIP_MATH §0): z_G 0.30 m, T_st 0.24 s for translations and 0.18 s
    for rotations, ℓx = ℓy = 0.07 m, θmax 40°, T_s 0.02 s, α 80 1/m², β 0.8 s²/m².
    ``foot_spacing`` is 2a = 2 × HipOffsetY; ``phase1_time`` is T1 of the start quintic (§2.2)
    and of the end quintic (its mirror); ``turn_phase1_time`` is the same T1 for a walk that
    starts or ends with a turn (:meth:`shift_time`), as ``turn_step_time`` is T_st for turns: a
    turn shifts its COM onto the first support of the wide turn stance (±w, up to 0.09 m, against
    ±a = 0.05 m for a translation), so the same shift in the same T1 needs up to 1.8× the lateral
    acceleration. Measured (physics, stabiliser on, the ``fast`` preset's other values, T_st 0.165
    s, ℓx 0.112 m): T1 = 0.08 s walks forty 3-5 m forward walks as accurately as the preset's 0.14
    s (35/40 against 36/40 within 10 cm) and 0.04 s faster, while the unseen 540° turn at T1 = 0.10
    s ended within 10° from 0 of 8 starts (7 of 8 at 0.14 s).
    ``turn_foot_spacing`` is the widest stance 2w a turn may open to (LIP_MATH §4.1 with
    L0 = (0, w), R0 = (0, −w)); the turn uses the narrowest 5 mm step of width that fits. At
    2a = 0.10 m the 0.16 × 0.08 m soles collide above ~10° per step; a θmax = 40° step about the
    mid-point needs 2w = 0.18 m, because the opening leader step lands next to the follower
    still at −a (sim/gait/rotation.py).
    ``max_step_arc_turn`` is the yaw Δ a translation's opening foot may add per step (an arc,
    sim/gait/stepping.py section 3); above :func:`arc_turn_limit` (11.0° for the default soles
    and stance) side-by-side soles would touch, so the arc widens its stance to
    :func:`stance_for_yaw` (at most ``turn_foot_spacing``, as a turn in place does).
    ``walk_height`` is not the pattern's: it is the height [m] above the ground at which the
    executing robot holds its whole-body COM (its knee bend; the pattern is planned with the
    pendulum height ``com_height``, which the world never imposes). The default is the NAO
    model's ``sim.robot.model.NAO_WALK_COM_HEIGHT`` (tests/test_robot_model.py ties the two);
    lower walks bend the knees more and lengthen the legs' horizontal reach (the NAO's 0.2029 m
    hip-ankle chain: the gait check's chain of walks at the limits, app/gaitcheck.py, refuses the
    scenarios' default gait with ℓx 0.11 or 0.12 m at T_st 0.20 s at 0.26 m, hip-ankle 0.2105 and
    0.2044 m, and passes both at 0.24 m). Its range
    is where the model can stand: above 0.275 m the legs are straight (hip-ankle 0.2046 m at
    0.28 m), below 0.21 m the knees pass their 2.11 rad limit (2.13 rad at 0.20 m); at 0.23 m
    and below, long steps already pass the ankles' −1.19 rad pitch limit, which the gait check
    (app/gaitcheck.py) refuses.
    Every field must be a finite number inside ``PARAM_RANGES``; otherwise ``GaitError`` (a
    ``ValueError``) names the field and its range; ``turn_foot_spacing`` must also be >=
    ``foot_spacing``.
    """

    com_height: float = 0.30
    step_time: float = 0.24
    turn_step_time: float = 0.18
    max_step_x: float = 0.07
    max_step_y: float = 0.07
    max_step_turn: float = math.radians(40.0)
    max_step_arc_turn: float = math.radians(20.0)
    sample_time: float = 0.02
    alpha: float = 80.0
    beta: float = 0.8
    foot_spacing: float = 0.10
    turn_foot_spacing: float = 0.18
    phase1_time: float = 0.24
    turn_phase1_time: float = 0.24
    swing_height: float = 0.02
    sole_length: float = 0.16
    sole_width: float = 0.08
    gravity: float = G
    walk_height: float = 0.26

    def __post_init__(self) -> None:
        for f in fields(self):  # a numpy scalar or int in, a float kept (checked by validate)
            v = as_finite(getattr(self, f.name))
            if v is not None:
                object.__setattr__(self, f.name, v)
        self.validate()

    def validate(self) -> None:
        """Re-check every field (a frozen dataclass can still be forged with object.__setattr__)."""
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise GaitError(f"GaitParams.{f.name} must be a number, got {show(v)}")
            lo, hi = PARAM_RANGES[f.name]
            x = as_finite(v)
            if x is None or not lo <= x <= hi:
                raise GaitError(
                    f"GaitParams.{f.name} must lie in [{lo:.4g}, {hi:.4g}], got {show(v)}"
                )
        if self.turn_foot_spacing < self.foot_spacing:
            raise GaitError(
                f"GaitParams.turn_foot_spacing ({self.turn_foot_spacing}) must be >= "
                f"foot_spacing ({self.foot_spacing})"
            )
        for name in ("step_time", "turn_step_time"):
            check_step_time(f"GaitParams.{name}", getattr(self, name), self)
        if self.sample_time > min(self.step_time, self.turn_step_time):
            raise GaitError(
                f"GaitParams.sample_time ({self.sample_time}) must not exceed the step times"
            )

    def shift_time(self, turn: bool) -> float:
        """T1 [s] of a start or end quintic: ``turn_phase1_time`` when the walk starts (ends)
        with a turn, else ``phase1_time``."""
        return self.turn_phase1_time if turn else self.phase1_time

    @property
    def half_spacing(self) -> float:
        """a = HipOffsetY [m]: lateral distance of each ankle from the mid-line (LIP_MATH §0)."""
        return 0.5 * self.foot_spacing

    @property
    def turn_half_spacing(self) -> float:
        """w: lateral distance of each ankle from the mid-line in a turn's cruise [m] (§4.1)."""
        return 0.5 * self.turn_foot_spacing

    @property
    def arc_turn_max(self) -> float:
        """Yaw [rad] an arc's opening foot may add per step: min(arc limit, turn limit θmax)."""
        return min(self.max_step_arc_turn, self.max_step_turn)

    @property
    def tc(self) -> float:
        """T_C = sqrt(z_G / g) [s] (LIP_MATH §0)."""
        return math.sqrt(self.com_height / self.gravity)
