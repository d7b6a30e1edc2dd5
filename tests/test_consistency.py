"""The verifier's consistency check, rule by rule: exact residuals on polynomials it must treat as
exact, planted wrong accelerations on uniform and non-uniform grids, and declared steps of q̈
inside an interval and at a sample (docs/verifier.md)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import quintic_trajectory, with_
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.limits import Limits
from planners.verify import VerifyOptions, verify

PHX = get_preset("phantomx")
STANCE = Stance.default(PHX)
LIM = Limits.from_robot(PHX)
RTOL = VerifyOptions().consistency_rtol
TOL_V, TOL_A = RTOL * LIM.velocity, RTOL * LIM.acceleration  # (3,) rad/s, rad/s²


def _poly(t: np.ndarray, coef: np.ndarray) -> tuple[np.ndarray, ...]:
    """q, q̇, q̈ of per-joint polynomials ``coef (deg + 1, 6, 3)`` (ascending powers) at ``t``."""
    deg = coef.shape[0] - 1
    pw = np.stack([t**k for k in range(deg + 1)])  # (deg + 1, n)
    q = np.einsum("kn,kij->nij", pw, coef)
    d1 = np.einsum("kn,kij->nij", pw[:-1], coef[1:] * np.arange(1, deg + 1)[:, None, None])
    k2 = np.arange(2, deg + 1)
    d2 = np.einsum("kn,kij->nij", pw[:-2], coef[2:] * (k2 * (k2 - 1))[:, None, None])
    return q, d1, d2


def _traj(t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, breaks=None):
    """A trajectory with the given joint motion (the body arrays are a rest pose: only the
    consistency check is read from its report)."""
    n = len(t)
    base = quintic_trajectory(PHX, STANCE, np.zeros(3), T=1.0, dt=1.0 / (n - 1))
    return with_(base, t=t, q=q, qd=qd, qdd=qdd, breaks=breaks)


def _coef(deg: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    c = rng.uniform(-0.5, 0.5, (deg + 1, 6, 3))
    c[0] = PHX.q_min[0] / 2 + PHX.q_max[0] / 2
    return c


def _consistency(traj, lim=LIM):
    return verify(PHX, STANCE, traj, lim)["consistency"]


def test_quartic_motion_leaves_no_residual_on_a_coarse_uniform_grid() -> None:
    """The corrected trapezoid rule (with h (q̈₁ − q̈₀)/12) and the O(h⁴) acceleration stencil are
    exact for quartics, at any step: a wrong coefficient in either leaves a large residual."""
    t = np.linspace(0.0, 1.0, 9)  # h = 0.125 s
    c = _consistency(_traj(t, *_poly(t, _coef(4))))
    assert c.status == "passed" and c.worst.ratio < 1e-9
    # the plain trapezoid rule (no correction term) leaves a residual 10⁶ × that bound
    q, qd, _ = _poly(t, _coef(4))
    plain = np.diff(q, axis=0) / 0.125 - 0.5 * (qd[1:] + qd[:-1])
    assert np.max(np.abs(plain) / TOL_V) > 1e-3


@pytest.mark.parametrize("n", [9, 40])
def test_quintic_motion_residual_is_the_known_error_term(n: int) -> None:
    """q = c t⁵ per joint: velocity level −h⁴ q⁽⁵⁾/720 per interval (Euler–Maclaurin), the
    acceleration stencil −h⁴ q⁽⁶⁾/360 = 0: so the reported residual is exactly h⁴ 120 c / 720."""
    t = np.linspace(0.0, 1.0, n)
    h = t[1]
    coef = np.zeros((6, 6, 3))
    coef[0] = 0.3
    coef[5] = 0.2 * (1 + np.arange(3)) * np.ones((6, 3))  # per joint type 0.2, 0.4, 0.6
    c = _consistency(_traj(t, *_poly(t, coef)))
    expect = h**4 * 120 * coef[5, 0] / 720 / TOL_V  # (3,) ratio per joint type
    assert c.worst.ratio == pytest.approx(expect.max(), rel=1e-6)
    assert c.worst.joint.endswith("tibia")  # the largest coefficient


@pytest.mark.parametrize("k", [1, 4, 7])
def test_a_wrong_acceleration_at_one_sample_is_caught_and_located(k: int) -> None:
    t = np.linspace(0.0, 1.0, 9)
    q, qd, qdd = _poly(t, _coef(4))
    delta = 1.5 * TOL_A[1]  # 1.5 × the tolerance on RM.femur's acceleration
    qdd = qdd.copy()
    qdd[k, 1, 1] += delta
    c = _consistency(_traj(t, q, qd, qdd))
    assert c.status == "failed" and c.worst.joint == "RM.femur" and c.worst.sample == k
    # at the acceleration level the stencil sees δ itself; the velocity level h δ / 12
    h = t[1]
    assert c.worst.ratio == pytest.approx(max(1.5, h * delta / 12 / TOL_V[1]), rel=1e-6)
    assert c.worst.value == pytest.approx(delta, rel=1e-6)
    assert c.n_failed == 1 and c.first_failure_time == pytest.approx(t[k])


def test_a_wrong_acceleration_just_inside_the_tolerance_passes() -> None:
    t = np.linspace(0.0, 1.0, 9)
    q, qd, qdd = _poly(t, _coef(4))
    qdd = qdd.copy()
    qdd[3, 2, 0] += 0.999 * TOL_A[0]
    c = _consistency(_traj(t, q, qd, qdd))
    assert c.status == "passed" and c.worst.ratio == pytest.approx(0.999, rel=1e-6)


def test_a_wrong_velocity_is_caught_at_the_velocity_level() -> None:
    t = np.linspace(0.0, 1.0, 9)
    q, qd, qdd = _poly(t, _coef(4))
    qd = qd.copy()
    qd[5, 0, 2] += 3.0 * TOL_V[2]  # intervals 4 and 5 both see half of it
    c = _consistency(_traj(t, q, qd, qdd))
    assert c.status == "failed" and c.worst.joint == "RF.tibia"
    assert c.worst.sample in (4, 6)  # the stencils on either side
    # velocity level: δ/2 per interval; acceleration level: (q̇₊ − q̇₋)/(2h) at samples 4 and 6
    h = t[1]
    assert c.worst.ratio == pytest.approx(max(1.5, 3.0 * TOL_V[2] / (2 * h) / TOL_A[2]), rel=1e-6)


def _nonuniform(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.2, n - 1))])


def test_nonuniform_grid_uses_the_interval_rules() -> None:
    """Cubic motion is exact for both interval rules (trapezoid of q̈ over each interval, the
    corrected trapezoid of q̇); a wrong q̈ at one sample is seen by the two intervals beside it,
    each with half its error."""
    t = _nonuniform(12, 5)
    q, qd, qdd = _poly(t, _coef(3))
    c = _consistency(_traj(t, q, qd, qdd))
    assert c.status == "passed" and c.worst.ratio < 1e-9
    k = 6
    delta = 3.0 * TOL_A[2]
    qdd = qdd.copy()
    qdd[k, 4, 2] -= delta
    c = _consistency(_traj(t, q, qd, qdd))
    h = np.diff(t)
    assert c.status == "failed" and c.worst.joint == "LM.tibia" and c.worst.sample in (k - 1, k)
    rv = max(h[k - 1], h[k]) * delta / 12 / TOL_V[2]
    assert c.worst.ratio == pytest.approx(max(1.5, rv), rel=1e-6)
    assert c.worst.value == pytest.approx(delta / 2, rel=1e-6)  # slope − mean q̈ = +δ/2


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(4, 30),
    k=st.integers(1, 28),
    size=st.floats(1.2, 50.0),
)
def test_any_planted_acceleration_error_fails_on_any_grid(seed, n, k, size) -> None:
    """A q̈ error over the tolerance (× size) at any interior sample fails, on uniform and on
    non-uniform grids, and names that leg and joint."""
    k = min(k, n - 2)
    rng = np.random.default_rng(seed)
    for t in (np.linspace(0.0, 1.0, n), _nonuniform(n, seed)):
        q, qd, qdd = _poly(t, _coef(3, seed))
        leg, j = int(rng.integers(6)), int(rng.integers(3))
        qdd = qdd.copy()
        qdd[k, leg, j] += size * TOL_A[j] * rng.choice([-1.0, 1.0]) * 2.0
        c = _consistency(_traj(t, q, qd, qdd))
        assert c.status == "failed"
        assert c.worst.joint == f"{STANCE.support[leg]}.{('coxa', 'femur', 'tibia')[j]}"


def _stepped(t: np.ndarray, tb: float, a0: float, a1: float):
    """One joint with q̈ = a0 before tb and a1 after (q, q̇ continuous), on every joint."""
    dt = t - tb
    qb, vb = 0.2 + 0.5 * a0 * tb**2, a0 * tb
    before = t < tb
    q = np.where(before, 0.2 + 0.5 * a0 * t**2, qb + vb * dt + 0.5 * a1 * dt**2)
    qd = np.where(before, a0 * t, vb + a1 * dt)
    qdd = np.where(before, a0, a1)
    # the sample at the break itself carries the acceleration after it
    shape = (len(t), 6, 3)
    return (np.broadcast_to(x[:, None, None], shape).copy() for x in (q, qd, qdd))


@pytest.mark.parametrize("frac", [0.3, 0.5, 0.85])
@pytest.mark.parametrize("uniform", [True, False])
def test_a_declared_step_inside_an_interval_is_exact(frac: float, uniform: bool) -> None:
    t = np.linspace(0.0, 1.0, 11) if uniform else _nonuniform(11, 9)
    k = 5
    tb = t[k] + frac * (t[k + 1] - t[k])
    q, qd, qdd = _stepped(t, tb, 4.0, -6.0)
    c = _consistency(_traj(t, q, qd, qdd, breaks=np.array([tb])))
    assert c.status == "passed" and c.worst.ratio < 1e-9
    assert "1 intervals hold a declared acceleration step" in c.detail
    undeclared = _consistency(_traj(t, q, qd, qdd))
    if frac != 0.5:  # at mid-interval the smooth rules' mean is exact: nearly invisible there
        assert undeclared.status == "failed" and undeclared.worst.sample in (k - 1, k, k + 1)
    # a break declared at the wrong fraction of the same interval does not excuse the step
    wrong = t[k] + (1.0 - frac) * (t[k + 1] - t[k]) if frac != 0.5 else t[k] + 0.05 * h(t, k)
    c = _consistency(_traj(t, q, qd, qdd, breaks=np.array([wrong])))
    assert c.status == "failed"


def h(t: np.ndarray, k: int) -> float:
    return float(t[k + 1] - t[k])


@pytest.mark.parametrize("uniform", [True, False])
def test_a_declared_step_at_a_sample_is_exact(uniform: bool) -> None:
    """A break exactly at sample k ends interval k − 1 (α = 1) and starts interval k (α = 0)."""
    t = np.linspace(0.0, 1.0, 11) if uniform else _nonuniform(11, 4)
    k = 4
    q, qd, qdd = _stepped(t, float(t[k]), 4.0, -6.0)
    c = _consistency(_traj(t, q, qd, qdd, breaks=np.array([t[k]])))
    assert c.status == "passed" and c.worst.ratio < 1e-9
    assert "2 intervals hold" in c.detail
    assert _consistency(_traj(t, q, qd, qdd)).status == "failed"
    # declared one sample away from where the step is: not excused
    assert _consistency(_traj(t, q, qd, qdd, breaks=np.array([t[k + 1]]))).status == "failed"
    assert _consistency(_traj(t, q, qd, qdd, breaks=np.array([t[k - 1]]))).status == "failed"


@pytest.mark.parametrize("declared", [-2, -1, 1, 2])
@pytest.mark.parametrize("uniform", [True, False])
def test_a_step_declared_within_rounding_of_a_sample_is_at_it(declared: int, uniform: bool):
    """A plan declares its step at T k / N, the grid samples it at its own rounding of that
    time: a few ulps either side of the sample, where the sample's q̈ is already the one after
    the step. Both intervals take the step's rules, as for a break at the sample; a wrong q̈
    planted beside it still fails (the sample's own q̈, either side's at a step, is read by the
    rate checks only)."""
    t = np.linspace(0.0, 1.0, 11) if uniform else _nonuniform(11, 4)
    k = 4
    q, qd, qdd = _stepped(t, float(t[k]), 4.0, -6.0)
    tb = t[k]
    for _ in range(abs(declared)):
        tb = np.nextafter(tb, np.inf if declared > 0 else -np.inf)
    c = _consistency(_traj(t, q, qd, qdd, breaks=np.array([tb])))
    assert c.status == "passed" and c.worst.ratio < 1e-9, c
    assert "2 intervals hold" in c.detail
    for j in (k - 1, k + 1):
        wrong = qdd.copy()
        wrong[j] += 3.0 * TOL_A
        assert _consistency(_traj(t, q, qd, wrong, breaks=np.array([tb]))).status == "failed"


@pytest.mark.parametrize("uniform", [True, False])
def test_a_declared_step_in_the_first_interval(uniform: bool) -> None:
    t = np.linspace(0.0, 1.0, 11) if uniform else _nonuniform(11, 2)
    tb = 0.35 * t[1]
    q, qd, qdd = _stepped(t, tb, 4.0, -6.0)
    c = _consistency(_traj(t, q, qd, qdd, breaks=np.array([tb])))
    assert c.status == "passed" and c.worst.ratio < 1e-9


def test_two_breaks_in_one_interval_are_checked_as_smooth() -> None:
    t = np.linspace(0.0, 1.0, 11)
    k = 5
    tb = t[k] + 0.4 * (t[k + 1] - t[k])
    q, qd, qdd = _stepped(t, tb, 4.0, -6.0)
    breaks = np.array([tb, tb + 0.01])
    assert _consistency(_traj(t, q, qd, qdd, breaks=breaks)).status == "failed"


def test_breaks_outside_the_samples_are_ignored() -> None:
    t = np.linspace(0.0, 1.0, 11)
    q, qd, qdd = _poly(t, _coef(4))
    c = _consistency(_traj(t, q, qd, qdd, breaks=np.array([-0.5, 0.0, 1.0, 3.0])))
    assert c.passed and c.worst.ratio < 1e-9 and "declared" not in c.detail


def test_tolerance_scales_with_the_option_and_the_limit() -> None:
    t = np.linspace(0.0, 1.0, 9)
    q, qd, qdd = _poly(t, _coef(4))
    qdd = qdd.copy()
    qdd[3, 0, 0] += 1.5 * TOL_A[0]
    traj = _traj(t, q, qd, qdd)
    loose = verify(PHX, STANCE, traj, LIM, VerifyOptions(consistency_rtol=2 * RTOL))
    assert loose["consistency"].passed
    assert loose["consistency"].worst.ratio == pytest.approx(0.75, rel=1e-6)
    from dataclasses import replace

    # with no acceleration limit the tolerance is rtol × 1 rad/s²
    c = _consistency(traj, replace(LIM, acceleration=np.full(3, np.inf)))
    assert c.worst.ratio == pytest.approx(1.5 * TOL_A[0] / RTOL, rel=1e-6)


def test_two_samples() -> None:
    t = np.array([0.0, 0.1])
    q, qd, qdd = _poly(t, _coef(3))
    assert _consistency(_traj(t, q, qd, qdd)).passed  # the interval rules
    qdd = qdd.copy()
    qdd[1, 0, 0] += 4 * TOL_A[0]
    assert _consistency(_traj(t, q, qd, qdd)).status == "failed"


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(3, 60),
    T=st.floats(0.05, 3.0),
    seed=st.integers(0, 2**32 - 1),
    plant=st.sampled_from(["none", "qd", "qdd", "nan", "inf"]),
)
def test_compiled_pass_equals_the_numpy_form(n: int, T: float, seed: int, plant: str) -> None:
    """The smooth, uniform case's compiled pass gives the numpy form's result to the bit: the
    worst ratio, its sample, leg and joint, value, limit and margin, the failures; also with a
    planted wrong rate or a NaN or infinite sample (which fails, as inf)."""
    from planners.consistency import consistency
    from planners.report import ReportBuilder

    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, T, n)
    q, qd, qdd = _poly(t, _coef(5, seed % 1000))
    k, leg, j = int(rng.integers(1, n - 1)), int(rng.integers(6)), int(rng.integers(3))
    # 10× the tolerance: on a coarse grid the smooth motion's own residual (up to the
    # tolerance, or it fails anyway) cannot cancel a planted error there (3× could: n = 3, T = 2.5)
    planted = {"qd": 10.0 * TOL_V[j], "qdd": 10.0 * TOL_A[j], "nan": np.nan, "inf": np.inf}
    arr = {"qd": qd, "qdd": qdd, "nan": q, "inf": qd}.get(plant)
    if arr is not None:  # at an interior sample: the acceleration level sees a wrong q̈ there
        arr[k, leg, j] = (
            arr[k, leg, j] + planted[plant] if plant in ("qd", "qdd") else planted[plant]
        )
    opt = VerifyOptions()
    got = [
        consistency(ReportBuilder(t, STANCE.support, engine), t, q, qd, qdd, LIM, opt)
        for engine in ("compiled", "numpy")
    ]
    assert repr(got[0]) == repr(got[1])  # floats to the bit, NaN equal to NaN
    if plant != "none":
        assert got[0].status == "failed"
