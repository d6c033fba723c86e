"""NAO description, URDF generation, leg kinematics and whole-body posture.

(``sim.robot.urdf_gen`` is not imported here so that ``python -m sim.robot.urdf_gen`` runs clean.)
"""

from sim.robot.errors import RobotError, UnreachablePose
from sim.robot.kinematics import JOINT_NAMES, com_position, leg_fk, leg_ik, link_poses
from sim.robot.model import FOOT_HEIGHT, NAO, NAO_LIP_HEIGHT, NAO_WALK_COM_HEIGHT
from sim.robot.posture import Posture, solve_posture

__all__ = [
    "FOOT_HEIGHT",
    "JOINT_NAMES",
    "NAO",
    "NAO_LIP_HEIGHT",
    "NAO_WALK_COM_HEIGHT",
    "Posture",
    "RobotError",
    "UnreachablePose",
    "com_position",
    "leg_fk",
    "leg_ik",
    "link_poses",
    "solve_posture",
]
