"""Q_N map throughput: phantomx, six-leg stance, every check on, one core.

Run: ``python bench/bench_workspace.py``. Target (issue 3): ≥ 2 M poses/s (41³ in ≤ 35 ms);
101³ reported too. Each time is the best of several runs of the full ``map_workspace`` call
(grid construction included). Issue 22's target: at 101³, a pose (every check, the body
clearance included) costs ≤ 0.4× six legs of fused IK + Jacobian (``bench_kinematics.py``'s
measure, taken here in the same run): the column "x six IK+J legs". Both engines of the pose
checker are timed in the same run: ``compiled`` (numba, the default) and ``numpy``; the last line
gives the compiled kernel's load time in a fresh process (numba's import and its on-disk cache).
"""

from __future__ import annotations

import subprocess
import sys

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
    cases = [
        (n, repeats, engine)
        for n, repeats in _common.sized(((41, 15), (101, 3)), ((11, 1),))
        for engine in ("compiled", "numpy")
    ]
    for n, repeats, engine in cases:
        a = np.radians(np.linspace(-20.0, 20.0, n))
        grid = GridSpec(a, a, a)
        ws = map_workspace(robot, stance, grid, engine=engine)
        t = _common.best_of(
            lambda grid=grid, engine=engine: map_workspace(robot, stance, grid, engine=engine),
            repeats,
        )
        rows.append(
            {
                "grid": f"{n}^3 (±20° each axis)",
                "engine": engine,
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
    print(f"compiled kernel loaded in a fresh process: {load_s():.2f} s")
    print("targets: >= 2 M poses/s; 41^3 in <= 35 ms; 101^3 <= 0.4x six IK+J legs per pose")


def load_s() -> float:
    """Seconds to load the compiled kernel in a fresh process (the core already imported)."""
    code = (
        "import time, planners.workspace as w; t = time.perf_counter(); w.warm_up(); "
        "print(time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


if __name__ == "__main__":
    main()
