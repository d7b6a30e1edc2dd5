from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planners import PRESETS, get_preset
from planners.kinematics import (
    IKReason,
    condition_number,
    fk,
    fk_bias_acceleration,
    ik,
    ik_paper_literal,
    jacobian,
    jacobian_det,
    leg_solve,
    leg_trig,
    manipulability,
)
from planners.stack3 import solve3

angle = st.floats(min_value=-1.0, max_value=1.0)


def random_reachable_q(rng: np.random.Generator, n: int) -> np.ndarray:
    """Joint angles on the IK's branch: any θ1 (no half-plane rule), knee strictly bent down."""
    q = np.empty((n, 3))
    q[:, 0] = rng.uniform(-np.pi + 0.02, np.pi - 0.02, n)
    q[:, 1] = rng.uniform(-1.5, 1.5, n)
    q[:, 2] = rng.uniform(-np.pi + 0.02, -0.02, n)
    return q


@pytest.mark.parametrize("name", sorted(PRESETS))
@given(
    t1=st.floats(-np.pi + 1e-3, np.pi - 1e-3),
    t2=st.floats(-1.5, 1.5),
    t3=st.floats(-np.pi + 1e-3, -1e-3),
    side=st.sampled_from([1.0, -1.0]),
)
def test_fk_ik_round_trip(name: str, t1: float, t2: float, t3: float, side: float) -> None:
    robot = get_preset(name)
    q = np.array([t1, t2, t3])
    p = fk(q, robot.link_lengths, side)
    if leg_trig(q, robot.link_lengths).r <= 1e-9:  # r ≤ 0: foot past the coxa axis, θ1 ± π
        return
    sol = ik(p, robot.link_lengths, side)
    assert sol.reachable
    np.testing.assert_allclose(fk(sol.q, robot.link_lengths, side), p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sol.q, q, rtol=0, atol=1e-6)  # angles: arccos loses digits near ±1


def test_fk_ik_round_trip_dense_all_legs(robot, rng) -> None:
    q = random_reachable_q(rng, 24000).reshape(-1, 6, 3)
    p = fk(q, robot.link_lengths, robot.eta)
    ok = leg_trig(q, robot.link_lengths).r > 1e-9  # every θ1; r ≤ 0 is the θ1 ± π branch
    sol = ik(p, robot.link_lengths, robot.eta)
    assert ok.mean() > 0.5 and sol.reachable[ok].all()  # no half-plane rule on θ1
    err = np.linalg.norm(fk(sol.q, robot.link_lengths, robot.eta) - p, axis=-1)[ok]
    assert err.max() < 1e-12
    np.testing.assert_allclose(sol.q[ok], q[ok], atol=1e-6)


def test_paper_literal_theta2_fails_round_trip(phantomx) -> None:
    """The paper's θ2 = arccos(…) − atan2(z, x') mirrors z. Do not 'fix' IK back to it."""
    p = np.array([0.12, 0.03, -0.09])  # foot below the hip, as when standing
    L = phantomx.link_lengths
    q_paper = ik_paper_literal(p, L, 1.0)
    p_back = fk(q_paper, L, 1.0)
    assert np.linalg.norm(p_back - p) > 0.05
    assert p_back[2] > 0  # the foot comes back above the hip
    np.testing.assert_allclose(fk(ik(p, L, 1.0).q, L, 1.0), p, atol=1e-12)


def test_ik_reasons(phantomx) -> None:
    L = phantomx.link_lengths
    pts = np.array(
        [
            [0.30, 0.0, -0.05],  # beyond l1 + l2 + l3
            [0.052 + 0.01, 0.0, -0.01],  # D < l3 - l2
            [-0.12, 0.03, -0.09],  # body side of a right hip: reachable, θ1 past 90°
            [0.12, 0.0, -0.09],  # fine
        ]
    )
    sol = ik(pts, L, 1.0)
    assert list(sol.reason) == [IKReason.TOO_FAR, IKReason.TOO_CLOSE, 0, 0]
    assert list(sol.reachable) == [False, False, True, True]
    assert np.isnan(sol.q[:2]).all() and np.isfinite(sol.q[2:]).all()
    assert sol.q[2, 0] == pytest.approx(np.arctan2(0.03, -0.12))  # 166°: joint limits decide
    np.testing.assert_allclose(fk(sol.q[2:], L, 1.0), pts[2:], atol=1e-12)
    # seen from a left hip the sides swap: the same point is now outward
    assert ik(pts[2], L, -1.0).q[0] == pytest.approx(np.arctan2(0.03, 0.12))


def test_jacobian_matches_central_differences(robot, rng) -> None:
    q = random_reachable_q(rng, 300).reshape(-1, 6, 3)
    L, eta = robot.link_lengths, robot.eta
    J = jacobian(q, L, eta)
    h = 1e-6
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = h
        fd = (fk(q + dq, L, eta) - fk(q - dq, L, eta)) / (2 * h)
        scale = np.abs(J).max(axis=(-1, -2))[..., None]
        rel_err = np.abs(fd - J[..., :, k]) / scale
        assert rel_err.max() < 1e-7, f"column {k}: relative error {rel_err.max():.2e}"


def test_fused_ik_jacobian_equals_analytic(robot, rng) -> None:
    q = random_reachable_q(rng, 600).reshape(-1, 6, 3)
    L, eta = robot.link_lengths, robot.eta
    p = fk(q, L, eta)
    sol = ik(p, L, eta, with_jacobian=True)
    ok = sol.reachable
    assert sol.jacobian is not None
    np.testing.assert_allclose(sol.jacobian[ok], jacobian(sol.q, L, eta)[ok], atol=1e-12)


def test_det_and_singularity_measures(robot, rng) -> None:
    q = random_reachable_q(rng, 120).reshape(-1, 6, 3)
    L, eta = robot.link_lengths, robot.eta
    J = jacobian(q, L, eta)
    np.testing.assert_allclose(jacobian_det(q, L, eta), np.linalg.det(J), atol=1e-14)
    np.testing.assert_allclose(
        manipulability(J), np.sqrt(np.linalg.det(J @ np.swapaxes(J, -1, -2)))
    )
    straight = np.array([0.3, 0.2, 0.0])  # knee straight: singular
    assert abs(jacobian_det(straight, L, 1.0)) < 1e-15
    assert condition_number(jacobian(straight, L, 1.0)) > 1e12
    assert np.all(condition_number(J) >= 1.0)


def test_bias_acceleration_matches_second_difference(robot, rng) -> None:
    """J̇q̇ = d²/dt² FK(q + t q̇) at t = 0."""
    q = random_reachable_q(rng, 60).reshape(-1, 6, 3)
    qd = rng.normal(size=q.shape)
    L, eta = robot.link_lengths, robot.eta
    h = 1e-4
    fd = (fk(q + h * qd, L, eta) - 2 * fk(q, L, eta) + fk(q - h * qd, L, eta)) / h**2
    np.testing.assert_allclose(fk_bias_acceleration(q, qd, L, eta), fd, atol=1e-6)


def test_ik_blocks_slice_a_per_point_eta_and_copy_everything(phantomx, rng) -> None:
    """Over 2048 rows IK runs in blocks; a per-point η (N,) must be sliced with p, and every
    output (q, reason, J, trig) copied from each block."""
    L = phantomx.link_lengths
    n = 5000
    q = random_reachable_q(rng, n)
    eta = rng.choice([-1.0, 1.0], n)
    p = fk(q, L, eta)
    p[::7] *= 3.0  # some unreachable rows in every block
    big = ik(p, L, eta, with_trig=True)
    parts = [ik(p[s : s + 1000], L, eta[s : s + 1000], with_trig=True) for s in range(0, n, 1000)]
    np.testing.assert_array_equal(big.q, np.concatenate([s.q for s in parts]))
    np.testing.assert_array_equal(big.reason, np.concatenate([s.reason for s in parts]))
    np.testing.assert_array_equal(big.jacobian, np.concatenate([s.jacobian for s in parts]))
    for name in ("c1", "s1", "c2", "s2", "c23", "s23", "r"):
        got = getattr(big.trig, name)
        want = np.concatenate([getattr(s.trig, name) for s in parts])
        np.testing.assert_array_equal(got, want, err_msg=name)
    assert (~big.reachable).sum() >= n // 7 - 1 and big.reachable.sum() > n // 2


@pytest.mark.parametrize("eta", [1.0, -1.0])
def test_the_legs_own_solve_inverts_its_jacobian(eta: float) -> None:
    """leg_solve (θ̇1 from the horizontal rates, then a 2 × 2 system) gives J w = b to round-off,
    and the same w as Cramer's rule on the 3 × 3 J, on both sides of the body."""
    rng = np.random.default_rng(11)
    q = random_reachable_q(rng, 2000)
    L = get_preset("phantomx").link_lengths
    J = jacobian(q, L, eta)
    b = rng.normal(size=(2000, 3))
    w = np.stack(leg_solve(leg_trig(q, L), L, eta, b[:, 0], b[:, 1], b[:, 2]), axis=-1)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J, w), b, atol=1e-9, rtol=1e-9)
    cond = condition_number(J)
    ok = cond < 1e4  # where J is well conditioned the two solves agree closely
    np.testing.assert_allclose(w[ok], solve3(J[ok], b[ok]), rtol=1e-8, atol=1e-9)
