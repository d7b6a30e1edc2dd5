"""IK + Jacobian throughput on one core, and the worst FK(IK) round-trip error.

Run: ``python bench/bench_kinematics.py [--n 1000000]``. Target (issue 2): ≥ 5 M leg solutions/s.
"""

from __future__ import annotations

import argparse

import _common  # first: sets one-thread env before numpy loads
import numpy as np

from planners import get_preset
from planners.kinematics import fk, ik, jacobian


def reachable_feet(robot, n_rows: int) -> np.ndarray:
    """Hip-frame feet ``(n_rows, 6, 3)`` of random joint angles on the IK's branch (seed 0)."""
    rng = np.random.default_rng(0)
    q = np.empty((n_rows, 6, 3))
    q[..., 0] = rng.uniform(-1.3, 1.3, q.shape[:2])
    q[..., 1] = rng.uniform(-1.4, 1.4, q.shape[:2])
    q[..., 2] = rng.uniform(-np.pi + 0.05, -0.05, q.shape[:2])
    return fk(q, robot.link_lengths, robot.eta)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1_000_000, help="leg configurations (multiple of 6)")
    args = ap.parse_args()
    _common.pin_one_core()
    robot = get_preset("phantomx")
    L, eta = robot.link_lengths, robot.eta
    p = reachable_feet(robot, args.n // 6)
    n = p.shape[0] * 6

    t_ik = _common.best_of(lambda: ik(p, L, eta))
    t_ikj = _common.best_of(lambda: ik(p, L, eta, with_jacobian=True))
    t_sep = _common.best_of(lambda: jacobian(ik(p, L, eta).q, L, eta))
    sol = ik(p, L, eta, with_jacobian=True)
    ok = sol.reachable
    err = np.linalg.norm(fk(sol.q, L, eta) - p, axis=-1)[ok]
    rows = [
        {"what": "IK only", "legs": n, "seconds": t_ik, "M legs/s": n / t_ik / 1e6},
        {"what": "IK + Jacobian (fused)", "legs": n, "seconds": t_ikj, "M legs/s": n / t_ikj / 1e6},
        {"what": "IK, then jacobian(q)", "legs": n, "seconds": t_sep, "M legs/s": n / t_sep / 1e6},
    ]
    _common.report("kinematics", rows)
    print(f"reachable: {ok.mean():.3f} of samples; worst |FK(IK(p)) - p| = {err.max():.3e} m")
    print("target: >= 5 M leg solutions/s for IK + Jacobian")


if __name__ == "__main__":
    main()
