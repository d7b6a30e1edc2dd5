"""Plan latency of the quintic back-end against one bare IK + Jacobian pass.

Run: ``python bench/bench_plan.py``. Case (issue 4): phantomx, six-leg stance, output at 1 kHz,
goal E = (11°, 7°, −7°) — a combined yaw/pitch/roll pose 15.1° from level (a pure 15° tilt is
outside phantomx's workspace: its femur limits stop it near 11–13°). Target: the plan (back-end
plus the shared verifier) costs at most 2× the bare pass over the same number of samples.
"""

from __future__ import annotations

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import get_preset
from planners.kinematics import ik
from planners.planning import PlanningProblem, plan
from planners.pose import feet_hip_from_pose


def main() -> None:
    _common.pin_one_core()
    robot = get_preset("phantomx")
    goal = np.radians([11.0, 7.0, -7.0])
    pr = PlanningProblem.create(robot, goal, dt=0.001)
    res = plan(pr)
    assert res.ok, res.message
    traj = res.trajectory
    n = traj.n
    feet_hip = feet_hip_from_pose(traj.position, traj.R, pr.stance.feet_world, robot.hip_body)
    best_ik, med_ik, _ = _common.timed(
        lambda: ik(feet_hip, robot.link_lengths, robot.eta, with_jacobian=True), 200
    )
    best_plan, med_plan, _ = _common.timed(lambda: plan(pr), 30)
    pr_it = PlanningProblem.create(robot, goal, dt=0.001, t_search="iterative")
    res_it = plan(pr_it)
    best_it, med_it, _ = _common.timed(lambda: plan(pr_it), 5)
    rows = [
        {
            "what": "bare IK + Jacobian pass",
            "samples": n,
            "best ms": best_ik * 1e3,
            "median ms": med_ik * 1e3,
            "x bare": 1.0,
        },
        {
            "what": "quintic plan, closed-form T",
            "samples": n,
            "best ms": best_plan * 1e3,
            "median ms": med_plan * 1e3,
            "x bare": best_plan / best_ik,
        },
        {
            "what": f"quintic plan, iterative T ({res_it.details['iterations']} steps of 0.01 s)",
            "samples": res_it.trajectory.n,
            "best ms": best_it * 1e3,
            "median ms": med_it * 1e3,
            "x bare": best_it / best_ik,
        },
    ]
    _common.report("plan", rows)
    print(
        f"T closed form = {res.details['T']:.6f} s, iterative = {res_it.details['T']:.6f} s; "
        f"binding: {res.details['bounds']['binding']}"
    )
    print("target: plan <= 2x the bare IK + Jacobian pass")


if __name__ == "__main__":
    main()
