"""Plan latency of the quintic back-end against one bare IK + Jacobian pass.

Run: ``python bench/bench_plan.py``. Case (issue 4): phantomx, six-leg stance, output at 1 kHz,
goal E = (11°, 7°, −7°) — a combined yaw/pitch/roll pose 15.1° from level (a pure 15° tilt is
outside phantomx's workspace: its femur limits stop it near 11–13°). Target (issue 22): the plan
(back-end plus the shared verifier) costs at most 4× the bare pass over the same number of
samples; the joint pass that maps the body motion to every leg's q, J, q̇ and q̈
(``map_body_motion``: numpy, and the compiled pass every back-end runs) is timed beside it. A
second table breaks the plan down by stage (best of the repeats, each stage timed on
its own with the plan's own functions): problem set-up, the back-end's steps, the verifier's
per-leg pass (reach, torques, foot drift, manipulability) and each of its checks
(``verify(timings=…)``), output sampling, and the service's response and serialisation; the
HTTP part is ``bench_api.py``'s.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import get_preset
from planners.backends import quintic
from planners.backends.kit import check_straight_path, straight_path
from planners.kinematics import ik
from planners.planning import PlanningProblem, output_grid, plan, verification_grid
from planners.pose import feet_hip_from_pose
from planners.trajectory import map_body_motion
from planners.verify import verify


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
    motion = (traj.t, traj.position, traj.velocity, traj.acceleration, traj.R, traj.omega)
    passes = {
        engine: _common.timed(
            lambda engine=engine: map_body_motion(
                robot, pr.stance, *motion, traj.omega_dot, traj.euler, engine=engine
            ),
            100,
        )
        for engine in ("numpy", "compiled")
    }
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
        *(
            {
                "what": f"joint pass (q, J, q̇, q̈), {engine}",
                "samples": n,
                "best ms": best * 1e3,
                "median ms": med * 1e3,
                "x bare": best / best_ik,
            }
            for engine, (best, med, _) in passes.items()
        ),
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
    print("target: plan <= 4x the bare IK + Jacobian pass")
    stage_rows = stages(
        pr,
        res.details["T"],
        lambda: ik(feet_hip, robot.link_lengths, robot.eta, with_jacobian=True),
    )
    _common.report("plan_stages", stage_rows)


def stages(pr: PlanningProblem, T: float, bare: Callable[[], object]) -> list[dict[str, object]]:
    """The plan at 1 kHz and at the default dt, stage by stage (best of the repeats, ms); each
    stage's "x bare" against the bare pass timed right after it (this machine's speed drifts
    within a run)."""
    from hexapose_client import models as m

    from app.service import planning as service
    from app.settings import Settings

    robot, goal = pr.robot, pr.goal.euler
    path = straight_path(pr)
    motion = partial(quintic._quintic_motion, pr, path, T)
    dense = motion(verification_grid(T))
    settings = Settings()
    rows: list[dict[str, object]] = []
    for dt in (0.001, None):
        opts = {} if dt is None else {"dt": dt}
        req = m.PlanRequest.model_validate({"goal": {"euler": goal.tolist()}, "options": opts})
        problem = PlanningProblem.create(robot, goal, **opts)
        t_out = output_grid(T, problem.options.dt)
        shared = len(t_out) == dense.n
        checks: dict[str, float] = {}
        best_checks: dict[str, float] = {}
        for _ in range(_common.sized(20, 1)):
            verify(robot, pr.stance, dense, pr.limits, timings=checks)
            best_checks = {k: min(v, best_checks.get(k, v)) for k, v in checks.items()}
        outcome = service.plan(req, settings)
        timed = {
            "problem set-up": lambda opts=opts: PlanningProblem.create(robot, goal, **opts),
            "back-end: straight-path check": lambda: check_straight_path(pr),
            "back-end: minimum T (path derivatives)": lambda: quintic.minimum_duration(pr, path),
            "verifier's grid: the motion mapped": lambda: motion(verification_grid(T)),
            "verifier (all checks)": lambda: verify(robot, pr.stance, dense, pr.limits),
            # on the verifier's grid the output is the verified samples (planning.plan)
            "output sampling (the verifier's samples)" if shared else "output sampling": (
                (lambda: None) if shared else (lambda t=t_out: motion(t))
            ),
            "service: response built": lambda o=outcome, r=req: service.plan_response(
                o.result, r.output, o.problem, r.geometry
            ),
            "service: serialised (pydantic)": lambda o=outcome: o.response.model_dump_json(
                exclude_none=True
            ),
            "whole plan (core)": lambda p=problem: plan(p),
        }
        label = "1 kHz" if dt else f"default dt ({problem.options.dt:g} s)"
        for what, fn in timed.items():
            best = _common.best_of(fn, 20)
            bare_s = _common.best_of(bare, 50)
            rows.append({"output": label, "stage": what, "ms": best * 1e3, "x bare": best / bare_s})
            if what == "verifier (all checks)":
                rows += [
                    {"output": label, "stage": f"  {k}", "ms": v * 1e3, "x bare": v / bare_s}
                    for k, v in best_checks.items()
                ]
    return rows


if __name__ == "__main__":
    main()
