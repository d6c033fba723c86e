"""3D-LIP walking engine (Hugel & Jouandeau 2012, corrected in LIP_MATH.md)."""

from sim.gait.engine import RequestRecord, WalkEngine
from sim.gait.errors import GaitError, InfeasibleStep
from sim.gait.footsteps import nb_steps
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Stop, Translate, WalkRequest
from sim.gait.types import Footstep, GaitSample

__all__ = [
    "Footstep",
    "GaitError",
    "GaitParams",
    "GaitSample",
    "InfeasibleStep",
    "RequestRecord",
    "Rotate",
    "Stop",
    "Translate",
    "WalkEngine",
    "WalkRequest",
    "nb_steps",
]
