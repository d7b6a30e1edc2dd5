from __future__ import annotations

import numpy as np
import pytest
from helpers import quintic_trajectory, with_

from planners import Stance
from planners.kinematics import jacobian
from planners.limits import Limits
from planners.statics import foot_forces_min_norm, joint_torques
from planners.verify import CHECKS, verify

E_TILT = np.radians([5.0, 6.0, -8.0])


@pytest.fixture
def six(phantomx):
    return Stance.default(phantomx)


def test_correct_trajectory_passes_every_check(robot) -> None:
    stance = Stance.default(robot)
    E1 = np.radians([3.0, 4.0, -5.0])
    traj = quintic_trajectory(robot, stance, E1, T=1.0, p1=robot.default_body_position + 0.003)
    rep = verify(robot, stance, traj)
    assert rep.feasible, rep.summary()
    assert [c.name for c in rep.checks] == list(CHECKS)
    assert rep["foot_drift"].worst.value < 1e-12
    assert rep["consistency"].worst.ratio < 0.1
    assert rep.min_normal_force > 0


def test_sign_error_in_qd_is_caught(phantomx, six) -> None:
    traj = quintic_trajectory(phantomx, six, E_TILT)
    bad = traj.qd.copy()
    bad[:, 2, 1] *= -1  # RR.femur velocity with the wrong sign
    rep = verify(phantomx, six, with_(traj, qd=bad))
    c = rep["consistency"]
    assert not rep.feasible and c.status == "failed"
    assert c.worst.joint == "RR.femur"
    assert 0.0 < c.worst.time < 1.0
    assert [f.name for f in rep.failed] == ["consistency"]


def test_one_sample_past_a_position_limit(phantomx, six) -> None:
    traj = quintic_trajectory(phantomx, six, E_TILT)
    k, leg, j = 37, 4, 2  # LM.tibia at t = 0.37 s
    q_max = traj.q[:, leg, j].max() + 1e-3
    limits = Limits.from_robot(
        phantomx, q_max=np.where(np.arange(18).reshape(6, 3) == 4 * 3 + j, q_max, phantomx.q_max)
    )
    q = traj.q.copy()
    q[k, leg, j] = q_max + 1e-4
    rep = verify(phantomx, six, with_(traj, q=q), limits)
    c = rep["joint_position"]
    assert c.status == "failed" and c.n_failed == 1
    assert (c.worst.joint, c.worst.sample) == ("LM.tibia", k)
    assert c.worst.margin == pytest.approx(-1e-4, abs=1e-12)
    assert c.worst.limit == pytest.approx(q_max)
    assert c.first_failure_time == pytest.approx(0.37)
    # the planted jump also shows as a foot moving and as an inconsistent velocity
    assert rep["foot_drift"].status == "failed" and rep["foot_drift"].worst.sample == k
    assert rep["consistency"].status == "failed"


def test_a_foot_that_moves(phantomx, six) -> None:
    traj = quintic_trajectory(phantomx, six, E_TILT)
    q = traj.q.copy()
    q[50:, 0, 0] += 1e-6  # RF coxa creeps: the foot slides ~0.1 µm
    rep = verify(phantomx, six, with_(traj, q=q))
    c = rep["foot_drift"]
    assert c.status == "failed" and c.worst.leg == "RF" and c.n_failed == 51
    assert 1e-8 < c.worst.value < 1e-6


@pytest.mark.parametrize(
    ("check", "override"),
    [
        ("joint_velocity", {"velocity": np.array([0.05, 0.05, 0.05])}),
        ("joint_acceleration", {"acceleration": np.array([0.2, 0.2, 0.2])}),
        ("joint_jerk", {"jerk": np.array([1.0, 1.0, 1.0])}),
        ("joint_torque", {"torque": np.array([0.05, 0.05, 0.05])}),
        ("torque_speed", {"omega_no_load": np.array([0.15, 0.15, 0.15])}),
        ("singularity", {"manipulability_floor": 0.6}),
        ("stability", {"min_stability_margin": 0.25}),
    ],
)
def test_each_limit_is_enforced(phantomx, six, check, override) -> None:
    traj = quintic_trajectory(phantomx, six, E_TILT)
    assert verify(phantomx, six, traj).feasible
    rep = verify(phantomx, six, traj, Limits.from_robot(phantomx, **override))
    c = rep[check]
    assert c.status == "failed", rep.summary()
    assert c.worst.ratio > 1 and c.worst.margin < 0
    assert not rep.feasible


def test_velocity_worst_case_is_exact(phantomx, six) -> None:
    traj = quintic_trajectory(phantomx, six, E_TILT)
    v = np.abs(traj.qd)
    k, leg, j = np.unravel_index(np.argmax(v), v.shape)
    lim = Limits.from_robot(phantomx, velocity=np.full(3, v.max() * 0.999))
    c = verify(phantomx, six, traj, lim)["joint_velocity"]
    assert (
        c.worst.sample == k
        and c.worst.joint == f"{six.support[leg]}.{['coxa', 'femur', 'tibia'][j]}"
    )
    assert c.worst.ratio == pytest.approx(1 / 0.999)


def test_unreachable_pose_is_reported(phantomx, six) -> None:
    p1 = phantomx.default_body_position + [0.0, 0.0, 0.15]  # lift the body out of reach
    traj = quintic_trajectory(phantomx, six, (0, 0, 0), p1=p1)
    rep = verify(phantomx, six, traj)
    c = rep["reachability"]
    assert c.status == "failed" and c.n_failed > 0
    # approaching the stretched-leg singularity, limits fail before reach is lost
    assert rep.first_failure.first_failure_time <= c.first_failure_time
    assert rep["singularity"].status == "failed"
    assert rep["joint_acceleration"].first_failure_time < c.first_failure_time


def test_torque_matches_hand_computation_standing(phantomx, six) -> None:
    """Level standing, six symmetric legs: weight shared ~equally; femur torque ≈ −x' f_z."""
    traj = quintic_trajectory(phantomx, six, (0, 0, 0), T=0.1)
    rep = verify(phantomx, six, traj)
    c = rep["joint_torque"]
    # by symmetry of the min-norm solution each foot carries mg/6 vertically; the femur lever is x'
    f_z = phantomx.mass * 9.80665 / 6
    xp = 0.12 - phantomx.links.coxa
    assert c.status == "passed"
    q = traj.q[:1]
    forces = foot_forces_min_norm(six.feet_world, traj.position[:1], phantomx.mass)
    np.testing.assert_allclose(forces.sum(axis=1)[0], [0, 0, phantomx.mass * 9.80665], atol=1e-9)
    tau = joint_torques(jacobian(q, phantomx.link_lengths, phantomx.eta), traj.R[:1], forces)
    np.testing.assert_allclose(np.abs(tau[0, :, 1]), f_z * xp, rtol=0.2)
