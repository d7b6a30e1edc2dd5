"""Back-end ``optimal`` with the real CasADi and Ipopt: objectives, starts, statuses."""

from __future__ import annotations

import time

import numpy as np
import pytest

from planners import get_preset
from planners.backends.optimal import OptimalOptions
from planners.limits import Limits
from planners.metrics import trajectory_metrics, trajectory_torques
from planners.planning import (
    FieldError,
    PlanningProblem,
    Status,
    get_backend,
    plan,
    verification_grid,
)
from planners.problem import BodyState
from planners.verify import verify

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])


def _dense(res):
    return res.motion(verification_grid(res.duration))


def _passes_verifier(res, pr) -> None:
    """An independent re-check of what the back-end returned, on a finer grid than plan()'s."""
    assert res.status == Status.OK, res.message
    t = np.linspace(0.0, res.duration, 4001)
    rep = verify(pr.robot, pr.stance, res.motion(t), pr.limits)
    assert rep.feasible, rep.summary()


def _node_tau2(res, pr, t):
    """Σ τ² over the support joints at times t (n,), the verifier's torque model."""
    tau = trajectory_torques(PHX, pr.stance, res.motion(t))
    return np.sum(tau**2, axis=(1, 2))


@pytest.fixture(scope="module")
def quintic():
    pr = PlanningProblem.create(PHX, G)
    return pr, plan(pr)


def test_min_jerk_from_rest_reproduces_the_quintic(quintic) -> None:
    _, rq = quintic
    T = rq.duration
    pr = PlanningProblem.create(PHX, G, objective="min_jerk", duration=T, budget_s=60.0)
    res = plan(pr, "optimal")
    _passes_verifier(res, pr)
    assert res.duration == pytest.approx(T, rel=1e-12)
    t = np.linspace(0.0, T, 301)
    dq = np.abs(res.motion(t).q - rq.motion(t).q)
    assert dq.max() <= 1e-3, dq.max()
    assert dq.max() > 0  # a real solve, not the warm start handed back
    # at the quintic's minimum T one acceleration row binds: the active-set path, not Ipopt
    assert res.details["objective"] == "min_jerk" and res.details["ipopt_status"] == "not_run"
    assert [r["solver"] for r in res.details["round_log"]] == ["active_set"]
    assert res.details["iterations"] > 1
    # the NLP's own torques (its copper loss at the nodes) are the verifier's, to O(h²)
    dense = trajectory_metrics(PHX, pr.stance, _dense(res), pr.limits).copper_loss
    assert res.details["copper_loss_nodes"] == pytest.approx(dense, rel=2e-3)
    log = res.details["round_log"]
    assert all(0.0 < r["solve_s"] < res.compute_time for r in log)
    assert res.details["controls"] == "jerk"
    # ... and exactly the trapezoid of the torques at the nodes (the active-set w is consistent)
    N, h = pr.options.of(OptimalOptions).nodes, T / pr.options.of(OptimalOptions).nodes
    tau2 = _node_tau2(res, pr, h * np.arange(N + 1))
    wq = np.ones(N + 1)
    wq[[0, -1]] = 0.5
    assert res.details["copper_loss_nodes"] == pytest.approx(h * wq @ tau2, rel=1e-9)
    # the objective: ∫ ‖jerk‖² / J_ref, J_ref the quintic's (720 ‖Δx‖² / T⁵; angles weighted 1)
    u = res.motion.u  # (N, 3) the jerk per interval
    J_ref = 720.0 * float(np.sum(G**2)) / T**5
    assert res.details["objective_value"] == pytest.approx(h * np.sum(u**2) / J_ref, rel=1e-9)
    out = get_backend("optimal").solve(pr, time.perf_counter() + 60.0)
    assert out.n_breaks == 0  # jerk controls: a smooth plan, no declared steps


def test_min_jerk_takes_the_quintic_T_without_a_duration(quintic) -> None:
    _, rq = quintic
    res = plan(PlanningProblem.create(PHX, G, objective="min_jerk"), "optimal")
    assert res.status == Status.OK and res.duration == pytest.approx(rq.duration, rel=1e-12)


def test_min_energy_uses_less_copper_than_the_quintic_and_its_forces_pass(quintic) -> None:
    prq, rq = quintic
    T = rq.duration
    pr = PlanningProblem.create(PHX, G, objective="min_energy", duration=T, budget_s=60.0)
    res = plan(pr, "optimal")
    _passes_verifier(res, pr)
    rep = res.report
    assert rep.torque_model == "foot_forces"
    assert rep["force_balance"].status == "passed" and rep["friction_cone"].status == "passed"
    mine = trajectory_metrics(PHX, pr.stance, _dense(res), pr.limits).copper_loss
    theirs = trajectory_metrics(PHX, prq.stance, _dense(rq), prq.limits).copper_loss
    assert mine < theirs, (mine, theirs)
    # the internal forces (the null-space part of f, Nᵀ f for N orthonormal) are the NLP's z at
    # the nodes and linear between them
    from planners.statics import equilibrium_basis

    _, _, Nmat = equilibrium_basis(pr.stance.feet_world)
    z = res.motion.z  # (N + 1, 3m − 6)
    h = T / pr.options.of(OptimalOptions).nodes
    t = h * np.array([3.0, 3.25, 3.5, 17.0, 17.75])
    f = res.motion(t).foot_forces.reshape(len(t), -1)
    want = np.array(
        [z[3], 0.75 * z[3] + 0.25 * z[4], (z[3] + z[4]) / 2, z[17], 0.25 * z[17] + 0.75 * z[18]]
    )
    np.testing.assert_allclose(f @ Nmat, want, atol=1e-9 * np.abs(z).max())
    assert np.abs(z[4] - z[3]).max() > 1e-3 * np.abs(z).max()  # z varies: the test can fail


def test_min_time_on_the_straight_path_is_near_toppra_and_beats_the_quintic(quintic) -> None:
    _, rq = quintic
    pr = PlanningProblem.create(PHX, G, objective="min_time", follow_path=True, budget_s=60.0)
    res = plan(pr, "optimal")
    _passes_verifier(res, pr)
    T_toppra = plan(PlanningProblem.create(PHX, G), "toppra").duration
    assert res.duration < rq.duration
    # without a jerk limit: constant acceleration per interval, its steps declared as breaks
    assert res.details["controls"] == "acceleration"
    dense = _dense(res)
    assert dense.breaks is not None and len(dense.breaks) == pr.options.of(OptimalOptions).nodes - 1
    assert res.report["consistency"].passed
    assert abs(res.duration / T_toppra - 1.0) <= 0.02, (res.duration, T_toppra)
    out = get_backend("optimal").solve(pr, time.perf_counter() + 60.0)  # cached: the grid rule
    assert out.n_breaks == pr.options.of(OptimalOptions).nodes - 1
    # copper at both ends of each interval (its own constant acceleration), trapezoid per interval
    N, T = pr.options.of(OptimalOptions).nodes, res.duration
    h = T / N
    k = np.arange(N)
    # just inside each interval: at a node itself t / h may round to the interval before
    starts = _node_tau2(res, pr, h * k + 1e-12 * T)
    ends = _node_tau2(res, pr, h * (k + 1) - 1e-12 * T)
    assert res.details["copper_loss_nodes"] == pytest.approx(
        h / 2 * (starts + ends).sum(), rel=1e-8
    )
    # the objective: T / T_ref + REG_TIME Σ ‖Δu‖² / h / J_ref (the jerk of the steps)
    from planners.backends.optimal import REG_TIME

    T_ref = res.details["T_reference"]
    du = np.diff(res.motion.ydd[:-1, 0])  # the steps of σ̈ between intervals
    J_ref = 720.0 * float(np.sum(G**2)) / T_ref**5
    reg = float(np.sum(G**2)) * np.sum(du**2) / h / J_ref
    assert res.details["objective_value"] == pytest.approx(T / T_ref + REG_TIME * reg, rel=1e-9)
    assert REG_TIME * reg > 1e-9  # the regulariser is there


def test_min_time_with_a_jerk_limit_uses_jerk_controls() -> None:
    lim = Limits.from_robot(PHX, jerk=np.full(3, 2000.0))
    pr = PlanningProblem.create(
        PHX, G, objective="min_time", follow_path=True, limits=lim, budget_s=60.0
    )
    res = plan(pr, "optimal")
    _passes_verifier(res, pr)
    assert res.details["controls"] == "jerk" and _dense(res).breaks is None
    assert res.report["joint_jerk"].status == "passed"
    assert res.report["joint_jerk"].worst.ratio > 0.5  # the jerk limit shapes the plan


def test_a_moving_start(quintic) -> None:
    _, rq = quintic
    start = rq.state_at(0.2)
    goal = np.radians([-2.0, 4.0, 3.0])
    pr = PlanningProblem.create(PHX, goal, start=start, objective="min_jerk", duration=0.6)
    res = plan(pr, "optimal")
    _passes_verifier(res, pr)
    s0 = res.motion(np.zeros(1))
    np.testing.assert_allclose(s0.euler[0], start.euler, atol=1e-9)
    np.testing.assert_allclose(s0.omega[0], start.omega, atol=1e-7)
    np.testing.assert_allclose(s0.omega_dot[0], start.omega_dot, atol=1e-6)
    np.testing.assert_allclose(res.motion(np.array([0.6])).euler[0], goal, atol=1e-9)


def test_the_nlp_cache_says_built_then_hit() -> None:
    pr = PlanningProblem.create(PHX, G, objective="min_jerk", nodes=7, duration=0.8)
    backend = get_backend("optimal")
    first = backend.solve(pr, time.perf_counter() + 60.0)
    again = backend.solve(pr, time.perf_counter() + 60.0)
    assert first.details["cache"] == "built" and first.details["build_s"] > 1e-3
    assert again.details["cache"] == "hit" and again.details["build_s"] < 1e-3


def test_a_goal_outside_the_workspace_is_infeasible_with_what_fails() -> None:
    res = plan(PlanningProblem.create(PHX, np.radians([80.0, 0.0, 0.0])), "optimal")
    assert res.status == Status.INFEASIBLE and res.trajectory is None
    assert "goal pose is outside the workspace" in res.message
    assert res.details["violation"]["at"] == "goal"


@pytest.mark.parametrize("objective", ["min_jerk", "min_energy", "min_time"])
@pytest.mark.parametrize("case", ["from_rest", "fixed_duration", "moving_start", "bad_start"])
def test_an_end_outside_the_workspace_is_named_in_every_branch(quintic, objective, case) -> None:
    """The ends are checked by the quintic's straight-path check where it runs from rest, by
    the back-end's own otherwise: either way the answer names the end and what fails there."""
    _, rq = quintic
    goal, kw = np.radians([80.0, 0.0, 0.0]), {}
    if case == "fixed_duration":
        if objective == "min_time":
            pytest.skip("min_time takes no duration")
        kw["duration"] = 0.8
    elif case == "moving_start":
        kw["start"] = rq.state_at(0.2)
    elif case == "bad_start":
        kw["start"] = BodyState(PHX.default_body_position, np.radians([0.0, 70.0, 0.0]))
        goal = G
    pr = PlanningProblem.create(PHX, goal, objective=objective, budget_s=60.0, **kw)
    res = get_backend("optimal").solve(pr, time.perf_counter() + 60.0)
    end = "start" if case == "bad_start" else "goal"
    assert res.status == Status.INFEASIBLE and res.motion is None, res.message
    assert res.message.startswith(f"the {end} pose is outside the workspace: ")
    assert res.details["violation"]["at"] == end and res.details["violation"]["failures"]


def test_a_budget_too_small_to_converge(quintic) -> None:
    plan(PlanningProblem.create(PHX, G, objective="min_energy"), "optimal")  # cached
    pr = PlanningProblem.create(PHX, G, objective="min_energy", budget_s=0.05)
    res = plan(pr, "optimal")
    assert res.status == Status.BUDGET_EXCEEDED and res.trajectory is None, res.message
    assert res.compute_time < 1.0  # the budget is honoured, not the solve finished first


def test_no_motion_holds_and_bad_options_are_named() -> None:
    res = plan(PlanningProblem.create(PHX, [0.0, 0.0, 0.0], objective="min_time"), "optimal")
    assert res.status == Status.OK and res.details["null_move"]
    with pytest.raises(ValueError, match=r"options\.objective"):
        PlanningProblem.create(PHX, G, objective="fastest")
    with pytest.raises(ValueError, match=r"options\.nodes"):
        PlanningProblem.create(PHX, G, nodes=2)
    with pytest.raises(FieldError, match="min_time chooses T") as e:
        plan(PlanningProblem.create(PHX, G, objective="min_time", duration=0.5), "optimal")
    assert e.value.loc == ("options", "duration")


def test_a_torque_limit_between_nodes_is_never_returned_broken() -> None:
    from planners.backends.kit import path_derivatives, straight_path

    pr0 = PlanningProblem.create(PHX, G)
    at_rest = path_derivatives(pr0, straight_path(pr0), np.linspace(0.0, 1.0, 401)).tau
    lim = Limits.from_robot(PHX, torque=1.05 * np.abs(at_rest).max(axis=(0, 1)))
    pr = PlanningProblem.create(
        PHX, G, objective="min_time", follow_path=True, limits=lim, budget_s=60.0
    )
    res = plan(pr, "optimal")
    _passes_verifier(res, pr)
    assert 0.99 <= res.report["joint_torque"].worst.ratio <= 1.0  # torque binds, within it


@pytest.mark.parametrize(
    ("ipopt", "status"),
    [
        ("Solve_Succeeded", None),
        ("Solved_To_Acceptable_Level", None),
        ("Infeasible_Problem_Detected", Status.INFEASIBLE),
        ("Restoration_Failed", Status.INFEASIBLE),
        ("Maximum_CpuTime_Exceeded", Status.BUDGET_EXCEEDED),
        ("User_Requested_Stop", Status.BUDGET_EXCEEDED),
        ("Maximum_Iterations_Exceeded", Status.SOLVER_FAILED),
        ("Invalid_Number_Detected", Status.SOLVER_FAILED),
    ],
)
def test_ipopt_statuses_become_statuses(ipopt, status) -> None:
    """Ipopt's return status → ours; infeasible names the row with the largest |multiplier|."""
    from types import SimpleNamespace

    from planners.backends.optimal import solver_status

    nlp = SimpleNamespace(labels=["dynamics", "RF.femur velocity limit at node 3", "LM reach"])
    lam = np.array([0.5, -7.0, 2.0])
    out = solver_status(ipopt, nlp, lam, {"objective": "min_jerk"}, [{"ipopt": ipopt}])
    if status is None:
        assert out is None
        return
    assert out.status == status and out.trajectory is None
    assert out.details["ipopt_status"] == ipopt and out.details["objective"] == "min_jerk"
    assert out.details["round_log"] == [{"ipopt": ipopt}]
    if status == Status.INFEASIBLE:
        assert out.details["binding"] == "RF.femur velocity limit at node 3"
        assert "RF.femur velocity limit at node 3" in out.message and ipopt in out.message
    elif status == Status.SOLVER_FAILED:
        assert out.message == f"Ipopt: {ipopt}"
    else:
        assert out.message == "Ipopt ran out of the budget"
    # the message names the solver that ran
    other = solver_status(ipopt, nlp, lam, {}, [{"solver": "sqpmethod", "ipopt": ipopt}])
    assert other is not None and other.message.startswith("CasADi's sqpmethod")


def _ipopt_only(pr: PlanningProblem) -> PlanningProblem:
    """The same problem with Ipopt alone (``options.solver``)."""
    from dataclasses import replace

    return replace(pr, options=pr.options.replace(solver="ipopt"))


@pytest.mark.parametrize(
    "case",
    [
        "binding",  # at the quintic's T: one acceleration row binds
        "slack",  # longer: the relaxation, one linear solve
        "moving",  # from a moving start (the start state's drift)
        "path",  # follow_path: one coordinate, B a column
        "tight",  # T = 0.40 s: rows at many nodes bind, two tightening rounds
        "jerk",  # a jerk limit: rows at the start node depend on u_0 alone (> 3 dependent)
    ],
)
def test_the_active_set_path_is_ipopts_optimum(quintic, case) -> None:
    """min_jerk's active-set SQP returns the NLP's optimum: Ipopt's, to its tolerance."""
    _, rq = quintic
    T = rq.duration
    kw: dict = {"objective": "min_jerk", "budget_s": 60.0, "duration": T}
    goal = G
    if case == "slack":
        kw["duration"] = 0.6
    elif case == "moving":
        kw.update(start=rq.state_at(0.2), duration=0.6)
        goal = np.radians([-2.0, 4.0, 3.0])
    elif case == "path":
        kw["follow_path"] = True
    elif case == "tight":
        kw["duration"] = 0.40
    elif case == "jerk":
        kw.update(duration=1.05 * T, limits=Limits.from_robot(PHX, jerk=np.full(3, 300.0)))
    pr = PlanningProblem.create(PHX, goal, **kw)
    fast = plan(pr, "optimal")
    _passes_verifier(fast, pr)
    assert {r["solver"] for r in fast.details["round_log"]} == {"active_set"}
    assert (fast.details["iterations"] == 1) == (case == "slack"), fast.details["round_log"]
    if case == "jerk":
        assert fast.report["joint_jerk"].worst.ratio > 0.99  # the jerk limit binds
    ref = plan(_ipopt_only(pr), "optimal")
    assert ref.details["round_log"][0]["solver"] == "ipopt"
    t = np.linspace(0.0, T, 101) * kw["duration"] / T
    dq = np.abs(fast.motion(t).q - ref.motion(t).q).max()
    assert dq <= 1e-6, dq
    # the same objective to Ipopt's tolerance; the active set holds rows 1e-7 inside
    f, f_ref = fast.details["objective_value"], ref.details["objective_value"]
    assert abs(f - f_ref) <= 1e-6 * abs(f_ref), (f, f_ref)


def test_the_active_set_hands_over_to_ipopt(quintic, monkeypatch) -> None:
    """Out of iterations, or past the deadline, the active set gives up and Ipopt decides."""
    from planners.backends import optimal

    _, rq = quintic
    pr = PlanningProblem.create(PHX, G, objective="min_jerk", duration=rq.duration)
    monkeypatch.setattr(optimal.active, "ACTIVE_SET_ITERATIONS", 1)  # a row binds: 1 is not enough
    res = plan(pr, "optimal")
    _passes_verifier(res, pr)
    assert [r["solver"] for r in res.details["round_log"]] == ["ipopt"]
    assert res.details["ipopt_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    monkeypatch.setattr(optimal.active, "ACTIVE_SET_ITERATIONS", 20)
    d = 3
    nlp, _ = optimal.nlp_for(pr, d, d, pr.options.of(OptimalOptions))
    scale = dict.fromkeys(optimal.SCALES, 1.0)
    extra = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
    args = (np.zeros(3 * d), G, rq.duration)
    p = optimal.params(pr, nlp, np.zeros(d), np.eye(d), *args[1:], scale, extra)
    assert optimal.active_set(nlp, p, *args, time.perf_counter() - 1.0) is None
    sol = optimal.active_set(nlp, p, *args, time.perf_counter() + 60.0)
    assert sol is not None and sol.iterations > 1
    w, f = sol.w, sol.f
    g_all, f_w = nlp.g_fn(w, p)
    assert f == float(f_w)
    g = np.asarray(g_all).ravel()
    assert np.all(g >= nlp.lbg - 1e-12) and np.all(g <= nlp.ubg + 1e-12)
    # the binding row sits ACTIVE_SET_BACKOFF inside its bound, no closer and no further
    inner = g[nlp.lbg != nlp.ubg]
    lo, hi = nlp.lbg[nlp.lbg != nlp.ubg], nlp.ubg[nlp.lbg != nlp.ubg]
    gap = np.min(np.minimum(inner - lo, hi - inner))
    assert gap == pytest.approx(optimal.ACTIVE_SET_BACKOFF, rel=1e-3), gap


def test_independent_rows_are_kept_in_order() -> None:
    from planners.backends.optimal import independent

    rng = np.random.default_rng(3)
    A_fixed = rng.normal(size=(3, 8))
    a, b = rng.normal(size=8), rng.normal(size=8)
    c = a + 1e-3 * rng.normal(size=8)  # close to a, but independent
    rows = np.array([a, A_fixed[0] - 2 * A_fixed[2], b, 2 * a - 0.5 * b, c, 3 * a])
    assert independent(A_fixed, rows).tolist() == [True, False, True, False, True, False]
    # the first of two dependent rows is kept, whichever it is
    assert independent(A_fixed, rows[[3, 0, 2]]).tolist() == [True, True, False]
    # a row within 1e-8 (relative) of the span is dependent; 1e-6 is not
    near = A_fixed[1] + 1e-10 * b
    assert independent(A_fixed, np.array([near])).tolist() == [False]
    assert independent(A_fixed, np.array([A_fixed[1] + 1e-6 * b])).tolist() == [True]


@pytest.mark.parametrize("duration", [0.05, 0.2])
def test_a_duration_below_the_rest_to_rest_bound_is_infeasible_at_once(duration) -> None:
    """No motion from rest to rest beats each joint's own bang-bang profile: below that bound a
    fixed duration is infeasible without any solve, the bound in details."""
    for objective in ("min_jerk", "min_energy"):
        pr = PlanningProblem.create(PHX, G, objective=objective, duration=duration)
        res = plan(pr, "optimal")
        assert res.status == Status.INFEASIBLE and "round_log" not in res.details
        low = res.details["lower_bound"]
        assert low["T"] > duration and low["joint"].count(".") == 1
        assert f"needs at least {low['T']:.4f} s" in res.message


@pytest.mark.parametrize("goal", [G, [0.1, -0.05, 0.08], [0.0, 0.0, 0.12]])
def test_the_rest_to_rest_bound_is_below_every_feasible_plan(goal) -> None:
    """The bound is sound: the quintic's and TOPP-RA's minimal T (feasible plans) are above it."""
    from planners.backends.optimal.backend import _lower_bound

    pr = PlanningProblem.create(PHX, goal)
    T_low, limit, _ = _lower_bound(pr)
    assert limit in ("joint_velocity", "joint_acceleration")
    for backend in ("quintic", "toppra"):
        res = plan(pr, backend)
        assert res.ok and res.duration >= T_low, (backend, res.duration, T_low)


@pytest.mark.parametrize("solver", ["sqpmethod", "fatrop"])
@pytest.mark.parametrize("objective", ["min_energy", "min_time"])
def test_solvers_for_min_jerk_only_refuse_other_objectives_naming_the_field(
    solver, objective
) -> None:
    """sqpmethod's QP cannot be stopped inside an iteration (minutes on these objectives, past
    any budget) and fatrop's stages leave them out: a FieldError on options.solver before
    anything is built, and the same objective with Ipopt is planned."""
    from planners.errors import FieldError

    pr = PlanningProblem.create(PHX, G, objective=objective, solver=solver, nodes=10)
    with pytest.raises(FieldError, match=f"{solver} solves min_jerk only, not {objective}") as e:
        plan(pr, "optimal")
    assert e.value.loc == ("options", "solver")
    ok = plan(
        PlanningProblem.create(PHX, G, objective=objective, solver="ipopt", nodes=10), "optimal"
    )
    assert ok.status in (Status.OK, Status.INFEASIBLE), ok.message
