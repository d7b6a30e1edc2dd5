"""Posture ranges: each body axis's feasible interval around a pose, all six axes, one core.

Run: ``python bench/bench_ranges.py``. Target (issue 23): ≤ 20 ms for all six axes, each end
within 1e-5 of the boundary (it is refined to 1e-9). Median of repeated calls of
``posture_ranges`` (its checker's construction included), with the poses it evaluated.
"""

from __future__ import annotations

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import Stance, get_preset
from planners.workspace import PoseChecker
from planners.workspace.ranges import posture_ranges

CASES = {
    "six legs, standing": (None, [0.0, 0.0, 0.0], None),
    "four legs, tilted and lowered": (["RF", "RR", "LR", "LF"], [0.0, 0.1, -0.05], 0.08),
    "three legs, yawed": (["RF", "RR", "LM"], [0.1, 0.0, 0.0], None),
}


def main() -> None:
    _common.pin_one_core()
    robot = get_preset("phantomx")
    rows = []
    counted = [0]
    codes = PoseChecker.codes

    def counting(self, p, R, deadline=None):  # type: ignore[no-untyped-def]
        counted[0] += len(p)
        return codes(self, p, R, deadline)

    for name, (support, euler, z) in CASES.items():
        stance = Stance.default(robot, support)
        p = robot.default_body_position.copy()
        if z is not None:
            p[2] = z
        e = np.array(euler)
        best, p50, _ = _common.timed(lambda s=stance, p=p, e=e: posture_ranges(robot, s, p, e), 21)
        PoseChecker.codes = counting  # type: ignore[method-assign]
        counted[0] = 0
        res = posture_ranges(robot, stance, p, e)
        PoseChecker.codes = codes  # type: ignore[method-assign]
        bound = sum(b is not None for r in res.ranges for b in (r.low_binding, r.high_binding))
        rows.append(
            {
                "case": name,
                "p50 ms": p50 * 1e3,
                "best ms": best * 1e3,
                "poses checked": counted[0],
                "ends bound": f"{bound}/12",
            }
        )
    _common.report("ranges", rows)
    print("target: <= 20 ms for all six axes")


if __name__ == "__main__":
    main()
