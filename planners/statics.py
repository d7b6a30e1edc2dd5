"""Quasi-static foot forces and joint torques (docs/verifier.md).

Foot-force distribution: the **minimum-norm** set of ground reaction forces ``f_i`` (world frame)
that balances the weight of the robot at its CoM, ``Σ f_i = m g ẑ`` and
``Σ (P_i − c) × f_i = 0``. Body accelerations are neglected (quasi-static: posture transitions are
slow against the robot's dynamics); no friction cone or unilateral constraint is imposed, so the
verifier also reports the smallest normal force (a negative one means a foot would have to pull).
Joint torques of leg i: ``τ_i = −J_iᵀ Rᵀ f_i`` (the motor torque that holds the foot force).
"""

from __future__ import annotations

import numpy as np

from .kinematics import cross3, dot3
from .pose import rotate_transpose
from .robot import GRAVITY


def foot_forces_min_norm(
    feet_world: np.ndarray, com_world: np.ndarray, mass: float, gravity: float = GRAVITY
) -> np.ndarray:
    """Minimum-norm ground reaction forces. ``feet_world (m, 3)``, ``com_world (n, 3)`` →
    ``(n, m, 3)`` newtons, world frame.

    Closed form: with ρ_i = P_i − P̄ (feet about their centroid), d = P̄ − c and F = m g ẑ, the
    minimiser of Σ|f_i|² under Σ f_i = F, Σ (P_i − c) × f_i = 0 is ``f_i = F/m + μ × ρ_i``
    with ``K μ = −d × F``, ``K = Σ (|ρ_i|² I − ρ_i ρ_iᵀ)`` (Lagrange conditions; K is constant
    because the feet are planted, and regular unless they are collinear).
    """
    feet = np.asarray(feet_world, dtype=float)
    m = len(feet)
    rho = feet - feet.mean(axis=0)
    K = np.eye(3) * np.sum(rho * rho) - rho.T @ rho
    F = np.array([0.0, 0.0, mass * gravity])
    d = feet.mean(axis=0) - np.asarray(com_world, dtype=float)  # (n, 3)
    mu = np.linalg.solve(K, -cross3(d, F).T).T  # (n, 3)
    return F / m + cross3(mu[:, None, :], rho[None, :, :])


def joint_torques(J: np.ndarray, R: np.ndarray, forces_world: np.ndarray) -> np.ndarray:
    """``τ = −Jᵀ Rᵀ f``. ``J (n, m, 3, 3)``, ``R (n, 3, 3)``, ``forces_world (n, m, 3)`` →
    ``(n, m, 3)`` N·m."""
    f_body = rotate_transpose(R, forces_world)
    return -np.stack([dot3(J[..., :, k], f_body) for k in range(3)], axis=-1)
