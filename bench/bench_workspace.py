"""Q_N map throughput: phantomx, six-leg stance, every check on, one core.

Run: ``python bench/bench_workspace.py``. Target (issue 3): ≥ 2 M poses/s (41³ in ≤ 35 ms);
101³ reported too. Each time is the best of several runs of the full ``map_workspace`` call
(grid construction included). Issue 22's target: at 101³, a pose (every check, the body
clearance included) costs ≤ 0.4× six legs of fused IK + Jacobian (``bench_kinematics.py``'s
measure, taken here in the same run): the column "x six IK+J legs".
"""

from __future__ import annotations

import _common  # first: sets one-thread env before numpy loads
import numpy as np
from bench_kinematics import reachable_feet

from planners import Stance, get_preset
from planners.kinematics import ik
from planners.workspace import GridSpec, map_workspace


def six_legs_ik_j(robot, n_rows: int) -> float:
    """Seconds per pose of six legs of fused IK + Jacobian (``bench_kinematics.py``'s feet)."""
    p = reachable_feet(robot, n_rows)
    L, eta = robot.link_lengths, robot.eta
    return _common.best_of(lambda: ik(p, L, eta, with_jacobian=True)) / n_rows


def main() -> None:
    _common.pin_one_core()
    robot = get_preset("phantomx")
    stance = Stance.default(robot)
    rows = []
    per_six = six_legs_ik_j(robot, _common.sized(1_000_000 // 6, 1000))
    for n, repeats in _common.sized(((41, 15), (101, 3)), ((11, 1),)):
        a = np.radians(np.linspace(-20.0, 20.0, n))
        grid = GridSpec(a, a, a)
        t = _common.best_of(lambda grid=grid: map_workspace(robot, stance, grid), repeats)
        ws = map_workspace(robot, stance, grid)
        rows.append(
            {
                "grid": f"{n}^3 (±20° each axis)",
                "poses": grid.size,
                "ms": t * 1e3,
                "M poses/s": grid.size / t / 1e6,
                "feasible": round(ws.feasible_fraction, 4),
                "ns/pose": t / grid.size * 1e9,
                "x six IK+J legs": t / grid.size / per_six,
            }
        )
    _common.report("workspace", rows)
    print(f"six legs of fused IK + J: {per_six * 1e9:.0f} ns per pose")
    print("targets: >= 2 M poses/s; 41^3 in <= 35 ms; 101^3 <= 0.4x six IK+J legs per pose")


if __name__ == "__main__":
    main()
