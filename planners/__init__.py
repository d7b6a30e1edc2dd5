"""hexapose numeric core: robot model, kinematics, pose mapping, stance, feasibility, planning.

Heavy optional packages (casadi, toppra, ruckig, matplotlib) are imported only inside the modules
that need them, so ``import planners`` stays fast.
"""

from .kinematics import IKReason, IKSolution, fk, ik, jacobian
from .presets import DEFAULT_ROBOT, PRESETS, get_preset
from .robot import JOINT_FULL_NAMES, JOINT_NAMES, LEG_NAMES, TRIPODS, Robot
from .stance import Stance

__all__ = [
    "DEFAULT_ROBOT",
    "JOINT_FULL_NAMES",
    "JOINT_NAMES",
    "LEG_NAMES",
    "PRESETS",
    "TRIPODS",
    "IKReason",
    "IKSolution",
    "Robot",
    "Stance",
    "fk",
    "get_preset",
    "ik",
    "jacobian",
]
__version__ = "0.1.0"
