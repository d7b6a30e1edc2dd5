"""The ``toppra`` back-end against bare toppra on the same path, constraints and gridpoints.

Run: ``python bench/bench_toppra.py``. Case: phantomx bench path, E = (11°, 7°, −7°), 18 joints.
"Bare toppra" is what a user of the library writes with the project's exact joint path: build the
path object (its q, q', q'' from the analytic mapping), the velocity (with torque-speed) and
acceleration constraints, the TOPPRA instance, and compute the parameterisation. The back-end
adds the straight-path workspace check, the torque-at-rest check and the profile; the overshoot
check on the verifier's grid is the verifier's report, read by its rounds (docs/planning.md,
"Refinement"), so "backend" is a plan's ``timings["backend"]``: its solve and refinements,
every verification excluded. It builds toppra's acceleration constraint once per limits (its
constructor formats a repr string of every joint's limits), the bare code each time.
The three are timed in turn, one call each per round (30 rounds), so their ratios compare
calls made moments apart. Target: back-end (verifier excluded) ≤ 1.3× bare toppra.
"""

from __future__ import annotations

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import get_preset
from planners.backends import toppra as tb
from planners.backends.kit import straight_path
from planners.backends.toppra.path import (
    _ACCELERATION,
    constraints,
    load_toppra,
    velocity_bounds,
)
from planners.planning import PlanningProblem, plan


def bare(pr: PlanningProblem, n: int) -> float:
    """What a toppra user writes with the exact joint path: the constraints at their limits
    (the torque-speed line linearised where the velocity limit alone would run), one solve."""
    toppra = load_toppra()
    grid = np.linspace(0.0, 1.0, n + 1)
    jp = tb.joint_path(pr, straight_path(pr))
    _, d1, _, tau = jp.evaluate(grid)
    scale = dict.fromkeys(("velocity", "acceleration", "torque", "torque_speed"), 1.0)
    v = velocity_bounds(pr.limits, jp.m, tau, scale)
    with np.errstate(divide="ignore"):
        x_ref = np.min(np.where(np.abs(d1) > 0, (v / np.abs(d1)) ** 2, np.inf), axis=1)
    x_ref = np.clip(x_ref, 1e-8, 1e6)
    # a user's code builds toppra's acceleration constraint each time: drop this one's cached
    # copy (only it: the back-end's own, timed in turn with this, stays)
    _ACCELERATION.pop(
        (np.tile(pr.limits.acceleration, jp.m) * scale["acceleration"]).tobytes(), None
    )
    inst = toppra.algorithm.TOPPRA(
        constraints(toppra, jp, pr.limits, grid, tau, scale, x_ref),
        jp,
        gridpoints=grid,
        solver_wrapper="seidel",
    )
    _, sd, _ = inst.compute_parameterization(0.0, 0.0)
    return float(tb.Profile.of(grid, sd).duration)


def main() -> None:
    _common.pin_one_core()
    robot = get_preset("phantomx")
    goal = np.radians([11.0, 7.0, -7.0])
    rows = []
    T_quintic = plan(PlanningProblem.create(robot, goal)).details["T"]
    for n in _common.sized((100, 200, 400), (100,)):
        pr = PlanningProblem.create(robot, goal, gridpoints=n, dt=0.001)
        times = _common.interleaved(
            {
                "bare": lambda pr=pr, n=n: bare(pr, n),
                "backend": lambda pr=pr: _common.backend_seconds(plan(pr, "toppra")),
                "plan": lambda pr=pr: plan(pr, "toppra"),
            },
            30,
        )
        (b_best, _), (s_best, s_med), (p_best, _) = times["bare"], times["backend"], times["plan"]
        res = plan(pr, "toppra")
        assert res.ok, res.message
        rows.append(
            {
                "gridpoints": n,
                "bare toppra ms": b_best * 1e3,
                "backend ms": s_best * 1e3,
                "backend/bare": s_best / b_best,
                "plan+verify ms": p_best * 1e3,
                "plan/bare": p_best / b_best,
                "median backend ms": s_med * 1e3,
                "rounds": res.details["rounds"],
                "T toppra s": res.details["T"],
                "T bare s": bare(pr, n),
                "quintic/toppra": T_quintic / res.details["T"],
            }
        )
    _common.report("toppra", rows)
    print(f"quintic T = {T_quintic:.6f} s; target: backend <= 1.3x bare toppra")


if __name__ == "__main__":
    main()
