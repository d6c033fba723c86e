"""A pitch: several NAOs, a ball and the goals' fixed parts in one world (physics or kinematic).

Physics: one PyBullet DIRECT client (:func:`sim.physics.client.configure_client`), every robot a
:class:`sim.physics.world.World` sharing it, the ball a rigid sphere (:mod:`sim.physics.ball`:
rolling friction set so it decelerates at c_rr·g), the goal posts static cylinders and the nets
static boxes. :meth:`Arena.tick` prepares every robot's joint targets, then for each physics
sub-step drives every robot and steps the client once: robots, ball and posts touch only through
PyBullet contacts (robot–robot contact is physical). A touch is a tick with at least one contact
point between the ball and a robot.

Sleeping robots (physics). Every robot body may sleep (Bullet deactivation: once all its links
have moved slower than Bullet's sleep thresholds for its 2 s timeout the body leaves the solver,
keeping its pose and its contact manifold, so it still measures its sole forces). A standing
robot then costs no solver time: a 4-robot step costs 4 × ~0.27 ms of SI iterations whether a
robot walks or stands, and the solver is most of a physics tick. A sleeping robot wakes when an
awake body touches it (Bullet activates the whole contact island: a walking robot, the ball,
which never sleeps), and :meth:`Arena.tick` wakes robot i whenever ``samples[i]`` is not the
same standing sample as its last one (it walks, or stands up anew after a reset), before its
motors get new targets. A robot whose base did not move by one bit during the last tick (it is
asleep) and whose sample is that same standing sample skips its posture, motor targets and
measurement: :meth:`World.repeat_tick` returns its last measurement with the new time (the
state is bit for bit the one measured); if a touch wakes it during the tick it is measured.
Measured (30 s of each match, CPU time, shared machine; sleeping / sleeping and skipping):
soccer_2v2 the same goal at 26.4 s with the same 14 touches, 0.44 → 0.30 / 0.24 s of CPU per
simulated second; soccer_defenders (three static defenders) the same 10 touches, 0.43 → 0.23 /
0.18 s; soccer_crossing (four robots walking all along) unchanged, the same walks to the same
goals.

Kinematic: every robot a kinematic world; the ball is the :class:`sim.physics.ball.KinematicBall`
push model, pushed by the soles whose bottom is below the ball's top (velocity from the last two
ticks' feet) and bounced by posts and nets. Robots do not touch each other here; the planner keeps
them apart.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from sim.gait.params import GaitParams
from sim.gait.types import GaitSample, Phase
from sim.physics.ball import (
    MAX_COORDINATE,
    MAX_SPEED,
    BallSpec,
    BallState,
    Circle,
    KinematicBall,
    Pusher,
    Rect,
    check_vector,
)
from sim.physics.client import SharedClient, WorldConfig, configure_client
from sim.physics.errors import PhysicsError
from sim.physics.world import NAO_GAIT, Measurement, Mode, World, as_mode, standing_sample
from sim.robot.errors import RobotError
from sim.robot.model import SOLE_SIZE

#: Largest number of robots on one pitch (two teams of 11).
MAX_ROBOTS = 22


@dataclass(frozen=True)
class Post:
    """A fixed vertical cylinder: centre (x, y) [m], ``radius``, ``height`` [m]."""

    x: float
    y: float
    radius: float
    height: float


@dataclass(frozen=True)
class Wall:
    """A fixed box standing on the ground: centre (x, y), sizes, ``height`` [m], ``yaw`` [rad]."""

    x: float
    y: float
    size_x: float
    size_y: float
    height: float
    yaw: float = 0.0


class Arena:
    """Robots, ball and fixed parts in one world; see the module docstring.

    ``robots`` (after :meth:`add_robot`) are the worlds in order; :meth:`tick` takes one gait
    sample per robot in that order. ``touches`` lists the robots that touched the ball in the
    last tick.
    """

    def __init__(
        self,
        params: GaitParams | None = None,
        *,
        mode: Mode = Mode.PHYSICS,
        ball: BallSpec,
        ball_position: tuple[float, float] = (0.0, 0.0),
        posts: tuple[Post, ...] = (),
        walls: tuple[Wall, ...] = (),
        config: WorldConfig | None = None,
    ) -> None:
        self.mode = as_mode(mode)
        self.params = params or NAO_GAIT
        self.config = config or WorldConfig()
        self.ball_spec = ball
        self.posts, self.walls = tuple(posts), tuple(walls)
        self.robots: list[World] = []
        self.touches: list[int] = []
        self.failed: list[int] = []
        #: wall-clock seconds spent inside PyBullet's stepSimulation by :meth:`tick` (the
        #: physics floor of a match's cost: ``playground bench soccer`` reports it)
        self.step_seconds = 0.0
        self._closed = False
        self._feet_prev: list[np.ndarray] = []
        self._last_samples: list[GaitSample | None] = []
        self._bases: list[tuple | None] = []  # each robot's base pose after the last tick
        self._still: list[bool] = []  # the robot did not move at all during the last tick
        self._last: list[Measurement] = []  # each robot's last measurement
        self.repeated = 0  # robot ticks answered by World.repeat_tick (asleep and standing)
        self._fixed: list[Pusher] = [Circle(p.x, p.y, p.radius) for p in self.posts] + [
            Rect(w.x, w.y, w.yaw, 0.5 * w.size_x, 0.5 * w.size_y) for w in self.walls
        ]
        if mode == Mode.PHYSICS:
            self._client = pb.connect(pb.DIRECT)
            self._plane = configure_client(self._client, self.config)
            self._build_fixed()
            self._ball = self._build_ball()
            self.place_ball(ball_position)
        else:
            self._client = -1
            self._kball = KinematicBall(ball, ball_position)

    # ---- set-up -------------------------------------------------------------------------
    def _build_fixed(self) -> None:
        c = self._client
        for p in self.posts:
            shape = pb.createCollisionShape(
                pb.GEOM_CYLINDER, radius=p.radius, height=p.height, physicsClientId=c
            )
            pb.createMultiBody(0.0, shape, basePosition=[p.x, p.y, 0.5 * p.height],
                               physicsClientId=c)  # fmt: skip
        for w in self.walls:
            half = [0.5 * w.size_x, 0.5 * w.size_y, 0.5 * w.height]
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
            orn = pb.getQuaternionFromEuler([0.0, 0.0, w.yaw])
            pb.createMultiBody(0.0, shape, basePosition=[w.x, w.y, 0.5 * w.height],
                               baseOrientation=orn, physicsClientId=c)  # fmt: skip

    def _build_ball(self) -> int:
        c, b = self._client, self.ball_spec
        shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=b.radius, physicsClientId=c)
        body = pb.createMultiBody(b.mass, shape, basePosition=[0, 0, b.radius], physicsClientId=c)
        pb.changeDynamics(
            body,
            -1,
            lateralFriction=b.friction,
            rollingFriction=b.bullet_rolling_friction(self.config.friction),
            spinningFriction=0.0,
            restitution=b.restitution,
            linearDamping=0.0,
            angularDamping=0.0,
            activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=c,
        )
        return body

    def add_robot(self, pose: tuple[float, float, float]) -> int:
        """A new robot standing at ``pose`` (x, y, yaw); returns its index."""
        self._check()
        if len(self.robots) >= MAX_ROBOTS:
            raise PhysicsError(f"an arena holds at most {MAX_ROBOTS} robots")
        if self.mode is Mode.PHYSICS:
            shared = SharedClient(self._client, self._plane)
            w = World(self.params, mode=Mode.PHYSICS, config=self.config, shared=shared)
            pb.changeDynamics(w.body, -1, activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING,
                              physicsClientId=self._client)  # fmt: skip
        else:
            w = World(self.params, mode=Mode.KINEMATIC, config=self.config)
        m = w.reset(pose, standing_sample(pose, self.params))
        self.robots.append(w)
        self._feet_prev.append(m.feet.copy())
        self._last_samples.append(None)
        self._bases.append(None)
        self._still.append(False)
        self._last.append(m)
        return len(self.robots) - 1

    @property
    def client(self) -> int:
        """The PyBullet client id (-1 in kinematic mode), for adding scripted bodies."""
        return self._client

    # ---- ball ---------------------------------------------------------------------------
    def place_ball(self, position: tuple[float, float]) -> None:
        """Put the ball at rest on the ground at ``position`` (x, y) [m]."""
        self._check()
        p = check_vector("ball position", position, MAX_COORDINATE)
        if self.mode is Mode.KINEMATIC:
            self._kball.place(p)
            return
        c = self._client
        pos = [float(p[0]), float(p[1]), self.ball_spec.radius]
        pb.resetBasePositionAndOrientation(self._ball, pos, [0, 0, 0, 1], physicsClientId=c)
        pb.resetBaseVelocity(self._ball, [0, 0, 0], [0, 0, 0], physicsClientId=c)

    def kick_ball(self, velocity: tuple[float, float]) -> None:
        """Give the ball a rolling ground velocity (vx, vy) [m/s] (a scripted kick)."""
        self._check()
        v = check_vector("ball velocity", velocity, MAX_SPEED)
        if self.mode is Mode.KINEMATIC:
            self._kball.kick(v)
            return
        r = self.ball_spec.radius
        w = [-v[1] / r, v[0] / r, 0.0]  # rolling without slipping: ω = ẑ × v / r
        pb.resetBaseVelocity(self._ball, [v[0], v[1], 0.0], w, physicsClientId=self._client)

    @property
    def ball(self) -> BallState:
        """The ball's ground position and velocity (field frame)."""
        self._check()
        if self.mode is Mode.KINEMATIC:
            return self._kball.state
        c = self._client
        pos = pb.getBasePositionAndOrientation(self._ball, physicsClientId=c)[0]
        vel = pb.getBaseVelocity(self._ball, physicsClientId=c)[0]
        return BallState(np.array(pos[:2]), np.array(vel[:2]))

    @property
    def ball_height(self) -> float:
        """Height of the ball's centre [m] (its radius on the ground)."""
        if self.mode is Mode.KINEMATIC:
            return self.ball_spec.radius
        return float(
            pb.getBasePositionAndOrientation(self._ball, physicsClientId=self._client)[0][2]
        )

    # ---- tick ---------------------------------------------------------------------------
    def tick(
        self, samples: list[GaitSample], tilts: list[np.ndarray | None] | None = None
    ) -> list[Measurement]:
        """Advance one sample period, robot i under ``samples[i]`` with its soles tilted by
        ``tilts[i]`` ((2, 2) roll, pitch [rad], a balance controller's; None: flat, as all are
        without ``tilts``); measure every robot.

        A robot whose legs cannot follow its sample (``RobotError``) is stood up where it is
        instead and listed in ``failed`` (its owner restarts its walk); the others go on.
        """
        self._check()
        if len(samples) != len(self.robots) or (tilts is not None and len(tilts) != len(samples)):
            raise PhysicsError(f"tick needs {len(self.robots)} samples (and tilts, if any)")
        self.failed = []
        samples = list(samples)
        frozen = self._frozen(samples) if self.mode is Mode.PHYSICS else set()
        postures: list = []
        for i, w in enumerate(self.robots):
            if i in frozen:
                postures.append(None)
                continue
            try:
                postures.append(w.prepare_tick(samples[i], tilts[i] if tilts else None))
            except RobotError:
                self.failed.append(i)
                pose = tuple(float(v) for v in w.measure_pose())
                samples[i] = standing_sample(pose, self.params)
                w.reset(pose, samples[i])
                postures.append(w.prepare_tick(samples[i]))
        if self.mode is Mode.KINEMATIC:
            out = [
                w.finish_tick(s, p) for w, s, p in zip(self.robots, samples, postures, strict=True)
            ]
            self._push_kinematic(out)
            return out
        self._wake(samples)
        index = {w.body: i for i, w in enumerate(self.robots)}
        touched: set[int] = set()
        for k in range(1, self.robots[0].substeps + 1 if self.robots else 1):
            for i, w in enumerate(self.robots):
                if i not in frozen:
                    w.drive_substep(k)
            t0 = time.perf_counter()
            pb.stepSimulation(physicsClientId=self._client)
            self.step_seconds += time.perf_counter() - t0
            for cp in pb.getContactPoints(bodyA=self._ball, physicsClientId=self._client):
                if cp[2] in index:
                    touched.add(index[cp[2]])
        if not self.robots:
            pb.stepSimulation(physicsClientId=self._client)
        self.touches = sorted(touched)
        out = []
        for i, (w, s, p) in enumerate(zip(self.robots, samples, postures, strict=True)):
            base = self._base(w)
            self._still[i] = base == self._bases[i]
            self._bases[i] = base
            if i in frozen and self._still[i]:
                self.repeated += 1
                out.append(w.repeat_tick())
            else:  # a frozen robot a touch woke this tick keeps its last posture's targets
                out.append(w.finish_tick(s, p if p is not None else self._last[i].posture))
        self._last = out
        return out

    def _base(self, w: World) -> tuple:
        return pb.getBasePositionAndOrientation(w.body, physicsClientId=self._client)

    def _frozen(self, samples: list[GaitSample]) -> set[int]:
        """Robots asleep under the same standing sample (module docstring, "Sleeping robots"):
        not one bit of their base moved during the last tick nor since (no reset), and no push
        waiting to act (its sub-steps apply it: skipped, it would wait for the next walk)."""
        return {
            i
            for i, (w, s) in enumerate(zip(self.robots, samples, strict=True))
            if self._still[i]
            and self._last_samples[i] is not None
            and _same_stance(s, self._last_samples[i])
            and self._base(w) == self._bases[i]
            and not w.backend.pushing
        }

    def _wake(self, samples: list[GaitSample]) -> None:
        """Wake every robot whose sample is not the standing sample it had last tick (module
        docstring, "Sleeping robots")."""
        for i, (w, s) in enumerate(zip(self.robots, samples, strict=True)):
            last = self._last_samples[i]
            self._last_samples[i] = s
            if s.phase == Phase.STAND and last is not None and _same_stance(s, last):
                continue
            pb.changeDynamics(w.body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP,
                              physicsClientId=self._client)  # fmt: skip

    def step_ball_only(self, duration: float) -> None:
        """Advance ``duration`` [s] with no robot (a scripted kick's roll-out)."""
        self._check()
        if self.robots:
            raise PhysicsError("step_ball_only is for an arena without robots")
        dt = self.config.time_step if self.mode is Mode.PHYSICS else self.params.sample_time
        for _ in range(max(1, round(duration / dt))):
            if self.mode is Mode.PHYSICS:
                pb.stepSimulation(physicsClientId=self._client)
            else:
                self._kball.step(dt, self._fixed)

    def _push_kinematic(self, measurements: list[Measurement]) -> None:
        dt = self.params.sample_time
        top = 2.0 * self.ball_spec.radius
        pushers: list[Pusher] = list(self._fixed)
        owner: list[int] = [-1] * len(pushers)
        hx, hy = 0.5 * SOLE_SIZE[0], 0.5 * SOLE_SIZE[1]
        for i, m in enumerate(measurements):
            prev = self._feet_prev[i]
            for k in range(2):
                f = m.feet[k]
                if f[2] < top:
                    vx, vy = (f[:2] - prev[k, :2]) / dt
                    pushers.append(Rect(f[0], f[1], f[3], hx, hy, vx, vy))
                    owner.append(i)
            self._feet_prev[i] = m.feet.copy()
        hit = self._kball.step(dt, pushers)
        self.touches = sorted({owner[j] for j in hit if owner[j] >= 0})

    # ---- life cycle ---------------------------------------------------------------------
    def _check(self) -> None:
        if self._closed:
            raise PhysicsError("this Arena was closed")

    def close(self) -> None:
        """Disconnect the shared client (idempotent)."""
        if not self._closed:
            for w in self.robots:
                w.close()
            if self._client >= 0:
                pb.disconnect(self._client)
        self._closed = True

    def __enter__(self) -> Arena:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _same_stance(a: GaitSample, b: GaitSample) -> bool:
    """Two standing samples with the same COM and feet (bit for bit: the same joint targets)."""
    return (
        b.phase == Phase.STAND
        and np.array_equal(a.com, b.com)
        and np.array_equal(a.left_foot, b.left_foot)
        and np.array_equal(a.right_foot, b.right_foot)
    )
