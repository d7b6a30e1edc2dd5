"""The Newton–Euler wrench, foot forces (minimum-norm and planned) and their verifier checks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import get_preset
from planners.backends.kit import map_path, path_derivatives, straight_path
from planners.limits import Limits
from planners.metrics import trajectory_torques
from planners.planning import PlanningProblem, plan
from planners.robot import GRAVITY
from planners.rotations import euler_to_matrix
from planners.statics import (
    body_wrench,
    equilibrium_basis,
    foot_forces_min_norm,
    support_forces,
    wrench_about_centroid,
)
from planners.verify import verify

PHX = get_preset("phantomx")
# a CoM off the body origin, so that ω̇ × r and ω × (ω × r) matter
OFFSET = PHX.model_copy(update={"com_body": (0.012, -0.02, 0.015)})
G = np.radians([4.0, 5.0, -6.0])


def _rotation_path(t: np.ndarray) -> tuple[np.ndarray, ...]:
    """A smooth body motion with its exact rates, for finite-difference re-checks."""
    E = np.stack([0.3 * np.sin(2 * t), 0.2 * np.cos(3 * t), 0.25 * np.sin(t + 1)], axis=1)
    p = np.stack([0.02 * np.sin(t), 0.01 * t**2, 0.1 + 0.01 * np.cos(2 * t)], axis=1)
    return p, E


def _fd(f: np.ndarray, h: float) -> np.ndarray:
    return (f[2:] - f[:-2]) / (2 * h)


def test_wrench_at_rest_is_the_weight() -> None:
    R = euler_to_matrix(np.array([[0.1, -0.2, 0.3]]))
    z = np.zeros((1, 3))
    F, M = body_wrench(OFFSET, R, z, z, z)
    np.testing.assert_allclose(F, [[0, 0, OFFSET.mass * GRAVITY]], atol=1e-12)
    np.testing.assert_allclose(M, 0, atol=1e-15)


def test_wrench_is_the_rate_of_momentum_by_finite_differences() -> None:
    """F − m g ẑ = d/dt (m ċ) and M = d/dt (I_w ω), each from samples of the pose alone."""
    h = 1e-4
    t = np.arange(0.0, 1.0, h)
    p, E = _rotation_path(t)
    R = euler_to_matrix(E)
    Rd = np.gradient(R, h, axis=0)
    omega_hat = Rd @ np.swapaxes(R, 1, 2)  # Ṙ Rᵀ = [ω]×
    omega = np.stack([omega_hat[:, 2, 1], omega_hat[:, 0, 2], omega_hat[:, 1, 0]], axis=1)
    omega_dot = np.gradient(omega, h, axis=0)
    acc = np.gradient(np.gradient(p, h, axis=0), h, axis=0)
    F, M = body_wrench(OFFSET, R, acc, omega, omega_dot)
    c = p + R @ OFFSET.com
    mom = OFFSET.mass * _fd(c, h)
    I_w = R @ np.asarray(OFFSET.inertia_body) @ np.swapaxes(R, 1, 2)
    L = np.einsum("nij,nj->ni", I_w, omega)
    inner = slice(2, -2)
    np.testing.assert_allclose((F - [0, 0, OFFSET.mass * GRAVITY])[inner], _fd(mom, h), atol=2e-5)
    np.testing.assert_allclose(M[inner], _fd(L, h)[1:-1], atol=2e-6)
    assert np.abs(M).max() > 1e-3  # the test has something to compare


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.lists(st.floats(-5, 5), min_size=6, max_size=6), st.integers(3, 6))
def test_min_norm_balances_and_is_the_pseudo_inverse(w: list[float], m: int) -> None:
    feet = PHX.default_feet_world[:m] if m > 3 else PHX.default_feet_world[[0, 2, 4]]
    com = np.array([[0.01, -0.02, 0.1]])
    F = np.array([w[:3]]) + [0, 0, 20.0]
    M = np.array([w[3:]])
    f = foot_forces_min_norm(feet, com, PHX.mass, force=F, moment=M)
    np.testing.assert_allclose(f.sum(axis=1), F, atol=1e-10)
    np.testing.assert_allclose(np.cross(feet - com[0], f[0]).sum(axis=0), M[0], atol=1e-10)
    A, _, N = equilibrium_basis(feet)
    wc = wrench_about_centroid(feet, com, F, M)
    np.testing.assert_allclose(f[0].ravel(), np.linalg.pinv(A) @ wc[0], atol=1e-10)
    np.testing.assert_allclose(A @ N, 0, atol=1e-12)
    assert N.shape == (3 * m, 3 * m - 6)


def test_torques_are_affine_in_path_acceleration_and_speed_squared() -> None:
    pr = PlanningProblem.create(OFFSET, G)
    path = straight_path(pr)
    s = np.linspace(0.0, 1.0, 21)
    pd = path_derivatives(pr, path, s)
    rng = np.random.default_rng(3)
    sd, sdd = rng.uniform(0, 3, 21), rng.uniform(-5, 5, 21)
    traj = map_path(pr, path, s, s, sd, sdd).trajectory
    direct = trajectory_torques(OFFSET, pr.stance, traj)
    np.testing.assert_allclose(pd.torques(sd, sdd), direct, atol=1e-12)
    assert np.abs(pd.tau_sd2).max() > 1e-6 and np.abs(pd.tau_sdd).max() > 1e-6


def _planned(traj, forces):
    return replace(traj, foot_forces=forces)


@pytest.fixture(scope="module")
def case():
    pr = PlanningProblem.create(PHX, G)
    res = plan(pr)
    traj = res.trajectory
    mn = support_forces(
        PHX,
        pr.stance.feet_world,
        traj.position,
        traj.R,
        traj.acceleration,
        traj.omega,
        traj.omega_dot,
    )
    return pr, traj, mn


def test_the_verifier_uses_the_dynamic_wrench(case) -> None:
    pr, traj, _ = case
    rep = verify(PHX, pr.stance, traj, pr.limits)
    assert rep.torque_model == "min_norm"
    assert rep["force_balance"].status == "skipped" and rep["friction_cone"].status == "skipped"
    tau = trajectory_torques(PHX, pr.stance, traj)
    static = trajectory_torques(
        PHX,
        pr.stance,
        replace(
            traj,
            acceleration=0 * traj.acceleration,
            omega=0 * traj.omega,
            omega_dot=0 * traj.omega_dot,
        ),
    )
    assert np.abs(tau - static).max() > 1e-3  # the dynamic part is there
    w = rep["joint_torque"].worst
    leg, j = pr.stance.support.index(w.leg), ("coxa", "femur", "tibia").index(w.joint[3:])
    assert w.value == pytest.approx(tau[w.sample, leg, j], abs=1e-12)


def test_planned_forces_with_internal_forces_pass_and_give_their_torques(case) -> None:
    pr, traj, mn = case
    _, _, N = equilibrium_basis(pr.stance.feet_world)
    squeeze = (N @ np.full(N.shape[1], 0.05)).reshape(-1, 3)  # internal: no net wrench
    forces = mn + squeeze[None]
    rep = verify(PHX, pr.stance, _planned(traj, forces), pr.limits)
    assert rep.torque_model == "foot_forces"
    assert rep["force_balance"].status == "passed", rep["force_balance"]
    assert rep["friction_cone"].status == "passed"
    tau = trajectory_torques(PHX, pr.stance, _planned(traj, forces))
    tau_mn = trajectory_torques(PHX, pr.stance, traj)
    assert np.abs(tau - tau_mn).max() > 1e-4  # the planned forces, not the min-norm ones


def test_unbalanced_forces_fail_with_the_instant(case) -> None:
    pr, traj, mn = case
    forces = mn.copy()
    k = traj.n // 3
    forces[k, 2, 2] += 1e-3 * PHX.mass * GRAVITY  # 0.1 % of the weight on one foot, once
    rep = verify(PHX, pr.stance, _planned(traj, forces), pr.limits)
    c = rep["force_balance"]
    assert c.status == "failed" and c.n_failed == 1 and c.worst.sample == k
    assert not rep.feasible


def test_friction_cone_exactly_at_the_edge_passes_and_just_over_fails(case) -> None:
    pr, traj, mn = case
    mu = pr.limits.friction
    k, leg = 5, 1
    fz = mn[k, leg, 2]
    forces = mn.copy()
    forces[k, leg, :2] = [mu * fz, 0.0]  # on the cone (the balance check is not the point)
    rep = verify(PHX, pr.stance, _planned(traj, forces), pr.limits)
    c = rep["friction_cone"]
    assert c.status == "passed" and c.worst.ratio == pytest.approx(1.0, abs=1e-12)
    forces[k, leg, :2] = [mu * fz * (1 + 1e-9), 0.0]
    c = verify(PHX, pr.stance, _planned(traj, forces), pr.limits)["friction_cone"]
    assert c.status == "failed" and c.worst.leg == pr.stance.support[leg] and c.worst.sample == k
    assert c.worst.value == pytest.approx(mu * fz * (1 + 1e-9)) and c.worst.limit == mu * fz
    assert c.worst.margin == pytest.approx(c.worst.limit - c.worst.value, abs=1e-15)
    forces = mn.copy()
    forces[k, leg] = [0.0, 0.0, -1e-9]  # pulling, however little
    c = verify(PHX, pr.stance, _planned(traj, forces), pr.limits)["friction_cone"]
    assert c.status == "failed"
    forces[k, leg] = 0.0  # an unloaded foot is inside the cone
    assert verify(PHX, pr.stance, _planned(traj, forces), pr.limits)["friction_cone"].passed


def test_friction_is_a_limit_from_the_robot_and_must_be_positive() -> None:
    assert Limits.from_robot(PHX).friction == PHX.friction == 0.5
    with pytest.raises(ValueError, match="friction"):
        Limits.from_robot(PHX, friction=0.0)
