"""The ``optimal`` back-end's NLP under other solvers than the ones it ships with (for ``min_jerk``
its active-set SQP, then Ipopt with a limited-memory Hessian): what each costs and whether it
gives the same answer.

Run: ``python bench/bench_optimal_solvers.py [--repeats 5] [--objectives min_jerk min_time]``.
Case: phantomx, E = (3°, 6°, −7°) from rest, N = 40, one core (as ``bench_optimal.py``).

The back-end's own NLP is built as usual; this script intercepts ``casadi.nlpsol`` and hands
the same functions to another plugin:

- ``active-set`` — as shipped: ``min_jerk``'s active-set SQP first (other objectives: Ipopt);
- ``ipopt`` — Ipopt alone, as shipped after the active set; ``ipopt-exact`` — exact Hessian;
- ``sqpmethod-qrqp`` — CasADi's SQP with its active-set QP solver, exact Hessian;
- ``fatrop`` — the structure-exploiting interior-point solver: the variables are reordered
  stage-wise (y_k, u_k) and the rows as (dynamics k, path constraints k), which its
  ``structure_detection = auto`` needs; ``min_time``'s free T is not a stage variable, so fatrop
  runs ``min_jerk`` only.

Per solver: the cold first request (NLP build included), warm back-end time p50 (one request of
the same structure, the tightening rounds included), the time inside the solver and the share
of it spent evaluating derivatives (the solver's own timers, last solve), iterations, the
objective value and the largest joint-angle difference from the shipped solver's plan on the
verifier's grid. Every variant but ``active-set`` runs with the active-set path switched off.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import _common  # first: sets one-thread env before numpy loads
import casadi as ca
import numpy as np

from planners import get_preset
from planners.backends import optimal
from planners.planning import PlanningProblem, get_backend, verification_grid

_REAL_NLPSOL = ca.nlpsol
_REAL_ACTIVE_SET = optimal._active_set


class _Reordered:
    """A solver over permuted variables and rows, called like the original one."""

    def __init__(self, solver: Any, perm: np.ndarray, gperm: np.ndarray) -> None:
        self.solver, self.perm, self.gperm = solver, perm, gperm

    def __call__(self, **kw: Any) -> dict[str, Any]:
        args = {}
        for k, v in kw.items():
            if k in ("lam_x0", "lam_g0"):
                continue  # fatrop takes no multipliers to start from
            v = np.asarray(v, dtype=float).ravel()
            args[k] = v[self.perm] if k in ("x0", "lbx", "ubx") else (
                v[self.gperm] if k in ("lbg", "ubg") else v)  # fmt: skip
        sol = dict(self.solver(**args))
        for k, perm in (("x", self.perm), ("lam_x", self.perm), ("lam_g", self.gperm)):
            back = np.empty(len(perm))
            back[perm] = np.asarray(sol[k]).ravel()
            sol[k] = ca.DM(back)
        return sol

    def stats(self) -> dict[str, Any]:
        st = dict(self.solver.stats())
        ok = st.get("success", False)
        st["return_status"] = "Solve_Succeeded" if ok else str(st.get("return_status"))
        return st


def _stage_order(nlp: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, list[bool]]:
    """Permutations to (y_k, u_k) stage order and (dynamics k, rows k) from the back-end's layout
    (vec Y, vec U; dynamics, then node rows), read from the symbols' names."""
    x, g = nlp["x"], nlp["g"]
    names = [x[i].name() for i in range(x.numel())]
    n_Y = sum(n.startswith("Y_") for n in names)
    n_U = sum(n.startswith("U_") for n in names)
    N = next(k for k in range(4, 401)
             if n_U % k == 0 and n_Y in (o * (n_U // k) * (k + 1) for o in (2, 3)))  # fmt: skip
    dy = n_U // N
    rows_y = n_Y // (N + 1)
    key = []
    for n in names:
        j = int(n.split("_")[1])
        key.append((j // rows_y, 0, j) if n.startswith("Y_") else (j // dy, 1, j))
    perm = np.array(sorted(range(len(names)), key=key.__getitem__))
    n_dyn = rows_y * N
    per_node = (g.numel() - n_dyn) // (N + 1)
    gkey = [(r // rows_y, 0, r) if r < n_dyn else ((r - n_dyn) // per_node, 1, r)
            for r in range(g.numel())]  # fmt: skip
    gperm = np.array(sorted(range(g.numel()), key=gkey.__getitem__))
    return perm, gperm, [gkey[r][1] == 0 for r in gperm]


def _nlpsol_for(variant: str) -> Any:
    def nlpsol(name: str, plugin: str, nlp: dict[str, Any], opts: dict[str, Any]) -> Any:
        base = {k: v for k, v in opts.items() if not k.startswith("ipopt.")}
        if variant in ("ipopt", "active-set"):
            return _REAL_NLPSOL(name, plugin, nlp, opts)
        if variant == "ipopt-exact":
            o = {k: v for k, v in opts.items() if k != "ipopt.hessian_approximation"}
            return _REAL_NLPSOL(name, plugin, nlp, o)
        if variant == "sqpmethod-qrqp":
            o = {**base, "qpsol": "qrqp", "print_header": False, "print_iteration": False,
                 "print_status": False, "max_iter": 100,
                 "qpsol_options": {"print_iter": False, "print_header": False,
                                   "error_on_fail": False}}  # fmt: skip
            return _REAL_NLPSOL(name, "sqpmethod", nlp, o)
        if variant == "fatrop":
            perm, gperm, equality = _stage_order(nlp)
            o = {"expand": True, "print_time": False, "structure_detection": "auto",
                 "equality": equality, "fatrop": {"print_level": 0, "tol": 1e-8}}  # fmt: skip
            nlp2 = {"x": nlp["x"][perm.tolist()], "p": nlp["p"], "f": nlp["f"],
                    "g": nlp["g"][gperm.tolist()]}  # fmt: skip
            return _Reordered(_REAL_NLPSOL(name, "fatrop", nlp2, o), perm, gperm)
        raise ValueError(variant)

    return nlpsol


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--objectives", nargs="*", default=["min_jerk", "min_time"])
    ap.add_argument("--solvers", nargs="*",
                    default=["active-set", "ipopt", "ipopt-exact", "sqpmethod-qrqp",
                             "fatrop"])  # fmt: skip
    args = ap.parse_args()
    _common.pin_one_core()
    robot = get_preset("phantomx")
    goal = np.radians([3.0, 6.0, -7.0])
    backend = get_backend("optimal")
    rows = []
    for objective in args.objectives:
        pr = PlanningProblem.create(robot, goal, objective=objective, budget_s=300.0,
                                    follow_path=objective == "min_time")  # fmt: skip
        reference = None
        for variant in args.solvers:
            if variant == "fatrop" and objective == "min_time":
                continue
            optimal._CACHE.clear()
            ca.nlpsol = _nlpsol_for(variant)
            if variant != "active-set":
                optimal._active_set = lambda *a, **k: None
            try:
                t0 = time.perf_counter()
                out = backend.solve(pr, time.perf_counter() + 300.0)
                cold = time.perf_counter() - t0
                _, p50, _ = _common.timed(
                    lambda pr=pr: backend.solve(pr, time.perf_counter() + 300.0), args.repeats
                )
                out = backend.solve(pr, time.perf_counter() + 300.0)
            finally:
                ca.nlpsol = _REAL_NLPSOL
                optimal._active_set = _REAL_ACTIVE_SET
            log = out.details.get("round_log", [])
            deriv = None
            if log and log[-1]["solver"] == "ipopt":
                solver = next(iter(optimal._CACHE.values())).solver
                st = (solver.solver if isinstance(solver, _Reordered) else solver).stats()
                deriv = sum(v for k, v in st.items() if k.startswith(("t_wall_nlp_jac",
                            "t_wall_nlp_hess", "t_wall_nlp_grad")))  # fmt: skip
            row: dict[str, Any] = {
                "objective": objective, "solver": variant, "status": out.status.value,
                "cold s": cold, "warm p50 ms": p50 * 1e3,
                "in solver ms": sum(r["solve_s"] for r in log) * 1e3,
                "derivatives %": None if deriv is None else 100 * deriv / log[-1]["solve_s"],
                "iterations": sum(r["iterations"] for r in log), "rounds": len(log),
                "objective value": out.details.get("objective_value"), "T s": out.duration,
            }  # fmt: skip
            if out.motion is not None:
                q = out.motion(verification_grid(out.duration)).q
                if reference is None:
                    reference = q
                elif reference.shape == q.shape:
                    row["max |Δq| rad"] = float(np.nanmax(np.abs(q - reference)))
            rows.append(row)
    optimal._CACHE.clear()
    _common.report("optimal_solvers", rows)


if __name__ == "__main__":
    main()
