"""PyBullet world of the NAO (and its kinematic twin), sensing, walking helper."""

from sim.physics.client import WorldConfig
from sim.physics.errors import PhysicsError, WorldClosed
from sim.physics.world import KinematicWorld, Measurement, World, standing_sample

__all__ = [
    "KinematicWorld",
    "Measurement",
    "PhysicsError",
    "World",
    "WorldClosed",
    "WorldConfig",
    "standing_sample",
]
