"""Posture-space limits from the joint limits (the package docstring has the rule)."""

from __future__ import annotations

import math

import numpy as np

from ...limits import Limits
from ...planning import PlanningProblem
from ...robot import JOINT_NAMES
from ...trajectory import map_euler_motion

START_WEIGHT_S = 0.6  # s: how much a start rate weighs against the distance to go
N_REGION = 11  # poses sampled on the straight segment to derive posture-space limits
RESERVE = {"acceleration": 0.8, "jerk": 0.7}


def unit_rates(problem: PlanningProblem, x: np.ndarray, d: int) -> np.ndarray:
    """J_x at poses ``x (k, d)``: joint rates ``(k, d, m·3)`` for unit rate of each coordinate."""
    k = len(x)
    E = np.repeat(x[:, :3], d, axis=0)
    p = np.repeat(x[:, 3:], d, axis=0) if d == 6 else np.tile(problem.start.position, (k * d, 1))
    unit = np.tile(np.eye(d), (k, 1))  # (k·d, d)
    Ed = unit[:, :3]
    pd = unit[:, 3:] if d == 6 else np.zeros((k * d, 3))
    z = np.zeros((k * d, 3))
    traj = map_euler_motion(
        problem.robot, problem.stance, np.arange(k * d, dtype=float), p, pd, z, E, Ed, z
    ).trajectory
    return traj.qd.reshape(k, d, -1)


def _joint_shares(
    problem: PlanningProblem,
    x0: np.ndarray,
    v0: np.ndarray,
    x1: np.ndarray,
    d: int,
    jerk: np.ndarray,
    tau_region: np.ndarray | None = None,
    path_rates: np.ndarray | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The coordinate weights ``w (d,)`` and, per limit class, each joint's limit over its
    weighted posture rate ``(dof,)``: the posture limit of the class is the smallest.
    ``tau_region``: :func:`region_torques` where the caller has it; ``path_rates``: from rest,
    the straight path's joint rates per unit path speed Q' ``(k, dof)`` (the table's), which
    give S exactly (module docstring)."""
    lim: Limits = problem.limits
    w = np.abs(x1 - x0) + START_WEIGHT_S * np.abs(v0)
    w = np.maximum(w, 1e-6 * max(float(w.max()), 1e-12))
    with np.errstate(invalid="ignore"):
        if path_rates is not None:
            S = np.nanmax(np.abs(path_rates), axis=0)
        else:
            s = np.linspace(0.0, 1.0, N_REGION)[:, None]
            Jx = unit_rates(problem, x0 + (x1 - x0) * s, d)  # (k, d, dof)
            S = np.nanmax(np.einsum("kdj,d->kj", np.abs(Jx), w), axis=0)  # (dof,)
    S = S.reshape(-1, 3)  # (m, 3): the limits per joint type broadcast over the legs
    v_joint = lim.velocity
    if np.isfinite(lim.omega_no_load).any():
        tau = region_torques(problem, x0, x1, d) if tau_region is None else tau_region
        cap = lim.omega_no_load * (1.0 - tau.reshape(-1, 3) / lim.tau_stall)
        v_joint = np.minimum(v_joint, np.maximum(cap, 1e-9))
    # a joint the motion does not move (S = 0, or NaN: out of reach throughout) bounds nothing
    per_rate = np.divide(1.0, S, out=np.full(S.shape, np.inf), where=S > 0)
    shares = {
        "velocity": (v_joint * per_rate).ravel(),
        "acceleration": (RESERVE["acceleration"] * lim.acceleration * per_rate).ravel(),
        "jerk": (RESERVE["jerk"] * jerk * per_rate).ravel(),
    }
    return w, shares


def posture_limits(
    problem: PlanningProblem,
    x0: np.ndarray,
    v0: np.ndarray,
    x1: np.ndarray,
    d: int,
    jerk: np.ndarray,
    tau_region: np.ndarray | None = None,
    path_rates: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Velocity, acceleration and jerk limits per posture coordinate (module docstring);
    ``tau_region``, ``path_rates``: as for :func:`_joint_shares`."""
    w, shares = _joint_shares(problem, x0, v0, x1, d, jerk, tau_region, path_rates)
    c = {k: float(np.min(v)) for k, v in shares.items()}
    if not all(math.isfinite(v) and v > 0 for v in c.values()):
        c = dict.fromkeys(c, 1.0)  # nothing moves a joint: any limit will do
    return {k: c[k] * w for k in ("velocity", "acceleration", "jerk")}


def binding_joint(
    problem: PlanningProblem,
    x0: np.ndarray,
    v0: np.ndarray,
    x1: np.ndarray,
    d: int,
    jerk: np.ndarray,
    kind: str,
) -> str:
    """The joint whose limit sets the posture limit of ``kind``, e.g. ``"RF.femur"``."""
    _, shares = _joint_shares(problem, x0, v0, x1, d, jerk)
    c = int(np.argmin(shares[kind]))
    return f"{problem.stance.support[c // 3]}.{JOINT_NAMES[c % 3]}"


def shortest_duration(limits: dict[str, np.ndarray], dx: np.ndarray) -> tuple[float, str]:
    """A lower bound on a rest-to-rest move of ``dx (d,)`` under posture ``limits``, and the
    class that sets it: per coordinate |Δx| / v, 2 √(|Δx| / a) and ∛(32 |Δx| / j) (the bang-bang
    profiles of each limit alone)."""
    worst = {"velocity": 0.0, "acceleration": 0.0, "jerk": 0.0}
    per_coordinate = zip(np.abs(dx).tolist(), *(limits[k].tolist() for k in worst), strict=True)
    for D, v, a, j in per_coordinate:  # d ≤ 6: floats, not arrays
        if D > 0:
            worst["velocity"] = max(worst["velocity"], _over(D, v))
            worst["acceleration"] = max(worst["acceleration"], 2.0 * math.sqrt(_over(D, a)))
            worst["jerk"] = max(worst["jerk"], math.cbrt(_over(32.0 * D, j)))
    kind = max(worst, key=lambda k: worst[k])
    return worst[kind], kind


def _over(a: float, b: float) -> float:
    """a / b for a > 0, b ≥ 0 (a limit that underflowed to 0: inf, as numpy's)."""
    return a / b if b > 0 else math.inf


def region_torques(problem: PlanningProblem, x0: np.ndarray, x1: np.ndarray, d: int) -> np.ndarray:
    """Largest quasi-static |τ| per joint ``(dof,)`` over the straight segment."""
    from ...metrics import trajectory_torques

    s = np.linspace(0.0, 1.0, N_REGION)[:, None]
    x = x0 + (x1 - x0) * s
    z = np.zeros((N_REGION, 3))
    p = x[:, 3:] if d == 6 else np.tile(problem.start.position, (N_REGION, 1))
    traj = map_euler_motion(
        problem.robot, problem.stance, np.arange(N_REGION, dtype=float), p, z, z, x[:, :3], z, z
    ).trajectory
    tau = np.abs(trajectory_torques(problem.robot, problem.stance, traj))
    return np.nanmax(tau.reshape(N_REGION, -1), axis=0)
