"""The ``optimal`` NLP's own derivative functions (one node's SX derivatives mapped over the
nodes and carried to the variables by a selection matrix) against CasADi's automatic
differentiation of the whole problem and against central finite differences, for every kind of
structure: jerk and acceleration controls, free T, internal forces, a jerk limit."""

from __future__ import annotations

import numpy as np
import pytest

from planners import get_preset
from planners.backends.optimal import backend as ob
from planners.backends.optimal import transcription
from planners.backends.optimal.layout import params
from planners.limits import Limits
from planners.planning import PlanningProblem

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
N = 6
CASES = {
    "min_jerk": ("min_jerk", {}),
    "min_energy": ("min_energy", {}),
    "min_time": ("min_time", {}),
    "min_time_path": ("min_time", {"follow_path": True}),
    "min_time_jerk_limit": ("min_time", {"follow_path": True, "jerk": 2e4}),
}


def _structure(case: str):
    objective, extra = CASES[case]
    kw = {k: v for k, v in extra.items() if k != "jerk"}
    jerk = {"jerk": np.full(3, extra["jerk"])} if "jerk" in extra else {}
    limits = Limits.from_robot(PHX, **jerk)
    pr = PlanningProblem.create(PHX, G, objective=objective, nodes=N, limits=limits, **kw)
    own = pr.options.of(ob.OptimalOptions)
    setup = ob.Setup.of(pr, own)
    nlp = transcription.build(pr, setup.d, setup.dy, objective, N)
    scale = dict.fromkeys(ob.SCALES, 1.0)
    extra_p = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
    p = params(pr, nlp, setup.x0, setup.B, setup.y_goal, 0.45, scale, extra_p)
    return nlp, p


def _point(nlp, rng) -> np.ndarray:
    w = rng.normal(scale=0.02, size=nlp.problem["x"].numel())
    if nlp.free_time:
        w[nlp.order * nlp.n_y * (N + 1) + nlp.n_y * N] = 0.4  # T
    return w


@pytest.mark.parametrize("case", list(CASES))
def test_the_assembled_derivatives_are_casadis_of_the_whole_problem(case) -> None:
    import casadi as ca

    nlp, p = _structure(case)
    if case == "min_time_jerk_limit":
        assert nlp.order == 3  # the jerk limit's rows are in the structure
        assert any("jerk limit" in lab for lab in nlp.labels)
    x, pp, f, g = (nlp.problem[k] for k in ("x", "p", "f", "g"))
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    whole = ca.Function(
        "whole",
        [x, pp, lam_f, lam_g],
        [
            ca.gradient(f, x),
            ca.jacobian(g, x),
            ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0]),
        ],
    ).expand()  # one fully expanded graph, differentiated as a whole
    d = nlp.derivatives
    rng = np.random.default_rng(7)
    for _ in range(2):
        w = _point(nlp, rng)
        lf, lg = 0.8, rng.normal(size=g.numel())
        grad_ref, jac_ref, hess_ref = (np.array(a) for a in whole(w, p, lf, lg))
        grad = np.array(d["grad_f"](w, p)[1]).ravel()
        jac = np.array(d["jac_g"](w, p)[1])
        hess = np.array(d["hess_lag"](w, p, lf, lg))
        np.testing.assert_allclose(grad, grad_ref.ravel(), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(jac, jac_ref, rtol=1e-10, atol=1e-12)
        scale = np.abs(hess_ref).max()
        np.testing.assert_allclose(hess, hess_ref, rtol=1e-9, atol=1e-12 * scale)
        assert np.abs(hess_ref).max() > 0 and np.abs(np.triu(hess_ref, 1)).max() > 0
        # CasADi's SQP takes the full Hessian and f, ∇f, g, ∂g/∂w from one function
        full = np.array(d["sqp"]["hess_lag"](w, p, lf, lg))
        np.testing.assert_allclose(full, hess + np.triu(hess, 1).T, rtol=1e-12, atol=0)
        f_s, grad_s, g_s, jac_s = (np.array(a) for a in d["sqp"]["jac_fg"](w, p))
        np.testing.assert_allclose(grad_s.ravel(), grad, rtol=1e-12, atol=0)
        np.testing.assert_allclose(jac_s, jac, rtol=1e-12, atol=0)
        assert f_s.item() == float(d["grad_f"](w, p)[0])
        np.testing.assert_array_equal(g_s, np.array(d["jac_g"](w, p)[0]))
        # the values the functions return with their derivatives are the problem's own
        f_g = ca.Function("fg", [x, pp], [f, g])(w, p)
        assert float(d["grad_f"](w, p)[0]) == pytest.approx(float(f_g[0]), rel=1e-12)
        np.testing.assert_allclose(np.array(d["jac_g"](w, p)[0]), np.array(f_g[1]), rtol=1e-12)


@pytest.mark.parametrize("case", ["min_energy", "min_time"])
def test_the_assembled_derivatives_against_finite_differences(case) -> None:
    import casadi as ca

    nlp, p = _structure(case)
    x, pp, f, g = (nlp.problem[k] for k in ("x", "p", "f", "g"))
    fg = ca.Function("fg", [x, pp], [f, g])
    d = nlp.derivatives
    rng = np.random.default_rng(3)
    w = _point(nlp, rng)
    lg = rng.normal(size=g.numel())
    eps = 1e-6
    for _ in range(3):
        v = rng.normal(size=w.size)
        up, dn = fg(w + eps * v, p), fg(w - eps * v, p)
        df = (float(up[0]) - float(dn[0])) / (2 * eps)
        dg = (np.array(up[1]) - np.array(dn[1])).ravel() / (2 * eps)
        grad = np.array(d["grad_f"](w, p)[1]).ravel()
        jac = np.array(d["jac_g"](w, p)[1])
        assert grad @ v == pytest.approx(df, rel=1e-5, abs=1e-7)
        np.testing.assert_allclose(jac @ v, dg, rtol=1e-5, atol=1e-6 * np.abs(dg).max())

        # the Hessian of the Lagrangian by differences of its gradient
        def lag_grad(wv):
            return np.array(d["grad_f"](wv, p)[1]).ravel() + np.array(d["jac_g"](wv, p)[1]).T @ lg

        dH = (lag_grad(w + eps * v) - lag_grad(w - eps * v)) / (2 * eps)
        H = np.array(d["hess_lag"](w, p, 1.0, lg))
        H = H + np.triu(H, 1).T
        np.testing.assert_allclose(H @ v, dH, rtol=1e-4, atol=1e-5 * np.abs(dH).max())


def test_build_memory_and_time_do_not_grow_with_the_copies_of_a_node() -> None:
    """The selection matrix is sparse (one entry per node variable) and the node functions
    are built once: a 200-node structure has the same SX code as a 6-node one."""
    pr = PlanningProblem.create(PHX, G, objective="min_energy", nodes=200)
    own = pr.options.of(ob.OptimalOptions)
    setup = ob.Setup.of(pr, own)
    big = transcription.build(pr, setup.d, setup.dy, "min_energy", 200)
    small, _ = _structure("min_energy")
    hb, hs = big.derivatives["hess_lag"], small.derivatives["hess_lag"]
    # the same node Hessian function inside both, mapped 201 and 7 times
    assert hb.n_instructions() < 2 * hs.n_instructions() + 2000


@pytest.mark.parametrize("case", ["min_energy", "min_time_path"])
def test_each_evaluation_reads_its_own_node_variables(case) -> None:
    """The rows at node k (jerk controls) or at either end of interval k (acceleration
    controls) are the node function of that node's state, read from w by hand."""
    import casadi as ca

    nlp, p = _structure(case)
    x, pp, g = (nlp.problem[k] for k in ("x", "p", "g"))
    rng = np.random.default_rng(5)
    w = _point(nlp, rng)
    g_w = np.array(ca.Function("g", [x, pp], [g])(w, p)).ravel()
    dy, o, nr = nlp.n_y, nlp.order, nlp.n_rows
    n_Y = o * dy * (N + 1)
    Y = w[:n_Y].reshape(N + 1, o * dy)
    U = w[n_Y : n_Y + dy * N].reshape(N, dy)
    Z = w[len(w) - nlp.n_z * (N + 1) :].reshape(N + 1, nlp.n_z) if nlp.n_z else None
    pr = _problem(case)
    d = ob.Setup.of(pr, pr.options.of(ob.OptimalOptions)).d
    node = transcription._node_function(ca, pr, d, dy, nlp.n_z > 0, nlp.layout)[0]
    n_v = node.size1_in(0)
    n_dyn = o * dy * N
    nodes = g_w[n_dyn:].reshape(-1, nr)
    for e, row in enumerate(nodes):
        v = np.zeros(n_v)
        if o == 3:
            v[: 3 * dy] = Y[e]
            v[3 * dy : 4 * dy] = U[min(e, N - 1)]
            if Z is not None:
                v[4 * dy :] = Z[e]
        else:
            k, end = e % N, e // N
            v[: 2 * dy] = Y[k + end]
            v[2 * dy : 3 * dy] = U[k]
        np.testing.assert_allclose(row, np.array(node(v, p)[0]).ravel(), rtol=1e-12, atol=1e-12)


def _problem(case: str) -> PlanningProblem:
    objective, extra = CASES[case]
    return PlanningProblem.create(PHX, G, objective=objective, nodes=N, **extra)


@pytest.mark.parametrize("solver", ["ipopt", "ipopt_exact", "sqpmethod", "fatrop"])
def test_every_solver_is_built_from_the_nlp_and_agrees_with_ipopt(solver) -> None:
    """Each ``options.solver`` builds over the NLP (its own derivative functions, or fatrop's
    expanded stage-wise problem) and finds the same min_jerk plan as Ipopt's exact Hessian."""
    from planners.planning import plan, verification_grid

    def joints(name: str):
        pr = PlanningProblem.create(PHX, G, objective="min_jerk", nodes=10, solver=name)
        res = plan(pr, "optimal")
        assert res.ok, (name, res.status, res.message)
        assert res.details["round_log"][0]["solver"] == ("ipopt" if "ipopt" in name else name)
        return res.motion(verification_grid(res.duration)).q

    ref = joints("ipopt_exact")
    np.testing.assert_allclose(joints(solver), ref, atol=1e-6)
