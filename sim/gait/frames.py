"""Planar frames: patterns are planned in a local (maybe mirrored) frame, then mapped to the field.

A local point (x, y) maps to origin + R(ψ)·(x, m·y); yaw maps to ψ + m·yaw; with m = −1 (mirror,
LIP_MATH §0 "mirror image" and §4.1 "clockwise turns swap L and R") left and right swap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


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

    def side(self, local_side: str) -> str:
        if self.m > 0:
            return local_side
        return "right" if local_side == "left" else "left"

    def to_local(self, p: tuple[float, float]) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = p[0] - self.ox, p[1] - self.oy
        return (c * dx + s * dy, self.m * (-s * dx + c * dy))

    def vec_to_local(self, v: tuple[float, float]) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (c * v[0] + s * v[1], self.m * (-s * v[0] + c * v[1]))
