"""One robot of a match: its own walking engine, request chain and planner calls.

A player walks chains of robot-relative requests like the session does (app/follower.py): a
chain issued while walking is computed from the field pose at which it takes effect (the next
primitive boundary, ``predicted_start``) and re-enters the engine there; a chain issued while
standing starts a fresh engine at the measured pose (the world re-bases its plan frame). The
world it walks in is one robot of a :class:`sim.physics.arena.Arena`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from app.follower import as_pose, issue_chain, predicted_start
from app.scenario import PlannerSettings
from app.soccer.spec import RobotSpec, Role, Team
from app.telemetry import EventKind
from planner import Disc, Field, Path, PathStatus, PlannerError, decompose, plan_path
from sim.balance.controller import BalanceController, balance_controller
from sim.balance.reflex import ReflexEvent
from sim.balance.stabiliser import StabiliserGains
from sim.gait import GaitError, GaitParams, Stop, WalkEngine
from sim.gait.frames import Pose, relative, wrap_angle
from sim.gait.requestlog import RequestStatus
from sim.gait.requests import Translate
from sim.gait.types import GaitSample
from sim.physics.world import Measurement, Mode, World, standing_sample

#: OMPL iterations per plan: bounded by iterations, not the clock, so a match is reproducible
#: for its seed (a path around the ball and a few robots takes ~1 ms).
PLAN_ITERATIONS = 2000
#: A robot's footprint radius [m] as another robot's planner sees it: the two soles side by side
#: (0.18 × 0.16 m) fit in a 0.13 m disc; 0.15 m leaves the swing foot's reach.
FOOTPRINT_RADIUS = 0.15
#: Velocity smoothing time [s] of the measured pose (a step sways the torso ±1 cm).
VELOCITY_TAU = 0.5
#: A player halts at the next step (``WalkEngine(halt_ramp=False)``), even where a fast
#: cruise's own stop would go half a step on: the match's yield rule stops a robot for another
#: within reach, and with the half step the ``fast`` 2v2 had soles touching in both modes (29
#: ticks kinematic); all 24 soccer scenario x preset x mode runs pass without it.
HALT_RAMP = False


@dataclass
class PlayerMetrics:
    """Per-robot metrics of a match (metrics.json ``robots``)."""

    distance_walked: float = 0.0
    touches: int = 0
    replans: int = 0
    fell: bool = False
    falls: int = 0
    reached: bool = False
    #: match times [s] the loss-of-balance flag rose and a capture-step reflex started (physics)
    balance_flags: list[float] = field(default_factory=list)
    reflexes: list[float] = field(default_factory=list)


class Player:
    """A robot: spec (team, role, start), engine, chain, measured pose and velocity; in physics
    the balance room between its engine and the arena (sim/balance/controller.py): with
    ``gains`` the stabiliser and capture-step reflex the session runs, with None the estimate and
    flag only (open loop)."""

    def __init__(
        self,
        index: int,
        spec: RobotSpec,
        params: GaitParams,
        world: World,
        gains: StabiliserGains | None = None,
    ) -> None:
        self.index = index
        self.spec = spec
        self.params = params
        self.world = world
        self.engine = WalkEngine(params, pose=spec.start, halt_ramp=HALT_RAMP)
        self.balance: BalanceController | None = None
        self._flag_up = False
        self._last_reflex: ReflexEvent | None = None
        self.set_balance(gains)
        self.gait_sample: GaitSample = standing_sample(spec.start, params)
        self.measurement: Measurement = world.reset(spec.start, self.gait_sample)
        self.pose = np.array(self.measurement.pose, dtype=float)
        self.velocity = np.zeros(2)
        self._mid = self._feet_mid()
        self.ids: list[int] = []
        self.path = np.zeros((0, 3))
        self.chain_target: Pose | None = None
        self.state = ""
        self.metrics = PlayerMetrics()
        self.last_error = ""
        self._obstacle: tuple[tuple, Disc] | None = None

    @property
    def team(self) -> Team:
        return self.spec.team

    @property
    def role(self) -> Role:
        return self.spec.role

    # ---- ticking ------------------------------------------------------------------------
    def next_sample(self) -> GaitSample:
        """The engine's next sample, corrected by the balance room if there is one."""
        self.gait_sample = self.engine.step()
        b = self.balance
        return self.gait_sample if b is None else b.command(self.gait_sample, self.engine)

    def set_balance(self, gains: StabiliserGains | None) -> None:
        """A fresh balance room in physics: with ``gains`` the stabiliser and reflex, None the
        estimate and flag only (the samples pass unchanged: open loop), as the session's
        switch does; none in kinematic mode."""
        if self.world.mode != Mode.PHYSICS:
            self.balance = None
            return
        self.balance = balance_controller(self.params, gains is not None, gains=gains)

    def foot_tilt(self) -> np.ndarray | None:
        """The soles' (roll, pitch) the balance room sends with the sample (None: flat)."""
        return None if self.balance is None else self.balance.foot_tilt()

    def observe(self, m: Measurement) -> None:
        """Book-keep the measurement of the last tick (pose, velocity, distance)."""
        if self.balance is not None:
            self.balance.observe(self.gait_sample, m, self.world)
        dt = self.params.sample_time
        prev = self.pose
        self.measurement = m
        self.pose = np.array(m.pose, dtype=float)
        v = (self.pose[:2] - prev[:2]) / dt
        self.velocity += (v - self.velocity) * min(1.0, dt / VELOCITY_TAU)
        mid = self._feet_mid()
        self.metrics.distance_walked += float(np.hypot(*(mid - self._mid)))
        self._mid = mid

    def note_balance(self, t: float) -> list[tuple[EventKind, str]]:
        """Record at match time ``t`` [s] a rise of the loss-of-balance flag and the reflexes
        started since the last call (``metrics``); the (kind, message) events to log."""
        b = self.balance
        if b is None:
            self._flag_up = False
            return []
        out: list[tuple[EventKind, str]] = []
        if b.flag and not self._flag_up:
            self.metrics.balance_flags.append(round(t, 6))
            out.append((EventKind.BALANCE, f"robot {self.index}: loss of balance detected"))
        self._flag_up = b.flag
        evs = b.reflexes  # a fresh list after every reset of the balance room
        seen = next((i + 1 for i in range(len(evs) - 1, -1, -1) if evs[i] is self._last_reflex), 0)
        for ev in evs[seen:]:
            self.metrics.reflexes.append(round(t, 6))
            out.append(
                (
                    EventKind.REFLEX,
                    f"robot {self.index}: capture-step reflex, its {ev.side} foot lands "
                    f"{ev.t_land - ev.t:.2f} s later as far as the DCM error asks",
                )
            )
        if evs:
            self._last_reflex = evs[-1]
        return out

    def _feet_mid(self) -> np.ndarray:
        f = self.measurement.feet
        return 0.5 * (f[0, :2] + f[1, :2])

    def recover(self) -> None:
        """Stand where the robot is (after a fall or an unreachable posture): fresh engine."""
        pose = as_pose(self.pose)
        self.engine = WalkEngine(self.params, pose=pose, halt_ramp=HALT_RAMP)
        self.gait_sample = standing_sample(pose, self.params)
        self.measurement = self.world.reset(pose, self.gait_sample)
        self.ids = []
        self.chain_target = None
        if self.balance is not None:
            self.balance.reset()

    # ---- chains -------------------------------------------------------------------------
    @property
    def walking(self) -> bool:
        """A chain is running or queued (False once the engine stands with nothing to do)."""
        if not self.ids:
            return not self.engine.is_standing
        last = self.engine.record(self.ids[-1])
        return (
            last is not None and last.status in (RequestStatus.PENDING, RequestStatus.ACTIVE)
        ) or (not self.engine.is_standing)

    def chain_start(self) -> tuple[Pose, Pose | None]:
        """(field pose, engine reference pose) a chain issued now starts from (None: standing)."""
        if self.engine.is_standing:
            return as_pose(self.pose), None
        return predicted_start(self.engine, self.measurement.feet)

    def issue(self, requests: list, ref: Pose | None, target: Pose) -> bool:
        """Walk ``requests`` (computed from :meth:`chain_start`); False with a reason if the
        engine refuses them."""
        if not requests:
            return False
        if ref is None or self.engine.is_standing:
            pose = as_pose(self.pose)
            self.engine = WalkEngine(self.params, pose=pose, halt_ramp=HALT_RAMP)
            self.world.rebase(standing_sample(pose, self.params))
            if self.balance is not None:  # a new engine, a new plan frame
                self.balance.reset()
            ref = None
        try:
            self.ids = issue_chain(self.engine, requests, ref)
        except GaitError as e:
            self.last_error = f"robot {self.index}: cannot walk {requests[0]!r}: {e}"
            self.ids = []
            return False
        self.chain_target = target
        return True

    def stop(self) -> None:
        """Halt as soon as the engine allows (yielding to another robot)."""
        if not self.engine.is_standing and self.chain_target is not None:
            self.engine.request(Stop())
            self.ids = []
            self.chain_target = None

    def walk_relative(self, target: Pose, speed: float = 1.0) -> bool:
        """One translation (an arc when it turns) from the chain start to field pose ``target``."""
        start, ref = self.chain_start()
        dx, dy, dyaw = relative(start, target)
        if math.hypot(dx, dy) < 1e-3 and abs(dyaw) < 1e-3:
            return False
        try:
            req = Translate(dx, dy, turn=wrap_angle(dyaw), speed=speed)
        except GaitError as e:
            self.last_error = f"robot {self.index}: {e}"
            return False
        return self.issue([req], ref, target)

    def plan_to(
        self,
        field: Field,
        obstacles: list[Disc],
        goal: Pose,
        settings: PlannerSettings,
        seed: int,
    ) -> PathStatus:
        """Plan with OMPL from the chain start to ``goal`` and walk it; the path's status."""
        start, ref = self.chain_start()
        try:
            path: Path = plan_path(
                field,
                obstacles,
                start,
                goal,
                planner=settings.name,
                robot_radius=settings.robot_radius,
                clearance=settings.clearance,
                seed=seed,
                max_iterations=PLAN_ITERATIONS,
            )
        except PlannerError as e:
            self.last_error = f"robot {self.index}: planning failed: {e}"
            return PathStatus.INVALID_GOAL
        if path.status is not PathStatus.EXACT:
            self.last_error = f"robot {self.index}: {path.message or path.status.value}"
            return path.status
        wp = np.array(path.waypoints, dtype=float)
        wp[0] = start
        try:
            # corners turned in place, as the match's yield rule was tuned on (README, soccer)
            requests = decompose(wp, self.params, start_yaw=start[2], round_corners=False)
        except (PlannerError, GaitError) as e:
            self.last_error = f"robot {self.index}: cannot decompose the path: {e}"
            return PathStatus.INVALID_GOAL
        self.metrics.replans += 1
        if not requests or not self.issue(requests, ref, goal):
            return PathStatus.EXACT
        self.path = wp
        return PathStatus.EXACT

    def obstacle(self, horizon: float) -> Disc:
        """How the other robots' planners see this one (planner.approach.moving_obstacle)."""
        from planner.approach import moving_obstacle

        p = (float(self.pose[0]), float(self.pose[1]))
        v = (float(self.velocity[0]), float(self.velocity[1]))
        key = (p, v, horizon)  # every other robot asks for it each tick: one Disc per state
        if self._obstacle is None or self._obstacle[0] != key:
            self._obstacle = (key, moving_obstacle(p, v, FOOTPRINT_RADIUS, horizon))
        return self._obstacle[1]
