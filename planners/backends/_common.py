"""Pieces shared by back-ends: sampling grids, unit-speed path derivatives, path feasibility."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..paths import PosturePath
from ..planning import PlanningProblem
from ..robot import JOINT_NAMES
from ..statics import foot_forces_min_norm, joint_torques
from ..trajectory import MappedMotion, map_body_motion
from ..workspace import PathLimit, path_limit


def straight_path(problem: PlanningProblem) -> PosturePath:
    s, g = problem.start, problem.goal
    return PosturePath(s.position, s.euler, g.position, g.euler, problem.options.path)


def time_grid(T: float, dt: float) -> np.ndarray:
    """Uniform samples on [0, T] with period ≤ dt and both ends included."""
    n = max(1, math.ceil(T / dt - 1e-9))
    return np.linspace(0.0, T, n + 1)


def map_path(
    problem: PlanningProblem,
    path: PosturePath,
    t: np.ndarray,
    s: np.ndarray,
    sd: np.ndarray,
    sdd: np.ndarray,
) -> MappedMotion:
    """Joint motion along ``path`` for the path parameter s(t) and its derivatives ``(n,)``."""
    m = path.motion(s, sd, sdd)
    return map_body_motion(
        problem.robot, problem.stance, t, m.position, m.velocity, m.acceleration, m.R,
        m.omega, m.omega_dot,
    )  # fmt: skip


@dataclass(frozen=True)
class PathDerivatives:
    """Along the path at parameters ``s (k,)``: Q' = dq/ds, Q'' = d²q/ds² ``(k, m, 3)``, the
    quasi-static torques ``tau (k, m, 3)`` (pose-only) and Q''' (None unless asked for)."""

    s: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    tau: np.ndarray
    d3: np.ndarray | None = None


def path_derivatives(
    problem: PlanningProblem, path: PosturePath, s: np.ndarray, *, third: bool = False
) -> PathDerivatives:
    """Unit-speed derivatives of the joint path: mapping with ṡ = 1, s̈ = 0 gives q̇ = Q', q̈ = Q''.

    Q''' (for jerk) is a central difference of the analytic Q'' with step 1e-4 in s (error
    O(1e-8) relative). Torques come from the same statics the verifier uses.
    """
    one, zero = np.ones_like(s), np.zeros_like(s)
    mm = map_path(problem, path, s, s, one, zero)
    traj = mm.trajectory
    robot, stance = problem.robot, problem.stance
    J = mm.jacobian
    R = traj.R
    com = traj.position + R @ robot.com
    tau = joint_torques(J, R, foot_forces_min_norm(stance.feet_world, com, robot.mass))
    d3 = None
    if third:
        h = 1e-4
        hi = map_path(problem, path, s, s + h, one, zero).trajectory.qdd
        lo = map_path(problem, path, s, s - h, one, zero).trajectory.qdd
        d3 = (hi - lo) / (2 * h)
    return PathDerivatives(s, traj.qd, traj.qdd, tau, d3)


def describe_failures(res: PathLimit) -> dict[str, Any]:
    """The first violation along a path as ``{constraint, leg, joint, fraction, failures}``."""
    first = res.failures[0] if res.failures else ""
    leg, _, what = first.partition(".")
    if first == "stability":
        constraint, leg_name, joint = "stability", None, None
    elif what in ("reach", "clearance"):
        constraint, leg_name, joint = "reachability", leg, None
    elif what == "singularity":
        constraint, leg_name, joint = "singularity", leg, None
    elif what in JOINT_NAMES:
        constraint, leg_name, joint = "joint_position", leg, first
    else:
        constraint, leg_name, joint = "unknown", None, None
    return {
        "constraint": constraint,
        "leg": leg_name,
        "joint": joint,
        "fraction": res.fraction,
        "failures": list(res.failures),
    }


def check_straight_path(problem: PlanningProblem) -> dict[str, Any] | None:
    """None if the straight posture path stays in Q_N; else the first violation."""
    s, g = problem.start, problem.goal
    # sampled like the quintic's dense pass (401 in s); a violation found is then bisected
    res = path_limit(
        problem.robot, problem.stance, (s.position, s.euler), (g.position, g.euler),
        kind=problem.options.path, limits=problem.limits, samples=401,
    )  # fmt: skip
    return None if res.fraction >= 1.0 else describe_failures(res)


def violation_message(v: dict[str, Any]) -> str:
    where = v["joint"] or v["leg"] or ""
    at = "the start" if v["fraction"] == 0.0 else f"{v['fraction']:.1%} of the path"
    return (
        f"the posture path leaves the workspace at {at}: {v['constraint']}"
        + (f" of {where}" if where else "")
        + f" ({', '.join(v['failures'])})"
    )
