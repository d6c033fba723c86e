"""Balance bench: push-survival thresholds open loop vs feedback, turn and speed with feedback.

``python -m sim.balance.bench [--out DIR] [--quick]`` or ``playground bench balance``. Prints
tables and writes ``balance_bench.json``.

Push survival. A 2 m forward walk with the paper's parameters is pushed at the torso for
``PUSH_DURATION`` in one direction (sagittal ±x, lateral ±y) at one of four phases: early
(25 %) and late (75 %) of a single-support phase of each foot, the first of each after
``PHASE_AFTER`` s (steady walking). A walk *survives* when it does not fall and ends within
10 cm of its goal. The threshold is the largest surviving impulse [N s] found by bisection on
[0, ``IMPULSE_MAX``] (``BISECTIONS`` halvings: resolution IMPULSE_MAX / 2^BISECTIONS), open
loop (estimate only) and with the stabiliser's default gains. Survival need not be monotone in
the impulse; the bisection reports the edge it converges to.

Capture bound of a push towards the stance side. In single support a lateral push towards the
stance foot's side cannot be caught by a step (the swing foot cannot cross over: the leg IK
puts its ankle at most 5.2 cm across the torso's midline, HipYawPitch at its limit, where a
crossing foot needs a + 8 cm = 13 cm; tests/test_robot_kinematics.py): the DCM must
stay on the inner side of the stance sole's outer edge e, the farthest the ZMP p can go. With
an external force F on the COM the LIP gives ξ̇ = ω(ξ − p) + F/(mω) (m the model's mass,
ω = √(g/z_c)); with p = e from the push's start (the best the ankle can do) and F = J/D for
D s, ξ(D) − e = (ξ_0 − e)·e^{ωD} + J·(e^{ωD} − 1)/(mω²D), so the walk can survive only if
J ≤ J* = m·ω·(e − ξ_0)·ωD/(1 − e^{−ωD}) (after the push ξ̇ = ω(ξ − e) keeps ξ on its side),
ξ_0 the plan's DCM at the push along the push direction and e the sole's support function in
that direction. J* ignores angular momentum (the rigid upper body's roll changes ξ by millimetres:
I·Δθ·ω/(m g) ≈ 0.05 kg m²·0.3 rad·5.5 s⁻¹/51 N ≈ 2 mm). ``capture_bound`` computes it from the
kinematic plan; it is None for the other pushes (a step can catch them).

The push's own moment, also left out, makes J* and J₂ (below) generous. The push acts at the
torso's COM (``PUSH_POINT``), h = 9.1 cm above the whole-body COM (standing, measured on the
folded model: 0.351 and 0.260 m up), so an impulse J also gives the robot the angular momentum
L = J·h about its COM. The legs are position controlled, so the push cannot move the COM
relative to the feet at once: it tips the whole robot about its sole edge (traced: 4.25 N s
sagittal at early left support pitched the torso 12° in 70 ms and 43° by the capture step's
landing, and the stance foot slid 9 cm back; 2.0 N s lateral at early left support rolled it
11° by the inner foot's landing). To stand again the ground must take L back, through a CMP
behind the ZMP, which moves the DCM on by up to ω·L/(m g) where the impulse itself moves it by
J/(m ω): a share h·ω²/g = h/z_c = 0.29 of the push on top (z_c = 0.32 m), the whole share if
L is taken back at once, less the later it is (weighted by e^{−ωt}). The LIP bounds may
therefore lie up to 1/(1 + 0.29) = 0.78 lower: J* 2.29 → 1.78 and 3.20 → 2.49 N s, J₂ 3.38 →
2.63 and 4.29 → 3.34 N s for the two left-support lateral phases, the last below that phase's
goal of 3.5 N s.

Two-step bound J₂ ≥ J* (``two_step_bound``). J* keeps the stance foot; the robot could instead
put the swinging (inner) foot down and step the stance (outer) foot out. Bounded generously:
the inner foot lands the instant the push ends, at its planned foothold, and the outer foot
lifts at once and lands ``TWO_STEP_SWING`` s later (0.10 s; the fastest gait here steps in
0.165 s) up to ``TWO_STEP_REACH`` m further out (0.15 m, the reflex's largest offset). With
δ = ξ(D) − e the DCM beyond the edge after the push, linear in J: δ = (J − J*)·(e^{ωD} − 1)/(mω²D).
While the outer foot swings the ZMP can go no further than the inner sole's edge e − W (W
[m] between the two edges along the push), so ξ(T_s) − (e − W) = (δ + W)·e^{ωT_s}; the outer
sole's new edge e + R must reach it: δ ≤ δ₂ = (R + W)·e^{−ωT_s} − W, and
J₂ = J* + max(0, δ₂)·mω²D/(e^{ωD} − 1). With the paper's gait (W = 0.10 m, ω = 5.54 s⁻¹)
δ₂ = 4.4 cm, J₂ = J* + 1.09 N s; at T_s 0.12 s J* + 0.71, at 0.15 s J* + 0.22 N s. A goal above
J₂ cannot be met by any reaction that does not cross its legs; one between J* and J₂ needs that
two-step capture (not built: it needs the engine to re-plan from an early touchdown, see
:mod:`sim.balance.reflex`).

Detection lead (``detection_leads``). The issue asks the loss-of-balance flag to rise at least
``LEAD_GOAL`` (0.2 s) before an open-loop fall caused by a push. The bench pushes the same 2 m
walk open loop for ``PUSH_DURATION`` at ``LEAD_INSTANTS`` instants spread evenly over a whole
step of each foot (from 0.05 s before early left support), in ±x and ±y, at ``LEAD_IMPULSES``,
and reports for every walk that falls the first flag after the push and the lead t_fall −
t_flag. A push starts with the first tick at or after its time (:func:`sim.physics.walk.walk`)
and shows first in that tick's measurement, T_s later: no flag can come sooner, so each short
lead is printed with the bound t_fall − t_first (measured: for the 6 N s falls 0.21-0.25 s after
the push, 0.18-0.22 s; that first measurement shows the push only as a required ZMP still inside
the soles or at most 2.4 mm outside, where walks that stand reach 19 mm:
sim/balance/detector.py).

Twisting torque of the support foot. From the ankle-roll force-torque sensor
(:meth:`sim.physics.world.World.foot_wrenches`: force F and moment M the leg exerts on the foot
about the ankle a, field frame), the yaw torque the ground must supply about the vertical
through the sole's COP c is τ = −(M_z + ((a − c) × F)_z) (quasi-static foot: its yaw inertia and
weight add nothing about z). Friction can supply at most μ·N·r with N the sole's normal force,
μ = 1 (``WorldConfig.friction``; Bullet's product of the two surfaces' μ) and r = 47.8 mm the
mean distance of the 16 × 8 cm sole from its centre (uniform pressure). ``TwistProbe`` records
|τ|/(μ N r) in every single-support tick; above 1 the foot must spin.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sim.balance.controller import BalanceController, balance_controller
from sim.balance.detector import DetectorConfig
from sim.balance.reflex import REFLEX_OFFSET_MAX, ReflexGains
from sim.gait.frames import relative
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Translate
from sim.gravity import G
from sim.physics.client import WorldConfig
from sim.physics.geometry import sole_corners
from sim.physics.walk import WalkResult, is_single_support, walk
from sim.physics.world import NAO_GAIT, Mode, Push, World
from sim.robot.model import NAO, NAO_LIP_HEIGHT, SOLE_SIZE
from sim.sides import SIDES, Support

PAPER = NAO_GAIT
PUSH_DURATION = 0.05
PHASE_AFTER = 1.5
IMPULSE_MAX = 8.0
BISECTIONS = 6
#: The issue's push goal: feedback survives at least this multiple of the open-loop threshold.
GOAL_RATIO = 2.0
#: The outer foot's step of the two-step bound (module docstring): swing time [s], reach [m].
TWO_STEP_SWING = 0.10
TWO_STEP_REACH = REFLEX_OFFSET_MAX
DIRECTIONS = {
    "sagittal +x": (1.0, 0.0),
    "sagittal -x": (-1.0, 0.0),
    "lateral +y": (0.0, 1.0),
    "lateral -y": (0.0, -1.0),
}
WALK = Translate(2.0)
#: The detection sweep (module docstring, "Detection lead"): push instants over a step of each
#: foot, impulses [N s], the lead the issue asks for [s].
LEAD_INSTANTS = 8
LEAD_IMPULSES = (2.5, 3.5, 4.5, 6.0)
LEAD_GOAL = 0.2
LEAD_DIRECTIONS = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))


#: The bench's modes: estimate only (open loop), and the stabiliser with the capture-step reflex
#: (:func:`sim.balance.controller.balance_controller`'s ``feedback``).
MODES = {"open loop": False, "feedback": True}


#: Mean distance [m] of the sole (uniform pressure) from its centre: r of μ·N·r.
_GX, _GY = np.meshgrid(
    np.linspace(-0.5, 0.5, 161) * SOLE_SIZE[0], np.linspace(-0.5, 0.5, 81) * SOLE_SIZE[1]
)
SOLE_TWIST_RADIUS = float(np.mean(np.hypot(_GX, _GY)))
FRICTION = WorldConfig().friction ** 2


class TwistProbe(BalanceController):
    """A balance controller that also records the support foot's twisting torque against
    μ·N·r in every single-support tick (module docstring)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.ratios: list[float] = []

    def observe(self, sample, m, world) -> None:
        super().observe(sample, m, world)
        wrench = world.foot_wrenches()
        if not is_single_support(sample):
            return
        k = sample.support.side.index
        cop, n = (m.cop_left, m.cop_right)[k], (m.force_left, m.force_right)[k]
        if not (np.all(np.isfinite(cop)) and n > 1.0):
            return
        f, mo = wrench[k, :3], wrench[k, 3:]
        d = m.feet[k, :2] - cop
        tau = -(mo[2] + d[0] * f[1] - d[1] * f[0])
        self.ratios.append(abs(float(tau)) / (FRICTION * n * SOLE_TWIST_RADIUS))


@dataclass(frozen=True)
class Threshold:
    """Largest surviving impulse [N s] for one direction and phase, open loop and feedback;
    ``bound`` the capture bound J* [N s] and ``two_step`` the two-step bound J₂ [N s] of a push
    towards the stance side (else None)."""

    direction: str
    phase: str
    t_push: float
    open_loop: float
    feedback: float
    bound: float | None = None
    two_step: float | None = None

    @property
    def verdict(self) -> str:
        """Against the issue's goal (feedback ≥ 2 × open loop): "met", "short", or "bounded"
        when even the bound lies below 2 × open loop — J₂ where known, else J* (no reaction
        without a crossing step can survive the impulse the goal asks for, module docstring)."""
        goal = GOAL_RATIO * self.open_loop
        if self.feedback >= goal:
            return "met"
        limit = self.two_step if self.two_step is not None else self.bound
        if limit is not None and limit < goal:
            return "bounded"
        return "short"


@lru_cache(maxsize=8)
def _plan(params: GaitParams) -> WalkResult:
    """The bench's 2 m walk in the kinematic world: the plan every push time and bound is read
    from (the same for every call with the same gait)."""
    return walk([WALK], mode=Mode.KINEMATIC, params=params)


def capture_bound(
    direction: tuple[float, float], t_push: float, params: GaitParams = PAPER
) -> float | None:
    """J* [N s] of a push towards the stance side at ``t_push`` (module docstring), else None."""
    r = _plan(params)
    s = next(s for s in r.samples if s.t >= t_push - 1e-9)
    if s.support.side is None:
        return None
    feet = (s.left_foot, s.right_foot)
    k = s.support.side.index
    d = np.array(direction, dtype=float) / float(np.hypot(*direction))
    outward = np.array(feet[k][:2]) - np.array(feet[1 - k][:2])
    yaw = float(feet[k][3])
    lat = np.array([-math.sin(yaw), math.cos(yaw)])
    if abs(float(np.dot(d, lat))) < 0.99 or float(np.dot(d, outward)) <= 0.0:
        return None  # not a lateral push towards the stance side
    w = math.sqrt(G / params.com_height)
    xi0 = float(np.dot(s.com[:2] + s.com_vel[:2] / w, d))
    edge = float(np.max(sole_corners(feet[k][0], feet[k][1], yaw) @ d))
    wd = w * PUSH_DURATION
    return NAO.total_mass * w * (edge - xi0) * wd / (1.0 - math.exp(-wd))


def two_step_bound(
    direction: tuple[float, float],
    t_push: float,
    params: GaitParams = PAPER,
    *,
    swing_time: float | None = None,
    reach: float | None = None,
) -> float | None:
    """J₂ [N s] (module docstring, "Two-step bound") of a push towards the stance side at
    ``t_push``, else None; ``swing_time`` [s] and ``reach`` [m] of the outer foot's step
    default to ``TWO_STEP_SWING`` and ``TWO_STEP_REACH``."""
    j_star = capture_bound(direction, t_push, params)
    if j_star is None:
        return None
    ts = TWO_STEP_SWING if swing_time is None else swing_time
    rr = TWO_STEP_REACH if reach is None else reach
    r = _plan(params)
    k0 = next(i for i, s in enumerate(r.samples) if s.t >= t_push - 1e-9)
    stance = r.samples[k0].support
    land = next(s for s in r.samples[k0:] if s.support != stance)  # the inner foot is down
    inner = land.right_foot if stance == Support.LEFT else land.left_foot
    outer = land.left_foot if stance == Support.LEFT else land.right_foot
    d = np.array(direction, dtype=float) / float(np.hypot(*direction))
    edge = float(np.max(sole_corners(outer[0], outer[1], float(outer[3])) @ d))
    inner_edge = float(np.max(sole_corners(inner[0], inner[1], float(inner[3])) @ d))
    w_gap = edge - inner_edge
    w = math.sqrt(G / params.com_height)
    delta = max(0.0, (rr + w_gap) * math.exp(-w * ts) - w_gap)
    m, dur = NAO.total_mass, PUSH_DURATION
    return j_star + delta * m * w * w * dur / (math.exp(w * dur) - 1.0)


def push_times(params: GaitParams = PAPER) -> dict[str, float]:
    """Push start times [s] of the four phases (module docstring), from the kinematic plan."""
    r = _plan(params)
    out: dict[str, float] = {}
    for side in SIDES:
        swing = side.other.index  # index of the swinging foot in (left, right)
        flags = [
            s.support == side and (s.left_foot, s.right_foot)[swing][2] > 0.0 for s in r.samples
        ]
        k0 = next(
            k
            for k in range(1, len(flags))
            if flags[k] and not flags[k - 1] and r.samples[k].t >= PHASE_AFTER
        )
        k1 = k0
        while k1 + 1 < len(flags) and flags[k1 + 1]:
            k1 += 1
        # sample times are the end of each tick: the phase runs from t(k0) - T_s to t(k1)
        start = r.samples[k0].t - params.sample_time
        length = r.samples[k1].t - start
        out[f"early {side} support"] = round(start + 0.25 * length, 6)
        out[f"late {side} support"] = round(start + 0.75 * length, 6)
    return out


def bench_push(impulse: float, direction: tuple[float, float], t_push: float) -> Push:
    """The bench's push: ``impulse`` [N s] over ``PUSH_DURATION`` along the unit ``direction``
    (x, y) of the field from ``t_push`` [s]."""
    f = impulse / PUSH_DURATION
    return Push(t_push, (f * direction[0], f * direction[1], 0.0), PUSH_DURATION)


def survives(
    impulse: float,
    direction: tuple[float, float],
    t_push: float,
    feedback: bool,
    *,
    reflex: ReflexGains | None = None,
    detector: DetectorConfig | None = None,
) -> bool:
    """Does the pushed 2 m walk stay up and reach its goal (within 10 cm)? (``reflex`` and
    ``detector``: the feedback's reflex and detector settings, default ``ReflexGains()`` and
    ``DetectorConfig()``.)

    A push moves the robot off its plan; like the session's path-level loop, a walk that stands
    more than 10 cm off gets one correction walk from its measured pose to the goal
    (:func:`correction`), on the same world, with the same controller.
    """
    if impulse <= 0.0:
        return True
    push = bench_push(impulse, direction, t_push)
    with World(PAPER) as w:
        c = balance_controller(PAPER, feedback, reflex=reflex, detector=detector)
        r = walk([WALK], params=PAPER, world=w, controller=c, pushes=[push])
        if r.fell:
            return False
        if r.position_error <= 0.10:
            return True
        c.reset()
        fix = walk(
            correction(r.final_pose, r.target), params=PAPER, world=w, controller=c, reset=False
        )
        here = w.measure_pose()
    return not fix.fell and float(np.hypot(*(here[:2] - r.target[:2]))) <= 0.10


def correction(pose: np.ndarray, target: np.ndarray) -> list:
    """Requests from ``pose`` to ``target`` (x, y, yaw): a straight walk, then a turn."""
    dx, dy, dyaw = relative(tuple(pose), tuple(target))
    reqs: list = [Translate(dx, dy)]
    if abs(dyaw) > math.radians(2.0):
        reqs.append(Rotate(dyaw))
    return reqs


def threshold(direction: tuple[float, float], t_push: float, feedback: bool) -> float:
    lo, hi = 0.0, IMPULSE_MAX
    if survives(hi, direction, t_push, feedback):
        return hi
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if survives(mid, direction, t_push, feedback) else (lo, mid)
    return lo


def _turn_and_speed() -> list[dict]:
    """360° with the paper's 40° steps, the fastest open-loop forward set and the fastest
    hand-picked set with feedback (T_st 0.20 s, ℓx 0.12 m; 0.16/0.10, 0.14/0.08, 0.19/0.115,
    0.20/0.125 and 0.22/0.135 are out of the legs' reach, 0.16/0.09, 0.17/0.095, 0.19/0.11,
    0.21/0.125 and 0.22/0.13 walk 0.49–0.52 m/s and end 6.5–18 cm off), both ways; and the two
    fastest sets at the lower walk height 0.24 m (``GaitParams.walk_height``: more knee bend,
    longer reach) that end within 5 cm: ℓx 0.12 m with z_G 0.30 m, T1 0.16 s at T_st 0.17 s and
    at 0.18 s. Of the 24 sets T_st 0.17–0.20 s × ℓx 0.11–0.13 m × z_G 0.30/0.32 m (walk height
    0.24 m, T1 0.16 s, feedback) these two are the only ones at ≥ 0.55 m/s within 5 cm; the others
    walk 0.36–0.70 m/s and end 4.5–63 cm off or fall (ℓx 0.13 m at T_st 0.17–0.18 s): the end
    error of fast walks is sideways drift that changes with small changes of the gait.

    The real-time factors divide the simulated time of every tick run (the walk and its
    settling) by the time :func:`walk` takes on a world built beforehand: building one
    (PyBullet connect, URDF load) is a set-up cost, paid once per world, not per tick."""
    rows = []
    fast = GaitParams(com_height=NAO_LIP_HEIGHT, step_time=0.20, max_step_x=0.11)
    faster = GaitParams(com_height=NAO_LIP_HEIGHT, step_time=0.20, max_step_x=0.12)
    low_t17 = GaitParams(
        com_height=0.30, step_time=0.17, max_step_x=0.12, phase1_time=0.16, walk_height=0.24
    )
    low_t18 = GaitParams(
        com_height=0.30, step_time=0.18, max_step_x=0.12, phase1_time=0.16, walk_height=0.24
    )
    quick_turn = GaitParams(com_height=NAO_LIP_HEIGHT, turn_step_time=0.14)
    # the torso held at the feet's mean yaw (before sim/gait/segments.py "Torso yaw")
    mean_torso = WorldConfig(steady_torso_yaw=False)
    for label, req, prm, cfg in (
        ("360 deg turn, 40 deg steps, T_st 0.18", Rotate(2.0 * math.pi), PAPER, None),
        ("  the same, torso at the feet's mean", Rotate(2.0 * math.pi), PAPER, mean_torso),
        ("360 deg turn, 40 deg steps, T_st 0.14", Rotate(2.0 * math.pi), quick_turn, None),
        ("4 m forward, T_st 0.20, lx 0.11", Translate(4.0), fast, None),
        ("4 m forward, T_st 0.20, lx 0.12", Translate(4.0), faster, None),
        ("4 m fwd, walk 0.24, T_st 0.17, lx 0.12", Translate(4.0), low_t17, None),
        ("4 m fwd, walk 0.24, T_st 0.18, lx 0.12", Translate(4.0), low_t18, None),
    ):
        for mode, feedback in MODES.items():
            c = balance_controller(prm, feedback, TwistProbe)
            with World(prm, config=cfg) as world:  # set-up (connect, URDF) once: not timed
                t0, c0 = time.perf_counter(), time.process_time()
                r = walk([req], params=prm, world=world, controller=c)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                simulated = world.time  # every tick run: the walk and its settling
            s = c.summary()
            yaws = np.unwrap([m.pose[2] for m in r.measurements])
            turned = float(yaws[-1] - yaws[0])
            rows.append(
                {
                    "walk": label,
                    "mode": mode,
                    "fell": r.fell,
                    "position_error_m": r.position_error,
                    "yaw_error_deg": math.degrees(r.yaw_error),
                    "turned_deg": math.degrees(turned),
                    "speed": (
                        turned / r.walk_time
                        if isinstance(req, Rotate)
                        else float(r.final_pose[0]) / r.walk_time
                    ),
                    "cop_inside": r.cop_inside_fraction,
                    "max_yaw_slip_deg": math.degrees(s.max_yaw_slip),
                    "flags": len(s.flag_times),
                    "rtf": simulated / wall,
                    "rtf_cpu": simulated / cpu,
                    "twist_max": max(c.ratios, default=math.nan),
                    "twist_p95": float(np.percentile(c.ratios, 95)) if c.ratios else math.nan,
                    "twist_over_1": float(np.mean(np.array(c.ratios) > 1.0)) if c.ratios else 0.0,
                }
            )
    print(
        f"\n{'walk':38s} {'mode':9s} {'fell':>5s} {'pos err':>8s} {'yaw err':>8s} {'turned':>7s} "
        f"{'speed':>6s} {'COP in':>6s} {'yaw slip':>8s} {'flags':>5s} {'RTF':>5s} {'CPU RTF':>7s} "
        f"{'twist/muNr max':>14s} {'p95':>5s} {'>1':>6s}"
    )
    for w in rows:
        print(
            f"{w['walk']:38s} {w['mode']:9s} {w['fell']!s:>5s} "
            f"{100 * w['position_error_m']:6.1f}cm {w['yaw_error_deg']:7.1f}d "
            f"{w['turned_deg']:6.0f}d {w['speed']:6.3f} {w['cop_inside']:6.3f} "
            f"{w['max_yaw_slip_deg']:7.1f}d {w['flags']:5d} {w['rtf']:5.1f} {w['rtf_cpu']:7.1f} "
            f"{w['twist_max']:14.2f} {w['twist_p95']:5.2f} {w['twist_over_1']:6.3f}"
        )
    print(
        "(turn speed in rad/s, forward in m/s; RTF = simulated time (every tick: the walk and "
        "its 0.5 s settling) / wall time of walk() (planning, ticks, statistics), one process; "
        "the world is built before the clock starts (PyBullet connect + URDF load, ~45 ms, "
        "once per world, not per tick); CPU RTF = simulated / the process's CPU time, what a "
        "quiet core would give)"
    )
    return rows


@dataclass(frozen=True)
class Lead:
    """One open-loop pushed walk of the detection sweep: push start ``t_push`` [s], unit
    ``direction`` (x, y), ``impulse`` [N s]; ``t_fall`` [s] (None: it stood) and ``t_flag`` the
    first flag at or after the push [s] (None: none)."""

    t_push: float
    direction: tuple[float, float]
    impulse: float
    t_fall: float | None
    t_flag: float | None

    @property
    def lead(self) -> float | None:
        """t_fall − t_flag [s] of a flagged fall, else None."""
        if self.t_fall is None or self.t_flag is None:
            return None
        return self.t_fall - self.t_flag


def detection_leads(
    params: GaitParams = PAPER,
    *,
    instants: int = LEAD_INSTANTS,
    impulses: tuple[float, ...] = LEAD_IMPULSES,
) -> list[Lead]:
    """The detection sweep (module docstring, "Detection lead"), open loop."""
    start = push_times(params)["early left support"] - 0.05
    cycle = 2.0 * params.step_time
    out = []
    for k in range(instants):
        t_push = round(start + cycle * k / instants, 6)
        for d in LEAD_DIRECTIONS:
            for j in impulses:
                push = bench_push(j, d, t_push)
                c = balance_controller(params, False)
                r = walk([WALK], params=params, controller=c, pushes=[push])
                flags = [t for t in c.summary().flag_times if t >= t_push - 1e-9]
                out.append(
                    Lead(t_push, d, j, float(r.t[-1]) if r.fell else None, min(flags, default=None))
                )
    return out


def _print_leads(leads: list[Lead], sample_time: float) -> None:
    falls = [x for x in leads if x.t_fall is not None]
    missed = [x for x in falls if x.t_flag is None]
    got = sorted(x.lead for x in falls if x.lead is not None)
    short = [x for x in falls if x.lead is not None and x.lead < LEAD_GOAL - 1e-9]
    impulses = "/".join(f"{j:g}" for j in sorted({x.impulse for x in leads}))
    print(
        f"\ndetection lead (open loop, {PUSH_DURATION * 1e3:.0f} ms pushes at "
        f"{len({x.t_push for x in leads})} instants over a step of each foot, +-x and +-y, "
        f"{impulses} N s): {len(falls)} of {len(leads)} walks fall; flag missed in "
        f"{len(missed)}; lead "
        + (f"min {got[0]:.2f} s, median {float(np.median(got)):.2f} s; " if got else "")
        + f"under {LEAD_GOAL:g} s in {len(short)}"
    )
    for x in short:
        # the push starts with the first tick at or after t_push and shows at its end
        t_first = (math.ceil(x.t_push / sample_time - 1e-9) + 1) * sample_time
        print(
            f"  push {x.impulse:g} N s along {x.direction} at {x.t_push:.2f} s: flag "
            f"{x.t_flag - x.t_push:.2f} s after it, fall {x.t_fall - x.t_push:.2f} s after it, "
            f"lead {x.lead:.2f} s (at most {x.t_fall - t_first:.2f} s, from the first "
            f"measurement the push can show in, {t_first:.2f} s)"
        )


def run_bench(out_dir: pathlib.Path, quick: bool = False) -> None:
    """Run the balance bench; ``quick`` measures only the early-left-support phase's thresholds
    and two instants of the detection sweep."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    phases = push_times()
    if quick:
        phases = dict(list(phases.items())[:1])
    print(
        f"push-survival thresholds [N s] ({PUSH_DURATION * 1e3:.0f} ms push at the torso, 2 m "
        f"forward walk, survive = no fall and within 10 cm; resolution "
        f"{IMPULSE_MAX / 2**BISECTIONS:.3f} N s)"
    )
    head = ("direction", "phase", "t [s]", "open loop", "feedback", "ratio", "J*", "J2", "goal")
    print("{:12s} {:22s} {:>6s} {:>9s} {:>9s} {:>6s} {:>6s} {:>6s} {:>8s}".format(*head))
    rows: list[Threshold] = []
    for dname, d in DIRECTIONS.items():
        for pname, tp in phases.items():
            ol = threshold(d, tp, MODES["open loop"])
            fb = threshold(d, tp, MODES["feedback"])
            bound, two = capture_bound(d, tp), two_step_bound(d, tp)
            row = Threshold(dname, pname, tp, ol, fb, bound, two)
            rows.append(row)
            ratio = fb / ol if ol > 0 else math.inf
            jb, j2 = ("-" if v is None else f"{v:.2f}" for v in (bound, two))
            print(
                f"{dname:12s} {pname:22s} {tp:6.2f} {ol:9.3f} {fb:9.3f} {ratio:6.2f} {jb:>6s} "
                f"{j2:>6s} {row.verdict:>8s}",
                flush=True,
            )
    verdicts = [r.verdict for r in rows]
    print(
        f"goal feedback >= {GOAL_RATIO:g} x open loop: met at {verdicts.count('met')} of "
        f"{len(rows)} phases; {verdicts.count('bounded')} bounded (J2 < {GOAL_RATIO:g} x open "
        "loop: a push towards the stance side that no reaction without a crossing step survives;"
        f" J2 with the outer foot stepping {TWO_STEP_REACH:g} m out in {TWO_STEP_SWING:g} s)"
    )
    turns = _turn_and_speed()
    leads = detection_leads(instants=2 if quick else LEAD_INSTANTS)
    _print_leads(leads, PAPER.sample_time)
    (out_dir / "balance_bench.json").write_text(
        json.dumps(
            {
                "thresholds": [{**r.__dict__, "verdict": r.verdict} for r in rows],
                "walks": turns,
                "detection": [{**x.__dict__, "lead": x.lead} for x in leads],
                "push_duration": PUSH_DURATION,
            },
            indent=2,
        )
    )


def main(argv: list[str] | None = None) -> None:
    """CLI entry: ``python -m sim.balance.bench [--out DIR] [--quick]``."""
    ap = argparse.ArgumentParser(description="balance bench")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/bench/balance"))
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    run_bench(args.out, quick=args.quick)


if __name__ == "__main__":
    main()
