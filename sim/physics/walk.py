"""Run walk requests through the engine and a world; collect what happened.

Used by the tests and the bench: ``walk([Translate(1.0)], mode="physics")`` builds a
:class:`sim.gait.engine.WalkEngine` at the start pose and a world, feeds each request when the
engine stands, ticks the world with every sample until the engine stands again, holds the final
standing sample ``settle`` seconds, and returns a :class:`WalkResult`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sim.gait.engine import WalkEngine
from sim.gait.errors import GaitError
from sim.gait.frames import wrap_angle
from sim.gait.params import GaitParams
from sim.gait.requests import WalkRequest, end_pose
from sim.gait.types import GaitSample
from sim.physics.client import WorldConfig
from sim.physics.errors import PhysicsError
from sim.physics.geometry import signed_distance_inside, sole_corners
from sim.physics.world import NAO_GAIT, Measurement, Mode, Push, World, standing_sample
from sim.robot.errors import RobotError
from sim.sides import Side, Support

#: How often :func:`walk` lets a controller relax an unreachable correction before it sends
#: the plan's own sample.
RELAX_TRIES = 4
#: COP this far [m] inside the support sole's edge counts as "interior" (foot not rolling).
INTERIOR_MARGIN = 0.005
#: A sample is single support when the plan names a support foot and lifts the other one at
#: least this high [m]: at the landing sample and in the pre-step the "swing" foot is still on
#: the ground, so the COP legitimately lies between the feet there.
SWING_CLEARANCE = 0.001
#: A COP this far outside the sole's edge [m] still counts as inside (contact points sit on it).
COP_EDGE_TOLERANCE = 5e-4


class TickController(Protocol):
    """Feedback between the engine and the world (e.g.
    ``sim.balance.controller.BalanceController``).

    Each tick :func:`walk` passes the engine's sample through :meth:`command` (what the world
    is sent) and then shows it the planned sample and the measurement (:meth:`observe`).
    """

    def command(self, sample: GaitSample, engine: WalkEngine) -> GaitSample: ...

    def observe(self, sample: GaitSample, m: Measurement, world: World) -> None: ...

    def foot_tilt(self) -> np.ndarray | None:
        """(2, 2) sole (roll, pitch) [rad] to send with the last commanded sample (None: flat)."""
        ...

    def relax(self, sample: GaitSample) -> GaitSample:
        """A milder correction of ``sample`` after the legs could not reach the last one."""
        ...


def is_single_support(sample: GaitSample) -> bool:
    """True when ``sample`` plans one foot loaded and the other ≥ ``SWING_CLEARANCE`` up."""
    if sample.support == Support.LEFT:
        return bool(sample.right_foot[2] >= SWING_CLEARANCE)
    if sample.support == Support.RIGHT:
        return bool(sample.left_foot[2] >= SWING_CLEARANCE)
    return False


@dataclass(frozen=True)
class WalkResult:
    """Outcome of :func:`walk` (field frame, SI units).

    ``samples``/``measurements`` one per tick; ``t`` (N,); ``com_plan``/``com`` (N, 3) planned
    (field frame) and measured COM; ``zmp`` (N, 2) LIP ZMP (field frame); ``cop`` (N, 2) measured
    total COP; ``support`` (N,) planned support; ``target`` (3,) the pose the requests ask for,
    composed from the start pose; ``final_pose`` (3,) measured after settling; ``fell``;
    ``cop_inside_fraction`` share of single-support samples (:func:`is_single_support`) whose
    total COP lies inside (≥ −0.5 mm) the measured support sole; ``cop_interior_fraction``
    the share ≥ ``INTERIOR_MARGIN`` inside;
    ``walk_time`` [s] from the first request to standing again.
    """

    samples: tuple[GaitSample, ...]
    measurements: tuple[Measurement, ...]
    t: np.ndarray
    com_plan: np.ndarray
    com: np.ndarray
    zmp: np.ndarray
    cop: np.ndarray
    support: np.ndarray
    target: np.ndarray
    final_pose: np.ndarray
    fell: bool
    cop_inside_fraction: float
    cop_interior_fraction: float
    walk_time: float

    @property
    def position_error(self) -> float:
        """Distance [m] between the measured final pose and the target."""
        return float(np.hypot(*(self.final_pose[:2] - self.target[:2])))

    @property
    def yaw_error(self) -> float:
        """|Δyaw| [rad] between the measured final pose and the target, wrapped."""
        d = self.final_pose[2] - self.target[2]
        return abs(wrap_angle(float(d)))

    @property
    def cop_rms_error(self) -> float:
        """RMS distance [m] between the measured COP and the LIP ZMP where both exist."""
        d = np.linalg.norm(self.cop - self.zmp, axis=1)
        d = d[np.isfinite(d)]
        return float(np.sqrt(np.mean(d * d))) if len(d) else float("nan")

    def __repr__(self) -> str:
        return (
            f"WalkResult(fell={self.fell} err={self.position_error * 100:.1f}cm "
            f"{math.degrees(self.yaw_error):.1f}deg cop_in={self.cop_inside_fraction:.3f} "
            f"T={self.walk_time:.2f}s N={len(self.t)})"
        )


def cop_margin(m: Measurement, support: Side) -> float:
    """Signed distance [m] of the measured total COP inside the measured ``support`` sole."""
    k = Side(support).index
    f = m.feet[k]
    return signed_distance_inside(sole_corners(f[0], f[1], f[3]), m.cop)


def walk(
    requests: Sequence[WalkRequest],
    mode: Mode = Mode.PHYSICS,
    params: GaitParams | None = None,
    *,
    pose: Sequence[float] = (0.0, 0.0, 0.0),
    config: WorldConfig | None = None,
    world: World | None = None,
    settle: float = 0.5,
    max_time: float = 120.0,
    chain: bool = False,
    controller: TickController | None = None,
    pushes: Sequence[Push] = (),
    reset: bool = True,
) -> WalkResult:
    """Execute ``requests`` one after the other from ``pose`` in a ``mode`` world.

    Without ``chain`` each request starts from standstill; with ``chain`` the first one is
    requested and the others are chained (``WalkEngine.follow``): one walk without halts.

    ``params`` default to the paper's with the model's pendulum height (``NAO_GAIT``:
    ``GaitParams(com_height=NAO_LIP_HEIGHT)``; the world places the COM at its own height).
    A given ``world`` is reset and reused (and
    not closed); otherwise one is made and closed. Stops early when the robot falls. Raises
    ``PhysicsError`` on an empty request list, a value that is not a walk request, a
    non-positive ``max_time`` or a negative ``settle``. A sample the legs cannot reach raises the
    robot's ``RobotError`` (``UnreachablePose``) from that tick, the world unchanged by it; with
    a ``controller`` the tick first tries up to ``RELAX_TRIES`` milder corrections, then the
    plain sample.

    ``controller`` (optional) corrects every sample before the world gets it and observes each
    measurement (:class:`TickController`); ``pushes`` start at the first tick whose time reaches
    their ``t`` (:meth:`World.push`, world time). ``samples`` in the result are the engine's
    (planned) ones. ``reset=False`` (with a given ``world``) continues from where the robot
    stands: ``pose`` is ignored, the engine starts at the measured pose and the world keeps its
    time (the session's path-level loop: a new walk from the measured pose).
    """
    try:  # once: a generator would be used up by the end pose, and nothing walked
        requests = list(requests)
    except TypeError:
        raise PhysicsError(f"walk needs walk requests, got {requests!r:.60}") from None
    if not requests:
        raise PhysicsError("walk needs at least one request")
    if not (math.isfinite(max_time) and max_time > 0.0 and math.isfinite(settle) and settle >= 0):
        raise PhysicsError("max_time must be > 0 and settle >= 0")
    prm = NAO_GAIT if params is None else params
    if not isinstance(prm, GaitParams):  # an empty dict was NAO_GAIT in silence
        raise PhysicsError(f"params must be GaitParams, got {prm!r:.60}")
    if not reset and world is None:
        raise PhysicsError("walk(reset=False) needs the world to continue in")
    pose_t = tuple(float(v) for v in (pose if reset else world.measure_pose()))
    try:
        target = np.array(end_pose(pose_t, requests))
    except GaitError as e:  # a value that is not a walk request
        raise PhysicsError(f"not a walk request: {e}") from e
    own = world is None
    w = world if world is not None else World(prm, mode=mode, config=config)
    try:
        engine = WalkEngine(prm, pose=pose_t)
        if reset:
            w.reset(pose_t)
        else:
            w.rebase(standing_sample(pose_t, prm))
        samples: list[GaitSample] = []
        meas: list[Measurement] = []
        fell = False
        n_max = int(max_time / prm.sample_time)
        tick = _Ticker(w, engine, controller, pushes)

        batches = [list(requests)] if chain else [[r] for r in requests]
        for batch in batches:
            engine.request(batch[0])
            for req in batch[1:]:
                engine.follow(req)
            while len(samples) < n_max:
                s = engine.step()
                m = tick(s)
                samples.append(s)
                meas.append(m)
                if m.fell:
                    fell = True
                    break
                if engine.is_standing:
                    break
            if fell:
                break
        walk_time = len(samples) * prm.sample_time
        if not fell and samples:
            for _ in range(int(round(settle / prm.sample_time))):
                m = tick(samples[-1])
                if m.fell:
                    fell = True
                    break
            meas_final = m
        else:
            meas_final = meas[-1] if meas else w.reset(pose_t)  # fell at once (or max_time 0)
        return _result(
            w, samples, meas, target=target, final=meas_final, fell=fell, walk_time=walk_time
        )
    finally:
        if own:
            w.close()


class _Ticker:
    """One tick of :func:`walk`: start the pushes that are due (world time), let the
    controller correct the sample (asking it for less, up to ``RELAX_TRIES`` times, while the
    legs cannot reach it; then the plain sample), tick the world and let the controller observe
    the measurement."""

    def __init__(
        self,
        world: World,
        engine: WalkEngine,
        controller: TickController | None,
        pushes: Sequence[Push],
    ) -> None:
        self.world, self.engine, self.controller = world, engine, controller
        self.todo = sorted(pushes, key=lambda p: p.t)

    def __call__(self, s: GaitSample) -> Measurement:
        w, controller, todo = self.world, self.controller, self.todo
        while todo and todo[0].t <= w.time + 1e-9:
            p = todo.pop(0)
            w.push(np.array(p.force, dtype=float), p.duration)
        sent = controller.command(s, self.engine) if controller is not None else s
        for _ in range(RELAX_TRIES):
            try:
                m = w.tick(sent, controller.foot_tilt() if controller is not None else None)
                break
            except RobotError:  # raised before the world changed: ask for less
                if controller is None:
                    raise
                sent = controller.relax(s)
        else:
            m = w.tick(s)
        if controller is not None:
            controller.observe(s, m, w)
        return m


def _result(
    w: World,
    samples: list[GaitSample],
    meas: list[Measurement],
    *,
    target: np.ndarray,
    final: Measurement,
    fell: bool,
    walk_time: float,
) -> WalkResult:
    """The :class:`WalkResult` of a walk's planned ``samples`` and ``meas``urements (field
    frame), its COP statistics over single support and the ``final`` measurement's pose."""
    margins = np.array(
        [
            cop_margin(m, s.support)
            for s, m in zip(samples, meas, strict=True)
            if is_single_support(s)
        ]
    )
    ok = np.nan_to_num(margins, nan=-1.0)
    inside = float(np.mean(ok >= -COP_EDGE_TOLERANCE)) if len(ok) else float("nan")
    interior = float(np.mean(ok >= INTERIOR_MARGIN)) if len(ok) else float("nan")
    fld = w.to_field  # one product for all samples, not one per sample
    plan_xy = fld(np.array([s.com[:2] for s in samples]).reshape(-1, 2))
    plan_z = np.array([s.com[2] for s in samples], dtype=float)
    return WalkResult(
        samples=tuple(samples),
        measurements=tuple(meas),
        t=np.array([m.t for m in meas]),
        com_plan=np.column_stack((plan_xy, plan_z)),
        com=np.array([m.com for m in meas]).reshape(-1, 3),
        zmp=fld(np.array([s.zmp_lip for s in samples]).reshape(-1, 2)),
        cop=np.array([m.cop for m in meas]).reshape(-1, 2),
        support=np.array([s.support for s in samples]),
        target=target,
        final_pose=final.pose.copy(),
        fell=fell,
        cop_inside_fraction=inside,
        cop_interior_fraction=interior,
        walk_time=walk_time,
    )
