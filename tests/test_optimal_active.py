"""The ``optimal`` back-end's active-set SQP (min_jerk and min_energy) against Ipopt on the same
NLP, and its pieces against independent computations: the Schur-eliminated KKT step against a
dense solve, the node gradients carried to the jerks against the states' own linear map, the
objective's gradient against finite differences of the NLP's own objective."""

from __future__ import annotations

import time

import numpy as np
import pytest
from optimal_helpers import ipopt_answer, last_round_nlp

from planners import get_preset
from planners.backends import optimal
from planners.backends.optimal import OptimalOptions, active, reduced
from planners.backends.optimal.backend import _Carry, _solve_once, solver_status
from planners.backends.optimal.layout import params, warm_start
from planners.backends.optimal.sampler import Motion
from planners.backends.optimal.structures import Setup, nlp_for
from planners.limits import Limits
from planners.planning import PlanningProblem, Status, plan
from planners.verify import verify

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
T_Q = 0.4504  # s, about the quintic's minimum T for G (the cases only need a T near it)
EXTRA = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}


def _independent_check(res, pr) -> None:
    assert res.status == Status.OK, res.message
    t = np.linspace(0.0, res.duration, 4001)
    rep = verify(pr.robot, pr.stance, res.motion(t), pr.limits)
    assert rep.feasible, rep.summary()


def _case(name: str) -> tuple[PlanningProblem, str | None]:
    """A min_energy problem and the check that binds at its optimum (ratio ≥ 0.99)."""
    kw: dict = {"objective": "min_energy", "budget_s": 60.0}
    goal, binds = G, "friction_cone"
    if name == "slack":
        kw["duration"] = 0.8
    elif name == "moving":  # the start's drift leaves the IK's reach: from the min-jerk motion
        start = plan(PlanningProblem.create(PHX, G)).state_at(0.2)
        kw.update(start=start, duration=0.6)
        goal = np.radians([-2.0, 4.0, 3.0])
    elif name == "translate":  # six pose coordinates; its first step is halved
        kw["goal_position"] = PHX.default_body_position + np.array([0.01, -0.005, 0.01])
        binds = "joint_acceleration"
    elif name == "torque":
        kw.update(duration=T_Q, limits=Limits.from_robot(PHX, torque=np.array([1.0, 0.12, 1.0])))
        binds = "joint_torque"
    elif name == "jerk":
        kw.update(duration=1.05 * T_Q, limits=Limits.from_robot(PHX, jerk=np.full(3, 300.0)))
        binds = "joint_jerk"
    elif name == "path":
        kw["follow_path"] = True
    return PlanningProblem.create(PHX, goal, **kw), binds


@pytest.mark.parametrize(
    "case", ["default", "slack", "moving", "translate", "torque", "jerk", "path"]
)
def test_min_energy_by_the_active_set_is_ipopts_optimum(tight_ipopt, case) -> None:
    """The plan passes an independent check with the case's row binding; and on its last
    round's NLP the active set's answer is Ipopt's (to 1e-12): the same joints to 1e-6 rad,
    the same objective to 1e-6, the same foot forces."""
    pr, binds = _case(case)
    fast = plan(pr, "optimal")
    _independent_check(fast, pr)
    assert {r["solver"] for r in fast.details["round_log"]} == {"active_set"}
    if binds is not None:
        assert fast.report[binds].worst.ratio >= 0.99, fast.report[binds].worst
    nlp, p, setup, T = last_round_nlp(pr, fast, "auto")
    sol = optimal.active_set(nlp, p, setup.y_start, setup.y_goal, T, time.perf_counter() + 60)
    assert sol is not None
    ref_nlp, p_ref, _, _ = last_round_nlp(pr, fast, "ipopt")
    np.testing.assert_array_equal(p_ref, p)
    w_ref, f_ref = ipopt_answer(
        ref_nlp, p, setup, warm_start(ref_nlp, setup.y_start, setup.y_goal, T)
    )
    assert abs(sol.f - f_ref) <= 1e-6 * abs(f_ref), (sol.f, f_ref)
    mine = Motion(pr, nlp, sol.w, setup.x0, setup.B, T)
    theirs = Motion(pr, ref_nlp, w_ref, setup.x0, setup.B, T)
    t = np.linspace(0.0, T, 201)
    dq = np.abs(mine(t).q - theirs(t).q).max()
    assert dq <= 1e-6, dq
    f_feet, f_feet_ref = mine(t).foot_forces, theirs(t).foot_forces
    assert np.abs(f_feet - f_feet_ref).max() <= 1e-4 * np.abs(f_feet_ref).max()
    # and the plan is that answer (its last round started warm, from the round before)
    np.testing.assert_allclose(fast.motion(t).q, mine(t).q, rtol=0, atol=1e-8)


def _energy_nlp(d: int = 3):
    goal_pos = PHX.default_body_position + (np.array([0.0, 0.0, 0.01]) if d == 6 else 0.0)
    pr = PlanningProblem.create(PHX, G, objective="min_energy", goal_position=goal_pos)
    own = pr.options.of(OptimalOptions)
    setup = Setup.of(pr, own)
    nlp, _ = nlp_for(pr, setup.d, setup.dy, own)
    scale = dict.fromkeys(optimal.SCALES, 1.0)
    p = params(pr, nlp, setup.x0, setup.B, setup.y_goal, T_Q, scale, EXTRA)
    return pr, setup, nlp, p


def test_the_kkt_step_eliminates_the_forces_exactly() -> None:
    """The Schur complement over Z's diagonal blocks gives the dense KKT system's solution."""
    rng = np.random.default_rng(7)
    n_u, K, nz, m = 9, 4, 3, 5
    n = n_u + K * nz
    L = rng.normal(size=(n, n))
    H = L @ L.T + n * np.eye(n)
    for a in range(K):  # Z's blocks of different nodes do not couple
        for b in range(K):
            if a != b:
                H[n_u + a * nz : n_u + (a + 1) * nz, n_u + b * nz : n_u + (b + 1) * nz] = 0.0
    H_zz = np.stack([H[n_u + k * nz :, n_u + k * nz :][:nz, :nz] for k in range(K)])
    g = rng.normal(size=n)
    A = rng.normal(size=(m, n))
    b = rng.normal(size=m)
    q = reduced.Quadratic(0.0, g[:n_u], g[n_u:], H[:n_u, :n_u], H[:n_u, n_u:], H_zz)
    du, dz, lam = reduced.kkt_step(q, A[:, :n_u], A[:, n_u:], b)
    KKT = np.block([[H, A.T], [A, np.zeros((m, m))]])
    want = np.linalg.solve(KKT, np.concatenate([-g, b]))
    np.testing.assert_allclose(np.concatenate([du, dz, lam]), want, rtol=1e-10, atol=1e-12)
    # without Z: the plain KKT system
    q0 = reduced.Quadratic(
        0.0, g[:n_u], np.zeros(0), H[:n_u, :n_u], np.zeros((n_u, 0)), np.zeros((K, 0, 0))
    )
    du0, dz0, lam0 = reduced.kkt_step(q0, A[:2, :n_u], np.zeros((2, 0)), b[:2])
    K0 = np.block([[H[:n_u, :n_u], A[:2, :n_u].T], [A[:2, :n_u], np.zeros((2, 2))]])
    want0 = np.linalg.solve(K0, np.concatenate([-g[:n_u], b[:2]]))
    np.testing.assert_allclose(np.concatenate([du0, lam0]), want0, rtol=1e-10)
    assert dz0.size == 0


@pytest.mark.parametrize("every_node", [True, False])
def test_node_gradients_carried_to_the_jerks_are_the_states_own_map(every_node) -> None:
    """A_u du = J Δv_k exactly: the node variables are linear in the jerks (the start's drift
    plus S U, and node k's own jerk, the last node the last interval's)."""
    _, setup, nlp, p = _energy_nlp()
    red = reduced.Reduced.of(nlp, p, setup.y_start, setup.y_goal, T_Q)
    rng = np.random.default_rng(3)
    N, dy, nz = red.N, red.dy, red.nz
    n_v = 4 * dy + nz
    node = np.repeat(np.arange(N + 1), 2) if every_node else rng.integers(0, N + 1, size=7)
    J = rng.normal(size=(len(node), n_v))
    A_u, A_z = red.by_x(J, node)
    u, du = rng.normal(size=(N, dy)), rng.normal(size=(N, dy))
    z, dz = rng.normal(size=(N + 1, nz)), rng.normal(size=(N + 1, nz))
    v0 = red.node_inputs(red.states(u), u, z)
    v1 = red.node_inputs(red.states(u + du), u + du, z + dz)
    want = np.einsum("rv,vr->r", J, (v1 - v0)[:, node])
    got = A_u @ du.ravel() + np.einsum("rz,rz->r", A_z, dz[node])
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())
    # the last node reads the last interval's jerk, not one past it
    assert red.kk[-1] == N - 1 and red.kk[0] == 0


def test_the_objectives_gradient_is_the_nlps_own() -> None:
    """objective()'s f and gradient in (U, Z) against the NLP's objective function (g_fn) and
    central differences of it, at a point with motion and internal forces."""
    _, setup, nlp, p = _energy_nlp()
    red = reduced.Reduced.of(nlp, p, setup.y_start, setup.y_goal, T_Q)
    run = active._Iteration(nlp, p, red)
    rng = np.random.default_rng(5)
    N, dy, nz = red.N, red.dy, red.nz
    u = 20.0 * rng.normal(size=(N, dy))
    z = 0.05 * rng.normal(size=(N + 1, nz))
    pt = run.at(u, z)
    assert pt is not None
    q = reduced.objective(red, u, pt.tau, pt.J_tau)

    def f_nlp(u_, z_) -> float:
        pt_ = run.at(u_, z_)
        return run.solution(pt_, T_Q, 0, {}).f

    assert q.f == pytest.approx(f_nlp(u, z), rel=1e-12)
    for _ in range(3):
        du, dz = rng.normal(size=(N, dy)), rng.normal(size=(N + 1, nz))
        eps = 1e-5
        fd = (f_nlp(u + eps * du, z + eps * dz) - f_nlp(u - eps * du, z - eps * dz)) / (2 * eps)
        an = q.g_u @ du.ravel() + q.g_z @ dz.ravel()
        assert an == pytest.approx(fd, rel=1e-6), (an, fd)


def test_anderson_solves_a_linear_fixed_point() -> None:
    """On a linear map of dimension 3 with memory 3 the acceleration is exact after 4 steps
    (as GMRES), where plain iteration is still far."""
    rng = np.random.default_rng(1)
    M = 0.9 * np.linalg.qr(rng.normal(size=(3, 3)))[0]  # contraction, rate 0.9
    c = rng.normal(size=3)
    fixed = np.linalg.solve(np.eye(3) - M, c)
    mix = reduced.Anderson(memory=3)
    x = y = np.zeros(3)
    for _ in range(5):
        x = mix.step(x, M @ x + c - x)
        y = M @ y + c
    assert np.abs(x - fixed).max() <= 1e-9 * np.abs(fixed).max()
    assert np.abs(y - fixed).max() > 1e-2 * np.abs(fixed).max()
    mix.clear()
    assert mix.step(x, np.ones(3)).tolist() == (x + 1).tolist()  # no history: the plain step


def test_a_cycling_working_set_hands_over_to_ipopt_once(monkeypatch) -> None:
    """μ = 0.12: the friction cones bind at most nodes and the working set cycles; the active
    set gives up after ACTIVE_SET_CHANGES changes, Ipopt solves, and the next round goes to
    Ipopt straight away."""
    changes = []
    real = reduced.Anderson.clear

    def counting(self) -> None:
        changes.append(1)
        real(self)

    monkeypatch.setattr(reduced.Anderson, "clear", counting)
    pr = PlanningProblem.create(
        PHX, G, objective="min_energy", budget_s=60.0, limits=Limits.from_robot(PHX, friction=0.12)
    )
    res = plan(pr, "optimal")
    _independent_check(res, pr)
    log = res.details["round_log"]
    assert [r["solver"] for r in log] == ["ipopt"] * len(log)
    assert log[0]["active_set_gave_up_s"] > 0.0
    assert all("active_set_gave_up_s" not in r for r in log[1:])
    assert len(changes) == active.ACTIVE_SET_CHANGES + 1  # tried once, in the first round only


def test_the_active_set_at_its_deadline_is_budget_exceeded_naming_it() -> None:
    pr, setup, nlp, p = _energy_nlp()
    own = pr.options.of(OptimalOptions)
    w0 = np.zeros(nlp.problem["x"].numel())
    state = (setup.y_start, setup.y_goal, T_Q, w0, _Carry())
    assert optimal.active_set(nlp, p, setup.y_start, setup.y_goal, T_Q, time.perf_counter()) is None
    _, _, status, log, carry = _solve_once(nlp, own, p, state, time.perf_counter() - 1.0)
    assert status == "User_Requested_Stop" and log["solver"] == "active_set"
    assert carry.active_failed
    out = solver_status(status, nlp, np.zeros(0), {}, [log])
    assert out is not None and out.status == Status.BUDGET_EXCEEDED
    assert out.message == "The active-set SQP ran out of the budget"


def test_a_later_round_starts_where_the_last_ended() -> None:
    """The warm start: the same NLP from the last solution and working set converges at once
    (one step, no row joining or leaving)."""
    _, setup, nlp, p = _energy_nlp()
    first = optimal.active_set(nlp, p, setup.y_start, setup.y_goal, T_Q, time.perf_counter() + 60)
    assert first is not None and first.iterations > 3 and first.warm.active
    again = optimal.active_set(
        nlp, p, setup.y_start, setup.y_goal, T_Q, time.perf_counter() + 60, first.warm
    )
    assert again is not None and again.iterations == 1
    assert again.warm.active == first.warm.active
    assert np.abs(again.w - first.w).max() <= 1e-6 * np.abs(first.w).max()
