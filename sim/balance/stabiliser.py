"""Stabiliser: feedback into the IK targets of each gait sample (ankle, levelling, yaw, capture).

The world runs the legs in stiff position control, so only the feet relative to the commanded
COM reach the robot (``sim.physics.world``). The stabiliser therefore corrects the sample it
passes on: per foot an offset o_L, o_R and a COM offset o_c, all plan frame [m], added to the
planned positions. Definitions (plan frame, SI units; e the DCM error of
:mod:`sim.balance.estimate` rotated into the plan frame, ω = √(g/z_c)):

- **Capture step** (foot placement). With the ZMP on the plan, the LIP error dynamics
  ė = ω(e − Δp) give e(t_land) = e(t)·e^{ω(t_land − t)}. Landing the swing foot that much
  further than planned leaves the DCM where the plan has it *relative to the new support*, so
  the plan holds from there. During a swing the target offset is
  o_target = (1 − λ)·o_stance + clip(k_step·e·e^{ω(t_land − t)}), re-evaluated every tick until
  ``freeze`` of the swing has passed; the swing foot's offset moves from its lift-off value to
  o_target with the smoothstep 3u² − 2u³ of the swing progress u, so it lands on it with zero
  relative velocity. λ (``decay``) returns a fraction of the previous offset to the plan at every
  step, so the walk ends where it was asked to. The lateral part never brings the swing ankle
  closer than ``min_spacing`` to the stance ankle. The correction is clipped to the ellipse of
  semi-axes (``max_step_offset``, ``max_step_offset_lat``) in the stance sole's frame (sagittal,
  lateral); while a capture-step reflex runs (:mod:`sim.balance.reflex`: the flag is up, or
  the correction is beyond that ellipse) the reflex's wider ellipse holds instead (measured:
  15 cm sagittal lifted the sagittal push thresholds by 0.25–0.5 N s; more than 9 cm lateral
  lowered the lateral ones).
- **COM follows the support**. Joint angles depend only on the feet relative to the COM, so an
  offset common to the feet and the COM changes nothing. After a capture step the COM offset
  converges to the support's offset o_s (the stance foot's; in double support the lever-rule
  mix of both by where the plan's ZMP lies between the ankles) as the LIP's COM converges to its
  DCM: ȯ_c = ω (o_s − o_c) (discretised exactly, factor 1 − e^{−ω T_s}).
- **COM shift** (hip strategy, off by default). Δc = −k_com·e, clipped to ``max_com_shift``
  and rate-limited to ``max_com_rate``: it moves the COM back relative to the feet while the
  robot tips forward about its toe, but on undisturbed backward walks it pushed the COP out of
  the sole (COP inside 0.885 instead of 0.927 open loop), so the ankle carries that job.
- **Ankle damping** (ankle strategy). The sole (roll, pitch) relative to the upright torso is
  sent to the IK (``World.tick(foot_tilt=...)``). For the stance sole in single support, with d
  the ZMP offset (sagittal, lateral) in the support frame, pitch' = −k_ankle·d_sag,
  roll' = +k_ankle·d_lat (plus the release −tilt/``tilt_release``): a COP ahead of the plan
  turns the sole toe-up relative to the leg, which leans the body back over the foot and
  unloads the toe (damping control; the opposite sign fell within 1.1 s, measured; k 2.0
  kept the backward COP in the sole too but drifted the shipped ``tour`` off its legs until the
  session replanned every second, 1.0 walks it).
- **Landing levelling**. The swing sole's tilt goes to −k_level·(roll, pitch) of the measured
  torso (soft ``tilt_deadband``) over the first half of the swing, so a robot tipped by a push
  lands flat instead of on a sole edge; after landing it is released with ``tilt_release``.
  Its position is not levelled (measured, not shipped): a reflex swing placed in the measured
  world frame, Δ' = Rᵀ·(Δ − h_s ẑ) with Δ the commanded swing-minus-stance ankle vector, R
  the measured torso tilt (k·roll, k·pitch) about the stance sole's yaw and h_s the stance
  ankle's measured lift (8 cm at 2.04 s when the 3.75 N s late-left sagittal push tips the
  robot about its toe), asks the legs for more than they reach (3.75 N s sagittal at early
  left support: from 1.84 s on nearly every tick relaxed down to the plain sample): with
  survival tried at 1.75-5.25 N s in 0.5 N s steps, the largest surviving impulse rose at no
  phase and fell at most, e.g. sagittal early left support from 4.25 N s to 2.75 (k 1 or
  0.5), 2.25 (k 1 without h_s), 3.75 (k −0.5 without h_s), 2.25 with k halved first
  whenever the legs cannot reach (k 1; on every swing, not only a reflex's, also 2.25).
  Nor is its height (measured 2026-12-25, not shipped). After a lateral push towards the
  stance side (2.0 N s at early left support, feedback) the robot rolls 11° onto the stance
  sole's outer edge as one body, so the inner foot lands 2.3 cm above the ground and never
  carries load (0 N to 2.06 s); the plan hands the support over at 1.82 s and lifts the foot
  that still carries the robot, and the torso pitches forward 28° by 2.00 s. Lowering the
  landing sole by the measured shortfall (integrated, gain 0.5 per tick, 4 mm deadband, up to
  4 cm, from 70 % of the swing until it is loaded, then released over 0.3 s) loads it at
  1.84 s (89 N), but the outer foot's swing then strikes the ground as the body rolls on (194 N
  at 1.92 s), and the walk falls; raising a reflex swing ×1.5–4, also lifting a swing whose
  sole is measured low, or keeping the next swing's sole down until the landing one carries
  load did not save it (with the last, 1.75 N s fell too). Over the 16 bench phases the
  thresholds fell everywhere (sum 36.25 N s against 51.125; lateral stance-side phases 1.5 and
  2.125 N s against 1.75 and 2.625).
- **Yaw-slip compensation**. A sole lands at the stance sole's *measured* yaw plus the
  commanded yaw difference, so the swing sole's yaw offset becomes o_w = o_s − k_yaw·δ_s with
  δ_s the stance sole's measured − planned field yaw (soft ``yaw_deadband``), ramped with the
  same smoothstep and clipped to ``max_yaw_offset``: the next step takes back what the support
  foot slipped.
- **Path hold** (steering back onto the planned path). Every comparison above is relative to
  the measured support, so nothing sees the robot's *absolute* drift from the plan: on fast
  walks the soles twist a few degrees per stance, each step is taken from the twisted sole, and
  headings off by 1-3° for a few steps add up to 10-25 cm sideways over 4 m with the heading
  held on average (relative landings measured within 1.2 mm mean / 1.4 mm std sideways of their
  command; a common-mode offset of the feet and COM moves nothing under a body-relative IK).
  The swing sole is therefore steered, like a vehicle with a look-ahead D (``path_lookahead``):
  with e_⊥ the stance ankle's measured − planned position across its planned heading (plan
  frame: the measured ankle mapped back through the plan-to-field transform) and r_f the
  planned step along that heading, the yaw-slip compensation aims at the landing yaw error

      ψ* = −sign(r_f)·atan(e_⊥ / D), clipped to ``max_steer``,   o_w = o_s − k_yaw·soft(δ_s − ψ*)

  instead of 0, so the following steps head back towards the path: ė_⊥ ≈ −v·e_⊥/D, a time
  constant D/v (1.7 s at 0.6 m/s, D = 1 m). Only straight translation steps steer (not a turn
  in place, an arc step, whose heading is the plan's turn, or a step with |r_f| below
  ``min_step_forward``: a side step has no heading to steer with), and the last
  ``UNSTEERED_LAST`` planned steps land on the plan's heading, so a walk ends on it. ψ* is
  computed once per swing, at its start. Steering arc steps too made the `fast` search's start
  fall on the train course's tour.
  Measured (stabiliser on, physics; eight 3-5 m forward walks, lone and chained, end errors):
  T_st 0.165 s, ℓx 0.112 m, z_G 0.30 m 1.6-20.0 cm without, 0.5-9.7 cm with; the ``fast``
  preset 2.7-8.2 cm without, 1.5-7.0 cm with; D = 0.5 m oscillated (torso yaw rms 6-7°, up
  to 19.9 cm off), max_steer 8° was no better than 5°. The session does not use it unless
  a scenario's ``[balance]`` sets ``path_lookahead`` (app/scenario.py, ``SESSION_GAINS``): its
  plan follower already re-derives the walk
  from the measured pose, and the two together corrected twice (the physics slalom ended
  27 cm off and needed a correction walk; the optimiser's tours were up to 3 s slower). It is
  for walks without a follower: ``walk()``, the optimiser's walk items, the benches.

Numerically: in the kinematic world (zero error) every corrected sample equals the planned one
and the sole tilts stay below 1e-6 rad (tests/test_balance.py); on the physics acceptance walks
the flag stays low and every walk passes; 360° with 40° steps turns 364° instead of 253° and
backward 2 m keeps the COP in the sole in 100 % of single support instead of 92.7 %
(tests/test_balance_physics.py); push thresholds in ``playground bench balance``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from sim.balance.errors import BalanceError
from sim.balance.estimate import BalanceState
from sim.balance.reflex import ReflexEvent, ReflexGains
from sim.gait.engine import WalkEngine
from sim.gait.frames import wrap_angle
from sim.gait.segments import Nature, SegmentKind
from sim.gait.types import GaitSample
from sim.gravity import G as _G
from sim.reals import as_finite, show
from sim.sides import Support

#: A step whose planned yaw changes by more than this [rad] is an arc step: not steered.
STRAIGHT_STEP = math.radians(1.0)
#: The last planned steps of a walk are not steered, so that it ends on the plan's heading.
UNSTEERED_LAST = 3


#: The closed range of every numeric :class:`StabiliserGains` field (SI units: m, rad, s, or
#: none): defined once here, used by its check, scenario and preset files and search spaces.
GAIN_RANGES: dict[str, tuple[float, float]] = {
    "deadband": (0.0, 0.1),
    "k_step": (0.0, 3.0),
    "decay": (0.0, 1.0),
    "freeze": (0.0, 1.0),
    "max_step_offset": (0.0, 0.15),
    "max_step_offset_lat": (0.0, 0.15),
    "min_spacing": (0.0, 0.3),
    "k_com": (0.0, 3.0),
    "max_com_shift": (0.0, 0.05),
    "max_com_rate": (0.0, 5.0),
    "k_level": (0.0, 2.0),
    "tilt_deadband": (0.0, 0.3),
    "max_tilt": (0.0, 0.6),
    "tilt_release": (0.02, 5.0),
    "k_ankle": (0.0, 100.0),
    "k_yaw": (0.0, 1.5),
    "yaw_deadband": (0.0, 0.5),
    "max_yaw_offset": (0.0, 0.7),
    "path_lookahead": (0.0, 10.0),
    "max_steer": (0.0, 0.35),
    "min_step_forward": (0.0, 0.2),
}
#: The :class:`StabiliserGains` switches (bools: they cannot be searched).
GAIN_SWITCHES = ("capture_step", "com_shift")


@dataclass(frozen=True)
class StabiliserGains:
    """Gains and limits of :class:`Stabiliser` (see the module docstring for each symbol).

    ``deadband`` [m] DCM error the stabiliser leaves alone (soft threshold: the correction acts
    on e·max(0, 1 − deadband/|e|), so an undisturbed walk's DCM error, mostly below 7 mm, is
    left alone), ``k_step`` [-], ``decay`` λ [-], ``freeze`` [-] fraction of the
    swing after which the target is held, ``max_step_offset``/``max_step_offset_lat`` [m]
    sagittal/lateral semi-axes of the capture correction's clip, ``min_spacing`` [m] least
    lateral ankle distance of a capture step, ``k_com`` [-], ``max_com_shift`` [m],
    ``max_com_rate`` [m/s]; ``k_level`` [-] landing-levelling gain, ``tilt_deadband`` [rad]
    torso tilt it leaves alone (soft threshold per axis, like ``deadband``), ``max_tilt`` [rad]
    its limit, ``tilt_release`` [s] time constant of a planted sole's levelling back to 0;
    ``k_ankle`` [rad/(s m)] ankle damping of the stance sole (pitch rate −k·d_sag, roll rate
    +k·d_lat from the ZMP offset d, released with ``tilt_release``), ``k_yaw`` [-],
    ``yaw_deadband`` [rad], ``max_yaw_offset`` [rad] of the yaw-slip compensation;
    ``path_lookahead`` D [m] (0 switches the path hold off), ``max_steer`` [rad],
    ``min_step_forward`` [m] of the path hold; ``capture_step``/``com_shift`` switch those
    two parts. k_step 1.0 overshot (the sagittal 3.5 N s pushes that 0.5 survives fell with it).
    """

    deadband: float = 0.015
    k_step: float = 0.5
    decay: float = 0.3
    freeze: float = 0.8
    max_step_offset: float = 0.06
    max_step_offset_lat: float = 0.06
    min_spacing: float = 0.09
    k_com: float = 0.3
    max_com_shift: float = 0.02
    max_com_rate: float = 0.5
    capture_step: bool = True
    com_shift: bool = False
    k_level: float = 1.0
    tilt_deadband: float = math.radians(2.0)
    max_tilt: float = 0.35
    tilt_release: float = 0.3
    k_ankle: float = 1.0
    k_yaw: float = 1.0
    yaw_deadband: float = math.radians(3.0)
    max_yaw_offset: float = math.radians(20.0)
    path_lookahead: float = 1.0
    max_steer: float = math.radians(5.0)
    min_step_forward: float = 0.02

    def __post_init__(self) -> None:
        for name, (lo, hi) in GAIN_RANGES.items():
            raw = getattr(self, name)
            v = as_finite(raw)  # a bool is no gain
            if v is None or not lo <= v <= hi:
                raise BalanceError(
                    f"StabiliserGains.{name} must lie in [{lo}, {hi}], got {show(raw)}"
                )
        for name in GAIN_SWITCHES:
            if not isinstance(getattr(self, name), bool):
                raise BalanceError(f"StabiliserGains.{name} must be a bool")


def _smoothstep(u: float) -> float:
    u = min(1.0, max(0.0, u))
    return u * u * (3.0 - 2.0 * u)


def _ellipse_radius(vx: float, vy: float, yaw: float, limits: tuple[float, float]) -> float:
    """Where (vx, vy) (plan frame) lies in the ellipse of semi-axes ``limits`` (sagittal,
    lateral) [m] > 0 of the frame with heading ``yaw`` [rad]: 1 on it, below 1 inside."""
    c, s = math.cos(yaw), math.sin(yaw)
    x, y = c * vx + s * vy, -s * vx + c * vy
    return math.hypot(x / limits[0], y / limits[1])


def _clip_ellipse(
    vx: float, vy: float, yaw: float, limits: tuple[float, float]
) -> tuple[float, float]:
    """(vx, vy) (plan frame) scaled into the ellipse of semi-axes ``limits`` (sagittal,
    lateral) [m] of the frame with heading ``yaw`` [rad]."""
    if limits[0] <= 0.0 or limits[1] <= 0.0:
        return 0.0 * vx, 0.0 * vy
    r = _ellipse_radius(vx, vy, yaw, limits)
    return (vx, vy) if r <= 1.0 else (vx / r, vy / r)


def _clip_norm(vx: float, vy: float, limit: float) -> tuple[float, float]:
    n = math.hypot(vx, vy)
    return (vx, vy) if n <= limit or n == 0.0 else (vx * (limit / n), vy * (limit / n))


def _towards(a: np.ndarray, b: np.ndarray, s: float) -> tuple[float, float]:
    """a + s·(b − a) of two (2,) vectors."""
    (a0, a1), (b0, b1) = a.tolist(), b.tolist()
    return a0 + s * (b0 - a0), a1 + s * (b1 - a1)


def _lever(a: tuple[float, ...], b: tuple[float, ...], p: tuple[float, ...]) -> float:
    """Where ``p`` lies along the segment a → b (x, y): the clipped projection λ ∈ [0, 1]."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    lam = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / max(dx * dx + dy * dy, 1e-12)
    return min(max(lam, 0.0), 1.0)


class Stabiliser:
    """Applies :class:`StabiliserGains` feedback to gait samples (see the module docstring)."""

    def __init__(
        self,
        gains: StabiliserGains,
        com_height: float,
        sample_time: float,
        reflex: ReflexGains | None = None,
    ) -> None:
        self.gains = gains
        self.reflex_gains = reflex if reflex is not None else ReflexGains(enabled=False)
        self.omega = math.sqrt(_G / com_height)
        self._follow = 1.0 - math.exp(-self.omega * sample_time)
        self._release = math.exp(-sample_time / gains.tilt_release)
        self._dt = sample_time
        self.reset()

    def reset(self) -> None:
        self.yaw_offset = np.zeros(2)
        self._yaw_start = 0.0
        self._yaw_target = 0.0
        self._steer_heading = 0.0
        self.tilt = np.zeros((2, 2))
        self._tilt_start = np.zeros(2)
        self._tilt_target = np.zeros(2)
        self.feet_offset = np.zeros((2, 2))
        self.com_offset = np.zeros(2)
        self.com_shift = np.zeros(2)
        self._swing_key: tuple[str, float] | None = None
        self._swing_start = np.zeros(2)
        self._swing_target = np.zeros(2)
        #: the swing (side, start time) the running capture-step reflex belongs to, if any,
        #: and every reflex so far
        self._reflex: tuple[str, float] | None = None
        self.reflexes: list[ReflexEvent] = []

    def _capture_target(
        self, sample: GaitSample, seg, k: int, e: tuple[float, float], t_left: float
    ) -> np.ndarray:
        g = self.gains
        stance = 1 - k
        ox, oy = self.feet_offset[stance].tolist()
        bx, by = (1.0 - g.decay) * ox, (1.0 - g.decay) * oy
        stance_foot = (sample.left_foot, sample.right_foot)[stance].tolist()
        yaw = stance_foot[3]
        rg = self.reflex_gains
        reflex = self._reflex is not None
        limits = (
            (rg.max_step_offset, rg.max_step_offset_lat)
            if reflex
            else (g.max_step_offset, g.max_step_offset_lat)
        )
        if g.capture_step:
            kg = self._asked_gain(t_left)
            cx, cy = _clip_ellipse(kg * e[0], kg * e[1], yaw, limits)
        else:
            cx, cy = 0.0 * e[0], 0.0 * e[1]
        tx, ty = bx + cx, by + cy
        # lateral: keep the swing ankle at least min_spacing from the stance ankle
        swing_land = (seg.left1, seg.right1)[k]
        lx, ly = float(swing_land[0]) + tx, float(swing_land[1]) + ty
        sx, sy = stance_foot[0] + ox, stance_foot[1] + oy
        latx, laty = -math.sin(yaw), math.cos(yaw)
        side = 1.0 if k == 0 else -1.0  # the left foot lies on the +lat side of the right
        d = side * ((lx - sx) * latx + (ly - sy) * laty)
        if d < g.min_spacing:
            push = side * (g.min_spacing - d)
            tx, ty = tx + push * latx, ty + push * laty
        b = math.hypot(bx, by)
        return np.array(_clip_ellipse(tx, ty, yaw, (limits[0] + b, limits[1] + b)))

    def _asked_gain(self, t_left: float) -> float:
        """k_step·e^{ω t_left}: the capture correction per metre of DCM error of a swing that
        lands in ``t_left`` [s] (module docstring, "Capture step")."""
        return self.gains.k_step * math.exp(self.omega * max(0.0, t_left))

    def _beyond_reach(
        self, sample: GaitSample, k: int, e: tuple[float, float], t_left: float
    ) -> bool:
        """Does the capture correction k_step·e·e^{ω t_left} lie outside the ordinary step's
        ellipse, in the stance sole's frame (reflex module, "Trigger")?"""
        g = self.gains
        limits = (g.max_step_offset, g.max_step_offset_lat)
        if not g.capture_step or limits[0] <= 0.0 or limits[1] <= 0.0:
            return False
        kg = self._asked_gain(t_left)
        yaw = float((sample.left_foot, sample.right_foot)[1 - k][3])
        return _ellipse_radius(kg * e[0], kg * e[1], yaw, limits) > 1.0

    def _maybe_reflex(self, sample: GaitSample, seg) -> None:
        """Start the capture-step reflex of this swing (reflex module)."""
        t_land = seg.t0 + seg.T
        if t_land - sample.t <= 2.0 * self._dt:
            return  # it lands now anyway
        self._reflex = (seg.swing, seg.t0)
        self.reflexes.append(ReflexEvent(sample.t, seg.swing, t_land))

    def command(
        self,
        sample: GaitSample,
        engine: WalkEngine,
        state: BalanceState | None,
        flag: bool = False,
    ):
        """The corrected sample to send to the world (``state``: the last estimate or None;
        ``flag``: the loss-of-balance flag, which starts the capture-step reflex)."""
        # plain floats on the (2,) vectors: the element-wise operations are numpy's own, the
        # norms and dot products written out (within 1e-12 of numpy's, tests/test_balance.py)
        g = self.gains
        ex, ey = state.dcm_error_plan.tolist() if state is not None else (0.0, 0.0)
        if not (math.isfinite(ex) and math.isfinite(ey)):
            ex, ey = 0.0, 0.0
        n = math.hypot(ex, ey)
        if n > 0.0:
            f = max(0.0, 1.0 - g.deadband / n)
            ex, ey = ex * f, ey * f
        seg = engine.segment
        if seg is not None and seg.swing is not None and seg.kind is SegmentKind.LIP:
            k = seg.swing.index
            key = (seg.swing, seg.t0)
            u = (sample.t - seg.t0) / seg.T
            if self._swing_key != key:
                self._swing_key = key
                self._swing_start = self.feet_offset[k].copy()
                self._swing_target = self._swing_start.copy()
                self._tilt_start = self.tilt[k].copy()
                self._tilt_target = self._tilt_start.copy()
                self._yaw_start = self._yaw_target = float(self.yaw_offset[k])
                self._steer_heading = self._steer(state, 1 - k, sample, seg, engine)
            if self._reflex is not None and self._reflex != key:
                self._reflex = None
            t_land = seg.t0 + seg.T
            rg = self.reflex_gains
            if rg.enabled and self._reflex is None:
                if flag or (
                    rg.on_reach and self._beyond_reach(sample, k, (ex, ey), t_land - sample.t)
                ):
                    self._maybe_reflex(sample, seg)
            if u <= g.freeze:
                self._tilt_target = self._level(state)
                self._yaw_target = self._yaw_compensation(state, 1 - k)
                self._swing_target = self._capture_target(
                    sample, seg, k, (ex, ey), t_land - sample.t
                )
            s = _smoothstep(u)
            self.feet_offset[k] = _towards(self._swing_start, self._swing_target, s)
            self.yaw_offset[k] = self._yaw_start + s * (self._yaw_target - self._yaw_start)
            s_t = _smoothstep(2.0 * u)  # level early: the sole must be flat before it lands
            self.tilt[k] = _towards(self._tilt_start, self._tilt_target, s_t)
            self.tilt[1 - k] *= self._release
            self._ankle(state, 1 - k)
        else:
            self._reflex = None
            self.tilt *= self._release
        # COM follows the support's offset
        (l0, l1), (r0, r1) = self.feet_offset.tolist()
        if sample.support == Support.DOUBLE:
            lam = _lever(
                sample.left_foot.tolist(), sample.right_foot.tolist(), sample.zmp_lip.tolist()
            )
            sx, sy = (1.0 - lam) * l0 + lam * r0, (1.0 - lam) * l1 + lam * r1
        else:
            sx, sy = (l0, l1) if sample.support == Support.LEFT else (r0, r1)
        cx, cy = self.com_offset.tolist()
        fo = self._follow
        self.com_offset = np.array((cx + fo * (sx - cx), cy + fo * (sy - cy)))
        if g.com_shift:
            wx, wy = _clip_norm(-g.k_com * ex, -g.k_com * ey, g.max_com_shift)
        else:
            wx, wy = 0.0, 0.0
        hx, hy = self.com_shift.tolist()
        dx, dy = _clip_norm(wx - hx, wy - hy, g.max_com_rate * self._dt)
        self.com_shift = np.array((hx + dx, hy + dy))
        return self._apply(sample)

    def _ankle(self, state: BalanceState | None, stance: int) -> None:
        """Damping control of the stance sole: yield to the torque the plan did not ask for."""
        k = self.gains.k_ankle
        if k == 0.0 or state is None:
            return
        d_sag, d_lat = state.zmp_offset.tolist()
        if not (math.isfinite(d_sag) and math.isfinite(d_lat)):
            return
        lim, dt = self.gains.max_tilt, self._dt
        roll, pitch = self.tilt[stance].tolist()
        self.tilt[stance] = (
            min(max(roll + (k * d_lat) * dt, -lim), lim),
            min(max(pitch + (-k * d_sag) * dt, -lim), lim),
        )

    def _yaw_compensation(self, state: BalanceState | None, stance: int) -> float:
        """Swing-sole yaw offset [rad] that lands it at its planned field yaw (module docstring).

        The swing sole lands at the stance sole's measured yaw plus the commanded difference,
        so o_w = o_s − k·δ_s with δ_s the stance sole's measured − planned yaw (soft deadband).
        """
        g = self.gains
        if state is None or not math.isfinite(float(state.foot_yaw_error[stance])):
            return float(self.yaw_offset[stance])
        d = float(state.foot_yaw_error[stance]) - self._steer_heading
        soft = math.copysign(max(0.0, abs(d) - g.yaw_deadband), d)
        o = float(self.yaw_offset[stance]) - g.k_yaw * soft
        return max(-g.max_yaw_offset, min(g.max_yaw_offset, o))

    def _steer(
        self, state: BalanceState | None, stance: int, sample: GaitSample, seg, engine: WalkEngine
    ) -> float:
        """Heading [rad] the swing sole should land at, relative to its plan, to steer the
        robot back onto the planned path (module docstring, "Path hold"); once per swing."""
        g = self.gains
        if g.path_lookahead <= 0.0 or seg.nature is not Nature.TRANSLATE or state is None:
            return 0.0
        if len(engine.planned_footsteps) <= UNSTEERED_LAST:
            return 0.0  # the last steps land on the plan's heading
        ex, ey = state.foot_position_error[stance].tolist()
        q_s = (sample.left_foot, sample.right_foot)[stance].tolist()
        q_w = (seg.left1, seg.right1)[1 - stance]
        c, s = math.cos(q_s[3]), math.sin(q_s[3])
        rf = c * (float(q_w[0]) - q_s[0]) + s * (float(q_w[1]) - q_s[1])
        lat = -s * ex + c * ey
        if abs(rf) < g.min_step_forward or not math.isfinite(lat):
            return 0.0
        if abs(wrap_angle(float(q_w[2]) - q_s[3])) > STRAIGHT_STEP:
            return 0.0  # an arc step: its heading is the plan's turn
        steer = -math.atan2(lat, g.path_lookahead) * math.copysign(1.0, rf)
        return max(-g.max_steer, min(g.max_steer, steer))

    def _level(self, state: BalanceState | None) -> np.ndarray:
        """Sole (roll, pitch) that lands level under the measured torso tilt: −k·tilt."""
        if state is None:
            return np.zeros(2)
        tilt = state.torso_tilt.tolist()
        if not all(math.isfinite(v) for v in tilt):
            return np.zeros(2)
        g = self.gains
        out = []
        for v in tilt:  # soft deadband: sign(v)·max(0, |v| − deadband)
            soft = math.copysign(max(0.0, abs(v) - g.tilt_deadband), v) if v != 0.0 else 0.0
            out.append(min(max(-g.k_level * soft, -g.max_tilt), g.max_tilt))
        return np.array(out)

    def relax(self, sample: GaitSample) -> GaitSample:
        """Halve every offset (the legs could not reach the last correction) and re-apply."""
        self.feet_offset *= 0.5
        self.com_offset *= 0.5
        self.com_shift *= 0.5
        self._swing_target *= 0.5
        self._swing_start *= 0.5
        self.tilt *= 0.5
        self.yaw_offset *= 0.5
        self._yaw_start *= 0.5
        self._yaw_target *= 0.5
        return self._apply(sample)

    def _apply(self, sample: GaitSample) -> GaitSample:
        (o0, o1), (o2, o3) = self.feet_offset.tolist()
        y0, y1 = self.yaw_offset.tolist()
        (cx, cy), (hx, hy) = self.com_offset.tolist(), self.com_shift.tolist()
        dx, dy = cx + hx, cy + hy
        lx, ly, lz, lyaw = sample.left_foot.tolist()
        rx, ry, rz, ryaw = sample.right_foot.tolist()
        com = sample.com.tolist()
        return replace(
            sample,
            com=np.array((com[0] + dx, com[1] + dy, *com[2:])),
            left_foot=np.array((lx + o0, ly + o1, lz, lyaw + y0)),
            right_foot=np.array((rx + o2, ry + o3, rz, ryaw + y1)),
        )
