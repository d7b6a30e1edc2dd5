"""The ``optimal`` back-end (CasADi/Ipopt): build time, warm solve times, and what each objective
gives against the quintic and TOPP-RA.

Run: ``python bench/bench_optimal.py [--repeats 5]``. Case: phantomx, E = (3°, 6°, −7°) from
rest, N = 40, one core. Per objective: the cold NLP build (first call in a fresh cache), the
warm back-end time p50/p95 (a new request of the same structure: the quintic reference, Ipopt
warm-started from it, the tightening rounds; ``plan()``'s own verification excluded), Ipopt
iterations, and the plan's T, copper loss ∫ Σ τ² dt, energy ∫ Σ |τ q̇| dt and peak joint jerk on
the verifier's grid, with the quintic's and TOPP-RA's. Target: warm ``min_jerk`` p50 ≤ 30 ms.
"""

from __future__ import annotations

import argparse
import time

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import get_preset
from planners.backends import optimal
from planners.metrics import trajectory_metrics
from planners.planning import PlanningProblem, get_backend, plan, verification_grid


def _figures(res, pr) -> dict:
    traj = res.motion(verification_grid(res.duration))
    mt = trajectory_metrics(pr.robot, pr.stance, traj, pr.limits)
    jerk = np.gradient(traj.qdd, traj.t, axis=0, edge_order=2)
    return {
        "T s": res.duration,
        "copper N²m²s": mt.copper_loss,
        "energy J": mt.energy,
        "peak jerk rad/s³": float(np.nanmax(np.abs(jerk))),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument(
        "--objectives",
        default="min_jerk,min_energy,min_time,min_time_path",
        help="comma-separated; min_time_path is min_time with follow_path",
    )
    args = ap.parse_args()
    _common.pin_one_core()
    robot = get_preset("phantomx")
    goal = np.radians([3.0, 6.0, -7.0])
    rows = []
    base = PlanningProblem.create(robot, goal)
    for name in ("quintic", "toppra"):
        res = plan(base, name)
        rows.append({"plan": name, "status": res.status.value, **_figures(res, base)})
    backend = get_backend("optimal")
    cases = {
        "min_jerk": ("min_jerk", {}),
        "min_energy": ("min_energy", {}),
        "min_time": ("min_time", {}),
        "min_time_path": ("min_time", {"follow_path": True}),
    }
    for objective, extra in (cases[c] for c in args.objectives.split(",")):
        pr = PlanningProblem.create(robot, goal, objective=objective, budget_s=120.0, **extra)
        optimal.CACHE.clear()
        t0 = time.perf_counter()
        out = backend.solve(pr, time.perf_counter() + 120.0)
        cold = time.perf_counter() - t0
        build = out.details.get("build_s", float("nan"))
        _, p50, ts = _common.timed(
            lambda pr=pr: backend.solve(pr, time.perf_counter() + 120.0), args.repeats
        )
        p95 = sorted(ts)[int(0.95 * (len(ts) - 1))]
        res = plan(pr, "optimal")
        label = objective + (" (path)" if extra else "")
        rows.append(
            {
                "plan": f"optimal {label}",
                "status": res.status.value,
                **_figures(res, pr),
                "build s": build,
                "cold s": cold,
                "warm p50 ms": p50 * 1e3,
                "warm p95 ms": p95 * 1e3,
                "iterations": res.details.get("iterations"),
                "rounds": res.details.get("rounds"),
                "solver": "+".join(r["solver"] for r in res.details.get("round_log", [])),
            }
        )
    _common.report("optimal", rows)
    print("target: warm min_jerk p50 <= 30 ms on one core (N = 40)")


if __name__ == "__main__":
    main()
