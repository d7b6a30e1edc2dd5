"""Kinematics at its edges: reach exactly at |l2 − l3| and l2 + l3 (reachable) and one ulp past
(not), the θ2 branch cut, the normalised manipulability against |det J|, the small linear
algebra against numpy, and the blocked path for long inputs with per-leg η."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import get_preset
from planners.kinematics import (
    IKReason,
    condition_number,
    fk,
    ik,
    jacobian,
    jacobian_det,
    leg_trig,
    normalised_manipulability,
)
from planners.stack3 import cross3, dot3, solve3

# dyadic lengths: every step of the reach test is exact in floating point
L = np.array([0.0625, 0.0625, 0.125])


def test_reach_exactly_at_the_outer_edge_and_one_ulp_past() -> None:
    edge = np.array([L.sum(), 0.0, 0.0])  # D = l2 + l3 exactly: the stretched leg
    sol = ik(edge, L, 1.0)
    assert sol.reachable and sol.reason == IKReason.OK
    np.testing.assert_allclose(sol.q, [0.0, 0.0, 0.0], atol=1e-7)
    past = np.array([np.nextafter(L.sum(), np.inf), 0.0, 0.0])
    sol = ik(past, L, 1.0)
    assert not sol.reachable and sol.reason == IKReason.TOO_FAR and np.isnan(sol.q).all()


def test_reach_exactly_at_the_inner_edge_and_one_ulp_inside() -> None:
    inner = np.array([L[0] + (L[2] - L[1]), 0.0, 0.0])  # D = l3 − l2: the folded knee
    sol = ik(inner, L, 1.0)
    assert sol.reachable and sol.reason == IKReason.OK
    assert sol.q[2] == pytest.approx(-np.pi)  # θ3 = arccos(1) − π
    np.testing.assert_allclose(fk(sol.q, L, 1.0), inner, atol=1e-12)
    inside = np.array([np.nextafter(inner[0], -np.inf), 0.0, 0.0])
    sol = ik(inside, L, 1.0)
    assert not sol.reachable and sol.reason == IKReason.TOO_CLOSE and np.isnan(sol.q).all()


def test_the_edges_through_the_vertical_too() -> None:
    """The same edges with the foot straight below the femur joint (x' = 0, D = |z|)."""
    below = np.array([L[0], 0.0, -(L[1] + L[2])])
    sol = ik(below, L, -1.0)
    assert sol.reachable
    assert sol.q[1] == pytest.approx(-np.pi / 2) and sol.q[2] == pytest.approx(0.0, abs=1e-7)
    assert not ik(below * [1, 1, 1 + 1e-15], L, -1.0).reachable


def test_theta2_stays_in_its_range_across_the_branch_cut() -> None:
    """Feet inside the coxa radius (x' < 0) and above the femur joint make atan2(z, x') +
    arccos B pass π: θ2 is wrapped into (−π, π] (an FK round trip alone cannot see the wrap)."""
    phx = get_preset("phantomx")
    l1, l2, l3 = phx.link_lengths
    r = np.linspace(0.005, 0.03, 6)
    z = np.linspace(0.06, 0.08, 6)
    p = np.stack([r, np.zeros(6), z], axis=1)
    xp, D = r - l1, np.hypot(r - l1, z)
    raw = np.arctan2(z, xp) + np.arccos((l2 * l2 - l3 * l3 + D * D) / (2 * l2 * D))
    assert np.all(raw > np.pi)  # every point is past the cut before wrapping
    sol = ik(p, phx.link_lengths, 1.0)
    assert sol.reachable.all()
    np.testing.assert_allclose(sol.q[:, 1], raw - 2 * np.pi, atol=1e-12)
    assert np.all(sol.q[:, 1] > -np.pi) and np.all(sol.q[:, 1] <= np.pi)
    np.testing.assert_allclose(fk(sol.q, phx.link_lengths, 1.0), p, atol=1e-12)
    # on the near side of the cut nothing is wrapped
    sol = ik(np.array([0.12, 0.0, -0.09]), phx.link_lengths, 1.0)
    assert -np.pi / 2 < sol.q[1] < np.pi / 2


def _random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    q = np.empty((n, 3))
    q[:, 0] = rng.uniform(-2.5, 2.5, n)
    q[:, 1] = rng.uniform(-1.4, 1.4, n)
    q[:, 2] = rng.uniform(-np.pi + 0.05, -0.05, n)
    return q


def test_normalised_manipulability_is_det_over_its_maximum() -> None:
    rng = np.random.default_rng(11)
    for name in ("phantomx", "pxmark4"):
        Lr = get_preset(name).link_lengths
        q = _random_q(rng, 400)
        want = np.abs(jacobian_det(q, Lr, 1.0)) / (Lr[1] * Lr[2] * Lr.sum())
        np.testing.assert_allclose(normalised_manipulability(q, Lr), want, rtol=1e-12)
        np.testing.assert_allclose(
            normalised_manipulability(q, Lr, leg_trig(q, Lr)), want, rtol=1e-12
        )
        np.testing.assert_allclose(
            np.abs(np.linalg.det(jacobian(q, Lr, -1.0))) / (Lr[1] * Lr[2] * Lr.sum()),
            want,
            rtol=1e-9,
        )
    # 1 at the best pose (stretched horizontally, knee at a right angle is not it: r = Σl
    # needs a straight leg, where sin θ3 = 0): bounded by 1, and 0 exactly at the singularity
    assert normalised_manipulability(np.array([0.0, 0.0, 0.0]), L) == 0.0
    assert normalised_manipulability(np.array([0.3, 0.0, -np.pi / 2]), L) == pytest.approx(
        (L[0] + L[1]) / L.sum()
    )


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(0, 2**31))
def test_small_linear_algebra_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(5, 4, 3)), rng.normal(size=(5, 4, 3))
    np.testing.assert_allclose(cross3(a, b), np.cross(a, b), atol=1e-14)
    np.testing.assert_allclose(dot3(a, b), np.einsum("...i,...i", a, b), atol=1e-14)
    J = rng.normal(size=(7, 3, 3)) + 2 * np.eye(3)
    x = rng.normal(size=(7, 3))
    np.testing.assert_allclose(solve3(J, np.einsum("nij,nj->ni", J, x)), x, atol=1e-9)
    np.testing.assert_allclose(solve3(J, x), np.linalg.solve(J, x[..., None])[..., 0], atol=1e-9)
    cn = condition_number(J)
    s = np.linalg.svd(J, compute_uv=False)
    np.testing.assert_allclose(cn, s[:, 0] / s[:, 2], rtol=1e-12)


def test_long_inputs_with_per_leg_eta_through_the_blocked_path() -> None:
    """(n, 6, 3) points with η per leg (6,): over 2048 rows the blocks broadcast η unsliced."""
    phx = get_preset("phantomx")
    Lp, eta = phx.link_lengths, phx.eta
    rng = np.random.default_rng(5)
    n = 2049 + 700  # two blocks, the second partial
    q = _random_q(rng, n * 6).reshape(n, 6, 3)
    p = fk(q, Lp, eta)
    p[::5, 2] *= 4.0  # some unreachable points in both blocks
    big = ik(p, Lp, eta, with_jacobian=True)
    small = [ik(p[s : s + 500], Lp, eta, with_jacobian=True) for s in range(0, n, 500)]
    np.testing.assert_array_equal(big.q, np.concatenate([s.q for s in small]))
    np.testing.assert_array_equal(big.reason, np.concatenate([s.reason for s in small]))
    np.testing.assert_array_equal(big.jacobian, np.concatenate([s.jacobian for s in small]))
    assert big.trig is None
    ok = big.reachable
    np.testing.assert_allclose(fk(big.q, Lp, eta)[ok], p[ok], atol=1e-12)
    assert (~ok).any() and ok[2048:].all(axis=-1).any()


def test_exactly_2048_rows_is_one_block() -> None:
    phx = get_preset("phantomx")
    rng = np.random.default_rng(6)
    q = _random_q(rng, 2048)
    p = fk(q, phx.link_lengths, 1.0)
    sol = ik(p, phx.link_lengths, 1.0, with_trig=True)
    assert sol.trig is not None and sol.jacobian is not None
    ok = sol.reachable
    assert ok.sum() > 1000
    np.testing.assert_allclose(sol.trig.r[ok], leg_trig(sol.q, phx.link_lengths).r[ok], atol=1e-12)


def test_the_trig_from_ik_is_the_trig_of_its_solution() -> None:
    phx = get_preset("phantomx")
    Lp = phx.link_lengths
    rng = np.random.default_rng(9)
    q = _random_q(rng, 300)
    sol = ik(fk(q, Lp, phx.eta[0]), Lp, phx.eta[0], with_trig=True)
    ok = sol.reachable
    ref = leg_trig(sol.q[ok], Lp)
    for name in ("c1", "s1", "c2", "s2", "c23", "s23", "r"):
        np.testing.assert_allclose(getattr(sol.trig, name)[ok], getattr(ref, name), atol=1e-12)
    assert ik(fk(q, Lp, 1.0), Lp, 1.0).trig is None  # only when asked for
    assert ik(fk(q, Lp, 1.0), Lp, 1.0).jacobian is None


def test_the_paper_literal_ik_is_the_mirrored_theta2() -> None:
    """θ1 and θ3 as ours; θ2 = arccos B − atan2(z, x′) where ours is atan2(z, x′) + arccos B."""
    from planners.kinematics import ik_paper_literal

    phx = get_preset("phantomx")
    Lp = phx.link_lengths
    rng = np.random.default_rng(10)
    q = _random_q(rng, 200)
    q[:, 1] = rng.uniform(-0.6, 0.6, 200)
    for eta in (1.0, -1.0):
        p = fk(q, Lp, eta)
        sol = ik(p, Lp, eta)
        with np.errstate(invalid="ignore"):
            paper = ik_paper_literal(p, Lp, eta)
        ok = sol.reachable & np.isfinite(paper).all(axis=1) & (np.abs(sol.q[:, 1]) < 3.0)
        assert ok.sum() > 150
        xp = np.hypot(p[ok, 0], p[ok, 1]) - Lp[0]
        np.testing.assert_allclose(paper[ok][:, [0, 2]], sol.q[ok][:, [0, 2]], atol=1e-9)
        want = sol.q[ok, 1] - 2 * np.arctan2(p[ok, 2], xp)
        np.testing.assert_allclose(paper[ok, 1], want, atol=1e-9)
