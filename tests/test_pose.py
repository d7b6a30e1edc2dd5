from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planners import LEG_NAMES, Stance
from planners.kinematics import fk, ik
from planners.pose import (
    estimate_pose,
    feet_hip_from_pose,
    joint_rates,
    joint_rates_and_accelerations,
    tripod_rotation_paper,
)
from planners.rotations import euler_accels_to_omega_dot, euler_rates_to_omega, euler_to_matrix


def pose_path(t: np.ndarray):
    """A smooth body path: Euler angles and translation, with exact first and second derivatives."""
    a = np.array([0.10, 0.12, -0.08])
    w = np.array([1.3, 0.7, 2.1])
    E = a * np.sin(w * t[:, None])
    Ed = a * w * np.cos(w * t[:, None])
    Edd = -a * w**2 * np.sin(w * t[:, None])
    b = np.array([0.01, -0.015, 0.012])
    v = np.array([0.9, 1.7, 1.1])
    p = np.array([0, 0, 0.09]) + b * np.sin(v * t[:, None])
    pd = b * v * np.cos(v * t[:, None])
    pdd = -b * v**2 * np.sin(v * t[:, None])
    return E, Ed, Edd, p, pd, pdd


def map_q(robot, stance, E, p):
    R = euler_to_matrix(E)
    sol = ik(
        feet_hip_from_pose(p, R, stance.feet_world, robot.hip_body),
        robot.link_lengths,
        robot.eta,
        with_jacobian=True,
    )
    return R, sol


def test_mapping_keeps_feet_planted(robot) -> None:
    stance = Stance.default(robot)
    t = np.linspace(0, 2, 50)
    E, _, _, p, _, _ = pose_path(t)
    R, sol = map_q(robot, stance, E, p)
    assert sol.reachable.all()
    feet = p[:, None, :] + np.einsum(
        "tij,tnj->tni", R, robot.hip_body + fk(sol.q, robot.link_lengths, robot.eta)
    )
    np.testing.assert_allclose(feet, np.broadcast_to(stance.feet_world, feet.shape), atol=1e-12)


def test_joint_rates_and_accelerations_match_numerical_derivatives_of_ik(robot) -> None:
    stance = Stance.default(robot)
    t = np.linspace(0.1, 2.0, 40)
    h = 1e-5
    E, Ed, Edd, p, pd, pdd = pose_path(t)
    R, sol = map_q(robot, stance, E, p)
    omega = euler_rates_to_omega(E, Ed)
    omega_dot = euler_accels_to_omega_dot(E, Ed, Edd)
    qd = joint_rates(sol.jacobian, R, omega, pd, p, stance.feet_world)
    qd2, qdd = joint_rates_and_accelerations(
        R,
        omega,
        omega_dot,
        pd,
        pdd,
        p,
        stance.feet_world,
        robot.link_lengths,
        robot.eta,
        q=sol.q,
    )
    np.testing.assert_allclose(qd2, qd, atol=1e-13)

    def q_at(tt):
        Et, _, _, pt, _, _ = pose_path(tt)
        return map_q(robot, stance, Et, pt)[1].q

    q_plus, q_minus = q_at(t + h), q_at(t - h)
    np.testing.assert_allclose(qd, (q_plus - q_minus) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(qdd, (q_plus - 2 * sol.q + q_minus) / h**2, atol=2e-3)
    # and the sign matters: a flipped mapping would be caught
    assert np.abs(qd).max() > 0.05


def test_translation_only_rates_are_inverse_jacobian_of_foot_motion(phantomx) -> None:
    stance = Stance.default(phantomx)
    p = phantomx.default_body_position
    R, sol = map_q(phantomx, stance, np.zeros((1, 3)), p[None])
    v = np.array([[0.0, 0.0, 0.01]])  # body rises: feet move down relative to the hips
    qd = joint_rates(sol.jacobian, R, np.zeros((1, 3)), v, p[None], stance.feet_world)
    foot_rate = np.einsum("tnij,tnj->tni", sol.jacobian, qd)
    np.testing.assert_allclose(foot_rate[0], np.tile([0, 0, -0.01], (6, 1)), atol=1e-15)


def test_kabsch_reduces_to_tripod_formula_on_exact_data(phantomx, rng) -> None:
    body = phantomx.hip_body + np.column_stack(
        [0.1 * phantomx.eta, np.zeros(6), -0.09 * np.ones(6)]
    )
    for tripod in (("RF", "RR", "LM"), ("LF", "LR", "RM")):
        idx = [LEG_NAMES.index(n) for n in tripod]
        R_true = Rotation.from_euler("ZYX", rng.uniform(-0.3, 0.3, 3)).as_matrix()
        feet_w = body[idx] @ R_true.T  # p = 0, the paper's case
        p, R, rms = estimate_pose(feet_w, body[idx])
        np.testing.assert_allclose(R, tripod_rotation_paper(feet_w, body[idx]), atol=1e-12)
        np.testing.assert_allclose(R, R_true, atol=1e-12)
        np.testing.assert_allclose(p, 0, atol=1e-12)
        assert rms < 1e-12


def test_kabsch_with_translation_and_noise(phantomx, rng) -> None:
    body = phantomx.hip_body + np.column_stack(
        [0.12 * phantomx.eta, np.zeros(6), -0.09 * np.ones(6)]
    )
    R_true = Rotation.from_euler("ZYX", [0.2, -0.1, 0.15]).as_matrix()
    p_true = np.array([0.02, -0.03, 0.1])
    sigma = 1e-3
    feet_w = body @ R_true.T + p_true + rng.normal(scale=sigma, size=body.shape)
    p, R, rms = estimate_pose(feet_w, body)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert np.linalg.norm(p - p_true) < 3 * sigma
    assert Rotation.from_matrix(R.T @ R_true).magnitude() < 0.03
    assert 0.3 * sigma < rms < 3 * sigma
    # the paper's formula on a noisy tripod does not return a rotation
    M = tripod_rotation_paper(feet_w[[0, 2, 4]] - p_true, body[[0, 2, 4]])
    assert np.abs(M.T @ M - np.eye(3)).max() > 1e-3


def test_kabsch_rejects_degenerate_input() -> None:
    with pytest.raises(ValueError, match="at least 3 feet"):
        estimate_pose(np.zeros((2, 3)), np.zeros((2, 3)))
    line = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with pytest.raises(ValueError, match="collinear"):
        estimate_pose(line, line)
