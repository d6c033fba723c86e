"""Capture-step reflex: when the loss-of-balance flag rises, the next landing may go much further.

Paper §VIII (4th item): react to a detected loss of balance with a reflex walking primitive. The
reflex here is a *capture step* executed on the running pattern: the request that was running
is never replaced, so it resumes by itself (the walk goes on with the plan's next steps,
corrected by the stabiliser's ordinary capture steps and their decay λ back to the plan; the
session's path-level loop replans from the measured pose if the robot ends off its path).

Definitions (plan frame, SI units; e the DCM error ``BalanceState.dcm_error_plan`` after the
stabiliser's soft deadband, ω = √(g/z_c), LIP_MATH §1; the capture step itself is the one of
:mod:`sim.balance.stabiliser`, o = (1 − λ)·o_stance + clip(k_step·e·e^{ω(t_land − t)})):

- **Trigger**: at a tick of a single-support LIP primitive whose swing has not reflexed yet and
  whose landing is more than two ticks away, either the detector's flag is up or (``on_reach``)
  the capture correction the DCM error asks for, k_step·e·e^{ω(t_land − t)}, lies outside the
  ordinary step's ellipse (the ordinary step cannot land where the error asks); the reflex holds
  for the rest of that swing. Every swing during which either holds takes its own reflex.
  The flag waits for the required ZMP to leave the support (detector module), the reach is
  exceeded as soon as the DCM error asks for it, and a tick of the swing's time matters:
  sagittal 4.25 N s at 1.62 s (early left support, the swing lands at 1.80 s) shows in the
  estimate at 1.66 s (DCM error 5.9 cm, 13.6 cm at 1.68 s). The reach is exceeded with that
  measurement, so ``on_reach``'s reflex starts at the sample of 1.68 s; the flag now rises
  with it too (the detector's deep rule: the required ZMP is 5.8 cm outside), and only that
  first reflex matters (allowing ``on_reach`` only after a first reflex changes no threshold).
  Measured (``playground bench balance`` thresholds, feedback): with the flag's 2-tick hold
  alone (1 cm, before the deep rule) the flag rose with the measurement of 1.68 s, its reflex
  at 1.70 s, and ``on_reach`` lifted the two early sagittal phases from 3.875 to 4.5 and
  4.375 N s, the other six unchanged; survival in 0.25 N s steps from 3 to 5 N s is monotone
  in both early phases either way (up to 3.75 N s without, 4.5 and 4.25 N s with); the same
  thresholds with the ellipse scaled by 0.5, 0.75, 1.25 or 1.5, the early phases back at
  3.875 N s at 2. With the deep rule all eight thresholds are the same with ``on_reach`` on or
  off (4.5/3.5/4.375/3.5 sagittal, 1.75/2.625/4.25/1.875 N s lateral); it stays on for a
  swing whose error outgrows the ordinary step before the flag rises.
  The acceptance walks keep their capture correction inside
  the ordinary ellipse, so they take no reflex (tests/test_balance_physics.py), nor do the
  non-soccer shipped scenarios at the ``default`` and ``paper`` presets.
- **Foothold**: for that swing the clip of the correction widens from the ordinary ellipse
  (``StabiliserGains.max_step_offset``/``max_step_offset_lat``, 6 cm) to the reflex's
  (sagittal ``max_step_offset``, lateral ``max_step_offset_lat``, in the stance sole's frame).
  An undisturbed walk neither raises the flag nor asks for more than the ordinary reach, so it
  keeps the ordinary (small) steps; a pushed one gets the long step the DCM error asks for.
  Latched (measured 2026-12-25, not shipped): after a hard backward push the asked correction
  shrinks as the swing goes on (sagittal −x 4.0 N s at early left support: 14.6 cm asked at
  1.68 s, 9.1 cm where the swing lands at 1.80 s, no leg-reach relaxation), because the LIP's
  e^{ω(t_land − t)} over-predicts the measured growth of the error while the pushed robot tilts
  back (25–29° over the next steps). Holding the reflex target at the largest asked so far in
  that swing lifted the early backward phases (3.875 → 4.25 and 4.0 N s) and lowered every
  other phase tried (late backward 3.25 → 2.5 and 2.375, the four sagittal +x phases to
  2.5–3.5, lateral +y to 1.25–1.625 N s); held per axis instead of in norm, late backward
  fell to 1.75 N s.
- **Timing** (measured, not shipped). Landing sooner shrinks the step the error asks for by
  e^{−ω(t_land − t_c)} (×0.64 for a touchdown 0.08 s early). Tried as a time warp of the plan's
  own swing (the foot down at t_c, held on its foothold until the plan lands it), it lowered
  every push threshold it was tried on (sagittal early left support 3.875 → 3.5 N s, lateral
  early right support 4.25 → 1.75 N s) and the legs left their reach just before each early
  touchdown (``RobotError``, the corrections halved): the plan still carries the COM over the
  old stance foot until its own landing time, so an early foothold far ahead is out of reach.
  Timing adaptation needs the engine to re-plan the COM from the early touchdown on; faster
  steps requested through the engine's re-entrance (``Translate(..., step_time=0.16 s or 0.20
  s)`` re-issued with the running request's reference pose, the original one re-issued to
  resume) moved the thresholds by −0.6 to +0.25 N s, so neither ships. Nor does running the
  whole plan's clock (feet *and* COM, so the legs keep their geometry) faster or slower than the
  world's during a reflex swing, the capture gain taken over the world's time left: survival
  at 1.75-4.75 N s in 0.5 N s steps, feedback, against the shipped clock (sagittal early left
  support up to 4.25 N s, early right up to 4.25, lateral early right up to 3.25 and 4.25):
  ×2 survived sagittal early left and right support only up to 2.25 N s and lateral early
  right up to 2.25; ×1.5 sagittal early left up to 3.25 and lateral early right up to 2.75
  (and 3.75); ×1.25 lateral early right up to 3.75 but sagittal early left up to 2.75 (and
  3.75); ×0.75 lateral early right up to 2.75;
  ×0.5 nothing above 2.75 N s; the other phases the same or lower, but for ×2 sagittal late
  right support (it fell at 3.25 and 3.75 N s and stood at 4.25). A reflex-only capture gain
  (k_step ×1.4 or ×2 while the reflex runs) lifted lateral late left support from 2.25 to
  2.75 N s at ×1.4 but dropped lateral early right support to 2.25 N s (×2: 2.25 and 3.25).

Checked numerically: the undisturbed acceptance walks never raise the flag, so they are walked
exactly as without the reflex (tests/test_balance_physics.py); the thresholds with and without
it are in ``playground bench balance`` and the README; a pushed walk takes reflexes and still
reaches its goal (tests/test_balance_physics.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.balance.errors import BalanceError

#: Largest capture correction [m] a reflex step may take (either semi-axis).
REFLEX_OFFSET_MAX = 0.15


@dataclass(frozen=True)
class ReflexGains:
    """Settings of the capture-step reflex (see the module docstring).

    ``enabled``; ``max_step_offset``/``max_step_offset_lat`` [m] the capture correction's
    sagittal and lateral semi-axes during a reflex step (the ordinary step's are
    ``StabiliserGains.max_step_offset``/``max_step_offset_lat``); ``on_reach``: a swing also
    reflexes, before the flag, when the correction its DCM error asks for lies beyond the
    ordinary step's reach (module docstring, "Trigger").
    """

    enabled: bool = True
    max_step_offset: float = 0.15
    max_step_offset_lat: float = 0.09
    on_reach: bool = True

    def __post_init__(self) -> None:
        for name in ("max_step_offset", "max_step_offset_lat"):
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and math.isfinite(v)
            if not (ok and 0.0 <= v <= REFLEX_OFFSET_MAX):
                raise BalanceError(
                    f"ReflexGains.{name} must lie in [0, {REFLEX_OFFSET_MAX:g}] m, got {v!r}"
                )
        for name in ("enabled", "on_reach"):
            if not isinstance(getattr(self, name), bool):
                raise BalanceError(f"ReflexGains.{name} must be a bool")


@dataclass(frozen=True)
class ReflexEvent:
    """One capture-step reflex: trigger time ``t`` [s], the swinging ``side`` and the time it
    lands ``t_land`` [s]."""

    t: float
    side: str
    t_land: float

    def describe(self) -> str:
        return (
            f"capture-step reflex at t={self.t:.2f} s: the {self.side} foot lands at "
            f"t={self.t_land:.2f} s as far as the DCM error asks (up to the reflex's reach)"
        )
