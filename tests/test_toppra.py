"""Back-end ``toppra`` with the real toppra library: time-optimal on the straight posture path,
never over a limit, every output through the shared verifier."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import with_

from planners import Stance, get_preset
from planners.backends import toppra as tb
from planners.backends.kit import MIN_T, path_derivatives, straight_path
from planners.limits import Limits
from planners.planning import BodyState, FieldError, PlanningProblem, Status, plan
from planners.verify import verify

PHX = get_preset("phantomx")
E_BENCH = np.radians([11.0, 7.0, -7.0])


def oracle_T(pr: PlanningProblem, n: int = 4001) -> float:
    """Independent time-optimal duration on the same path: forward–backward integration of the
    phase plane x = ṡ² on a fine grid (velocity, torque-speed and acceleration limits)."""
    s = np.linspace(0.0, 1.0, n)
    pd = path_derivatives(pr, straight_path(pr), s)
    m = pr.stance.n
    d1, d2, tau = (a.reshape(n, -1) for a in (pd.d1, pd.d2, pd.tau))
    lim = pr.limits
    v = np.tile(lim.velocity, m)
    if np.isfinite(lim.omega_no_load).any():
        v = np.minimum(
            v, np.tile(lim.omega_no_load, m) * (1 - np.abs(tau) / np.tile(lim.tau_stall, m))
        )
    a = np.tile(lim.acceleration, m)
    with np.errstate(divide="ignore"):
        x_mvc = np.min(np.where(np.abs(d1) > 0, (v / np.abs(d1)) ** 2, np.inf), axis=1)

    def u_range(i: int, x: float) -> tuple[float, float]:
        lo, hi = -np.inf, np.inf
        for j in range(d1.shape[1]):
            c, b = d1[i, j], d2[i, j] * x
            if abs(c) < 1e-12:
                if abs(b) > a[j]:  # acceleration bound violated at this x: cap x instead
                    return np.nan, np.nan
                continue
            r1, r2 = (-a[j] - b) / c, (a[j] - b) / c
            lo, hi = max(lo, min(r1, r2)), min(hi, max(r1, r2))
        return lo, hi

    ds = s[1] - s[0]
    back = np.zeros(n)
    for i in range(n - 2, -1, -1):
        lo, _ = u_range(i + 1, back[i + 1])
        back[i] = min(x_mvc[i], back[i + 1] - 2 * ds * lo)
    fwd = np.zeros(n)
    for i in range(n - 1):
        _, hi = u_range(i, fwd[i])
        fwd[i + 1] = min(back[i + 1], fwd[i] + 2 * ds * hi)
    sq = np.sqrt(np.maximum(fwd, 0))
    return float(np.sum(2 * ds / (sq[1:] + sq[:-1])))


def check_output(res, pr) -> None:
    assert res.status == Status.OK, res.message
    rep = res.report
    assert rep.feasible, rep.summary()
    assert rep["foot_drift"].worst.value <= 1e-9
    assert rep["joint_acceleration"].worst.ratio <= 1.0 and rep["joint_velocity"].worst.ratio <= 1.0


CASES = [
    ("phantomx", "euler", [11, 7, -7], [0, 0, 0]),
    ("phantomx", "geodesic", [-8, 5, 6], [0.01, -0.01, 0.005]),
    ("pxmark4", "euler", [5, -4, 3], [0.0, 0.01, -0.005]),
    ("pxmark4", "geodesic", [0, 6, -5], [-0.01, 0, 0.0]),
    ("phantomx", "euler", [20, 0, 0], [0, 0, 0]),  # yaw past where the old rule stopped
]


@pytest.mark.parametrize(("name", "kind", "E", "dp"), CASES)
def test_never_longer_than_the_quintic_and_always_verified(name, kind, E, dp) -> None:
    robot = get_preset(name)
    pr = PlanningProblem.create(
        robot, np.radians(E), path=kind, goal_position=robot.default_body_position + dp
    )
    res = plan(pr, "toppra")
    check_output(res, pr)
    quintic = plan(pr, "quintic")
    assert quintic.status == Status.OK
    assert res.details["T"] <= quintic.details["T"] * (1 + 1e-9)
    # the independent phase-plane optimum: toppra within 1 % above it (and not below)
    T_star = oracle_T(pr)
    assert T_star * (1 - 2e-3) <= res.details["T"] <= T_star * 1.01, (res.details["T"], T_star)


def test_bench_case_ratio_and_phase_plane() -> None:
    pr = PlanningProblem.create(PHX, E_BENCH)
    res = plan(pr, "toppra")
    check_output(res, pr)
    ratio = plan(pr, "quintic").details["T"] / res.details["T"]
    assert ratio == pytest.approx(1.235, abs=0.01)
    pp = res.details["phase_plane"]
    sd = np.array(pp["sd"])
    sd_max = np.array([np.inf if v is None else v for v in pp["sd_max"]])
    ctrl = np.array(pp["sd_controllable"])
    assert len(pp["sigma"]) == len(sd) == 201 and sd[0] == 0 and sd[-1] == pytest.approx(0)
    assert np.all(sd <= sd_max * (1 + 1e-6) + 1e-9) and np.all(sd <= ctrl * (1 + 1e-6) + 1e-9)
    assert np.any(sd > 0.5 * ctrl)


def test_velocity_bound_case() -> None:
    lim = Limits.from_robot(PHX, velocity=np.full(3, 0.4), acceleration=np.full(3, 1e3))
    pr = PlanningProblem.create(PHX, E_BENCH, limits=lim)
    res = plan(pr, "toppra")
    check_output(res, pr)
    assert res.report["joint_velocity"].worst.ratio > 0.99  # velocity binds
    assert res.details["T"] == pytest.approx(oracle_T(pr), rel=0.01)


def test_the_overshoot_loop_tightens_and_says_so(monkeypatch) -> None:
    monkeypatch.setattr(tb, "PRE_TIGHTEN", 0.0)
    pr = PlanningProblem.create(PHX, E_BENCH, gridpoints=40)  # coarse: overshoots between
    res = plan(pr, "toppra")
    check_output(res, pr)
    log = res.details["round_log"]
    assert res.details["rounds"] >= 2 and log[0]["overshoot"] and not log[-1]["overshoot"]
    assert res.details["scale"]["acceleration"] < 1.0
    assert log[-1]["T"] >= log[0]["T"]


def test_zero_and_tiny_motion() -> None:
    res = plan(PlanningProblem.create(PHX, [0, 0, 0]), "toppra")
    assert res.status == Status.OK and res.details["null_move"]
    res = plan(PlanningProblem.create(PHX, [1e-9, 0, 0]), "toppra")
    assert res.status == Status.OK and res.report.feasible, res.message
    assert res.details["T"] == pytest.approx(MIN_T)  # a tiny move takes the 1 ms floor
    assert "tiny_motion" not in res.details  # TOPP-RA's own answer at 1e-9 rad


@pytest.mark.parametrize("rad", [1e-14, 1e-30, 1e-100, 1e-300])
def test_a_motion_below_toppras_numbers_takes_the_floor_without_it(rad: float) -> None:
    """Motions the limits allow in far less than MIN_T (TOPP-RA failed on them: "float
    division", "FailUncontrollable", an infinite T) are planned in MIN_T at constant path
    acceleration and deceleration, and verified; the same for a fixed duration."""
    for extra in ({}, {"duration": 0.5}):
        pr = PlanningProblem.create(PHX, [rad, -rad, 0.5 * rad], **extra)
        res = plan(pr, "toppra")
        assert res.ok and res.report is not None and res.report.feasible, res.message
        assert res.duration == pytest.approx(extra.get("duration", MIN_T), rel=1e-12)
        assert "without TOPP-RA" in res.details["tiny_motion"] and not res.details["round_log"]
        s = res.motion(np.linspace(0.0, res.duration, 101)).euler[:, 0]
        assert s[0] == 0.0 and s[-1] == pytest.approx(rad, rel=1e-9)
        assert np.all(np.diff(s) >= 0.0)  # straight to the goal, at rest at both ends


def test_torque_infeasible_robot() -> None:
    lim = Limits.from_robot(PHX, torque=np.full(3, 0.1))
    res = plan(PlanningProblem.create(PHX, E_BENCH, limits=lim), "toppra")
    assert res.status == Status.LIMITS_TOO_TIGHT and res.trajectory is None
    t = res.details["torque_at_rest"]
    assert t["joint"].endswith(".femur") and 0 <= t["sigma"] <= 1 and "N·m" in res.message


def test_a_jerk_limit_is_refused() -> None:
    lim = Limits.from_robot(PHX, jerk=np.full(3, 100.0))
    with pytest.raises(FieldError, match=r"limits\.jerk: TOPP-RA cannot honour") as e:
        plan(PlanningProblem.create(PHX, E_BENCH, limits=lim), "toppra")
    assert e.value.loc == ("limits", "jerk") and "quintic" in str(e.value)


def test_moving_start_along_and_across_the_path() -> None:
    pr = PlanningProblem.create(PHX, E_BENCH)
    E0 = pr.start.euler
    half = 0.5 * E_BENCH
    along = BodyState(position=pr.start.position, euler=E0, omega=half[::-1].copy())
    # at E = 0, ω = W(0) Ė = (φ̇, θ̇, ψ̇): this is Ė = 0.5 (E1 − E0), along the path
    res = plan(replace(pr, start=along), "toppra")
    check_output(res, pr)
    np.testing.assert_allclose(res.trajectory.omega[0], along.omega, atol=1e-9)
    across = BodyState(position=pr.start.position, euler=E0, omega=np.array([0.1, 0.0, 0.0]))
    with pytest.raises(FieldError, match="ruckig"):
        plan(replace(pr, start=across), "toppra")


def test_fixed_duration() -> None:
    pr = PlanningProblem.create(PHX, E_BENCH)
    T_opt = plan(pr, "toppra").details["T"]
    res = plan(PlanningProblem.create(PHX, E_BENCH, duration=1.5 * T_opt), "toppra")
    check_output(res, pr)
    assert res.details["T"] == pytest.approx(1.5 * T_opt) and res.trajectory.t[-1] == pytest.approx(
        1.5 * T_opt
    )
    short = plan(PlanningProblem.create(PHX, E_BENCH, duration=0.9 * T_opt), "toppra")
    assert short.status == Status.INFEASIBLE and short.details["min_feasible_T"] == pytest.approx(
        T_opt
    )


def test_breaks_do_not_hide_a_wrong_acceleration() -> None:
    pr = PlanningProblem.create(PHX, E_BENCH, dt=0.001)
    res = plan(pr, "toppra")
    traj = res.trajectory
    assert traj.breaks is not None and len(traj.breaks) == 199
    stance = Stance.default(PHX)
    assert verify(PHX, stance, traj)["consistency"].passed
    # a q̈ of the wrong sign at one sample: caught
    k = traj.n // 3
    bad = traj.qdd.copy()
    bad[k, 1, 1] *= -1.0
    assert abs(bad[k, 1, 1]) > 1.0
    rep = verify(PHX, stance, with_(traj, qdd=bad))
    assert rep["consistency"].status == "failed" and rep["consistency"].worst.joint == "RM.femur"
    # without its breaks the same correct trajectory fails: the steps are real
    assert not verify(PHX, stance, with_(traj, breaks=None))["consistency"].passed


def test_seeded_random_goals_never_slower_than_the_quintic() -> None:
    rng = np.random.default_rng(20261214)
    done = 0
    for _ in range(12):
        name = ["phantomx", "pxmark4"][int(rng.integers(2))]
        kind = ["euler", "geodesic"][int(rng.integers(2))]
        robot = get_preset(name)
        E = rng.uniform(-0.1, 0.1, 3)
        dp = rng.uniform(-0.01, 0.01, 3)
        pr = PlanningProblem.create(
            robot, E, path=kind, goal_position=robot.default_body_position + dp
        )
        quintic = plan(pr, "quintic")
        if quintic.status != Status.OK:  # outside Q_N: toppra must say so too
            assert plan(pr, "toppra").status == quintic.status
            continue
        res = plan(pr, "toppra")
        check_output(res, pr)
        assert res.details["T"] <= quintic.details["T"] * (1 + 1e-9)
        done += 1
    assert done >= 6


def test_the_acceleration_constraint_is_built_once_per_limits_and_changes_with_them() -> None:
    """The cached constraint (its constructor formats a repr string for every joint) is the
    one for these limits: the same object again for the same limits, a new one for others, and
    a tighter acceleration limit still gives a slower plan than the default one."""
    from planners.backends.toppra.path import _acceleration_constraint, load_toppra

    toppra = load_toppra()
    a = np.full(18, 30.0)
    c = _acceleration_constraint(toppra, a)
    assert _acceleration_constraint(toppra, a.copy()) is c
    other = _acceleration_constraint(toppra, a * 0.5)
    assert other is not c and np.allclose(other.alim[:, 1], 15.0)
    assert np.allclose(c.alim, np.stack([-a, a], axis=-1))
    fast = plan(PlanningProblem.create(PHX, E_BENCH), "toppra")
    slow_lim = replace(Limits.from_robot(PHX), acceleration=Limits.from_robot(PHX).acceleration / 4)
    slow = plan(PlanningProblem.create(PHX, E_BENCH, limits=slow_lim), "toppra")
    assert fast.ok and slow.ok and slow.details["T"] > fast.details["T"] * 1.2
