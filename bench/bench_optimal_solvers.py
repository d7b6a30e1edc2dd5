"""The ``optimal`` back-end's NLP under other solvers than the ones it ships with (for ``min_jerk``
its active-set SQP, then Ipopt with a limited-memory Hessian): what each costs and whether it
gives the same answer.

Run: ``python bench/bench_optimal_solvers.py [--repeats 5] [--objectives min_jerk min_time]
[--nodes 40] [--free-pose]``. Case: phantomx, E = (3°, 6°, −7°) from rest, N = 40 (the default),
one core (as ``bench_optimal.py``); ``min_time`` on the straight path, or with ``--free-pose``
on the free pose.

The back-end's own NLP under each value of its ``options.solver``
(planners/backends/optimal/solvers.py):

- ``auto`` — as shipped: ``min_jerk``'s active-set SQP first (min_energy and min_time:
  their own SQPs, then Ipopt);
- ``ipopt`` — Ipopt alone, as shipped after the active set; ``ipopt_exact`` — exact Hessian;
- ``sqpmethod`` — CasADi's SQP with its active-set QP solver qrqp, exact Hessian;
- ``fatrop`` — the structure-exploiting interior-point solver on the variables reordered
  stage-wise (y_k, u_k) and the rows as (dynamics k, path constraints k); ``min_jerk`` only.

Per solver: the cold first request (NLP build included), warm back-end time p50 (one request of
the same structure, the tightening rounds included), the time inside the solver and the share
of it spent evaluating derivatives (the solver's own timers, last solve), iterations, the
objective value and the largest joint-angle difference from the shipped solver's plan on the
verifier's grid. Every variant but ``auto`` runs without the active-set path.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from typing import Any

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import get_preset
from planners.backends import optimal
from planners.planning import PlanningProblem, get_backend, verification_grid


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--objectives", nargs="*", default=["min_jerk", "min_time"])
    ap.add_argument("--nodes", type=int, default=None, help="default: the back-end's (40)")
    ap.add_argument(
        "--free-pose", action="store_true", help="min_time on the free pose (default: the path)"
    )
    ap.add_argument(
        "--solvers",
        nargs="*",
        default=list(optimal.SOLVERS),
    )
    args = ap.parse_args()
    _common.pin_one_core()
    robot = get_preset("phantomx")
    goal = np.radians([3.0, 6.0, -7.0])
    backend = get_backend("optimal")
    rows = []
    for objective in args.objectives:
        nodes = {} if args.nodes is None else {"nodes": args.nodes}
        pr = PlanningProblem.create(
            robot,
            goal,
            objective=objective,
            budget_s=300.0,
            follow_path=objective == "min_time" and not args.free_pose,
            **nodes,
        )
        reference = None
        for variant in args.solvers:
            if variant == "fatrop" and objective != "min_jerk":
                continue
            optimal.CACHE.clear()
            pv = replace(pr, options=pr.options.replace(solver=variant))
            t0 = time.perf_counter()
            out = backend.solve(pv, time.perf_counter() + 300.0)
            cold = time.perf_counter() - t0
            optimal.codegen.wait()  # the active set's node code, compiled on a first run
            _, p50, _ = _common.timed(
                lambda pv=pv: backend.solve(pv, time.perf_counter() + 300.0), args.repeats
            )
            out = backend.solve(pv, time.perf_counter() + 300.0)
            log = out.details.get("round_log", [])
            deriv = None
            if log and log[-1]["solver"] not in ("active_set", "time_sqp"):
                solver = optimal.CACHE.values()[0].solver
                st = getattr(solver, "solver", solver).stats()
                deriv = sum(
                    v
                    for k, v in st.items()
                    if k.startswith(("t_wall_nlp_jac", "t_wall_nlp_hess", "t_wall_nlp_grad"))
                )
            row: dict[str, Any] = {
                "objective": objective,
                "solver": variant,
                "status": out.status.value,
                "cold s": cold,
                "warm p50 ms": p50 * 1e3,
                "in solver ms": sum(r["solve_s"] for r in log) * 1e3,
                "derivatives %": None if deriv is None else 100 * deriv / log[-1]["solve_s"],
                "iterations": sum(r["iterations"] for r in log),
                "rounds": len(log),
                "objective value": out.details.get("objective_value"),
                "T s": out.duration,
            }
            if out.motion is not None:
                q = out.motion(verification_grid(out.duration)).q
                if reference is None:
                    reference = q
                elif reference.shape == q.shape:
                    row["max |Δq| rad"] = float(np.nanmax(np.abs(q - reference)))
            rows.append(row)
    optimal.CACHE.clear()
    _common.report("optimal_solvers", rows)


if __name__ == "__main__":
    main()
