"""What the verifier's report says, exactly: which check failed first in time, where (leg, joint,
instant), the margins it prints, the reasons of an unreachable leg, ratios at zero values, and
the force-balance tolerance of a pure moment."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import quintic_trajectory, with_
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.kinematics import IK_REASON_TEXT
from planners.limits import Limits
from planners.robot import GRAVITY, JOINT_NAMES
from planners.statics import support_forces
from planners.verify import CHECKS, VerifyOptions, verify

PHX = get_preset("phantomx")
STANCE = Stance.default(PHX)
TRAJ = quintic_trajectory(PHX, STANCE, np.radians([5.0, 6.0, -8.0]), T=1.0, dt=0.01)
LIM = Limits.from_robot(PHX)


def _drifted() -> object:
    q = TRAJ.q.copy()
    q[:, 0, 1] += 1e-3  # RF.femur off by 1 mrad throughout: the foot is not where it is planted
    return with_(TRAJ, q=q)


def test_first_failure_is_the_earliest_in_time_not_the_first_in_order() -> None:
    slow = replace(LIM, velocity=np.full(3, 0.2))  # joint_velocity fails mid-motion
    rep = verify(PHX, STANCE, _drifted(), slow)
    vel, drift = rep["joint_velocity"], rep["foot_drift"]
    assert vel.status == drift.status == "failed"
    assert [c.name for c in rep.failed] == ["joint_velocity", "foot_drift"]
    assert drift.first_failure_time == 0.0 < vel.first_failure_time
    assert CHECKS.index("joint_velocity") < CHECKS.index("foot_drift")
    assert rep.first_failure is drift
    assert verify(PHX, STANCE, TRAJ, slow).first_failure.name == "joint_velocity"
    assert verify(PHX, STANCE, TRAJ).first_failure is None


def test_a_per_leg_check_names_its_leg_not_a_joint_and_its_margin() -> None:
    rep = verify(PHX, STANCE, _drifted())
    c = rep["foot_drift"]
    assert c.worst.leg == "RF" and c.worst.joint is None
    tol = LIM.foot_drift_tol
    assert c.worst.limit == tol
    assert c.worst.margin == pytest.approx(tol - c.worst.value) and c.worst.margin < 0
    assert c.worst.ratio == pytest.approx(c.worst.value / tol)
    s = rep.summary()
    assert f"foot_drift at RF, t = {c.worst.time:.4f} s: " in s
    # a whole-body check names neither
    off = replace(TRAJ, position=TRAJ.position + [0.5, 0.0, 0.0])
    st = verify(PHX, STANCE, off)["stability"]
    assert st.worst.leg is None and st.worst.joint is None
    assert "stability at -, t = " in verify(PHX, STANCE, off).summary()


def test_joint_checks_name_the_joint() -> None:
    rep = verify(PHX, STANCE, TRAJ, replace(LIM, velocity=np.full(3, 0.2)))
    w = rep["joint_velocity"].worst
    assert w.joint is not None and w.joint.startswith(w.leg + ".")
    assert f"joint_velocity at {w.joint}, t = {w.time:.4f} s" in rep.summary()


def test_unreachable_legs_are_named_with_their_reasons_in_order() -> None:
    far = replace(TRAJ, position=TRAJ.position + np.linspace(0, 0.3, TRAJ.n)[:, None] * [1, 0, 0])
    c = verify(PHX, STANCE, far)["reachability"]
    assert c.status == "failed"
    assert "from t = " in c.detail
    assert any(text in c.detail for text in IK_REASON_TEXT.values())
    parts = c.detail.split("; ")[1:]
    assert parts, c.detail
    times = [float(p.split("from t = ")[1].split(" s")[0]) for p in parts]
    assert times == sorted(times)  # in the order they first fail
    assert c.first_failure_time == pytest.approx(min(times))
    ok = verify(PHX, STANCE, TRAJ)["reachability"]
    assert ok.status == "passed" and ";" not in ok.detail


def test_a_value_exactly_zero_under_a_positive_floor_has_an_infinite_ratio() -> None:
    q = TRAJ.q.copy()
    q[50, 2, 2] = 0.0  # RR's knee exactly straight at one sample: manipulability 0
    c = verify(PHX, STANCE, with_(TRAJ, q=q))["singularity"]
    assert c.status == "failed" and c.worst.ratio == np.inf and c.worst.value == 0.0
    assert c.worst.leg == "RR" and c.worst.sample == 50 and c.n_failed == 1


def test_force_balance_of_a_pure_moment_uses_the_moment_tolerance() -> None:
    """Forces that balance F but leave a couple: the residual is a moment, measured against
    balance_rtol × m g ℓ (ℓ: the feet's largest distance from their centroid)."""
    f = support_forces(
        PHX, STANCE.feet_world, TRAJ.position, TRAJ.R, TRAJ.acceleration, TRAJ.omega, TRAJ.omega_dot
    )
    feet = STANCE.feet_world
    ell = float(np.max(np.linalg.norm(feet - feet.mean(axis=0), axis=1)))
    tol_m = 1e-6 * PHX.mass * GRAVITY * ell
    # ±δ ẑ on two feet: zero net force, moment δ ẑ × (P0 − P3)
    arm = float(np.linalg.norm((feet[0] - feet[3])[:2]))
    for want in (0.5, 2.0):
        delta = want * tol_m / arm
        g = f.copy()
        g[40, 0, 2] += delta
        g[40, 3, 2] -= delta
        c = verify(PHX, STANCE, with_(TRAJ, foot_forces=g))["force_balance"]
        assert c.worst.sample == 40
        assert c.worst.ratio == pytest.approx(want, rel=1e-3)
        assert c.worst.limit == pytest.approx(tol_m)
        assert c.status == ("passed" if want < 1 else "failed")
    # the force tolerance, by a net force along x̂
    g = f.copy()
    g[40, 0, 0] += 2.0 * 1e-6 * PHX.mass * GRAVITY
    c = verify(PHX, STANCE, with_(TRAJ, foot_forces=g))["force_balance"]
    assert c.worst.limit == pytest.approx(1e-6 * PHX.mass * GRAVITY)
    assert c.worst.ratio >= 2.0 - 1e-6 and c.status == "failed"
    looser = verify(
        PHX, STANCE, with_(TRAJ, foot_forces=g), options=VerifyOptions(balance_rtol=1e-3)
    )
    assert looser["force_balance"].passed


def test_timings_name_every_stage_and_change_nothing() -> None:
    """``verify(timings=…)`` (bench_plan's breakdown) records the per-leg pass and each check's
    seconds, and gives the same report as without it."""
    timings: dict[str, float] = {}
    with_t = verify(PHX, STANCE, TRAJ, LIM, timings=timings)
    assert with_t == verify(PHX, STANCE, TRAJ, LIM)
    stages = ["per-leg pass", "reachability", "joint_position", "servo_range", "rates"]
    stages += ["singularity", "stability", "foot_drift", "consistency", "forces"]
    assert list(timings) == stages
    assert all(v >= 0.0 for v in timings.values())


def _from_ratio_by_broadcast(ctx, ratio, value, limit, margin):
    """The worst case read the plain way: NaN replaced by inf, the first maximum, every array
    broadcast to the ratio's shape."""
    r = np.where(np.isnan(ratio), np.inf, ratio)
    flat = r.reshape(len(ctx.t), -1)
    fail = (flat > 1.0).any(axis=1)
    where = np.unravel_index(int(np.argmax(r)), r.shape)
    picks = [float(np.broadcast_to(a, r.shape)[where]) for a in (value, limit, margin)]
    return int(fail.sum()), where, float(r[where]), picks, fail


@pytest.mark.parametrize("shape", [(40,), (40, 6), (40, 6, 3)])
@pytest.mark.parametrize("specials", ["none", "nan", "inf", "nan_and_inf"])
def test_the_worst_case_is_the_first_maximum_with_nan_as_inf(shape, specials) -> None:
    """from_ratio against the plain reading on random ratios (NaN counts as inf, the first of
    equal maxima wins), with value, limit and margin of every broadcastable shape."""
    from planners.report import Check, ReportBuilder

    rng = np.random.default_rng(len(shape) * 10 + len(specials))
    ctx = ReportBuilder(np.linspace(0.0, 0.39, 40), STANCE.support)
    for _ in range(30):
        ratio = rng.uniform(0.0, 1.2, shape)
        if specials in ("nan", "nan_and_inf"):
            ratio.flat[rng.integers(ratio.size, size=3)] = np.nan
        if specials in ("inf", "nan_and_inf"):
            ratio.flat[rng.integers(ratio.size, size=3)] = np.inf
        value = rng.normal(size=shape)
        limit = rng.normal(size=shape[-1:]) if len(shape) > 1 else np.ones(1)
        margin = rng.normal(size=(shape[0],) + (1,) * (len(shape) - 1))
        got = ctx.from_ratio(Check.JOINT_VELOCITY, ratio, value, limit, margin, "")
        n_failed, where, worst, picks, fail = _from_ratio_by_broadcast(
            ctx, ratio, value, limit, margin
        )
        assert got.n_failed == n_failed and got.worst.sample == where[0]
        assert got.worst.ratio == worst
        assert [got.worst.value, got.worst.limit, got.worst.margin] == picks
        assert got.first_failure_time == (float(ctx.t[np.argmax(fail)]) if n_failed else None)
        if len(shape) > 1:
            assert got.worst.leg == STANCE.support[where[1]]
        if len(shape) == 3:
            assert got.worst.joint == f"{STANCE.support[where[1]]}.{JOINT_NAMES[where[2]]}"


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 30),
    seed=st.integers(0, 2**32 - 1),
    specials=st.sampled_from(["none", "nan", "inf", "over", "ties", "no_room"]),
)
def test_the_compiled_rate_checks_give_the_numpy_forms_result(n, seed, specials) -> None:
    """A rate check's ratios (and the joint position check's) scanned as they are made (the
    compiled form) against the ratio arrays of the numpy form: the same result to the bit
    (worst sample, leg, joint, value, limit, margin, failures), with NaN and infinite samples,
    ties, values over the limit and rates past the no-load speed (no torque left: inf); an
    infinite limit reads as 0 used."""
    from planners.report import Check, ReportBuilder
    from planners.verify import _joint_position, rate_check, torque_speed_check

    rng = np.random.default_rng(seed)
    value = rng.normal(0.0, 2.0, (n, 6, 3))
    qd = rng.normal(0.0, 2.0, (n, 6, 3))
    if specials in ("nan", "inf"):
        for a in (value, qd):
            a.flat[rng.integers(a.size, size=2)] = np.nan if specials == "nan" else np.inf
    if specials == "over":
        value *= 10.0
    if specials == "ties":
        value = np.round(value)  # equal ratios: the first one is the worst
    if specials == "no_room":
        qd *= 10.0
    limit = np.array([3.0, np.inf, 1.5])
    lim = Limits.from_robot(PHX, tau_stall=np.array([4.0, 6.0, 5.0]), omega_no_load=np.full(3, 7.0))
    t = np.linspace(0.0, 0.1 * n, n)
    got = []
    for engine in ("compiled", "numpy"):
        ctx = ReportBuilder(t, STANCE.support, engine)
        with np.errstate(invalid="ignore"):  # inf / inf in the numpy form's arrays
            rate = rate_check(ctx, Check.JOINT_VELOCITY, value, limit, "rad/s")
            speed = torque_speed_check(ctx, value, qd, lim)
            position = _joint_position(ctx, 0.3 * value, lim.q_min, lim.q_max)
            got.append(repr((rate, speed, position)))
    assert got[0] == got[1]
