"""The ``ruckig`` back-end against bare ruckig on the same posture-space problem.

Run: ``python bench/bench_ruckig.py``. Case: phantomx, E = (11°, 7°, −7°) from rest, and a
moving start (the quintic's state at t = 0.2 s towards a new goal). "Bare ruckig" is one
``Ruckig.calculate`` of the same start, target and posture-space limits (the back-end's final
ones). The back-end adds the limit derivation (J_x at 11 poses), the scaling rounds (each on a
coarse grid of its profile: from rest read off a table of the straight path in one compiled
pass, from a moving start a joint pass there; the chosen profile then checked once by the
verifier's report of it) and the closed-form profile:
"backend" is a plan's ``timings["backend"]``, its solve and refinement, every verification
excluded. Target: back-end ≤ 1 ms p50
(phantomx, from rest).
"""

from __future__ import annotations

import _common  # first: sets one-thread env before numpy loads
import numpy as np
import ruckig

from planners import get_preset
from planners.planning import PlanningProblem, plan


def bare(details: dict, x0, v0, a0, x1, phase: bool) -> float:
    lim = details["posture_limits"]
    scale = details["scale"]
    d = len(x0)
    otg, inp, traj = ruckig.Ruckig(d), ruckig.InputParameter(d), ruckig.Trajectory(d)
    inp.current_position, inp.current_velocity, inp.current_acceleration = x0, v0, a0
    inp.target_position = x1
    inp.max_velocity = [v * scale["velocity"] for v in lim["velocity"]]
    inp.max_acceleration = [v * scale["acceleration"] for v in lim["acceleration"]]
    inp.max_jerk = [v * scale["jerk"] for v in lim["jerk"]]
    if phase:
        inp.synchronization = ruckig.Synchronization.Phase
    otg.calculate(inp, traj)
    return traj.duration


def main() -> None:
    _common.pin_one_core()
    robot = get_preset("phantomx")
    goal = np.radians([11.0, 7.0, -7.0])
    rows = []
    rest = PlanningProblem.create(robot, goal)
    first = plan(PlanningProblem.create(robot, goal), "quintic")
    moving = PlanningProblem.create(robot, np.radians([-4.0, 3.0, 5.0]), start=first.state_at(0.2))
    for name, pr in (("from rest", rest), ("moving start", moving)):
        d = plan(pr, "ruckig").details
        st = pr.start
        from planners.backends.kit import start_euler_rates

        Ed, Edd = start_euler_rates(pr)
        x0, v0, a0, x1 = list(st.euler), list(Ed), list(Edd), list(pr.goal.euler)
        _, b_p50, _ = _common.timed(
            lambda d=d, x0=x0, v0=v0, a0=a0, x1=x1, st=st: bare(d, x0, v0, a0, x1, st.at_rest), 200
        )
        _, s_p50, ts = _common.timed(lambda pr=pr: _common.backend_seconds(plan(pr, "ruckig")), 50)
        s_p95 = sorted(ts)[int(0.95 * (len(ts) - 1))]
        res = plan(pr, "ruckig")
        q = plan(pr, "quintic")
        rows.append(
            {
                "case": name,
                "bare ruckig p50 ms": b_p50 * 1e3,
                "backend p50 ms": s_p50 * 1e3,
                "backend p95 ms": s_p95 * 1e3,
                "rounds": d["rounds"],
                "status": res.status.value,
                "T ruckig s": d["T"],
                "T quintic s": q.details.get("T"),
                "ruckig/quintic": d["T"] / q.details["T"] if q.details.get("T") else None,
            }
        )
    _common.report("ruckig", rows)
    print("target: backend <= 1 ms p50 (from rest), verifier excluded")


if __name__ == "__main__":
    main()
