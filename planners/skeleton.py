"""The robot's shape over a trajectory, in the world frame: each support leg's hip, knee, ankle
and foot, the body outline, the CoM and the support polygon (for drawing: the viewer holds no
kinematics of its own).

Names: the hip is the coxa joint (the hip mount), the knee the femur joint (l1 out along the
coxa), the ankle the tibia joint, the foot the tibia's end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .robot import Robot
from .stance import Stance
from .trajectory import Trajectory

POINTS = ("hip", "knee", "ankle", "foot")


@dataclass(frozen=True)
class Skeleton:
    """``points (n, m, 4, 3)`` hip, knee, ankle, foot of each support leg; ``outline (n, k, 3)``
    the body outline; ``com (n, 3)``; ``support (s, 2)`` the support polygon on the ground
    (counter-clockwise); ``margin (n,)`` the signed stability margin. World frame, metres."""

    points: np.ndarray
    outline: np.ndarray
    com: np.ndarray
    support: np.ndarray
    margin: np.ndarray


def skeleton(robot: Robot, stance: Stance, traj: Trajectory) -> Skeleton:
    """The shape of ``robot`` at every sample of ``traj`` (its support legs' joint angles and
    body pose), vectorised over samples and legs."""
    idx = stance.leg_index
    l1, l2, l3 = robot.link_lengths
    q = traj.q  # (n, m, 3)
    t1, t2, t23 = q[..., 0], q[..., 1], q[..., 1] + q[..., 2]
    eta = robot.eta[idx]
    u = np.stack([eta * np.cos(t1), np.sin(t1), np.zeros_like(t1)], axis=-1)  # radial, hip frame
    z = np.array([0.0, 0.0, 1.0])
    reach_knee = np.full_like(t1, l1)
    reach_ankle = l1 + l2 * np.cos(t2)
    reach_foot = reach_ankle + l3 * np.cos(t23)
    up_ankle = l2 * np.sin(t2)
    up_foot = up_ankle + l3 * np.sin(t23)
    local = np.stack(
        [
            np.zeros_like(u),
            reach_knee[..., None] * u,
            reach_ankle[..., None] * u + up_ankle[..., None] * z,
            reach_foot[..., None] * u + up_foot[..., None] * z,
        ],
        axis=2,
    )  # (n, m, 4, 3) from each hip, body axes
    body = robot.hip_body[idx][None, :, None, :] + local
    points = traj.position[:, None, None, :] + np.einsum("nij,nmkj->nmki", traj.R, body)
    hull = robot.outline_hull  # (k, 2) body XY
    ring = np.column_stack([hull, np.zeros(len(hull))])
    outline = traj.position[:, None, :] + np.einsum("nij,kj->nki", traj.R, ring)
    com = traj.position + traj.R @ robot.com
    return Skeleton(points, outline, com, stance.hull(), stance.stability_margin(com))
