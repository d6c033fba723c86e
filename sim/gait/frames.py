"""Planar frames: patterns are planned in a local (maybe mirrored) frame, then mapped to the field.

A local point (x, y) maps to origin + R(ψ)·(x, m·y); yaw maps to ψ + m·yaw; with m = −1 (mirror,
LIP_MATH §0 "mirror image" and §4.1 "clockwise turns swap L and R") left and right swap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.angles import wrap_angle
from sim.sides import Side


@dataclass(frozen=True)
class Frame:
    """Origin (ox, oy) [m], yaw [rad] and mirror sign m ∈ {+1, −1} of a local planning frame."""

    ox: float
    oy: float
    yaw: float
    m: int = 1

    def point(self, p: tuple[float, float]) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x, y = p[0], self.m * p[1]
        return (self.ox + c * x - s * y, self.oy + s * x + c * y)

    def vec(self, v: tuple[float, float]) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x, y = v[0], self.m * v[1]
        return (c * x - s * y, s * x + c * y)

    def pose(self, p: tuple[float, float, float]) -> tuple[float, float, float]:
        q = self.point((p[0], p[1]))
        return (q[0], q[1], self.yaw + self.m * p[2])

    def side(self, local_side: Side) -> Side:
        """The field side of ``local_side``: a mirrored frame swaps left and right."""
        return local_side if self.m > 0 else local_side.other

    def to_local(self, p: tuple[float, float]) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = p[0] - self.ox, p[1] - self.oy
        return (c * dx + s * dy, self.m * (-s * dx + c * dy))

    def vec_to_local(self, v: tuple[float, float]) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (c * v[0] + s * v[1], self.m * (-s * v[0] + c * v[1]))


# ---------------------------------------------------------------------------- SE(2) helpers
# The one SE(2) compose of the project, and its one wrap (``sim.angles``, re-exported): the
# planner and the app import both from here.

#: A planar pose (x, y, yaw) [m, m, rad] and a point (x, y) [m]: the project's one spelling.
Pose = tuple[float, float, float]
Point = tuple[float, float]


def compose(ref: Pose, dx: float, dy: float, dyaw: float) -> Pose:
    """Pose ref ∘ (dx, dy, dyaw): a robot-relative motion applied to a field pose (x, y, yaw)."""
    c, s = math.cos(ref[2]), math.sin(ref[2])
    return (ref[0] + c * dx - s * dy, ref[1] + s * dx + c * dy, ref[2] + dyaw)


def inverse(p: Pose) -> Pose:
    """p⁻¹ in SE(2): ``compose(p, *inverse(p))`` is the identity (yaw not wrapped)."""
    c, s = math.cos(p[2]), math.sin(p[2])
    return (-c * p[0] - s * p[1], s * p[0] - c * p[1], -p[2])


def relative(ref: Pose, pose: Pose) -> Pose:
    """ref⁻¹ ∘ pose: ``pose`` expressed in the frame of ``ref`` (yaw difference wrapped)."""
    c, s = math.cos(ref[2]), math.sin(ref[2])
    dx, dy = pose[0] - ref[0], pose[1] - ref[1]
    return (c * dx + s * dy, -s * dx + c * dy, wrap_angle(pose[2] - ref[2]))


def _vmat(th: float) -> tuple[float, float]:
    """(sin θ/θ, (1 − cos θ)/θ), the entries of SE(2)'s left Jacobian V(θ), series near 0."""
    if abs(th) < 1e-6:
        return 1.0 - th * th / 6.0, 0.5 * th
    return math.sin(th) / th, (1.0 - math.cos(th)) / th


def se2_log(dx: float, dy: float, dth: float) -> Pose:
    """Body twist (v_x, v_y, ω) whose unit-time exponential is the motion (dx, dy, dθ).

    exp(u·ξ) traces the circular arc (constant curvature, constant body velocity) from the
    identity (u = 0) to (dx, dy, dθ) (u = 1): p(u) = V(uω)·u·v with V(θ) = [[a, −b], [b, a]],
    a = sin θ/θ, b = (1 − cos θ)/θ.
    """
    a, b = _vmat(dth)
    det = a * a + b * b
    return ((a * dx + b * dy) / det, (-b * dx + a * dy) / det, dth)


def se2_exp(twist: Pose, u: float) -> Pose:
    """Pose exp(u·ξ) [m, m, rad] of the body twist ξ = (v_x, v_y, ω) at fraction ``u``."""
    vx, vy, w = twist[0] * u, twist[1] * u, twist[2] * u
    a, b = _vmat(w)
    return (a * vx - b * vy, b * vx + a * vy, w)
