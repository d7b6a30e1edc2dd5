"""Physics replay (MuJoCo) of the strategies on phantomx: the paper's comparison, and the
simulator's speed. One core.

Run: ``python bench/bench_simulate.py``. For each goal the quintic at its minimal T, step and
linear at that same T, toppra and ruckig at their own: peak body angular acceleration, residual
oscillation over the hold (peak to peak), the largest foot slip, how deep the feet sank into the
floor, lift-off and saturation shares, and the predicted / simulated peak joint torque under
both load-sharing rules, minimum-norm (the verifier's) and stiffness-weighted: the median over
the support joints and the range over the loaded ones (simulated peak ≥ 20 % of the largest),
the largest predicted peak over the largest simulated one, and the median with the predicted
torques as feed-forward. Then the robot standing still with the model's foot contacts and with
MuJoCo's default ones.
Target (issue 25): ≥ 20× real time for a 0.5 s plan with settle and hold.
"""

from __future__ import annotations

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import Stance, get_preset
from planners.planning import PlanningProblem, plan
from planners.sim.replay import Servos, replay

GOALS = [[3.0, 6.0, -7.0], [11.0, 7.0, -7.0], [0.0, 8.0, 0.0], [-8.0, 3.0, 4.0], [5.0, -5.0, 5.0]]


def _ratios(rule: str, by_joint: dict[str, float], peaks: dict[str, float]) -> dict[str, object]:
    """The median ratio over the support joints, the range over the loaded ones, and the
    largest predicted peak over the largest simulated one (what a torque-limit check sees)."""
    top = max(peaks[k] for k in by_joint)
    loaded = [v for k, v in by_joint.items() if peaks[k] >= 0.2 * top]
    return {
        f"{rule} pred/sim": float(np.median(list(by_joint.values()))),
        f"{rule} range": f"{min(loaded):.2f}-{max(loaded):.2f}",
        f"{rule} max/max": max(v * peaks[k] for k, v in by_joint.items()) / top,
    }


def _standing(robot, stance) -> list[dict[str, object]]:
    """Standing still with the model's foot contacts and with MuJoCo's defaults: how deep the
    feet sink into the floor and how the body sits against the plan."""
    from planners.sim import mjcf

    still = plan(PlanningProblem.create(robot, np.zeros(3), dt=0.005)).trajectory
    rows = []
    for name, contact in (("the model's", mjcf.CONTACT), ("MuJoCo's default", "")):
        mjcf.CONTACT, kept = contact, mjcf.CONTACT  # the model reads it when it is built
        try:
            rep = replay(robot, stance, still)
        finally:
            mjcf.CONTACT = kept
        rows.append(
            {
                "goal (deg)": f"standing still, {name} foot contacts",
                "backend": "quintic",
                "slip mm": max(rep.slip.values()) * 1e3,
                "sink mm": rep.foot_sink * 1e3,
                "body z error mm": rep.position_max * 1e3,
            }
        )
    return rows


def main() -> None:
    _common.pin_one_core()
    robot = get_preset("phantomx")
    stance = Stance.default(robot)
    rows = []
    for goal in _common.sized(GOALS, GOALS[:1]):
        g = np.radians(goal)
        quintic = plan(PlanningProblem.create(robot, g, dt=0.005))
        T = quintic.duration
        for backend in ("quintic", "linear", "step", "toppra", "ruckig"):
            fixed = backend in ("linear", "step")
            res = (
                quintic
                if backend == "quintic"
                else plan(
                    PlanningProblem.create(robot, g, dt=0.005, duration=T if fixed else None),
                    backend,
                )
            )
            if res.trajectory is None:
                continue
            rep = replay(robot, stance, res.trajectory)
            ff = replay(robot, stance, res.trajectory, servos=Servos(feedforward=True))
            rows.append(
                {
                    "goal (deg)": ",".join(f"{v:g}" for v in goal),
                    "backend": backend,
                    "status": res.status.value,
                    "T s": res.trajectory.duration,
                    "peak alpha rad/s2": rep.peak_angular_acceleration,
                    "residual osc mrad": rep.residual_oscillation * 1e3,
                    "slip mm": max(rep.slip.values()) * 1e3,
                    "sink mm": rep.foot_sink * 1e3,
                    "lift-off": max(rep.lift_off.values()),
                    "saturated": rep.saturated,
                    **_ratios("min-norm", rep.predicted_over_simulated, rep.peak_torque),
                    **_ratios("stiffness", rep.stiffness_over_simulated, rep.peak_torque),
                    "min-norm ff": float(np.median(list(ff.predicted_over_simulated.values()))),
                    "x real time": rep.realtime_factor,
                }
            )
    rows += _standing(robot, stance)
    half = plan(PlanningProblem.create(robot, np.radians(GOALS[0]), dt=0.005, duration=0.5))
    speed = [
        replay(robot, stance, half.trajectory).realtime_factor for _ in range(_common.sized(5, 1))
    ]
    rows.append(
        {
            "goal (deg)": "0.5 s plan, settle 0.5 s, hold 0.5 s",
            "backend": "quintic",
            "x real time": float(np.median(speed)),
        }
    )
    _common.report("simulate", rows)
    print("target: >= 20x real time for a 0.5 s plan with settle and hold")


if __name__ == "__main__":
    main()
