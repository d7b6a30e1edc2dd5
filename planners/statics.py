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

from functools import lru_cache

import numpy as np

from . import engines
from .errors import FieldError
from .pose import rotate_transpose
from .robot import GRAVITY, Robot
from .rotations import skew
from .stack3 import cross3, dot3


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
    rho, K = _distribution(feet)
    F = np.broadcast_to(np.array([0.0, 0.0, mass * gravity]), com.shape) if force is None else force
    M = np.zeros_like(com) if moment is None else moment
    d = feet.mean(axis=0) - com  # (n, 3)
    mu = np.linalg.solve(K, (M - cross3(d, F)).T).T  # (n, 3)
    return F[:, None, :] / m + cross3(mu[:, None, :], rho[None, :, :])


def _distribution(feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The feet about their centroid ``rho (m, 3)`` and the minimum-norm distribution's
    ``K = Σ (|ρ_i|² I − ρ_i ρ_iᵀ)`` (3, 3) (:func:`foot_forces_min_norm`)."""
    rho = feet - feet.mean(axis=0)
    return rho, np.eye(3) * np.sum(rho * rho) - rho.T @ rho


def _distribution_inverse(feet: np.ndarray) -> np.ndarray:
    """K⁻¹ of :func:`_distribution` ``(3, 3)`` for the feet ``(m, 3)``, kept per set of feet
    (by value): a stance's feet never move, and a plan distributes forces on them several
    times. The kernels only read it."""
    return _inverse_of(feet.tobytes(), feet.shape)


@lru_cache(maxsize=256)  # a few kB: 256 stances
def _inverse_of(raw: bytes, shape: tuple[int, ...]) -> np.ndarray:
    return np.linalg.inv(_distribution(np.frombuffer(raw).reshape(shape))[1])


def joint_torques(J: np.ndarray, R: np.ndarray, forces_world: np.ndarray) -> np.ndarray:
    """``τ = −Jᵀ Rᵀ f``. ``J (n, m, 3, 3)``, ``R (n, 3, 3)``, ``forces_world (n, m, 3)`` →
    ``(n, m, 3)`` N·m."""
    f_body = rotate_transpose(R, forces_world)
    return -np.stack([dot3(J[..., :, k], f_body) for k in range(3)], axis=-1)


def support_torques(
    robot: Robot,
    feet_world: np.ndarray,
    position: np.ndarray,
    R: np.ndarray,
    J: np.ndarray,
    acceleration: np.ndarray,
    omega: np.ndarray,
    omega_dot: np.ndarray,
    *,
    engine: str = "compiled",
    normal_forces: np.ndarray | None = None,
) -> np.ndarray:
    """Joint torques ``(k, m, 3)`` N·m holding the minimum-norm foot forces of the body's
    Newton–Euler wrench, for ``c`` body motions stacked in ``acceleration``, ``omega``,
    ``omega_dot`` ``(k = c n, 3)`` at the ``n`` poses ``position (n, 3)``, ``R (n, 3, 3)`` with
    leg Jacobians ``J (n, m, 3, 3)`` (motion ``i`` at pose ``i % n``): :func:`body_wrench`,
    :func:`foot_forces_min_norm` and :func:`joint_torques` in one pass. ``engine``:
    ``"compiled"`` (numba, :func:`planners.joint_pass.support_torques`) or ``"numpy"`` (those
    three functions); tests require the same numbers from both. ``normal_forces (k, m)``, if
    given, receives each foot's normal (world z) force."""
    n, k = len(position), len(acceleration)
    if k % n:
        raise FieldError(("acceleration",), f"{k} motions do not stack on {n} poses")
    if not engines.compiled(engine):
        c = k // n
        R_k = np.concatenate([R] * c)
        F, M = body_wrench(robot, R_k, acceleration, omega, omega_dot)
        com = np.concatenate([position + R @ robot.com] * c)
        forces = foot_forces_min_norm(feet_world, com, robot.mass, force=F, moment=M)
        if normal_forces is not None:
            normal_forces[...] = forces[..., 2]
        return joint_torques(np.concatenate([J] * c), R_k, forces)
    from .joint_pass import support_torques as kernel

    feet = np.asarray(feet_world, dtype=float)
    args = [position, R, acceleration, omega, omega_dot, J, robot.com, robot.inertia_body]
    args += [np.array([robot.mass, GRAVITY]), feet, _distribution_inverse(feet)]
    P, R_n, A, W, WD, J_n, com, inertia, consts, feet, K_inv = engines.kernel_arrays(*args)
    tau = np.empty((k, len(feet), 3))
    fz = np.empty((k, len(feet))) if normal_forces is None else normal_forces
    kernel(P, R_n, A, W, WD, J_n, com, inertia, consts, feet, K_inv, tau, fz)
    return tau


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


def leg_stiffness_world(J: np.ndarray, R: np.ndarray, kp: np.ndarray) -> np.ndarray:
    """The Cartesian stiffness each planted foot presents, world frame ``(n, m, 3, 3)`` N/m:
    ``K_i = R J_i⁻ᵀ diag(kp) J_i⁻¹ Rᵀ`` for joint position servos of stiffness ``kp (3,)``
    N·m/rad (coxa, femur, tibia) at ``J (n, m, 3, 3)`` (hip frame) and ``R (n, 3, 3)``.
    Regular away from singular legs (the verifier's manipulability floor keeps them away); at a
    singular or undefined (NaN) leg the stiffness is NaN."""
    Jw = R[:, None] @ J
    ok = np.isfinite(Jw).all(axis=(-2, -1)) & (np.abs(np.linalg.det(np.nan_to_num(Jw))) > 1e-12)
    Jw_inv = np.full_like(Jw, np.nan)  # (n, m, 3, 3): foot displacement → joint deflection
    Jw_inv[ok] = np.linalg.inv(Jw[ok])
    return np.swapaxes(Jw_inv, -1, -2) @ (np.asarray(kp, dtype=float)[:, None] * Jw_inv)


def foot_forces_stiffness(
    feet_world: np.ndarray,
    com_world: np.ndarray,
    stiffness_world: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
) -> np.ndarray:
    """Stiffness-weighted foot forces ``(n, m, 3)`` N, world frame: the distribution of a
    rigid body on compliant legs with pinned feet, loaded from a zero-load state.

    The body displaces by a small twist δ; foot i's leg deflects by G_iᵀ δ and pushes back
    f_i = K_i G_iᵀ δ, with G_i = [I; (P_i − c)×] (``stiffness_world`` K_i ``(n, m, 3, 3)`` from
    :func:`leg_stiffness_world`). Equilibrium Σ G_i f_i = W = [F; M] gives
    ``δ = (Σ G_i K_i G_iᵀ)⁻¹ W`` — the minimiser of the complementary energy Σ f_iᵀ K_i⁻¹ f_i
    under the wrench balance; with every K_i the same multiple of I it is the minimum-norm
    distribution (:func:`foot_forces_min_norm`). Samples whose stiffness is not finite, or
    whose legs cannot hold the wrench together (a singular Σ G_i K_i G_iᵀ), get NaN forces."""
    r = np.asarray(feet_world, dtype=float)[None] - np.asarray(com_world, dtype=float)[:, None]
    n, m = r.shape[:2]
    G = np.zeros((n, m, 6, 3))
    G[:, :, :3, :] = np.eye(3)
    G[:, :, 3:, :] = skew(r)  # the moment of f about the CoM
    GK = G @ stiffness_world  # (n, m, 6, 3)
    A = np.einsum("nmij,nmkj->nik", GK, G)  # (n, 6, 6)
    W = np.concatenate([force, moment], axis=-1)
    ok = np.isfinite(A).all(axis=(1, 2))
    ok[ok] = np.linalg.cond(A[ok]) < 1e12
    delta = np.full((n, 6), np.nan)
    delta[ok] = np.linalg.solve(A[ok], W[ok][..., None])[..., 0]
    return np.einsum("nmji,nj->nmi", GK, delta)
