"""The ``optimal`` back-end's SQP of ``min_time`` in the jerks and T (:mod:`.timed`) against Ipopt
on the same NLP, and its pieces against finite differences: the node variables' first and
second derivatives by (U, T), the objective's, and the whole Lagrangian's Hessian."""

from __future__ import annotations

import time

import numpy as np
import pytest
from optimal_helpers import ipopt_answer, last_round_nlp

from planners import get_preset
from planners.backends import optimal
from planners.backends.optimal import OptimalOptions, step_qp, timed
from planners.backends.optimal.backend import _Carry, _solve_once, solver_status
from planners.backends.optimal.layout import params, warm_start
from planners.backends.optimal.sampler import Motion
from planners.backends.optimal.structures import Setup, nlp_for
from planners.backends.optimal.transcription import TIME_SQP_MAX_NODES
from planners.limits import Limits
from planners.planning import PlanningProblem, Status, plan
from planners.verify import verify

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
T_Q = 0.4504  # s, about the quintic's minimum T for G
EXTRA = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}


def _case(name: str) -> tuple[PlanningProblem, str]:
    """A min_time problem and the check that binds at its optimum (ratio ≥ 0.99)."""
    kw: dict = {"objective": "min_time", "budget_s": 60.0}
    goal, binds = G, "joint_acceleration"
    if name == "translate":  # six pose coordinates
        kw["goal_position"] = PHX.default_body_position + np.array([0.01, -0.005, 0.01])
    elif name == "moving":  # a moving start: the drift's derivatives by T enter
        start = plan(PlanningProblem.create(PHX, G)).state_at(0.2)
        kw["start"] = start
        goal = np.radians([-2.0, 4.0, 3.0])
    elif name == "torque":
        kw["limits"] = Limits.from_robot(PHX, torque=np.array([1.0, 0.25, 1.0]))
        binds = "joint_torque"
    elif name == "velocity":
        kw["limits"] = Limits.from_robot(PHX, velocity=np.full(3, 0.6))
        binds = "joint_velocity"
    return PlanningProblem.create(PHX, goal, **kw), binds


@pytest.mark.parametrize("case", ["default", "translate", "moving", "torque", "velocity"])
def test_min_time_by_the_sqp_is_ipopts_optimum(tight_ipopt, case) -> None:
    """The plan passes an independent check with the case's row binding; on its last round's
    NLP the SQP's answer is Ipopt's (to 1e-12): the same T and joints to 1e-6, the same
    objective to 1e-6 relative; and the plan is that answer."""
    pr, binds = _case(case)
    fast = plan(pr, "optimal")
    assert fast.status == Status.OK, fast.message
    rep = verify(pr.robot, pr.stance, fast.motion(np.linspace(0, fast.duration, 4001)), pr.limits)
    assert rep.feasible, rep.summary()
    assert {r["solver"] for r in fast.details["round_log"]} == {"time_sqp"}
    assert fast.report[binds].worst.ratio >= 0.99, fast.report[binds].worst
    nlp, p, setup, T = last_round_nlp(pr, fast, "auto")
    w0 = warm_start(nlp, setup.y_start, setup.y_goal, T)
    sol = timed.time_sqp(nlp, p, setup.y_start, setup.y_goal, w0, time.perf_counter() + 60)
    assert sol is not None
    ref_nlp, p_ref, _, _ = last_round_nlp(pr, fast, "ipopt")
    np.testing.assert_array_equal(p_ref, p)
    w_ref, f_ref = ipopt_answer(ref_nlp, p, setup, w0)
    assert abs(sol.f - f_ref) <= 1e-6 * abs(f_ref), (sol.f, f_ref)
    mine = Motion(pr, nlp, sol.w, setup.x0, setup.B, T)
    theirs = Motion(pr, ref_nlp, w_ref, setup.x0, setup.B, T)
    assert abs(mine.T - theirs.T) <= 1e-6, (mine.T, theirs.T)
    s = np.linspace(0.0, 1.0, 201)
    dq = np.abs(mine(s * mine.T).q - theirs(s * theirs.T).q).max()
    assert dq <= 1e-6, dq
    np.testing.assert_allclose(fast.motion(s * fast.duration).q, mine(s * mine.T).q, atol=1e-7)


def _timed(d: int = 3, start=None):
    goal_pos = PHX.default_body_position + (np.array([0.0, 0.0, 0.01]) if d == 6 else 0.0)
    kw = {"start": start} if start is not None else {}
    pr = PlanningProblem.create(PHX, G, objective="min_time", goal_position=goal_pos, **kw)
    own = pr.options.of(OptimalOptions)
    setup = Setup.of(pr, own)
    nlp, _ = nlp_for(pr, setup.d, setup.dy, own)
    scale = dict.fromkeys(optimal.SCALES, 1.0)
    p = params(pr, nlp, setup.x0, setup.B, setup.y_goal, T_Q, scale, EXTRA)
    ts = timed.TimeScaled.of(nlp, p, setup.y_start, setup.y_goal)
    w0 = warm_start(nlp, setup.y_start, setup.y_goal, T_Q)
    n_Y = 3 * setup.dy * (nlp.N + 1)
    return nlp, p, setup, ts, w0[n_Y : n_Y + ts.n].copy()


def _moving():
    return plan(PlanningProblem.create(PHX, G)).state_at(0.15)


@pytest.mark.parametrize("moving", [False, True])
def test_the_node_variables_derivatives_by_jerks_and_T_are_finite_differences(moving) -> None:
    """∂v/∂x and Σ G ∇²v against central differences of the node inputs (a moving start: the
    drift's own derivatives by T too)."""
    _, _, _, ts, x = _timed(start=_moving() if moving else None)
    rng = np.random.default_rng(3)
    x = x + rng.normal(scale=0.05, size=x.size) * np.abs(x).max() * np.r_[np.ones(ts.n - 1), 0]

    def v(x):
        return ts.node_inputs(ts.states(x), x).T  # (N+1, n_v)

    D = ts.jacobian(x)
    eps = 1e-6 * np.maximum(np.abs(x), 1.0)
    fd = np.stack([(v(x + e) - v(x - e)) / (2 * e.sum()) for e in np.diag(eps)], axis=-1)
    assert np.abs(D - fd).max() <= 1e-6 * np.abs(D).max()
    G = rng.normal(size=(ts.N + 1, ts.n_v))
    H = ts.curvature(x, G)

    def grad(x):
        return np.einsum("kv,kvn->n", G, ts.jacobian(x))

    fd2 = np.stack([(grad(x + e) - grad(x - e)) / (2 * e.sum()) for e in np.diag(eps)], axis=1)
    assert np.abs(H - fd2).max() <= 1e-5 * np.abs(H).max()
    assert np.abs(H[-1, -1]) > 0 and np.abs(H[:-1, -1]).max() > 0  # the blocks it claims


def test_the_objectives_derivatives_are_the_nlps_own() -> None:
    """f, ∇f and ∇²f in (U, T) against the NLP's own objective of the packed variables and
    central differences of it."""
    nlp, p, _, ts, x = _timed()
    run = timed._Sqp(nlp, p, ts)
    pt = run.at(x)
    assert pt is not None
    f, grad, H = ts.objective(x)
    w = timed._solution(nlp, p, ts, pt, 1, timed.TimeWarm(x, {}, {}, np.zeros(9))).w
    assert abs(f - float(nlp.derivatives["grad_f"](w, p)[0])) <= 1e-12 * abs(f)
    eps = 1e-2 * np.maximum(np.abs(x), 1e-3)  # f is cubic: central differences exact but rounding
    fd = np.array(
        [(ts.objective(x + e)[0] - ts.objective(x - e)[0]) / (2 * e.sum()) for e in np.diag(eps)]
    )
    assert np.abs(grad - fd).max() <= 1e-6 * np.abs(grad).max()
    fd2 = np.stack(
        [(ts.objective(x + e)[1] - ts.objective(x - e)[1]) / (2 * e.sum()) for e in np.diag(eps)],
        axis=1,
    )
    assert np.abs(H - fd2).max() <= 1e-5 * np.abs(H).max()


def test_the_lagrangians_hessian_is_the_finite_difference_of_its_gradient() -> None:
    """The step's Hessian (node Hessians carried to x, the states' curvature, the goal's)
    against central differences of ∇f + Σ λ ∇g_r + Σ ν ∇c, all by x; the multipliers on
    rows at several nodes and on the goal."""
    nlp, p, _, ts, x = _timed(d=6)
    run = timed._Sqp(nlp, p, ts)
    rng = np.random.default_rng(5)
    n_rows = nlp.n_rows
    lam = {int(r): float(rng.normal()) for r in rng.choice((ts.N + 1) * n_rows, 60, replace=False)}
    nu = rng.normal(size=3 * ts.dy)

    def grad_lagrangian(x):
        pt = run.at(x)
        A_all = np.matmul(pt.J, ts.jacobian(x)).reshape(-1, ts.n)
        A_goal = ts.jacobian(x)[-1, : 3 * ts.dy, :]
        rows = np.fromiter(lam, dtype=int)
        return ts.objective(x)[1] + A_all[rows].T @ np.fromiter(lam.values(), float) + A_goal.T @ nu

    pt = run.at(x)
    H, grad = run.hessian(pt, ts.jacobian(x), lam, nu)
    np.testing.assert_array_equal(grad, ts.objective(x)[1])
    np.testing.assert_allclose(H, H.T, rtol=0, atol=1e-9 * np.abs(H).max())
    # H v against the central difference of the gradient along v: random directions, and the
    # directions of T alone and of the jerks alone (each block of H is exercised)
    scale = np.maximum(np.abs(x), 1e-3)
    e_T = np.zeros(ts.n)
    e_T[-1] = 1.0
    for v in [*rng.normal(size=(3, ts.n)), e_T, np.r_[rng.normal(size=ts.n - 1), 0.0]]:
        step = 1e-6 * v * scale
        fd = (grad_lagrangian(x + step) - grad_lagrangian(x - step)) / 2
        Hv = H @ step
        assert np.abs(Hv - fd).max() <= 1e-4 * np.abs(Hv).max(), np.abs(Hv - fd).max()


def test_the_factor_adds_the_held_rows_then_the_identity_only_as_needed() -> None:
    """H positive definite: no change; indefinite but positive on the rows' null space: ρ AᵀA
    (the identity untouched); indefinite there too: a multiple of the identity."""
    rng = np.random.default_rng(0)
    A = rng.normal(size=(2, 5))
    Q = np.linalg.qr(np.vstack([A, rng.normal(size=(3, 5))]).T)[0]
    Z = Q[:, 2:]  # the null space of A
    H = Z @ Z.T - 5 * A.T @ A  # positive on null(A), negative on A's rows
    _, rho, M = step_qp.factor(np.eye(5), A)
    assert rho == 0.0
    np.testing.assert_array_equal(M, np.eye(5))
    cho, rho, M = step_qp.factor(H, A)
    assert rho > 0.0
    np.testing.assert_allclose(M, H + rho * A.T @ A, rtol=0, atol=1e-12)
    L = np.tril(cho[0]) if cho[1] else np.triu(cho[0]).T
    np.testing.assert_allclose(L @ L.T, M, atol=1e-9)
    _, rho, M = step_qp.factor(-np.eye(5), A)  # negative everywhere: the identity too
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert not np.allclose(M, -np.eye(5) + rho * A.T @ A)
    with pytest.raises(np.linalg.LinAlgError):
        step_qp.factor(np.full((5, 5), np.nan), A)


def test_a_later_round_starts_where_the_last_ended() -> None:
    nlp, p, setup, _ts, _x = _timed()
    w0 = warm_start(nlp, setup.y_start, setup.y_goal, T_Q)
    first = timed.time_sqp(nlp, p, setup.y_start, setup.y_goal, w0, time.perf_counter() + 60)
    assert first is not None and first.iterations > 3 and first.warm.active
    again = timed.time_sqp(
        nlp, p, setup.y_start, setup.y_goal, w0, time.perf_counter() + 60, first.warm
    )
    assert again is not None and again.iterations == 1
    assert again.warm.active == first.warm.active
    np.testing.assert_array_equal(again.w, first.w)


def test_the_sqp_at_its_deadline_is_budget_exceeded_naming_it() -> None:
    nlp, p, setup, _ts, _x = _timed()
    own = OptimalOptions(objective="min_time")
    w0 = warm_start(nlp, setup.y_start, setup.y_goal, T_Q)
    assert timed.time_sqp(nlp, p, setup.y_start, setup.y_goal, w0, time.perf_counter()) is None
    state = (setup.y_start, setup.y_goal, T_Q, w0, _Carry())
    _, _, status, log, carry = _solve_once(nlp, own, p, state, time.perf_counter() - 1.0)
    assert status == "User_Requested_Stop" and log["solver"] == "time_sqp"
    assert carry.active_failed
    out = solver_status(status, nlp, np.zeros(0), {}, [log])
    assert out is not None and out.status == Status.BUDGET_EXCEEDED
    assert out.message == "The SQP in the jerks and T ran out of the budget"


def test_where_the_sqp_gives_up_ipopt_answers_and_the_next_round_goes_straight_to_it(
    monkeypatch,
) -> None:
    monkeypatch.setattr(timed, "TIME_SQP_ITERATIONS", 1)
    pr = PlanningProblem.create(PHX, G, objective="min_time", budget_s=60.0)
    res = plan(pr, "optimal")
    assert res.status == Status.OK, res.message
    log = res.details["round_log"]
    assert [r["solver"] for r in log] == ["ipopt"] * len(log)
    assert log[0]["active_set_gave_up_s"] > 0.0
    assert all("active_set_gave_up_s" not in r for r in log[1:])


def test_ipopt_alone_when_asked() -> None:
    pr = PlanningProblem.create(PHX, G, objective="min_time", budget_s=60.0, solver="ipopt")
    res = plan(pr, "optimal")
    assert res.status == Status.OK, res.message
    assert {r["solver"] for r in res.details["round_log"]} == {"ipopt"}
    fast = plan(PlanningProblem.create(PHX, G, objective="min_time", budget_s=60.0), "optimal")
    assert abs(fast.duration - res.duration) <= 1e-6 * res.duration


@pytest.mark.parametrize(
    "kw",
    [
        {"limits": Limits.from_robot(PHX, jerk=np.full(3, 300.0))},
        {"follow_path": True},
        {"nodes": TIME_SQP_MAX_NODES + 1},
    ],
    ids=["jerk_limit", "straight_path", "many_nodes"],
)
def test_the_sqp_serves_the_free_pose_without_a_jerk_limit_only(kw) -> None:
    """A jerk limit, the straight path or more than TIME_SQP_MAX_NODES nodes: the structure
    has none of the SQP's functions, so _solve_once does not try it (the straight path: a plan
    whose rounds are Ipopt's, no attempt logged)."""
    pr = PlanningProblem.create(PHX, G, objective="min_time", budget_s=60.0, **kw)
    own = pr.options.of(OptimalOptions)
    setup = Setup.of(pr, own)
    nlp, _ = nlp_for(pr, setup.d, setup.dy, own)
    assert nlp.node_jac is None and nlp.node_hess is None and "time_qp" not in nlp.extra
    if kw.get("follow_path"):
        res = plan(pr, "optimal")
        assert res.status == Status.OK, res.message
        log = res.details["round_log"]
        assert [r["solver"] for r in log] == ["ipopt"] * len(log)
        assert all("active_set_gave_up_s" not in r for r in log)


def test_the_dual_active_set_qp_is_a_kkt_point_of_its_qp(monkeypatch) -> None:
    """The QP where the working set does not settle, by daqp on a few rows at a time: a random
    strictly convex QP (an equality, 200 two-sided rows), two rows joining at a time; its answer
    satisfies every row, the equality, stationarity and complementarity with λ > 0 at upper
    bounds, and ``active`` is the rows whose multiplier is not zero."""
    import casadi as ca

    rng = np.random.default_rng(2)
    n, e = 6, 1
    L = rng.normal(size=(n, n))
    M, q = L @ L.T + np.eye(n), rng.normal(size=n) * 10
    d_in = rng.normal(size=n) * 0.1  # a point inside every row, on the equality
    A_goal, A = rng.normal(size=(e, n)), rng.normal(size=(200, n))
    b_goal = A_goal @ d_in
    lo, hi = A @ d_in - rng.uniform(0.1, 1.0, 200), A @ d_in + rng.uniform(0.1, 1.0, 200)
    sp = {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(e + step_qp.QP_ROWS, n)}
    solver = ca.conic("t", "daqp", sp, {"error_on_fail": False})
    active: dict[int, bool] = {0: True}
    monkeypatch.setattr(step_qp, "QP_ADD", 2)  # several generations
    out = step_qp.dual_qp(solver, M, q, (A_goal, b_goal), (A, lo, hi), active, np.array([1, 2, 3]))
    assert out is not None
    d, nu, held, lam = out
    lin = A @ d
    assert np.all(lin >= lo - 1e-9) and np.all(lin <= hi + 1e-9)
    np.testing.assert_allclose(A_goal @ d, b_goal, atol=1e-9)
    grad = M @ d + q + A_goal.T @ nu + A[held].T @ lam
    assert np.abs(grad).max() <= 1e-8 * np.abs(q).max()
    assert len(held) > 0
    at_hi, at_lo = np.isclose(lin[held], hi[held]), np.isclose(lin[held], lo[held])
    assert np.all(at_hi | at_lo)
    assert np.all(lam[at_hi] > 0) and np.all(lam[at_lo] < 0)
    assert active == {int(r): bool(v > 0) for r, v in zip(held, lam, strict=True)}


def test_where_the_working_set_cycles_daqp_finishes_the_qp(monkeypatch) -> None:
    """The QP's working set cut off after 5 changes: daqp answers each step's QP, and the SQP
    ends at the same optimum."""
    nlp, p, setup, _, _ = _timed()
    w0 = warm_start(nlp, setup.y_start, setup.y_goal, T_Q)
    ref = timed.time_sqp(nlp, p, setup.y_start, setup.y_goal, w0, time.perf_counter() + 60)
    calls = []
    real = step_qp.dual_qp

    def counted(*args):
        out = real(*args)
        calls.append(out is not None)
        return out

    monkeypatch.setattr(step_qp, "QP_CHANGES", 5)
    monkeypatch.setattr(step_qp, "dual_qp", counted)
    sol = timed.time_sqp(nlp, p, setup.y_start, setup.y_goal, w0, time.perf_counter() + 60)
    assert ref is not None and sol is not None
    assert calls and all(calls)
    n_Y = 3 * setup.dy * (nlp.N + 1)
    T, T_ref = sol.w[n_Y + nlp.N * setup.dy], ref.w[n_Y + nlp.N * setup.dy]
    assert abs(T - T_ref) <= 1e-9 * T_ref
    assert abs(sol.f - ref.f) <= 1e-9 * abs(ref.f)
