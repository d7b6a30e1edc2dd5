"""``min_jerk``'s active-set path against Ipopt alone on the same NLP, over cases where more and
more rows bind.

Run: ``python bench/bench_active_set.py [--repeats 5]``. Cases: phantomx, E = (3°, 6°, −7°)
from rest, N = 40, one core — at the quintic's minimal T (the bench case of
``bench_optimal.py``), at longer and shorter T, and with a jerk limit. Per case and path: the
rounds and iterations of the last request, the time inside the solver (all its rounds), the
warm back-end time p50 (a new request of the cached structure, the quintic reference and the
tightening rounds included) and the largest joint-angle difference between the two plans on
101 samples.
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
from planners.limits import Limits
from planners.planning import PlanningProblem, get_backend


def _run(pr: PlanningProblem, repeats: int, active_set: bool) -> tuple[Any, float]:
    """The back-end with its default solver (the active set first) or Ipopt alone."""
    backend = get_backend("optimal")
    pr = replace(pr, options=pr.options.replace(solver="auto" if active_set else "ipopt"))
    solve = lambda: backend.solve(pr, time.perf_counter() + 120.0)  # noqa: E731
    _, p50, _ = _common.timed(solve, repeats)
    return solve(), p50


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    _common.pin_one_core()
    robot = get_preset("phantomx")
    goal = np.radians([3.0, 6.0, -7.0])
    T_q = get_backend("quintic").solve(PlanningProblem.create(robot, goal), 1e18).duration
    jerk = Limits.from_robot(robot, jerk=np.full(3, 300.0))
    cases = [
        ("quintic's T", {"duration": T_q}),
        ("T = 0.60 s", {"duration": 0.60}),
        ("T = 0.44 s", {"duration": 0.44}),
        ("T = 0.40 s", {"duration": 0.40}),
        ("jerk 300 rad/s³, 1.05 × quintic's T", {"duration": 1.05 * T_q, "limits": jerk}),
    ]
    rows = []
    for name, kw in cases:
        pr = PlanningProblem.create(robot, goal, objective="min_jerk", budget_s=120.0, **kw)
        t = np.linspace(0.0, kw["duration"], 101)
        q_ref = None
        for active_set in (True, False):
            out, p50 = _run(pr, args.repeats, active_set)
            log = out.details["round_log"]
            q = out.motion(t).q
            q_ref = q if q_ref is None else q_ref
            rows.append(
                {
                    "case": name,
                    "T s": out.duration,
                    "path": "active set" if active_set else "Ipopt alone",
                    "solvers": "+".join(r["solver"] for r in log),
                    "rounds": len(log),
                    "iterations": sum(r["iterations"] for r in log),
                    "in solver ms": 1e3 * sum(r["solve_s"] for r in log),
                    "warm p50 ms": 1e3 * p50,
                    "max |Δq| rad": None if active_set else float(np.max(np.abs(q - q_ref))),
                }
            )
    optimal.CACHE.clear()
    _common.report("active_set", rows)


if __name__ == "__main__":
    main()
