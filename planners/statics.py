"""The body's Newton–Euler wrench, foot forces and joint torques (docs/verifier.md).

The feet must supply the wrench that moves the body: with the CoM c = p + R c_C, its acceleration
c̈ = p̈ + ω̇ × r + ω × (ω × r) (r = R c_C), and the world inertia I_w = R I_C Rᵀ,

    Σ f_i = F = m (c̈ + g ẑ),        Σ (P_i − c) × f_i = M = I_w ω̇ + ω × I_w ω.

(The legs are lumped into the body: their own motion is slow and light against it.) The
**minimum-norm** distribution solves this for the smallest Σ|f_i|²; a planner that chooses its
forces (``optimal`` with ``min_energy``) adds internal forces from the null space of the
equilibrium map, which never change the wrench. Joint torques of leg i: ``τ_i = −J_iᵀ Rᵀ f_i``
(the motor torque that holds the foot force).
"""

from __future__ import annotations

import numpy as np

from .kinematics import cross3, dot3
from .pose import rotate_transpose
from .robot import GRAVITY, Robot


def body_wrench(
    robot: Robot,
    R: np.ndarray,
    acceleration: np.ndarray,
    omega: np.ndarray,
    omega_dot: np.ndarray,
    gravity: float = GRAVITY,
) -> tuple[np.ndarray, np.ndarray]:
    """Force F and moment M about the CoM that the feet must supply, world frame.

    ``R (n, 3, 3)``, body-origin ``acceleration`` p̈, ``omega``, ``omega_dot`` ``(n, 3)`` →
    ``F, M`` ``(n, 3)`` (N, N·m). At rest F = m g ẑ and M = 0 (the quasi-static case)."""
    r = R @ robot.com  # (n, 3) CoM offset, world
    c_dd = acceleration + cross3(omega_dot, r) + cross3(omega, cross3(omega, r))
    F = robot.mass * (c_dd + np.array([0.0, 0.0, gravity]))
    inertia = np.asarray(robot.inertia_body, dtype=float)
    I_w = R @ inertia @ np.swapaxes(R, -1, -2)  # (n, 3, 3)
    L = np.einsum("nij,nj->ni", I_w, omega)
    M = np.einsum("nij,nj->ni", I_w, omega_dot) + cross3(omega, L)
    return F, M


def equilibrium_basis(feet_world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The map A from foot forces ``(3m,)`` to the wrench about the feet's centroid P̄, its
    pseudo-inverse and an orthonormal basis of its null space (internal forces).

    Returns ``A (6, 3m)``, ``A_pinv (3m, 6)``, ``N (3m, 3m − 6)``. Constant for planted feet,
    so one factorisation serves every sample; the feet must not be collinear."""
    feet = np.asarray(feet_world, dtype=float)
    rho = feet - feet.mean(axis=0)
    m = len(feet)
    A = np.zeros((6, 3 * m))
    for i in range(m):
        A[:3, 3 * i : 3 * i + 3] = np.eye(3)
        x, y, z = rho[i]
        A[3:, 3 * i : 3 * i + 3] = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]
    _, sv, vt = np.linalg.svd(A)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    return A, np.linalg.pinv(A), vt[rank:].T


def wrench_about_centroid(
    feet_world: np.ndarray, com_world: np.ndarray, F: np.ndarray, M: np.ndarray
) -> np.ndarray:
    """The wrench ``(n, 6)`` [F; M + (c − P̄) × F] the feet supply about their centroid P̄."""
    d = np.asarray(com_world, dtype=float) - np.asarray(feet_world, dtype=float).mean(axis=0)
    return np.concatenate([F, M + cross3(d, F)], axis=-1)


def foot_forces_min_norm(
    feet_world: np.ndarray,
    com_world: np.ndarray,
    mass: float,
    gravity: float = GRAVITY,
    *,
    force: np.ndarray | None = None,
    moment: np.ndarray | None = None,
) -> np.ndarray:
    """Minimum-norm ground reaction forces. ``feet_world (m, 3)``, ``com_world (n, 3)`` →
    ``(n, m, 3)`` newtons, world frame.

    The wrench is ``force`` and ``moment`` about the CoM ``(n, 3)`` (:func:`body_wrench`);
    without them the weight alone, F = m g ẑ, M = 0 (quasi-static).

    Closed form: with ρ_i = P_i − P̄ (feet about their centroid) and d = P̄ − c, the minimiser of
    Σ|f_i|² under Σ f_i = F, Σ (P_i − c) × f_i = M is ``f_i = F/m + μ × ρ_i`` with
    ``K μ = M − d × F``, ``K = Σ (|ρ_i|² I − ρ_i ρ_iᵀ)`` (Lagrange conditions; K is constant
    because the feet are planted, and regular unless they are collinear).
    """
    feet = np.asarray(feet_world, dtype=float)
    com = np.asarray(com_world, dtype=float)
    m = len(feet)
    rho = feet - feet.mean(axis=0)
    K = np.eye(3) * np.sum(rho * rho) - rho.T @ rho
    F = np.broadcast_to(np.array([0.0, 0.0, mass * gravity]), com.shape) if force is None else force
    M = np.zeros_like(com) if moment is None else moment
    d = feet.mean(axis=0) - com  # (n, 3)
    mu = np.linalg.solve(K, (M - cross3(d, F)).T).T  # (n, 3)
    return F[:, None, :] / m + cross3(mu[:, None, :], rho[None, :, :])


def joint_torques(J: np.ndarray, R: np.ndarray, forces_world: np.ndarray) -> np.ndarray:
    """``τ = −Jᵀ Rᵀ f``. ``J (n, m, 3, 3)``, ``R (n, 3, 3)``, ``forces_world (n, m, 3)`` →
    ``(n, m, 3)`` N·m."""
    f_body = rotate_transpose(R, forces_world)
    return -np.stack([dot3(J[..., :, k], f_body) for k in range(3)], axis=-1)


def support_forces(
    robot: Robot,
    feet_world: np.ndarray,
    position: np.ndarray,
    R: np.ndarray,
    acceleration: np.ndarray,
    omega: np.ndarray,
    omega_dot: np.ndarray,
) -> np.ndarray:
    """Minimum-norm foot forces ``(n, m, 3)`` balancing the Newton–Euler wrench of the body
    motion (p, R, p̈, ω, ω̇ as in :func:`body_wrench`, world frame)."""
    F, M = body_wrench(robot, R, acceleration, omega, omega_dot)
    com = position + R @ robot.com
    return foot_forces_min_norm(feet_world, com, robot.mass, force=F, moment=M)
