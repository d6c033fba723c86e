"""The soccer ball: a rolling sphere in PyBullet, and a kinematic push model for headless runs.

Balls (``BALLS``): RoboCup 3D simulation league, radius 0.042 m, mass 0.026 kg (the default);
RoboCup SPL, radius 0.05 m, mass 0.044 kg.

Rolling resistance
------------------
Definitions: v [m/s] the ball's ground speed, r [m] its radius, m [kg] its mass, g = 9.81 m/s²,
c_rr (dimensionless) the turf's rolling-resistance coefficient (``BallSpec.rolling_resistance``,
0.05 by default: a ball kicked at 1 m/s stops after about 1 m, like a ball on short grass or the
SPL carpet). The classic model is a resisting force F = c_rr·m·g, i.e. a constant deceleration

    dv/dt = −c_rr·g   until v = 0,   so   d(v₀) = v₀² / (2·c_rr·g),   t_stop = v₀ / (c_rr·g).

PyBullet models rolling friction as a torque τ = c_roll·N resisting the rotation (c_roll [m];
Bullet combines the two bodies' values as c_ball·μ_ground + c_ground·μ_ball, the ground's c being
0). For a solid sphere (I = 2/5·m·r²) rolling without slipping, m·dv/dt = f and
I·dω/dt = −f·r − τ with v = ω·r give dv/dt = −5·τ / (7·m·r) = −5·c_roll·g / (7·r); so the world
sets c_ball = 7·r·c_rr / (5·μ_ground) to obtain the model's deceleration. Linear and angular
damping of the ball are set to 0 (PyBullet's 0.04 default would add an exponential decay).
Checked numerically (PyBullet 3.2.7, 4 ms steps, 100 iterations): both balls, c_rr 0.03–0.1,
v₀ 0.5–2 m/s rolled 93–100 % of d(v₀) (the shortfall is the first step's impact with the ground
at low speed); tests/test_soccer_ball.py kicks it with a scripted foot.

Kinematic push model
--------------------
Without contacts (kinematic mode) the ball is a disc of radius r on the ground pushed by
*pushers*: the robots' soles (oriented rectangles whose bottom is below the ball's top, 2r) and
fixed obstacles (goal posts as discs, nets as boxes). Per tick of length Δt:

1. roll: the speed drops by c_rr·g·Δt (never below 0); the position advances by v·Δt;
2. contact: for every pusher whose shape is closer than r to the ball's centre, with n the unit
   normal from the shape's closest point to the centre and u its velocity (0 for fixed
   obstacles), the ball is moved out along n to distance r and, if it approaches the pusher
   (v·n < u·n), its normal velocity becomes u·n + e·(u·n − v·n) — an impact with restitution
   ``e`` against a body far heavier than the ball (a NAO foot is driven by its motors, a post is
   fixed); the tangential part is kept.

A foot walking at 0.25 m/s into a resting ball thus sends it off at (1 + e)·0.25 m/s and it
rolls d = ((1+e)·u)²/(2·c_rr·g) ahead (0.14 m with e = 0.5): the robot catches up and pushes
again, which is how a NAO dribbles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.fields import FieldKind
from sim.gravity import G
from sim.physics.errors import PhysicsError

#: The ball's centre stays within this distance of the centre spot [m] (any field fits).
MAX_COORDINATE = 100.0
#: Largest ground speed a scripted kick may give the ball [m/s] (a hard NAO kick is ~3 m/s).
MAX_SPEED = 20.0


def check_vector(name: str, value: object, limit: float) -> tuple[float, float]:
    """``value`` as an (x, y) float pair if both are finite and within ±``limit``; otherwise
    :class:`PhysicsError` naming ``name``."""
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise PhysicsError(f"{name} must be two numbers, got {value!r}") from None
    if v.shape != (2,) or not np.all(np.isfinite(v)):
        raise PhysicsError(f"{name} must be finite (x, y), got {value!r}")
    if np.any(np.abs(v) > limit):
        raise PhysicsError(f"{name} must lie within ±{limit:g}, got {value!r}")
    return float(v[0]), float(v[1])


def _positive(name: str, v: object, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise PhysicsError(f"{name} must be a finite number, got {v!r}")
    if not 0.0 < v <= hi:
        raise PhysicsError(f"{name} must lie in (0, {hi:g}], got {v!r}")
    return float(v)


@dataclass(frozen=True)
class BallSpec:
    """A ball: ``radius`` [m], ``mass`` [kg], ``rolling_resistance`` c_rr, ``restitution`` e of
    its impacts, ``friction`` μ of its surface (see the module docstring)."""

    radius: float
    mass: float
    rolling_resistance: float = 0.05
    restitution: float = 0.5
    friction: float = 0.8

    def __post_init__(self) -> None:
        _positive("BallSpec.radius", self.radius, 0.5)
        _positive("BallSpec.mass", self.mass, 5.0)
        _positive("BallSpec.rolling_resistance", self.rolling_resistance, 1.0)
        _positive("BallSpec.restitution", self.restitution, 1.0)
        _positive("BallSpec.friction", self.friction, 2.0)

    @property
    def deceleration(self) -> float:
        """c_rr·g [m/s²]."""
        return self.rolling_resistance * G

    def rolling_distance(self, v0: float) -> float:
        """d(v₀) = v₀²/(2·c_rr·g) [m]: how far a ball rolling at ``v0`` [m/s] goes."""
        return v0 * v0 / (2.0 * self.deceleration)

    def bullet_rolling_friction(self, ground_friction: float) -> float:
        """c_ball [m] = 7·r·c_rr/(5·μ_ground): PyBullet's rolling friction for this model."""
        return 7.0 * self.radius * self.rolling_resistance / (5.0 * ground_friction)


#: Balls by field kind (the field kind names are the planner's; these are just the two balls).
BALLS = {
    FieldKind.ROBOCUP3D: BallSpec(radius=0.042, mass=0.026),
    FieldKind.SPL: BallSpec(radius=0.05, mass=0.044),
}


@dataclass(frozen=True)
class BallState:
    """Ball on the ground (field frame): ``position`` (2,) [m], ``velocity`` (2,) [m/s]."""

    position: np.ndarray
    velocity: np.ndarray

    @property
    def speed(self) -> float:
        return float(np.hypot(*self.velocity))

    def __repr__(self) -> str:
        p, v = self.position, self.velocity
        return f"BallState(at ({p[0]:+.3f}, {p[1]:+.3f}) m, v ({v[0]:+.3f}, {v[1]:+.3f}) m/s)"


@dataclass(frozen=True)
class Rect:
    """An oriented rectangle pusher: centre (x, y) [m], heading ``yaw`` [rad], half sizes [m],
    velocity (vx, vy) [m/s] (0 for a fixed box)."""

    x: float
    y: float
    yaw: float
    half_x: float
    half_y: float
    vx: float = 0.0
    vy: float = 0.0


@dataclass(frozen=True)
class Circle:
    """A disc pusher: centre (x, y) [m], ``radius`` [m], velocity (vx, vy) [m/s]."""

    x: float
    y: float
    radius: float
    vx: float = 0.0
    vy: float = 0.0


Pusher = Rect | Circle


def contact_normal(shape: Pusher, p: np.ndarray) -> tuple[float, np.ndarray]:
    """(distance [m] from ``shape`` to point ``p``, unit normal from the shape towards ``p``);
    a point inside a rectangle gets a negative distance and the normal of the nearest side."""
    match shape:
        case Circle(x=x, y=y, radius=rad):
            d = p - np.array([x, y])
            n = float(np.hypot(*d))
            return n - rad, (d / n if n > 1e-12 else np.array([1.0, 0.0]))
        case Rect(x=x, y=y, yaw=yaw, half_x=hx, half_y=hy):
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = p[0] - x, p[1] - y
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            qx, qy = min(max(lx, -hx), hx), min(max(ly, -hy), hy)
            if (qx, qy) != (lx, ly):
                ex, ey = lx - qx, ly - qy
                d = math.hypot(ex, ey)
                nl = (ex / d, ey / d)
            else:  # inside: leave through the nearest side
                gaps = (hx - lx, hx + lx, hy - ly, hy + ly)
                k = int(np.argmin(gaps))
                d = -gaps[k]
                nl = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))[k]
            return d, np.array([c * nl[0] - s * nl[1], s * nl[0] + c * nl[1]])
    raise PhysicsError(f"unknown pusher {shape!r}")


class KinematicBall:
    """The kinematic push model of the module docstring (one ball, field frame)."""

    def __init__(self, spec: BallSpec, position: tuple[float, float]) -> None:
        self.spec = spec
        self.place(position)

    def place(self, position: tuple[float, float]) -> None:
        """Put the ball at rest at ``position`` (x, y) [m]."""
        self._p = np.array(check_vector("ball position", position, MAX_COORDINATE))
        self._v = np.zeros(2)

    def kick(self, velocity: tuple[float, float]) -> None:
        """Set the ball's ground velocity [m/s] (a scripted kick)."""
        self._v = np.array(check_vector("ball velocity", velocity, MAX_SPEED))

    @property
    def state(self) -> BallState:
        return BallState(self._p.copy(), self._v.copy())

    def step(self, dt: float, pushers: list[Pusher]) -> list[int]:
        """Advance ``dt`` [s]; returns the indices of the pushers that touched the ball."""
        speed = float(np.hypot(*self._v))
        if speed > 0.0:
            new = max(0.0, speed - self.spec.deceleration * dt)
            self._p = self._p + self._v * (0.5 * (speed + new) / speed) * dt
            self._v = self._v * (new / speed)
        touched = []
        r, e = self.spec.radius, self.spec.restitution
        for i, sh in enumerate(pushers):
            d, n = contact_normal(sh, self._p)
            if d >= r:
                continue
            touched.append(i)
            self._p = self._p + n * (r - d)
            un = sh.vx * n[0] + sh.vy * n[1]
            vn = float(self._v @ n)
            if vn < un:
                self._v = self._v + n * ((un + e * (un - vn)) - vn)
        return touched
