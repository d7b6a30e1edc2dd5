"""The ``optimal`` NLP's derivatives, assembled from one node's: the selection of each
evaluation's node variables from w, and the solver's ``grad_f``, ``jac_g`` and ``hess_lag`` as
one node's SX derivatives mapped over the evaluations plus the (small) rest's own. CasADi
differentiates one node, not N + 1 copies of it, so build time and memory do not grow with N."""

from __future__ import annotations

from typing import Any

import numpy as np


def node_selection(
    ca: Any, order: int, dy: int, nz: int, N: int, n_Y: int, n_UT: int
) -> tuple[Any, int]:
    """The sparse 0/1 matrix ``(n_v · n_eval, nw)`` that stacks each evaluation's node
    variables v = (y, ẏ, ÿ, u, z) from w (an empty row: an input the evaluation holds at 0),
    and n_eval. Jerk controls: one evaluation per node (the last node takes the last
    interval's jerk). Acceleration controls: each interval at its start and at its end, ÿ its
    acceleration."""
    o = order * dy
    U0, Z0 = n_Y, n_Y + n_UT
    cols: list[list[int]] = []  # per evaluation: w index per entry of v (−1: zero)
    if order == 3:
        for k in range(N + 1):
            z = [Z0 + k * nz + i for i in range(nz)] if nz else [-1]
            u = [U0 + min(k, N - 1) * dy + i for i in range(dy)]
            cols.append([k * o + i for i in range(3 * dy)] + u + z)
    else:
        for end in (0, 1):
            for k in range(N):
                acc = [U0 + k * dy + i for i in range(dy)]
                state = [(k + end) * o + i for i in range(2 * dy)]
                cols.append(state + acc + [-1] * (dy + max(nz, 1)))
    idx = np.array(cols).ravel()  # row e·n_v + i → its w index
    rows = np.flatnonzero(idx >= 0)
    nw = n_Y + n_UT + nz * (N + 1)
    sp = ca.Sparsity.triplet(len(idx), nw, rows.tolist(), idx[rows].tolist())
    return ca.DM(sp, 1.0), len(cols)


def quadrature(order: int, N: int) -> np.ndarray:
    """Weights of Σ τ² over the evaluations, (n_eval,): the trapezoid over the nodes, or each
    interval's two ends."""
    if order == 3:
        wq = np.ones(N + 1)
        wq[[0, -1]] = 0.5
        return wq
    return np.full(2 * N, 0.5)


def node_derivatives(ca: Any, node: Any, n_p: int, energy: bool) -> dict[str, Any]:
    """One node's SX derivatives for the solver: its rows with their Jacobian (``node_jac``),
    [Σ τ² with its gradient (``node_grad``), min_energy], and the Hessian of its Lagrangian
    (``node_hess``), by the node's variables v."""
    SX = ca.SX
    n_v, n_rows = node.size1_in(0), node.size1_out(0)
    v, pv = SX.sym("v", n_v), SX.sym("p", n_p)
    rows_v, tau2_v, _ = node(v, pv)
    mu, c = SX.sym("mu", n_rows), SX.sym("c")
    # values and derivatives from one pass over each node (no second evaluation of its IK)
    out = {"node_jac": ca.Function("node_jac", [v, pv], [rows_v, ca.jacobian(rows_v, v)])}
    if energy:
        out["node_grad"] = ca.Function("node_grad", [v, pv], [tau2_v, ca.gradient(tau2_v, v)])
    lagrangian = ca.dot(mu, rows_v) + (c * tau2_v if energy else 0)
    out["node_hess"] = ca.Function("node_hess", [v, pv, mu, c], [ca.hessian(lagrangian, v)[0]])
    return out


def assemble(
    ca: Any, nodes: dict[str, Any], rest: Any, sel: Any, sym: tuple[Any, ...], n_dyn: int
) -> dict[str, Any]:
    """The solver's ``grad_f``, ``jac_g`` and ``hess_lag`` functions, assembled from one node's
    derivatives (:func:`node_derivatives`, as SX functions or their compiled code) mapped over
    the evaluations and the (small) rest's own: the block-diagonal node parts are carried to w
    by the selection matrix (Sᵀ D S)."""
    w, p, V, f, g, c_f = sym
    SX, MX = ca.SX, ca.MX
    n_v, n_eval = V.shape
    node_jac, node_hess = nodes["node_jac"], nodes["node_hess"]
    n_rows = node_jac.size1_out(0)
    ws, ps = SX.sym("w", w.numel()), SX.sym("p", p.numel())
    dyn_s, f_s = rest(ws, ps)
    sf, lam_d = SX.sym("sigma"), SX.sym("lam_dyn", n_dyn)
    rest_jac = ca.Function("rest_jac", [ws, ps], [ca.jacobian(dyn_s, ws)])
    rest_grad = ca.Function("rest_grad", [ws, ps], [ca.gradient(f_s, ws)])
    rest_hess = ca.Function(
        "rest_hess", [ws, ps, sf, lam_d], [ca.hessian(sf * f_s + ca.dot(lam_d, dyn_s), ws)[0]]
    )
    S = sel

    def blocks(M: Any) -> Any:  # (r, n_v · n_eval) → block diagonal (r · n_eval, n_v · n_eval)
        return ca.diagcat(*ca.horzsplit(M, M.shape[1] // n_eval))

    dyn, f_rest = rest(w, p)
    grad = rest_grad(w, p)
    if c_f is not None:
        tau2, G = nodes["node_grad"].map(n_eval)(V, p)  # (1, n_eval), (n_v, n_eval)
        f = f_rest + ca.mtimes(c_f, tau2.T)
        grad = grad + ca.mtimes(S.T, ca.vec(G * ca.repmat(c_f, n_v, 1)))
    R, J = node_jac.map(n_eval)(V, p)
    g = ca.vertcat(dyn, ca.vec(R))
    jac = ca.vertcat(rest_jac(w, p), ca.mtimes(blocks(J), S))
    lam_f, lam_g = MX.sym("lam_f"), MX.sym("lam_g", g.numel())
    mu_all = ca.reshape(lam_g[n_dyn:], n_rows, n_eval)
    c_all = lam_f * c_f if c_f is not None else MX.zeros(1, n_eval)
    D = blocks(node_hess.map(n_eval)(V, p, mu_all, c_all))
    H = rest_hess(w, p, lam_f, lam_g[:n_dyn]) + ca.mtimes(S.T, ca.mtimes(D, S))
    lag_in = ["x", "p", "lam_f", "lam_g"]
    return {  # Ipopt's (an upper triangle), then CasADi's SQP's (jac_fg, a full Hessian)
        "grad_f": ca.Function("nlp_grad_f", [w, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [w, p], [g, jac], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function(
            "nlp_hess_l", [w, p, lam_f, lam_g], [ca.triu(H)], lag_in, ["triu_hess_gamma_x_x"]
        ),
        "sqp": {
            "jac_fg": ca.Function(
                "nlp_jac_fg",
                [w, p],
                [f, grad, g, jac],
                ["x", "p"],
                ["f", "grad_f_x", "g", "jac_g_x"],
            ),
            "hess_lag": ca.Function(
                "nlp_hess_l", [w, p, lam_f, lam_g], [H], lag_in, ["hess_gamma_x_x"]
            ),
        },
    }
