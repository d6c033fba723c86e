"""The field kinds, below every room of ``sim`` (it imports nothing of the project).

The planner owns the fields' geometry (``planner.field.Field``, which re-exports this enum) and
the physics their balls (``sim.physics.ball.BALLS``); both key on these names.
"""

from __future__ import annotations

from enum import StrEnum


class FieldKind(StrEnum):
    """The fields the playground knows: the RoboCup 3D simulation league's and the SPL's."""

    ROBOCUP3D = "robocup3d"
    SPL = "spl"
