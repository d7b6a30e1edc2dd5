"""The solvers of the ``optimal`` back-end's NLP, chosen by ``options.solver`` (never patched in).

- ``auto``: ``min_jerk`` and ``min_energy`` by the active-set SQP (:mod:`.active`), ``min_time``
  on the free pose without a jerk limit by the SQP in the jerks and T (:mod:`.timed`), Ipopt
  where they do not converge (limited-memory Hessian for ``min_jerk``) and for the rest;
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

from .layout import Nlp
from .options import IPOPT_SOLVERS
from .transcription import casadi

IPOPT_TOL = 1e-8  # Ipopt's own (scaled) KKT tolerance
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
        "ipopt.tol": IPOPT_TOL,
        "ipopt.acceptable_tol": 1e-6,
        "ipopt.max_cpu_time": 600.0,
        "error_on_fail": False,
        "iteration_callback": nlp.stop,
    }
    # about a third fewer iterations to the same optimum (bench_optimal); acceleration controls
    # too, since the verifier takes a step declared within rounding of a sample to be at it
    ipopt["ipopt.mu_strategy"] = "adaptive"
    if nlp.free_time:
        # min_time's T enters every row: MUMPS's own choice of ordering (METIS) made its KKT
        # systems several times slower, and Ipopt took more iterations, than AMD (bench_optimal)
        ipopt["ipopt.mumps_pivot_order"] = 0
    if solver in ("auto", "ipopt") and objective == "min_jerk":
        ipopt["ipopt.hessian_approximation"] = "limited-memory"
        del ipopt["hess_lag"]
    if solver in IPOPT_SOLVERS:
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
