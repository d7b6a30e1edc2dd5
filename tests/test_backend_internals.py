"""The path back-ends' inner pieces against independent evaluations: toppra's joint-path cache and
its torque constraint rows, its own limit ratios against the verifier, its phase-plane report,
the min_duration stretch; ruckig with a goal below and behind the start."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import get_preset
from planners.backends import toppra as tb
from planners.backends.kit import path_derivatives, straight_path
from planners.limits import Limits
from planners.planning import (
    PlanningProblem,
    Status,
    get_backend,
    plan,
    verification_grid,
    verified,
)
from planners.verify import verify

PHX = get_preset("phantomx")
E = np.radians([3.0, 6.0, -7.0])


def test_joint_path_cache_is_keyed_by_the_values_not_the_shape() -> None:
    pr = PlanningProblem.create(PHX, E)
    path = straight_path(pr)
    jp = tb.joint_path(pr, path)
    s1, s2 = np.linspace(0.0, 0.5, 7), np.linspace(0.4, 1.0, 7)
    jp.evaluate(s1)
    q2, d1, _, tau = jp.evaluate(s2)
    ref = path_derivatives(pr, path, s2)
    np.testing.assert_allclose(q2, ref.q.reshape(7, -1))
    np.testing.assert_allclose(d1, ref.d1.reshape(7, -1))
    np.testing.assert_allclose(tau, ref.tau.reshape(7, -1))
    assert jp(0.3).shape == (18,) and jp(np.array([0.3])).shape == (1, 18)


@pytest.mark.parametrize("speed_line", [False, True])
def test_torque_rows_are_the_torque_on_both_sides(speed_line: bool) -> None:
    """The canonical rows a u + b x + c ≤ g (u = s̈, x = ṡ²): ±τ(u, x) ≤ cap, and with the
    torque-speed line ±τ + κ √x ≤ τ_stall, √x replaced by its tangent at x_ref."""
    pr = PlanningProblem.create(PHX, E)
    jp = tb.joint_path(pr, straight_path(pr))
    grid = np.linspace(0.0, 1.0, 11)
    dof = 18
    cap = np.full(dof, 1.5)
    stall = np.full(dof, 1.8) if speed_line else None
    kappa = np.full(dof, 0.2) if speed_line else None
    x_ref = np.full(11, 4.0) if speed_line else None
    cons = tb.torque_constraint_class()(jp, cap, stall, kappa, x_ref)
    a, b, c, F, g, _, _ = cons.compute_constraint_params(None, grid)
    tau0, tau_a, tau_b = jp.torque_terms(grid)
    u, x = 0.7, 4.0  # at x_ref the tangent is exact
    tau = tau0 + tau_a * u + tau_b * x
    rows = a * u + b * x + c
    np.testing.assert_allclose(rows[:, :dof], tau)
    np.testing.assert_allclose(rows[:, dof : 2 * dof], -tau)
    np.testing.assert_allclose(g[: 2 * dof], np.concatenate([cap, cap]))
    np.testing.assert_array_equal(F, np.eye(rows.shape[1]))
    if speed_line:
        assert rows.shape[1] == 4 * dof
        np.testing.assert_allclose(rows[:, 2 * dof : 3 * dof], tau + 0.2 * 2.0)
        np.testing.assert_allclose(rows[:, 3 * dof :], -tau + 0.2 * 2.0)
        np.testing.assert_allclose(g[2 * dof :], 1.8)
    else:
        assert rows.shape[1] == 2 * dof


def _toppra(pr: PlanningProblem):
    """The back-end's answer refined by the verifier's reports, as plan() refines it."""
    return verified(pr, get_backend("toppra").solve(pr, float("inf")), float("inf"))[0]


@pytest.mark.parametrize("shift", [None, (0.01, -0.015, 0.008)], ids=["rotate", "translate"])
def test_its_own_ratios_are_the_verifiers(shift) -> None:
    """translate: the body's origin moves too, so the wrench has a linear acceleration."""
    goal_p = None if shift is None else PHX.default_body_position + np.asarray(shift)
    pr0 = PlanningProblem.create(PHX, E, goal_position=goal_p)
    at_rest = path_derivatives(pr0, straight_path(pr0), np.linspace(0, 1, 401)).tau
    lim = Limits.from_robot(PHX, torque=1.1 * np.abs(at_rest).max(axis=(0, 1)))
    pr = PlanningProblem.create(PHX, E, goal_position=goal_p, limits=lim)
    out = _toppra(pr)
    assert out.status == Status.OK
    profile = out.motion.profile
    jp = tb.joint_path(pr, straight_path(pr))
    used = tb.profile_ratios(pr, jp, profile)
    t = verification_grid(profile.duration, len(profile.u) - 1)
    rep = verify(PHX, pr.stance, out.motion(t), lim)
    assert used["torque"] == pytest.approx(rep["joint_torque"].worst.ratio, rel=1e-9)
    assert used["velocity"] == pytest.approx(rep["joint_velocity"].worst.ratio, rel=1e-9)
    assert used["acceleration"] == pytest.approx(rep["joint_acceleration"].worst.ratio, rel=1e-9)
    assert 0.95 < used["torque"] <= 1.0  # the torque limit nearly binds
    assert used["torque_speed"] == pytest.approx(rep["torque_speed"].worst.ratio, rel=1e-9)


def test_toppra_with_its_budget_spent_before_any_round() -> None:
    import time

    out = get_backend("toppra").solve(PlanningProblem.create(PHX, E), time.perf_counter() - 1.0)
    assert out.status == Status.BUDGET_EXCEEDED and out.motion is None
    assert out.message == "budget ran out after 0 TOPP-RA rounds"


def test_the_phase_plane_velocity_curve_is_the_velocity_limits_over_the_path_speed() -> None:
    pr = PlanningProblem.create(PHX, E)
    res = plan(pr, "toppra")
    pp = res.details["phase_plane"]
    sigma = np.array(pp["sigma"])
    pd = path_derivatives(pr, straight_path(pr), sigma)
    lim = pr.limits
    m = pr.stance.n
    tau = np.abs(pd.tau.reshape(len(sigma), -1))
    speed_line = np.tile(lim.omega_no_load, m) * (1.0 - tau / np.tile(lim.tau_stall, m))
    v = np.minimum(np.tile(lim.velocity, m), speed_line)
    d1 = np.abs(pd.d1.reshape(len(sigma), -1))
    with np.errstate(divide="ignore"):
        want = np.min(np.where(d1 > 0, v / d1, np.inf), axis=1)
    got = np.array([np.inf if x is None else x for x in pp["sd_max"]])
    np.testing.assert_allclose(got, want, rtol=1e-3)  # the limits as tightened by its rounds


def test_min_duration_stretches_the_optimal_profile() -> None:
    T_opt = _toppra(PlanningProblem.create(PHX, E)).duration
    out = _toppra(PlanningProblem.create(PHX, E, min_duration=2.0 * T_opt))
    assert out.duration == pytest.approx(2.0 * T_opt, rel=1e-12)
    assert out.details["t_search"].startswith("min_duration")
    out = _toppra(PlanningProblem.create(PHX, E, min_duration=0.5 * T_opt))
    assert out.duration == pytest.approx(T_opt, rel=1e-12)
    assert out.details["t_search"] == "time-optimal"


def test_the_relinearised_speed_line_keeps_the_best_round_and_converges() -> None:
    lim = Limits.from_robot(PHX, omega_no_load=np.full(3, 1.2))  # the speed line binds
    pr = PlanningProblem.create(PHX, E, limits=lim)
    out = _toppra(pr)
    assert out.status == Status.OK
    log = out.details["round_log"]
    clean = [r["T"] for r in log if not r["overshoot"]]
    assert out.details["T_optimal"] == pytest.approx(min(clean))
    assert out.details["rounds"] < tb.MAX_ROUNDS  # stopped on gain, not on the round cap


@pytest.mark.parametrize("dp", [[-0.01, 0.0, 0.0], [0.0, -0.008, -0.01], [0.004, -0.006, 0.0]])
def test_ruckig_reaches_a_goal_behind_or_below(dp) -> None:
    goal_p = PHX.default_body_position + np.array(dp)
    pr = PlanningProblem.create(PHX, E, goal_position=goal_p)
    res = plan(pr, "ruckig")
    assert res.status == Status.OK, res.message
    end = res.motion(np.array([res.duration]))
    np.testing.assert_allclose(end.position[0], goal_p, atol=1e-9)
    np.testing.assert_allclose(end.euler[0], E, atol=1e-9)
    mid = res.motion(np.array([0.5 * res.duration]))
    assert np.all(
        np.sign(mid.position[0] - PHX.default_body_position)[np.array(dp) != 0]
        == np.sign(np.array(dp))[np.array(dp) != 0]
    )


@pytest.mark.parametrize(
    ("euler_deg", "shift"),
    [((3.0, 6.0, -7.0), (0.0, 0.0, 0.0)), ((-9.0, 2.0, 4.0), (0.01, -0.005, 0.008))],
)
def test_ruckig_reads_the_region_torques_off_its_table(euler_deg, shift) -> None:
    """From rest the straight path's table gives region_torques' figure (the same N_REGION
    poses are table points), and the back-end's posture limits are those it gives with the
    table's joint rates per unit path speed."""
    from planners.backends import ruckig as rb
    from planners.backends.kit import PostureEnds
    from planners.backends.ruckig.table import N_TABLE, REGION_STEP, PathTable

    assert REGION_STEP * (rb.N_REGION - 1) == N_TABLE - 1
    goal = np.radians(euler_deg)
    pr = PlanningProblem.create(PHX, goal, goal_position=PHX.default_body_position + shift)
    ends = PostureEnds.of(pr)
    table = PathTable.of(pr, ends)
    assert table is not None
    want = rb.region_torques(pr, ends.x0, ends.x1, ends.d)
    np.testing.assert_allclose(table.region_torques(), want, rtol=1e-12, atol=1e-15)
    jerk = pr.limits.acceleration / rb.DEFAULT_JERK_RAMP_S
    res = get_backend("ruckig").solve(pr, 1e18)
    rates = table.path_rates()
    base = rb.posture_limits(pr, ends.x0, ends.v0, ends.x1, ends.d, jerk, path_rates=rates)
    for kind, lim in base.items():
        np.testing.assert_allclose(res.details["posture_limits"][kind], lim, rtol=1e-12)
    # the table's rates are the unit rates J_x along the path's direction: Q' = J_x Δ
    delta = ends.x1 - ends.x0
    Jx = rb.unit_rates(pr, ends.x0 + delta * np.linspace(0, 1, N_TABLE)[:, None], ends.d)
    along = np.einsum("kdj,d->kj", Jx, delta)
    np.testing.assert_allclose(rates, along, rtol=1e-9, atol=1e-12 * np.abs(along).max())


def test_ruckig_from_rest_puts_the_binding_joint_exactly_on_its_limit_along_the_path() -> None:
    """From rest every coordinate moves in proportion (ẋ = Δ ṡ): at the posture velocity
    limits c_v |Δ| the path speed is c_v, and the binding joint's largest |Q'| c_v over the table
    is exactly its velocity limit (acceleration: RESERVE of it); the triangle inequality's
    bound of the general rule is looser (its limits are lower)."""
    from planners.backends import ruckig as rb
    from planners.backends.kit import PostureEnds
    from planners.backends.ruckig.table import PathTable

    pr = PlanningProblem.create(PHX, np.radians([11.0, 7.0, -7.0]))
    ends = PostureEnds.of(pr)
    table = PathTable.of(pr, ends)
    assert table is not None
    jerk = pr.limits.acceleration / rb.DEFAULT_JERK_RAMP_S
    tau = table.region_torques()
    args = (pr, ends.x0, ends.v0, ends.x1, ends.d, jerk, tau)
    exact = rb.posture_limits(*args, path_rates=table.path_rates())
    general = rb.posture_limits(*args)
    delta = np.abs(ends.x1 - ends.x0)
    c = {k: exact[k] / delta for k in exact}
    for k in c:
        np.testing.assert_allclose(c[k], c[k][0], rtol=1e-12)
        assert np.all(general[k] < exact[k])
    m = pr.stance.n
    w0, stall = np.tile(pr.limits.omega_no_load, m), np.tile(pr.limits.tau_stall, m)
    v_joint = np.minimum(np.tile(pr.limits.velocity, m), w0 * (1.0 - tau / stall))
    peak = np.abs(table.path_rates()).max(axis=0)  # (dof,) per unit path speed
    assert np.max(peak * c["velocity"][0] / v_joint) == pytest.approx(1.0, rel=1e-12)
    a_joint = np.tile(pr.limits.acceleration, m)
    use_a = np.max(peak * c["acceleration"][0] / a_joint)
    assert use_a == pytest.approx(rb.RESERVE["acceleration"], rel=1e-12)


def test_a_joint_the_motion_does_not_move_bounds_no_posture_limit() -> None:
    """A joint whose rate is zero all along (S = 0) gives no share: the posture limits are set
    by the joints that move, not by the fallback for a motion that moves none (c = 1)."""
    from planners.backends import ruckig as rb

    pr = PlanningProblem.create(PHX, np.radians([0.0, 10.0, 0.0]))
    x0, x1 = np.zeros(3), pr.goal.euler
    jerk = pr.limits.acceleration / rb.DEFAULT_JERK_RAMP_S
    rates = np.abs(rb.unit_rates(pr, x0 + (x1 - x0) * np.linspace(0, 1, 11)[:, None], 3))
    rates = rates[:, 1] * x1[1]  # (k, dof): the pitch's rates along the path
    rates[:, 0] = 0.0  # a joint that stays still
    lims = rb.posture_limits(pr, x0, np.zeros(3), x1, 3, jerk, path_rates=rates)
    m = pr.stance.n
    v_joint = np.tile(pr.limits.velocity, m)  # no torque-speed line in the way of the check
    moved = rates.max(axis=0) > 0
    c_v = np.min(v_joint[moved] / rates.max(axis=0)[moved])
    if np.isfinite(pr.limits.omega_no_load).any():
        c_v = lims["velocity"][1] / x1[1]  # the torque-speed line lowers it: only bounded
        assert c_v <= np.min(v_joint[moved] / rates.max(axis=0)[moved])
    assert lims["velocity"][1] == pytest.approx(c_v * x1[1], rel=1e-12)
    assert lims["velocity"][1] != pytest.approx(x1[1])  # not the fallback c = 1


def test_ruckig_posture_limits_put_the_binding_joint_exactly_on_its_limit() -> None:
    """Velocity limits per posture coordinate, c_v w: the worst joint over the segment, moved
    by every coordinate at its limit at once, is exactly at its own velocity limit (and
    acceleration at RESERVE of it)."""
    from planners.backends import ruckig as rb

    pr = PlanningProblem.create(PHX, E, goal_position=PHX.default_body_position + [0.01, 0, 0])
    x0 = np.concatenate([np.zeros(3), PHX.default_body_position])
    x1 = np.concatenate([E, pr.goal.position])
    jerk = pr.limits.acceleration / 0.05
    lims = rb.posture_limits(pr, x0, np.zeros(6), x1, 6, jerk)
    s = np.linspace(0.0, 1.0, rb.N_REGION)[:, None]
    Jx = np.abs(rb.unit_rates(pr, x0 + (x1 - x0) * s, 6))  # (k, d, dof)
    m = pr.stance.n
    tau = rb.region_torques(pr, x0, x1, 6)
    w0, stall = np.tile(pr.limits.omega_no_load, m), np.tile(pr.limits.tau_stall, m)
    v_joint = np.minimum(np.tile(pr.limits.velocity, m), w0 * (1.0 - tau / stall))
    use_v = np.nanmax(np.einsum("kdj,d->kj", Jx, lims["velocity"]) / v_joint)
    assert use_v == pytest.approx(1.0, rel=1e-12)
    a_joint = np.tile(pr.limits.acceleration, m)
    use_a = np.nanmax(np.einsum("kdj,d->kj", Jx, lims["acceleration"]) / a_joint)
    assert use_a == pytest.approx(rb.RESERVE["acceleration"], rel=1e-12)
    use_j = np.nanmax(np.einsum("kdj,d->kj", Jx, lims["jerk"]) / np.tile(jerk, m))
    assert use_j == pytest.approx(rb.RESERVE["jerk"], rel=1e-12)
    # the weights follow the distance to go (plus the start rate): proportional to |x1 − x0|
    moved = np.abs(x1 - x0) > 0
    ratio = lims["velocity"][moved] / np.abs(x1 - x0)[moved]
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)
    # a coordinate that does not move keeps a tiny limit (1e-6 of the largest weight)
    np.testing.assert_allclose(lims["velocity"][~moved], 1e-6 * ratio[0] * np.abs(x1 - x0).max())


def test_ruckig_rate_ratios_are_the_verifiers() -> None:
    from planners.backends import ruckig as rb

    pr = PlanningProblem.create(PHX, E)
    out = get_backend("ruckig").solve(pr, float("inf"))
    assert out.status == Status.OK
    profile = out.motion.profile
    used = rb.dense_ratios(pr, profile, 3)
    rep = verify(PHX, pr.stance, out.motion(verification_grid(profile.duration)), pr.limits)
    assert used["velocity"] == pytest.approx(
        max(rep["joint_velocity"].worst.ratio, rep["torque_speed"].worst.ratio), rel=1e-9
    )
    assert used["acceleration"] >= rep["joint_acceleration"].worst.ratio * (1 - 1e-12)
    assert 0.97 <= max(used.values()) <= 1.0  # scaled until the binding limit is used to 98 %


def test_the_numerical_jerk_share_is_the_verifiers() -> None:
    """kit.jerk_ratio (ruckig's check of its own default jerk limit, and rate_ratios') reads the
    jerk as the verifier's joint_jerk check does: the same worst share, to the bit; an
    understated jerk (a first-order difference, a wrong spacing) would differ."""
    from planners.backends.kit import jerk_ratio

    jerk = np.array([40.0, 55.0, 70.0])  # rad/s³
    pr = PlanningProblem.create(PHX, E, limits=Limits.from_robot(PHX, jerk=jerk))
    res = plan(pr, "quintic")
    traj = res.motion(verification_grid(res.duration))
    rep = verify(PHX, pr.stance, traj, pr.limits)
    worst = rep["joint_jerk"].worst.ratio
    for engine in ("compiled", "numpy"):
        assert jerk_ratio(traj.t, traj.qdd, jerk, engine) == {"jerk": worst}
        assert jerk_ratio(traj.t[:2], traj.qdd[:2], jerk, engine) == {}  # two samples: no jerk
        assert jerk_ratio(traj.t, traj.qdd, np.full(3, np.inf), engine) == {}  # no finite limit


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(3, 40),
    seed=st.integers(0, 2**32 - 1),
    grid=st.sampled_from(["uniform", "linspace", "random"]),
    nan=st.booleans(),
)
def test_the_compiled_jerk_share_is_np_gradients(n: int, seed: int, grid: str, nan: bool) -> None:
    """The compiled pass reads the numerical jerk as np.gradient does, on exactly uniform
    steps (numpy's own branch), on a linspace (steps equal to rounding) and on random steps:
    the same share to the bit; a NaN anywhere gives INF (a NaN share counts as over)."""
    from planners.backends.kit import INF, jerk_ratio

    rng = np.random.default_rng(seed)
    if grid == "uniform":
        t = np.arange(n) * 0.25
    elif grid == "linspace":
        t = np.linspace(0.0, rng.uniform(0.1, 3.0), n)
    else:
        t = np.cumsum(rng.uniform(0.01, 0.2, n))
    qdd = rng.normal(0.0, 20.0, (n, 6, 3))
    if nan:
        qdd[rng.integers(n), rng.integers(6), rng.integers(3)] = np.nan
    limit = rng.uniform(10.0, 100.0, 3)
    got = jerk_ratio(t, qdd, limit)
    assert got == jerk_ratio(t, qdd, limit, engine="numpy")
    assert (got["jerk"] == INF) == nan


def test_ruckig_null_move_from_a_tilted_pose() -> None:
    tilted = np.radians([2.0, -3.0, 1.0])
    from planners.planning import BodyState

    st = BodyState(position=PHX.default_body_position, euler=tilted)
    res = plan(PlanningProblem.create(PHX, tilted, start=st), "ruckig")
    assert res.status == Status.OK and res.details["null_move"]


def test_the_speed_line_rounds_stop_when_relinearising_gains_nothing() -> None:
    lim = Limits.from_robot(PHX, omega_no_load=np.full(3, 2.0))  # the line binds, ≥ 99 %
    out = _toppra(PlanningProblem.create(PHX, E, limits=lim))
    log = out.details["round_log"]
    assert out.status == Status.OK and len(log) == 2  # the second round gains < 1e-4 T: stop
    assert log[1]["T"] == pytest.approx(log[0]["T"], rel=1e-4)


def test_a_torque_limit_without_a_speed_line_is_a_constraint_from_the_first_round() -> None:
    pr0 = PlanningProblem.create(PHX, E)
    at_rest = path_derivatives(pr0, straight_path(pr0), np.linspace(0, 1, 401)).tau
    lim = Limits.from_robot(
        PHX,
        torque=1.05 * np.abs(at_rest).max(axis=(0, 1)),
        acceleration=np.full(3, 1e3),
        velocity=np.full(3, 50.0),
        omega_no_load=np.full(3, np.inf),
    )  # only the torque can bind
    pr = PlanningProblem.create(PHX, E, limits=lim)
    out = _toppra(pr)
    assert out.status == Status.OK
    first = out.details["round_log"][0]
    # constrained at the gridpoints from the first round: over only between them, by < 2 %
    assert first["overshoot"].get("torque", 1.0) < 1.02
    jp = tb.joint_path(pr, straight_path(pr))
    assert 0.99 <= tb.profile_ratios(pr, jp, out.motion.profile)["torque"] <= 1.0


def test_a_buffered_casadi_function_gives_what_its_dm_call_gives() -> None:
    """Buffered reads arguments and writes results in CasADi's column-major order: a matrix
    output of two matrix arguments equals the DM call's, twice in a row (the buffer is reused);
    a sparse output and an argument of the wrong size are refused."""
    import casadi as ca

    from planners.backends.optimal.buffered import Buffered

    A, b = ca.SX.sym("A", 3, 2), ca.SX.sym("b", 2)
    top = ca.horzcat(ca.mtimes(A, b), A[:, 0] * b[1])  # (3, 2)
    out = ca.densify(ca.vertcat(top, ca.sin(A[:2, :]) * 2.0 - A[1:, :]))  # (5, 2)
    fn = ca.Function("f", [A, b], [out, ca.sumsqr(A)])
    call = Buffered(fn)
    rng = np.random.default_rng(3)
    for _ in range(2):
        a_val, b_val = rng.normal(size=(3, 2)), rng.normal(size=2)
        got, s = call(a_val, b_val)
        want = np.asarray(fn(a_val, b_val)[0])
        assert got.shape == want.shape == (5, 2)
        np.testing.assert_array_equal(got, want)
        assert s[0, 0] == pytest.approx(float(np.sum(a_val**2)), rel=1e-15)
    with pytest.raises(TypeError, match="not dense"):
        Buffered(ca.Function("g", [b], [ca.diag(b)]))  # a 2 × 2 diagonal: 2 of 4 entries
    with pytest.raises(TypeError, match="argument 1 has 3 values"):
        call(a_val, np.zeros(3))


@settings(max_examples=60, deadline=None)
@given(
    d=st.sampled_from([3, 6]),
    seed=st.integers(0, 2**32 - 1),
    zero_limit=st.booleans(),
)
def test_ruckig_s_shortest_duration_is_the_largest_bang_bang_bound(
    d: int, seed: int, zero_limit: bool
) -> None:
    """Per coordinate that moves: |Δx| / v, 2 √(|Δx| / a) and ∛(32 |Δx| / j), the largest of
    each class over the coordinates, and the class of the largest; a coordinate that does not
    move counts for none, a limit that underflowed to 0 gives inf."""
    from planners.backends.ruckig.limits import shortest_duration

    rng = np.random.default_rng(seed)
    dx = rng.uniform(-1.0, 1.0, d) * (rng.random(d) < 0.7)
    lims = {k: 10.0 ** rng.uniform(-3, 3, d) for k in ("velocity", "acceleration", "jerk")}
    if zero_limit:
        lims["acceleration"][rng.integers(d)] = 0.0
    D = np.abs(dx)
    with np.errstate(divide="ignore", invalid="ignore"):  # 0 / 0 where nothing moves
        want = {
            "velocity": D / lims["velocity"],
            "acceleration": 2.0 * np.sqrt(D / lims["acceleration"]),
            "jerk": np.cbrt(32.0 * D / lims["jerk"]),
        }
    want_max = {k: float(np.max(np.where(D > 0, v, 0.0))) for k, v in want.items()}
    T, kind = shortest_duration(lims, dx)
    top = max(want_max.values())
    assert T == pytest.approx(top, rel=1e-15)  # numpy's cbrt may differ from libm's by an ulp
    assert want_max[kind] == pytest.approx(T, rel=1e-15)
    assert all(v <= T * (1 + 1e-15) for v in want_max.values())
