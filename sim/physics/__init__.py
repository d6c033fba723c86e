"""PyBullet world of the NAO (and its kinematic twin), sensing, walking helper."""

from sim.physics.quiet_import import import_pybullet

import_pybullet()  # before any module of the package imports it: no build banner (its docstring)

from sim.physics.client import WorldConfig  # noqa: E402 - after the quiet import
from sim.physics.errors import PhysicsError, WorldClosed  # noqa: E402
from sim.physics.world import KinematicWorld, Measurement, World, standing_sample  # noqa: E402

__all__ = [
    "KinematicWorld",
    "Measurement",
    "PhysicsError",
    "World",
    "WorldClosed",
    "WorldConfig",
    "standing_sample",
]
