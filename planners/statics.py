"""Quasi-static foot forces and joint torques (DESIGN.md §4).

Foot-force distribution: the **minimum-norm** set of ground reaction forces ``f_i`` (world frame)
that balances the weight of the robot at its CoM, ``Σ f_i = m g ẑ`` and
``Σ (P_i − c) × f_i = 0``. Body accelerations are neglected (quasi-static: posture transitions are
slow against the robot's dynamics); no friction cone or unilateral constraint is imposed, so the
verifier also reports the smallest normal force (a negative one means a foot would have to pull).
Joint torques of leg i: ``τ_i = −J_iᵀ Rᵀ f_i`` (the motor torque that holds the foot force).
"""

from __future__ import annotations

import numpy as np

from .robot import GRAVITY
from .rotations import skew


def foot_forces_min_norm(
    feet_world: np.ndarray, com_world: np.ndarray, mass: float, gravity: float = GRAVITY
) -> np.ndarray:
    """Minimum-norm ground reaction forces. ``feet_world (m, 3)``, ``com_world (n, 3)`` →
    ``(n, m, 3)`` newtons, world frame."""
    n, m = len(com_world), len(feet_world)
    rel = feet_world[None, :, :] - com_world[:, None, :]  # (n, m, 3)
    A = np.zeros((n, 6, 3 * m))
    A[:, 0:3, :] = np.tile(np.eye(3), m)
    A[:, 3:6, :] = np.concatenate(list(np.moveaxis(skew(rel), 1, 0)), axis=-1)
    b = np.zeros((n, 6))
    b[:, 2] = mass * gravity
    f = np.einsum("nij,nj->ni", np.linalg.pinv(A), b)
    return f.reshape(n, m, 3)


def joint_torques(J: np.ndarray, R: np.ndarray, forces_world: np.ndarray) -> np.ndarray:
    """``τ = −Jᵀ Rᵀ f``. ``J (n, m, 3, 3)``, ``R (n, 3, 3)``, ``forces_world (n, m, 3)`` →
    ``(n, m, 3)`` N·m."""
    f_body = np.einsum("nji,nmj->nmi", R, forces_world)
    return -np.einsum("nmji,nmj->nmi", J, f_body)
