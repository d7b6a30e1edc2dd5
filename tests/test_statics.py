"""Statics at its conventions: the torque sign by virtual work against finite differences of the
FK, the equilibrium map's rank and null space (also for collinear feet), one-sample calls, and
the stiffness-weighted distribution (balance, optimality, its minimum-norm special case)."""

from __future__ import annotations

import numpy as np

from planners import Stance, get_preset
from planners.kinematics import fk, jacobian
from planners.rotations import euler_to_matrix
from planners.statics import (
    equilibrium_basis,
    foot_forces_min_norm,
    foot_forces_stiffness,
    joint_torques,
    leg_stiffness_world,
    wrench_about_centroid,
)

PHX = get_preset("phantomx")
STANCE = Stance.default(PHX)


def test_torque_sign_by_virtual_work() -> None:
    """τ = −Jᵀ Rᵀ f holds the foot against the ground force f: for any small joint motion δq,
    τ · δq = −f_body · δp with δp the FK displacement (not J δq)."""
    rng = np.random.default_rng(4)
    L, eta = PHX.link_lengths, PHX.eta
    q = np.array(
        [
            [0.1, 0.3, -1.2],
            [-0.2, 0.1, -1.5],
            [0.0, -0.2, -1.0],
            [0.3, 0.4, -1.3],
            [-0.1, 0.2, -1.1],
            [0.2, 0.0, -0.9],
        ]
    )
    R = euler_to_matrix(np.array([0.1, -0.05, 0.08]))
    f_world = rng.normal(size=(6, 3)) + [0.0, 0.0, 5.0]
    tau = joint_torques(jacobian(q, L, eta)[None], R[None], f_world[None])[0]
    f_body = f_world @ R  # Rᵀ f per row
    h = 1e-7
    for _ in range(5):
        dq = rng.normal(size=(6, 3))
        dp = (fk(q + h * dq, L, eta) - fk(q - h * dq, L, eta)) / 2  # (6, 3), about h J dq
        np.testing.assert_allclose(
            np.sum(tau * dq, axis=1) * h, -np.sum(f_body * dp, axis=1), rtol=1e-6, atol=1e-15
        )


def test_equilibrium_basis_maps_forces_to_the_wrench_and_spans_its_null_space() -> None:
    feet = STANCE.feet_world
    A, A_pinv, N = equilibrium_basis(feet)
    m = len(feet)
    assert A.shape == (6, 3 * m) and A_pinv.shape == (3 * m, 6) and N.shape == (3 * m, 3 * m - 6)
    rng = np.random.default_rng(8)
    f = rng.normal(size=(m, 3))
    rho = feet - feet.mean(axis=0)
    np.testing.assert_allclose(A @ f.ravel(), np.concatenate([f.sum(0), np.cross(rho, f).sum(0)]))
    np.testing.assert_allclose(A @ A_pinv, np.eye(6), atol=1e-12)
    np.testing.assert_allclose(A @ N, 0.0, atol=1e-12)
    np.testing.assert_allclose(N.T @ N, np.eye(3 * m - 6), atol=1e-12)
    # the wrench about the centroid of forces that supply (F, M) about a CoM c
    c = feet.mean(axis=0) + [0.01, -0.02, 0.1]
    F, M = f.sum(0), np.cross(feet - c, f).sum(0)
    np.testing.assert_allclose(
        A @ f.ravel(), wrench_about_centroid(feet, c[None], F[None], M[None])[0]
    )
    np.testing.assert_allclose(wrench_about_centroid(feet, c, F, M), A @ f.ravel())  # (3,) inputs
    # the minimum-norm forces are the pseudo-inverse's
    w = wrench_about_centroid(feet, c[None], F[None], M[None])
    got = foot_forces_min_norm(feet, c[None], PHX.mass, force=F[None], moment=M[None])[0]
    np.testing.assert_allclose(got.ravel(), A_pinv @ w[0], atol=1e-10)


def test_the_equilibrium_map_on_uneven_ground() -> None:
    """Feet at different heights: the moment rows use every component of ρ = P − P̄."""
    rng = np.random.default_rng(12)
    feet = STANCE.feet_world + np.column_stack([np.zeros((6, 2)), rng.uniform(-0.03, 0.03, 6)])
    A, A_pinv, N = equilibrium_basis(feet)
    f = rng.normal(size=(6, 3))
    rho = feet - feet.mean(axis=0)
    np.testing.assert_allclose(A @ f.ravel(), np.concatenate([f.sum(0), np.cross(rho, f).sum(0)]))
    np.testing.assert_allclose(A @ N, 0.0, atol=1e-12)
    c = feet.mean(axis=0) + [0.0, 0.01, 0.12]
    F, M = f.sum(0), np.cross(feet - c, f).sum(0)
    got = foot_forces_min_norm(feet, c[None], PHX.mass, force=F[None], moment=M[None])[0]
    np.testing.assert_allclose(got.ravel(), A_pinv @ A @ f.ravel(), atol=1e-10)


def test_collinear_feet_lose_one_rank() -> None:
    """Feet on a line cannot resist a moment about it: rank 5, a null space of 3m − 5."""
    feet = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.25, 0.0, 0.0], [0.4, 0.0, 0.0]])
    A, _, N = equilibrium_basis(feet)
    assert N.shape == (12, 7)
    np.testing.assert_allclose(A @ N, 0.0, atol=1e-12)


def _random_stiffness(rng: np.random.Generator, n: int, m: int) -> np.ndarray:
    A = rng.normal(size=(n, m, 3, 3))
    return A @ np.swapaxes(A, -1, -2) * 500.0 + np.eye(3) * 100.0  # SPD, N/m


def test_stiffness_weighted_forces_balance_the_wrench_and_minimise_compliance_energy() -> None:
    """Σ f = F and Σ (P_i − c) × f = M exactly, and any internal force added (null space of the
    equilibrium map) raises Σ fᵀ K⁻¹ f: the distribution is the complementary-energy minimiser."""
    rng = np.random.default_rng(7)
    n, feet = 20, STANCE.feet_world
    com = feet.mean(axis=0) + rng.normal(scale=0.01, size=(n, 3)) + [0.0, 0.0, 0.1]
    F = rng.normal(size=(n, 3)) + [0.0, 0.0, 20.0]
    M = rng.normal(scale=0.3, size=(n, 3))
    K = _random_stiffness(rng, n, len(feet))
    f = foot_forces_stiffness(feet, com, K, F, M)
    assert np.allclose(f.sum(axis=1), F, atol=1e-9)
    moment = np.cross(feet[None] - com[:, None], f).sum(axis=1)
    assert np.allclose(moment, M, atol=1e-9)
    _, _, N = equilibrium_basis(feet)
    C = np.linalg.inv(K)

    def energy(forces: np.ndarray) -> np.ndarray:
        return np.einsum("nmi,nmij,nmj->n", forces, C, forces)

    for _ in range(20):
        z = N @ rng.normal(scale=0.5, size=N.shape[1])  # an internal force (3m,)
        assert np.all(energy(f + z.reshape(-1, 3)[None]) > energy(f))


def test_equal_isotropic_stiffness_is_the_minimum_norm_rule() -> None:
    rng = np.random.default_rng(8)
    feet = STANCE.feet_world
    com = feet.mean(axis=0) + rng.normal(scale=0.01, size=(5, 3)) + [0.0, 0.0, 0.1]
    F = rng.normal(size=(5, 3)) + [0.0, 0.0, 20.0]
    M = rng.normal(scale=0.3, size=(5, 3))
    K = np.broadcast_to(np.eye(3) * 1234.0, (5, len(feet), 3, 3))
    got = foot_forces_stiffness(feet, com, K, F, M)
    want = foot_forces_min_norm(feet, com, PHX.mass, force=F, moment=M)
    assert np.allclose(got, want, atol=1e-10)
    # only the stiffnesses' ratios count: scaling every leg alike changes nothing
    K2 = _random_stiffness(rng, 5, len(feet))
    a = foot_forces_stiffness(feet, com, K2, F, M)
    assert np.allclose(a, foot_forces_stiffness(feet, com, 7.0 * K2, F, M), atol=1e-10)


def test_leg_stiffness_is_the_servos_stiffness_seen_at_the_foot() -> None:
    """A foot pushed by δp (world) bends its joints by δq = (R J)⁻¹ δp; the servos answer
    τ = kp δq, which holds a force f with τ = Jᵀ Rᵀ f (virtual work): f = K δp."""
    rng = np.random.default_rng(9)
    q = np.array([[0.2, 0.5, -1.8], [-0.3, 0.3, -1.4]])[None]  # (1, 2, 3)
    J = jacobian(q, PHX.link_lengths, PHX.eta[:2])
    R = euler_to_matrix(np.array([0.2, -0.1, 0.05]))[None]
    kp = np.array([10.0, 20.0, 30.0])
    K = leg_stiffness_world(J, R, kp)
    assert np.allclose(K, np.swapaxes(K, -1, -2))
    assert np.all(np.linalg.eigvalsh(K) > 0)
    for i in range(2):
        dp = rng.normal(size=3) * 1e-3
        dq = np.linalg.solve(R[0] @ J[0, i], dp)
        f = K[0, i] @ dp
        assert np.allclose((R[0] @ J[0, i]).T @ f, kp * dq, rtol=1e-10, atol=1e-12)
