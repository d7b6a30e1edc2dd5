"""Q_N map throughput: phantomx, six-leg stance, every check on, one core.

Run: ``python bench/bench_workspace.py``. Target (issue 3): ≥ 2 M poses/s (41³ in ≤ 35 ms);
101³ reported too. Each time is the best of several runs of the full ``map_workspace`` call
(grid construction included).
"""

from __future__ import annotations

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import Stance, get_preset
from planners.workspace import GridSpec, map_workspace


def main() -> None:
    _common.pin_one_core()
    robot = get_preset("phantomx")
    stance = Stance.default(robot)
    rows = []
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
            }
        )
    _common.report("workspace", rows)
    print("target: >= 2 M poses/s; 41^3 in <= 35 ms")


if __name__ == "__main__":
    main()
