"""Following a plan as one continuous walk (the session's plan follower).

A plan is a tour: one path per goal (leg), decomposed into robot-relative requests that the
engine walks as one chain (``WalkEngine.request`` for the first, ``follow`` for the rest), so the
robot never stands still between requests or goals.

Frames. The engine plans in its own frame; the world measures the field frame. When a plan is
issued it fixes the map M (engine → field) it assumes: M = F₀ ∘ E₀⁻¹ with E₀ the engine pose the
chain starts from (``WalkEngine.next_boundary_pose``) and F₀ the field pose it was planned from.
The measured map D = f ∘ e⁻¹ (f: the measured pose of a planted foot ∘ (0, ∓a), e: the engine's,
``planted_poses``) drifts from M
open loop; the plan's drift is relative(M∘e, f). A re-plan or re-derivation starts from
D ∘ next_boundary_pose(), the field pose at which the new chain will take effect, and resets M = D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from planner import Path, integrate
from sim.gait import WalkEngine
from sim.gait.frames import Pose, compose, relative, wrap_angle


def as_pose(p: object) -> Pose:
    x, y, yaw = (float(v) for v in p)  # type: ignore[union-attr]
    return (x, y, yaw)


def inverse(p: Pose) -> Pose:
    """p⁻¹ in SE(2)."""
    c, s = math.cos(p[2]), math.sin(p[2])
    return (-c * p[0] - s * p[1], s * p[0] - c * p[1], -p[2])


def times(a: Pose, b: Pose) -> Pose:
    """a ∘ b in SE(2)."""
    return compose(a, b[0], b[1], b[2])


def feet_pose(feet: np.ndarray) -> Pose:
    """Mid-point of two feet rows (x, y, z, yaw) and their mean yaw."""
    lf, rf = feet[0], feet[1]
    d = wrap_angle(float(rf[3]) - float(lf[3]))
    return (0.5 * float(lf[0] + rf[0]), 0.5 * float(lf[1] + rf[1]), float(lf[3]) + 0.5 * d)


@dataclass
class Plan:
    """A tour being walked: ``paths`` one per leg, their requests in one chain.

    ``expected[k]``: field pose after request k (integrated from ``start_pose``); ``leg_ends[i]``:
    index of the last request of leg i, which ends at goal ``goal_indices[i]``; ``ids``: engine
    request ids of the chain; ``index``: the request being walked; ``map``: M, engine → field.
    """

    number: int
    paths: list[Path]
    requests: list
    start_pose: np.ndarray
    expected: list[np.ndarray]
    leg_ends: list[int]
    goal_indices: list[int]
    map: Pose = (0.0, 0.0, 0.0)
    ids: list[int] = field(default_factory=list)
    index: int = -1
    estimated_time: float = 0.0

    @cached_property
    def path(self) -> Path:
        """The legs as one path (waypoints concatenated) for display; built once."""
        if len(self.paths) == 1:
            return self.paths[0]
        wp = np.vstack([self.paths[0].waypoints] + [p.waypoints[1:] for p in self.paths[1:]])
        return replace(self.paths[0], waypoints=wp, length=float(sum(p.length for p in self.paths)))

    def leg_of(self, k: int) -> int:
        """The leg that request ``k`` belongs to."""
        for i, end in enumerate(self.leg_ends):
            if k <= end:
                return i
        return len(self.leg_ends) - 1


def planted_poses(engine: WalkEngine, feet: np.ndarray) -> tuple[Pose, Pose]:
    """(engine, measured) pose of the robot seen from a planted foot: the foot that supported
    the last primitive (it swings next) ∘ (0, ∓a); in double support the feet mid-point. The
    foot that has just landed is not used: in physics it still lags its target by degrees."""
    seg = engine.segment
    side = seg.swing if seg is not None and seg.swing is not None else None
    if side is None:
        return feet_pose(np.array(engine.feet)), feet_pose(feet)
    k = 0 if side == "left" else 1
    off = (-1.0 if side == "left" else 1.0) * engine.params.half_spacing
    e, f = engine.feet[k], feet[k]
    return (
        compose((float(e[0]), float(e[1]), float(e[3])), 0.0, off, 0.0),
        compose((float(f[0]), float(f[1]), float(f[3])), 0.0, off, 0.0),
    )


def expected_poses(requests: list, start: Pose) -> list[np.ndarray]:
    out, pose = [], start
    for r in requests:
        pose = integrate([r], pose)
        out.append(np.array(pose, dtype=float))
    return out


def measured_map(engine: WalkEngine, feet: np.ndarray) -> Pose:
    """D = f ∘ e⁻¹: the engine → field map the world measures now."""
    e, f = planted_poses(engine, feet)
    return times(f, inverse(e))


def plan_drift(plan: Plan, engine: WalkEngine, feet: np.ndarray) -> tuple[float, float]:
    """How far [m, rad] the measured feet are from where the plan's map puts the engine's."""
    e, f = planted_poses(engine, feet)
    d = relative(times(plan.map, e), f)
    return math.hypot(d[0], d[1]), abs(d[2])


def predicted_start(engine: WalkEngine, feet: np.ndarray) -> tuple[Pose, Pose]:
    """(field pose, engine pose) at which a chain issued now takes effect."""
    e = engine.next_boundary_pose()
    return times(measured_map(engine, feet), e), e


def issue_chain(engine: WalkEngine, requests: list, ref: Pose | None) -> list[int]:
    """Hand ``requests`` to the engine as one chain; the first replaces whatever runs."""
    ids = [engine.request(requests[0], ref=ref)]
    ids += [engine.follow(r) for r in requests[1:]]
    return ids


def finished_count(plan: Plan, engine: WalkEngine) -> int:
    """How many requests of the chain are over (finished, failed or superseded)."""
    n = 0
    for rid in plan.ids:
        rec = engine.record(rid)
        if rec is None or rec.status in ("pending", "active"):
            break
        n += 1
    return n
