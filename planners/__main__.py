"""``python -m planners``: joint angles of every support leg for a tilted body pose.

Usage: ``python -m planners [ROBOT] [YAW_DEG PITCH_DEG ROLL_DEG]`` (defaults: phantomx, 0 5 -6).
"""

from __future__ import annotations

import sys

import numpy as np

from . import LEG_NAMES, get_preset
from .kinematics import IK_REASON_TEXT, IKReason, ik
from .pose import feet_hip_from_pose
from .rotations import euler_to_matrix
from .stance import Stance

USAGE = """usage: python -m planners [ROBOT] [YAW_DEG PITCH_DEG ROLL_DEG]

Joint angles of every support leg of ROBOT (a preset; default phantomx) standing with its body
turned to the given posture (degrees; default 0 5 -6), and the static stability margin."""


def main(argv: list[str]) -> int:
    if any(a in ("-h", "--help") for a in argv):
        print(USAGE)
        return 0
    name = argv[0] if argv and not _is_number(argv[0]) else "phantomx"
    from . import PRESETS

    if name not in PRESETS:
        print(f"unknown robot {name!r}; presets are {', '.join(sorted(PRESETS))}", file=sys.stderr)
        return 2
    nums = [float(a) for a in argv if _is_number(a)] or [0.0, 5.0, -6.0]
    if len(nums) != 3 or not all(np.isfinite(nums)):
        print("give three angles in degrees: yaw pitch roll", file=sys.stderr)
        return 2
    robot = get_preset(name)
    stance = Stance.default(robot)
    E = np.radians(nums)
    R = euler_to_matrix(E)
    feet_hip = feet_hip_from_pose(robot.default_body_position, R, stance.feet_world, robot.hip_body)
    sol = ik(feet_hip, robot.link_lengths, robot.eta, clearance=robot.clearance(range(6)))
    com = robot.default_body_position + R @ robot.com
    margin = float(stance.stability_margin(com))
    print(f"robot {robot.name}: body pose ψ={nums[0]:g}° θ={nums[1]:g}° φ={nums[2]:g}°")
    print(f"{'leg':<4}{'coxa °':>9}{'femur °':>9}{'tibia °':>9}  status")
    for i, leg in enumerate(LEG_NAMES):
        q = np.degrees(sol.q[i])
        in_limits = bool(np.all((sol.q[i] >= robot.q_min[i]) & (sol.q[i] <= robot.q_max[i])))
        status = IK_REASON_TEXT[IKReason(int(sol.reason[i]))]
        if sol.reachable[i] and not in_limits:
            status = "outside joint limits"
        print(f"{leg:<4}{q[0]:9.2f}{q[1]:9.2f}{q[2]:9.2f}  {status}")
    print(f"static stability margin: {margin * 1000:.1f} mm")
    return 0


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
