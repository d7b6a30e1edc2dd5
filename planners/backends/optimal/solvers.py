"""The solvers of the ``optimal`` back-end's NLP, chosen by ``options.solver`` (never patched in).

- ``auto``: ``min_jerk`` by the exact active-set path (:func:`active_set`), Ipopt where it does
  not converge; every other objective by Ipopt (limited-memory Hessian for ``min_jerk``);
- ``ipopt`` (Ipopt alone, as ``auto`` after the active set), ``ipopt_exact`` (exact Hessian),
  ``sqpmethod`` (CasADi's SQP with its active-set QP solver qrqp) and ``fatrop`` (the
  structure-exploiting interior point, on the variables reordered stage-wise); the last two
  ``min_jerk`` only (:data:`.options.MIN_JERK_ONLY` says why).

Every solver runs under one process-wide lock (MUMPS and the NLP's CasADi functions are not
thread-safe) and stops at the request's deadline (an iteration callback).
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np

from .buffered import Buffered
from .layout import Nlp, pack
from .transcription import casadi

ACTIVE_SET_ITERATIONS = 20  # min_jerk's active-set SQP, before Ipopt
ACTIVE_SET_TOL = 1e-9  # its relative step at convergence
ACTIVE_SET_BACKOFF = 1e-7  # its active rows' distance inside their bound (rows are scaled to ±1)
LOCK = threading.Lock()  # one solve per process at a time
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
WARM = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_init": 1e-6,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_bound_frac": 1e-9,
    "ipopt.warm_start_slack_bound_push": 1e-9,
    "ipopt.warm_start_slack_bound_frac": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
}


def attach(nlp: Nlp, solver: str, objective: str) -> Nlp:
    """Build the chosen solver over ``nlp`` (with its deadline callback)."""
    ca = casadi()
    x, g, p = nlp.problem["x"], nlp.problem["g"], nlp.problem["p"]
    nlp.stop = _deadline_callback(ca, x.numel(), g.numel(), p.numel())
    # the NLP's own derivative functions (per node, mapped): nothing is expanded or derived here
    derivatives = dict(nlp.derivatives)
    sqp = derivatives.pop("sqp", {})
    own = {**derivatives, "expand": False, "calc_lam_p": False}
    ipopt = {
        **own,
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": 300,
        "ipopt.tol": 1e-8,
        "ipopt.acceptable_tol": 1e-6,
        "ipopt.max_cpu_time": 600.0,
        "error_on_fail": False,
        "iteration_callback": nlp.stop,
    }
    if nlp.order == 3:
        # jerk controls: about a third fewer iterations to the same optimum (bench_optimal);
        # acceleration controls keep the monotone update (cleaner bang-bang steps)
        ipopt["ipopt.mu_strategy"] = "adaptive"
    if solver in ("auto", "ipopt") and objective == "min_jerk":
        ipopt["ipopt.hessian_approximation"] = "limited-memory"
        del ipopt["hess_lag"]
    if solver in ("auto", "ipopt", "ipopt_exact"):
        nlp.solver = ca.nlpsol("optimal", "ipopt", nlp.problem, ipopt)
        # a second round starts from the first's primal-dual point (its limits barely moved)
        nlp.warm_solver = ca.nlpsol("optimal_warm", "ipopt", nlp.problem, {**ipopt, **WARM})
    elif solver == "sqpmethod":
        opts = {
            **sqp,
            "expand": False,
            "calc_lam_p": False,
            "print_time": False,
            "error_on_fail": False,
            "qpsol": "qrqp",
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "max_iter": 100,
            "iteration_callback": nlp.stop,
            "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
        }
        nlp.solver = _Renamed(ca.nlpsol("optimal", "sqpmethod", nlp.problem, opts))
    else:
        nlp.solver = _fatrop(ca, nlp)
    return nlp


class _Renamed:
    """A CasADi solver whose stats say ``return_status`` in Ipopt's words on success."""

    def __init__(self, solver: Any) -> None:
        self.solver = solver

    def __call__(self, **kw: Any) -> Any:
        return self.solver(**kw)

    def stats(self) -> dict[str, Any]:
        st = dict(self.solver.stats())
        st["return_status"] = CONVERGED[0] if st.get("success") else str(st.get("return_status"))
        return st


class _Reordered(_Renamed):
    """A solver over permuted variables and rows, called like the original one."""

    def __init__(self, solver: Any, perm: np.ndarray, gperm: np.ndarray) -> None:
        super().__init__(solver)
        self.perm, self.gperm = perm, gperm

    def __call__(self, **kw: Any) -> dict[str, Any]:
        ca = casadi()
        args = {}
        for k, v in kw.items():
            if k in ("lam_x0", "lam_g0"):
                continue  # fatrop takes no multipliers to start from
            v = np.asarray(v, dtype=float).ravel()
            args[k] = (
                v[self.perm]
                if k in ("x0", "lbx", "ubx")
                else (v[self.gperm] if k in ("lbg", "ubg") else v)
            )
        sol = dict(self.solver(**args))
        for k, perm in (("x", self.perm), ("lam_x", self.perm), ("lam_g", self.gperm)):
            back = np.empty(len(perm))
            back[perm] = np.asarray(sol[k]).ravel()
            sol[k] = ca.DM(back)
        return sol


def _fatrop(ca: Any, nlp: Nlp) -> _Reordered:
    """fatrop over the variables in stage order (y_k, u_k) and the rows as (dynamics k, node
    rows k), which its ``structure_detection = auto`` needs."""
    dy, N, o = nlp.n_y, nlp.N, nlp.order
    n_Y, n_U = o * dy * (N + 1), dy * N
    key = [(j // (o * dy), 0, j) for j in range(n_Y)]
    key += [(j // dy, 1, n_Y + j) for j in range(n_U)]
    perm = np.array([k[2] for k in sorted(key)])
    n_dyn = o * dy * N
    g = nlp.problem["g"]
    gkey = [
        (r // (o * dy), 0, r) if r < n_dyn else ((r - n_dyn) // nlp.n_rows, 1, r)
        for r in range(g.numel())
    ]
    order = sorted(gkey)
    gperm = np.array([k[2] for k in order])
    opts = {
        "expand": True,
        "print_time": False,
        "structure_detection": "auto",
        "equality": [k[1] == 0 for k in order],
        "fatrop": {"print_level": 0, "tol": 1e-8},
        "iteration_callback": nlp.stop,
    }
    x, p = nlp.problem["x"], nlp.problem["p"]
    fg = ca.Function("fg", [x, p], [nlp.problem["f"], g])
    xs = ca.MX.sym("x", x.numel())  # x in stage order: x = xs[inverse]
    inverse = np.empty(len(perm), dtype=int)
    inverse[perm] = np.arange(len(perm))
    f_s, g_s = fg(xs[inverse.tolist()], p)
    problem = {"x": xs, "p": p, "f": f_s, "g": g_s[gperm.tolist()]}
    return _Reordered(ca.nlpsol("optimal", "fatrop", problem, opts), perm, gperm)


def _deadline_callback(ca: Any, nx: int, ng: int, npar: int) -> Any:
    """An iteration callback that asks the solver to stop when its next iteration would end past
    ``deadline`` (the request's budget: ``max_cpu_time`` is fixed when the solver is built): the
    next is taken to last as long as the one just done (the first: the solver's set-up), so a
    solve ends about at the deadline, not one iteration after it."""

    class Deadline(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.deadline = math.inf
            self.last = 0.0  # when the previous iteration ended (or the solve began)
            self.construct("deadline", {})

        def get_n_in(self) -> int:
            return int(ca.nlpsol_n_out())

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return str(ca.nlpsol_out(i))

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int) -> Any:
            n = ca.nlpsol_out(i)
            if n == "f":
                return ca.Sparsity.scalar()
            if n in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if n in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            if n == "lam_p":
                return ca.Sparsity.dense(npar)
            return ca.Sparsity(0, 0)

        def eval(self, arg: Any) -> list[int]:
            now = time.perf_counter()
            step, self.last = now - self.last, now
            return [1 if now + step > self.deadline else 0]

    return Deadline()


def run_nlp_solver(
    nlp: Nlp, args: dict[str, Any], deadline: float
) -> tuple[np.ndarray, float, str, int, float, np.ndarray, np.ndarray]:
    """One solve: (w, objective, status, iterations, seconds, λ_x, λ_g)."""
    with LOCK:
        t0 = time.perf_counter()
        nlp.stop.deadline, nlp.stop.last = deadline, t0  # it stops before passing it
        solver = nlp.warm_solver if "lam_g0" in args and nlp.warm_solver else nlp.solver
        sol = solver(**args)
        stats = solver.stats()
        solve_s = time.perf_counter() - t0
    status = str(stats.get("return_status", "unknown"))
    w = np.asarray(sol["x"]).ravel()
    its = int(stats.get("iter_count", -1))
    lam_x, lam_g = np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()
    return w, float(sol["f"]), status, its, solve_s, lam_x, lam_g


def _active_rows_qp(
    nlp: Nlp,
    node_jac: Buffered,
    p: np.ndarray,
    active: dict[int, tuple[float, bool]],
    g: np.ndarray,
    u: np.ndarray,
    states: np.ndarray,
    S: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows in ``active`` linearised at u: (row indices, gradients by u, values)."""
    N, dy = u.shape
    rows = np.array(list(active), dtype=int)  # in the order they joined
    A_rows = np.zeros((len(rows), N * dy))
    g_rows = np.zeros(len(rows))
    for node in np.unique(rows // nlp.n_rows).tolist():
        kk = min(node, N - 1)  # the last node's jerk is the last interval's
        Jn = node_jac(states[0, node], states[1, node], states[2, node], u[kk], p)[0]
        # (n_rows, 4 dy)
        sel = rows // nlp.n_rows == node
        Jr = Jn[rows[sel] % nlp.n_rows].reshape(-1, 4, dy)  # (r, [y ẏ ÿ u], dy)
        grad = np.einsum("rlc,lj->rjc", Jr[:, :3], S[:, node, :])
        grad[:, kk, :] += Jr[:, 3]
        A_rows[sel] = grad.reshape(-1, N * dy)
        g_rows[sel] = g[rows[sel]]
    return rows, A_rows, g_rows


def active_set(
    nlp: Nlp,
    p: np.ndarray,
    y_start: np.ndarray,
    y_goal: np.ndarray,
    T: float,
    deadline: float,
) -> tuple[np.ndarray, float, int] | None:
    """``min_jerk`` by a primal active-set SQP on its few binding rows, before Ipopt.

    With the states eliminated, the NLP is min Σ_k u_kᵀ H u_k (H = Bᵀ diag(wts)² B) over the
    jerks U (N, dy), with the goal state linear in U and the node rows nonlinear. Its relaxation
    (no node rows) is one linear solve; a relaxation's optimum that satisfies every row is the
    NLP's optimum (the cost is convex and the dynamics linear, so the global one). Otherwise the
    violated rows join the active set, held ``ACTIVE_SET_BACKOFF`` inside their bound by their
    linearisation (each row's gradient from its node's Jacobian), rows whose multiplier has the
    wrong sign leave, and the equality-constrained QP is solved again: a fixed point (feasible,
    multipliers of the right sign, step ≈ 0) satisfies the KKT conditions of the NLP with its
    active bounds moved in by the back-off (as an interior point's answer lies inside them);
    ignoring the rows' curvature only slows convergence. Returns ``(w, objective,
    iterations)``, or None for Ipopt to decide: not ``min_jerk`` with jerk controls, no
    convergence in ``ACTIVE_SET_ITERATIONS`` or by the deadline, or a degenerate active set.
    (Its length is the algorithm's, kept in one piece to be read against the description.)
    """
    if nlp.g_fn is None:
        return None
    dy, N = nlp.n_y, nlp.N
    h = T / N
    n_dyn = 3 * dy * N
    s0 = y_start.reshape(3, dy)  # rows y, ẏ, ÿ
    k = np.arange(N + 1)[:, None]  # node
    j = np.arange(N)[None, :]  # interval
    tau = (k - 1 - j) * h  # time from the end of interval j to node k
    # (3, N+1, N): the node states per unit jerk in each interval
    S = np.stack(
        [h**3 / 6 + tau * h**2 / 2 + tau**2 * h / 2, h**2 / 2 + tau * h, np.full_like(tau, h)]
    ) * (k > j)
    tk = k * h  # (N+1, 1)
    drift = np.stack(
        [
            s0[0] + tk * s0[1] + tk**2 / 2 * s0[2],
            s0[1] + tk * s0[2],
            np.broadcast_to(s0[2], (N + 1, dy)),
        ]
    )  # (3, N+1, dy)
    goal = np.stack([y_goal, np.zeros(dy), np.zeros(dy)]) - drift[:, -1, :]  # (3, dy)
    lay = nlp.layout
    B = p[lay.slices["B"]].reshape(dy, -1).T  # (d, dy); stored column-major
    H = np.kron(np.eye(N), B.T @ np.diag(p[lay.slices["weights"]] ** 2) @ B)  # (N dy, N dy)
    A_goal = np.einsum("lj,cd->lcjd", S[:, -1, :], np.eye(dy)).reshape(3 * dy, N * dy)
    lo, hi = nlp.lbg[n_dyn:], nlp.ubg[n_dyn:]
    g = np.zeros(len(lo))
    u = np.zeros((N, dy))
    states = drift.copy()  # (3, N+1, dy) at u
    # node row (index into g after the dynamics) → (its target, at its upper bound): a row is
    # held ACTIVE_SET_BACKOFF inside its bound, as an interior point stays (the verifier's rule
    # |value| ≤ limit has no tolerance)
    active: dict[int, tuple[float, bool]] = {}
    g_fn, node_jac = Buffered(nlp.g_fn), Buffered(nlp.node_jac)  # this call's own buffers
    for it in range(1, ACTIVE_SET_ITERATIONS + 1):
        if time.perf_counter() > deadline:
            return None
        rows, A_rows, g_rows = _active_rows_qp(nlp, node_jac, p, active, g, u, states, S)
        # a row dependent on the goal and the rows before it is not held: at the start node
        # only u_0 moves the rows, at the last the goal fixes the state
        keep = independent(A_goal, A_rows)
        for i in rows[~keep].tolist():
            del active[i]
        rows, A_rows, g_rows = rows[keep], A_rows[keep], g_rows[keep]
        A = np.vstack([A_goal, A_rows])
        b = np.concatenate(
            [
                (goal - np.einsum("lj,jc->lc", S[:, -1, :], u)).ravel(),
                np.array([active[i][0] for i in rows]) - g_rows,
            ]
        )
        m = len(b)
        K = np.block([[H, A.T], [A, np.zeros((m, m))]])
        try:
            sol = np.linalg.solve(K, np.concatenate([-H @ u.ravel(), b]))
        except np.linalg.LinAlgError:
            return None  # dependent active rows: Ipopt handles degeneracy
        if not np.all(np.isfinite(sol)):
            return None
        du = sol[: N * dy].reshape(N, dy)
        lam = sol[N * dy + 3 * dy :]  # ≥ 0 at an upper bound, ≤ 0 at a lower one
        u = u + du
        step = float(np.max(np.abs(du))) / max(float(np.max(np.abs(u))), 1e-300)
        states = drift + S @ u
        w = pack(nlp, states.transpose(1, 0, 2).reshape(N + 1, 3 * dy), u, T)
        g_all, f = g_fn(w, p)
        g = g_all.ravel()[n_dyn:]
        violated = np.flatnonzero((g < lo) | (g > hi))
        wrong = [
            int(i)
            for i, lam_i in zip(rows, lam, strict=True)
            if (lam_i < 0 if active[int(i)][1] else lam_i > 0)
        ]
        if not len(violated) and not wrong and (not len(rows) or step <= ACTIVE_SET_TOL):
            return w, float(f[0, 0]), it
        for i in wrong:
            del active[i]
        # joining: the most violated row of each node, most violated first
        excess = np.maximum(lo - g, g - hi)[violated]
        order = np.argsort(-excess, kind="stable")
        _, first = np.unique(violated[order] // nlp.n_rows, return_index=True)
        for r in violated[order][np.sort(first)].tolist():
            upper = bool(g[r] > hi[r])
            active[r] = (hi[r] - ACTIVE_SET_BACKOFF if upper else lo[r] + ACTIVE_SET_BACKOFF, upper)
    return None


def independent(A_fixed: np.ndarray, A_rows: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    """Which rows of ``A_rows (r, n)``, taken in order, are linearly independent of
    ``A_fixed (f, n)`` (full row rank) and of the rows kept before them: (r,) bool, by
    Gram–Schmidt (twice, for orthogonality in floating point)."""
    Q = np.linalg.qr(A_fixed.T)[0].T  # (f, n) orthonormal rows spanning A_fixed
    keep = np.zeros(len(A_rows), dtype=bool)
    for i, a in enumerate(A_rows):
        r = a - Q.T @ (Q @ a)
        r = r - Q.T @ (Q @ r)
        nr = float(np.linalg.norm(r))
        if nr > rtol * float(np.linalg.norm(a)):
            keep[i] = True
            Q = np.vstack([Q, r / nr])
    return keep
