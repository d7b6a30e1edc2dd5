"""The active-set path (``min_jerk``: Newton; ``min_energy``: Gauss–Newton with Anderson
acceleration) against Ipopt alone on the same NLP, over cases where more and more rows bind.

Run: ``python bench/bench_active_set.py [--repeats 5] [--objectives min_jerk,min_energy]``.
Cases: phantomx, E = (3°, 6°, −7°) from rest, N = 40, one core — ``min_jerk`` at the quintic's
minimal T (the bench case of ``bench_optimal.py``), at longer and shorter T, and with a jerk
limit; ``min_energy`` at the quintic's T and longer, from a moving start, with a translation,
with a binding torque or jerk limit, and with μ = 0.12, where the friction cones bind at most
nodes, the working set cycles and Ipopt decides (the active set's attempt included). Per case
and path: the rounds and iterations of the last request, the time inside the solver (all its
rounds), the warm back-end time p50 (a new request of the cached structure, the quintic
reference and the tightening rounds included) and the largest joint-angle difference between the
two plans on 101 samples.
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
from planners.planning import PlanningProblem, get_backend, plan

GOAL = np.radians([3.0, 6.0, -7.0])


def _run(pr: PlanningProblem, repeats: int, active_set: bool) -> tuple[Any, float]:
    """The back-end with its default solver (the active set first) or Ipopt alone."""
    backend = get_backend("optimal")
    pr = replace(pr, options=pr.options.replace(solver="auto" if active_set else "ipopt"))
    solve = lambda: backend.solve(pr, time.perf_counter() + 120.0)  # noqa: E731
    solve()
    optimal.codegen.wait()  # the node code's first compile (its next solve runs it)
    _, p50, _ = _common.timed(solve, repeats)
    return solve(), p50


def _cases(robot: Any, T_q: float) -> list[tuple[str, str, dict[str, Any]]]:
    jerk = Limits.from_robot(robot, jerk=np.full(3, 300.0))
    start = plan(PlanningProblem.create(robot, GOAL)).state_at(0.2)  # the quintic, moving
    state = {"start": start, "duration": 0.6}
    shift = robot.default_body_position + np.array([0.01, -0.005, 0.01])
    torque = Limits.from_robot(robot, torque=np.array([1.0, 0.12, 1.0]))
    return [
        ("min_jerk", "quintic's T", {"duration": T_q}),
        ("min_jerk", "T = 0.60 s", {"duration": 0.60}),
        ("min_jerk", "T = 0.44 s", {"duration": 0.44}),
        ("min_jerk", "T = 0.40 s", {"duration": 0.40}),
        (
            "min_jerk",
            "jerk 300 rad/s³, 1.05 × quintic's T",
            {"duration": 1.05 * T_q, "limits": jerk},
        ),
        ("min_energy", "quintic's T", {"duration": T_q}),
        ("min_energy", "T = 0.80 s", {"duration": 0.80}),
        ("min_energy", "moving start, T = 0.6 s", state),
        ("min_energy", "translation 1 cm (d = 6)", {"goal_position": shift}),
        ("min_energy", "femur torque ≤ 0.12 N·m", {"duration": T_q, "limits": torque}),
        (
            "min_energy",
            "jerk 300 rad/s³, 1.05 × quintic's T",
            {"duration": 1.05 * T_q, "limits": jerk},
        ),
        (
            "min_energy",
            "μ = 0.12 (hands over)",
            {"limits": Limits.from_robot(robot, friction=0.12)},
        ),
    ]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--objectives", default="min_jerk,min_energy", help="comma-separated")
    args = ap.parse_args()
    _common.pin_one_core()
    robot = get_preset("phantomx")
    T_q = get_backend("quintic").solve(PlanningProblem.create(robot, GOAL), 1e18).duration
    rows = []
    seen: set[str] = set()
    for objective, name, kw in _cases(robot, T_q):
        if objective not in args.objectives.split(",") or (_common.SMOKE and objective in seen):
            continue  # the smoke run: the first case of each objective
        seen.add(objective)
        pr = PlanningProblem.create(robot, GOAL, objective=objective, budget_s=120.0, **kw)
        q_ref = None
        for active_set in (True, False):
            out, p50 = _run(pr, args.repeats, active_set)
            log = out.details["round_log"]
            q = out.motion(np.linspace(0.0, out.duration, 101)).q
            q_ref = q if q_ref is None else q_ref
            rows.append(
                {
                    "objective": objective,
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
