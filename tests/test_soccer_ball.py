"""The ball (sim/physics/ball.py, sim/physics/arena.py): a rolling sphere in PyBullet kicked by a
scripted foot, and the kinematic push model, against the documented rolling model
d(v0) = v0^2 / (2 c_rr g)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from sim.physics.arena import Arena, Post
from sim.physics.ball import BALLS, BallSpec, Circle, KinematicBall, Rect
from sim.physics.errors import PhysicsError

FOOT_HALF = (0.08, 0.04, 0.025)  # a NAO sole's half sizes, 5 cm tall


def _scripted_foot(arena: Arena, x0: float) -> tuple[int, int]:
    c = arena.client
    shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=FOOT_HALF, physicsClientId=c)
    pos = [x0, 0.0, FOOT_HALF[2] + 1e-3]
    foot = pb.createMultiBody(0.3, shape, basePosition=pos, physicsClientId=c)
    cid = pb.createConstraint(foot, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
                              physicsClientId=c)  # fmt: skip
    return foot, cid


def _kick(arena: Arena, speed: float, swing: float, duration: float) -> dict:
    """Drive a sole-sized box at ``speed`` for ``swing`` s into the ball resting at x = 0, then
    hold it; record the ball every physics step."""
    c, r = arena.client, arena.ball_spec.radius
    x = -FOOT_HALF[0] - r - 0.05
    foot, cid = _scripted_foot(arena, x)
    dt = arena.config.time_step
    out: dict = {"gap": math.inf, "release": None, "x": []}
    for i in range(round(duration / dt)):
        if i * dt < swing:
            x += speed * dt
        pb.changeConstraint(cid, [x, 0.0, FOOT_HALF[2] + 1e-3], maxForce=200, physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)
        ball = arena.ball
        front = pb.getBasePositionAndOrientation(foot, physicsClientId=c)[0][0] + FOOT_HALF[0]
        out["gap"] = min(out["gap"], ball.position[0] - r - front)
        touching = bool(pb.getContactPoints(bodyA=arena._ball, bodyB=foot, physicsClientId=c))
        if out["release"] is None and not touching and ball.speed > 0.05:
            out["release"] = (ball.position.copy(), ball.speed)
        out["x"].append(ball.position[0])
    out["final"] = arena.ball
    return out


@pytest.mark.physics
@pytest.mark.parametrize("kind", ["spl", "robocup3d"])
def test_kicked_ball_rolls_its_documented_distance_and_stops(kind: str) -> None:
    spec = BALLS[kind]
    with Arena(mode="physics", ball=spec) as arena:
        rec = _kick(arena, speed=0.8, swing=0.25, duration=3.0)
    assert rec["release"] is not None, "the foot never sent the ball off"
    p0, v0 = rec["release"]
    assert 0.6 < v0 < 1.2  # a 0.8 m/s foot, inelastic to elastic impact
    rolled = rec["final"].position[0] - p0[0]
    expected = spec.rolling_distance(v0)
    # measured 2.6 % (spl) and 3.5 % (robocup3d) short: the release speed is taken at the
    # first tick without contact and the ball slides a little before it rolls; 6 % still
    # catches a rolling friction 7 % off (the distance goes as its inverse)
    assert abs(rolled - expected) <= 0.06 * expected, (rolled, expected)
    assert rec["final"].speed < 1e-3  # it stopped
    assert abs(rec["final"].position[1]) < 0.01  # straight
    assert rec["gap"] > -2e-3, "the ball went into the foot"  # Bullet's contact slop is ~1 mm


@pytest.mark.physics
def test_ball_kicked_at_a_post_never_passes_it() -> None:
    spec = BALLS["spl"]
    post = Post(0.6, 0.0, 0.05, 0.8)
    with Arena(mode="physics", ball=spec, posts=(post,)) as arena:
        rec = _kick(arena, speed=2.0, swing=0.12, duration=1.5)
        final = arena.ball
    limit = post.x - post.radius - spec.radius
    assert max(rec["x"]) <= limit + 2e-3, (max(rec["x"]), limit)
    assert final.position[0] <= limit + 1e-3 and final.speed < 0.05  # stopped by it
    assert rec["gap"] > -2e-3


def test_kinematic_push_and_roll_follow_the_model() -> None:
    spec = BALLS["spl"]
    ball = KinematicBall(spec, (0.0, 0.0))
    foot = Rect(-0.08 - spec.radius + 0.004, 0.0, 0.0, 0.08, 0.04, vx=0.3, vy=0.0)
    assert ball.step(0.02, [foot]) == [0]
    v0 = ball.state.speed
    assert v0 == pytest.approx((1.0 + spec.restitution) * 0.3, rel=1e-9)
    assert ball.state.position[0] >= foot.x + 0.08 + spec.radius - 1e-9  # pushed out of the sole
    p0 = ball.state.position[0]
    for _ in range(500):
        ball.step(0.02, [])
    # the trapezoid step integrates constant deceleration exactly except in the last tick
    assert ball.state.position[0] - p0 == pytest.approx(spec.rolling_distance(v0), abs=v0 * 0.02)
    assert ball.state.speed == 0.0


def test_kinematic_ball_bounces_off_a_post_and_a_net() -> None:
    spec = BALLS["robocup3d"]
    ball = KinematicBall(spec, (0.0, 0.0))
    ball.kick((1.5, 0.0))
    post = Circle(0.5, 0.0, 0.05)
    xs = []
    for _ in range(100):
        ball.step(0.02, [post])
        xs.append(ball.state.position[0])
    assert max(xs) <= post.x - post.radius - spec.radius + 1e-9
    assert ball.state.position[0] < 0.4 and ball.state.velocity[0] <= 0.0
    net = Rect(0.0, -0.5, 0.0, 1.0, 0.05)
    ball.place((0.0, 0.0))
    ball.kick((0.0, -1.0))
    for _ in range(50):
        ball.step(0.02, [net])
        assert ball.state.position[1] >= -0.5 + 0.05 + spec.radius - 1e-9


@pytest.mark.parametrize(
    "kw",
    [{"radius": 0.0}, {"radius": math.nan}, {"mass": 1e300}, {"rolling_resistance": -1e-300},
     {"restitution": True}],
)  # fmt: skip
def test_bad_ball_spec_is_refused_by_name(kw: dict) -> None:
    base = {"radius": 0.05, "mass": 0.044}
    with pytest.raises(PhysicsError, match=next(iter(kw))):
        BallSpec(**{**base, **kw})


def test_bad_ball_positions_are_refused() -> None:
    ball = KinematicBall(BALLS["spl"], (1.0, 2.0))
    for bad in [(math.inf, 0.0), (1e300 * 10, 0.0), (0.0,)]:
        with pytest.raises(PhysicsError, match="ball position"):
            ball.place(bad)  # type: ignore[arg-type]
    for bad in [(1e300, 0.0), (0.0, -1e-300 - 21.0)]:
        with pytest.raises(PhysicsError, match="ball velocity"):
            ball.kick(bad)
    np.testing.assert_array_equal(ball.state.position, [1.0, 2.0])


@pytest.mark.physics
def test_a_standing_robot_sleeps_and_wakes_for_a_touch_and_for_its_walk() -> None:
    from sim.gait import WalkEngine
    from sim.gait.requests import Translate
    from sim.physics.world import standing_sample

    with Arena(ball=BALLS["robocup3d"], ball_position=(0.5, 0.0)) as a:
        poses = [(0.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
        for p in poses:
            a.add_robot(p)
        stand = [standing_sample(p, a.params) for p in poses]

        def base(i: int) -> tuple:
            return pb.getBasePositionAndOrientation(a.robots[i].body, physicsClientId=a.client)

        for _ in range(150):  # 3 s standing: past Bullet's 2 s sleep timeout
            a.tick(stand)
        frozen, first = base(0), a.tick(stand)[0]
        for _ in range(5):
            m = a.tick(stand)[0]
        assert base(0) == frozen  # asleep: not one bit of its state moves
        assert a.repeated >= 10  # both robots' last ticks: no posture, targets or measurement
        assert m.t == pytest.approx(first.t + 5 * a.params.sample_time)
        assert np.array_equal(m.feet, first.feet) and m.force_left == first.force_left > 10.0
        a.kick_ball((-0.8, 0.0))  # rolls 0.5 m (v²/2a = 0.59 m) into robot 0's toes
        touched = False
        for _ in range(100):
            a.tick(stand)
            touched |= 0 in a.touches
        assert touched and base(0) != frozen  # the ball's contact woke it
        assert not any(m.fell for m in a.tick(stand))
        engine = WalkEngine(a.params, pose=poses[1])
        engine.request(Translate(0.2))
        for _ in range(200):  # robot 1 has slept all along; its walk wakes it
            ms = a.tick([stand[0], engine.step()])
        assert ms[1].pose[0] > 0.12 and not ms[1].fell, ms[1]


def test_the_arena_counts_the_time_its_physics_steps_take() -> None:
    """``Arena.step_seconds`` (the bench's physics floor) grows with every physics tick and
    stays below the wall time of the ticks that contain it."""
    import time

    from sim.physics.world import standing_sample

    with Arena(ball=BALLS["robocup3d"], ball_position=(0.5, 0.0)) as a:
        a.add_robot((0.0, 0.0, 0.0))
        stand = [standing_sample((0.0, 0.0, 0.0), a.params)]
        assert a.step_seconds == 0.0
        t0 = time.perf_counter()
        for _ in range(10):
            a.tick(stand)
        wall = time.perf_counter() - t0
        assert 0.0 < a.step_seconds < wall
    with Arena(mode="kinematic", ball=BALLS["robocup3d"]) as k:
        k.add_robot((0.0, 0.0, 0.0))
        k.tick([standing_sample((0.0, 0.0, 0.0), k.params)])
        assert k.step_seconds == 0.0  # no PyBullet in the kinematic arena
