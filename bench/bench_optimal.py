"""The ``optimal`` back-end (CasADi/Ipopt): build time, warm solve times, and what each objective
gives against the quintic and TOPP-RA.

Run: ``python bench/bench_optimal.py [--repeats 5] [--nodes 40,200]``. Case: phantomx, E = (3°,
6°, −7°) from rest, N = 40 (or ``--nodes``), one core. Per objective: the cold NLP build (first
call in a fresh cache), the warm back-end time p50/p95 (a new request of the same structure: the
quintic reference, the active set or Ipopt warm-started from it, the tightening rounds; a
plan's ``timings["backend"]``, so every verification excluded, the one whose report each
round reads included), the solver's iterations, and the plan's T, copper loss
∫ Σ τ² dt, energy ∫ Σ |τ q̇| dt and peak joint jerk on the verifier's grid, with the quintic's
and TOPP-RA's; ``RSS MB``: the resident memory the cold request added (the structure's build and
its first solve; after the first row it can be low, as the cleared cache's freed memory is
reused); ``node code``: what ran the active set's node functions (``compiled``: C from the
on-disk cache, the service's default, compiled on the first run on a machine, whose compile the
bench waits for before the warm rows; ``vm``: CasADi's virtual machine, ``--codegen off``);
``compile s``: that wait after the cold request (0 where the cache had the code);
``× quintic``: warm p50 over the quintic back-end's on the same goal, timed in the same
run (the machine's speed cancels). Targets (issue #20): warm p50 at N = 40 ``min_jerk`` ≤ 15 ms,
``min_energy`` ≤ 100 ms, ``min_time`` ≤ 150 ms; build ≤ 1 s at N = 40, ≤ 5 s at N = 200; ≤ 300
MB per N = 200 structure.
"""

from __future__ import annotations

import argparse
import os
import time

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import get_preset
from planners.backends import optimal
from planners.backends.optimal import codegen
from planners.backends.optimal.cache import resident_bytes
from planners.metrics import trajectory_metrics
from planners.planning import PlanningProblem, plan, verification_grid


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


def _node_code(res) -> str:
    """Which code the active set's node functions ran: compiled, vm, or – (Ipopt alone)."""
    codes = {c for r in res.details.get("round_log", []) for c in r.get("node_code", {}).values()}
    return "+".join(sorted(codes)) or "–"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument(
        "--objectives",
        default="min_jerk,min_energy,min_time,min_time_path",
        help="comma-separated; min_time_path is min_time with follow_path",
    )
    ap.add_argument("--nodes", default="40", help="comma-separated node counts")
    ap.add_argument(
        "--codegen",
        choices=("auto", "off"),
        default=os.environ.get("HEXAPOSE_CODEGEN", "auto"),
        help="compiled node code (auto: the service's default) or CasADi's VM only",
    )
    args = ap.parse_args()
    codegen.configure(args.codegen)
    _common.pin_one_core()
    robot = get_preset("phantomx")
    goal = np.radians([3.0, 6.0, -7.0])
    rows = []
    base = PlanningProblem.create(robot, goal)
    quintic_ms = 0.0
    for name in ("quintic", "toppra"):
        res = plan(base, name)
        solve = lambda name=name: _common.backend_seconds(plan(base, name))  # noqa: E731
        p50 = 1e3 * _common.timed(solve, args.repeats)[1]
        quintic_ms = quintic_ms or p50
        row = {"plan": name, "status": res.status.value, **_figures(res, base)}
        rows.append({**row, "warm p50 ms": p50, "× quintic": p50 / quintic_ms})
    cases = {
        "min_jerk": ("min_jerk", {}),
        "min_energy": ("min_energy", {}),
        "min_time": ("min_time", {}),
        "min_time_path": ("min_time", {"follow_path": True}),
    }
    runs = [(c, int(n)) for n in args.nodes.split(",") for c in args.objectives.split(",")]
    for case, nodes in runs:
        objective, extra = cases[case]
        pr = PlanningProblem.create(
            robot, goal, objective=objective, budget_s=120.0, nodes=nodes, **extra
        )
        optimal.CACHE.clear()
        rss0 = resident_bytes()
        first = plan(pr, "optimal")
        cold = first.timings["backend"]
        rss = (resident_bytes() - rss0) / 2**20
        build = first.details.get("build_s", float("nan"))
        t0 = time.perf_counter()
        codegen.wait()  # a first compile of the node code ends (on the next build: loaded)
        compile_s = time.perf_counter() - t0
        _, p50, ts = _common.timed(
            lambda pr=pr: _common.backend_seconds(plan(pr, "optimal")), args.repeats
        )
        p95 = sorted(ts)[int(0.95 * (len(ts) - 1))]
        res = plan(pr, "optimal")
        label = objective + (" (path)" if extra else "")
        rows.append(
            {
                "plan": f"optimal {label}",
                "N": nodes,
                "status": res.status.value,
                **_figures(res, pr),
                "build s": build,
                "cold s": cold,
                "warm p50 ms": p50 * 1e3,
                "warm p95 ms": p95 * 1e3,
                "× quintic": p50 * 1e3 / quintic_ms,
                "iterations": res.details.get("iterations"),
                "rounds": res.details.get("rounds"),
                "solver": "+".join(r["solver"] for r in res.details.get("round_log", [])),
                "node code": _node_code(res),
                "compile s": compile_s,
                "RSS MB": rss,
            }
        )
    _common.report("optimal", rows)
    print(
        "targets (N = 40, one core): warm p50 min_jerk <= 15 ms, min_energy <= 100 ms, "
        "min_time <= 150 ms; build <= 1 s (N = 40), <= 5 s (N = 200); <= 300 MB per N = 200"
    )


if __name__ == "__main__":
    main()
