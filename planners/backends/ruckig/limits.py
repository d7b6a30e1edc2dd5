"""Posture-space limits from the joint limits (the package docstring has the rule)."""

from __future__ import annotations

import math

import numpy as np

from ...limits import Limits
from ...planning import PlanningProblem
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


def posture_limits(
    problem: PlanningProblem,
    x0: np.ndarray,
    v0: np.ndarray,
    x1: np.ndarray,
    d: int,
    jerk: np.ndarray,
) -> dict[str, np.ndarray]:
    """Velocity, acceleration and jerk limits per posture coordinate (module docstring)."""
    lim: Limits = problem.limits
    w = np.abs(x1 - x0) + START_WEIGHT_S * np.abs(v0)
    w = np.maximum(w, 1e-6 * max(float(w.max()), 1e-12))
    s = np.linspace(0.0, 1.0, N_REGION)[:, None]
    Jx = unit_rates(problem, x0 + (x1 - x0) * s, d)  # (k, d, dof)
    with np.errstate(invalid="ignore"):
        S = np.nanmax(np.einsum("kdj,d->kj", np.abs(Jx), w), axis=0)  # (dof,)
    m = problem.stance.n
    v_joint = np.tile(lim.velocity, m)
    if np.isfinite(lim.omega_no_load).any():
        tau = region_torques(problem, x0, x1, d)
        cap = np.tile(lim.omega_no_load, m) * (1.0 - tau / np.tile(lim.tau_stall, m))
        v_joint = np.minimum(v_joint, np.maximum(cap, 1e-9))
    S = np.where(np.isfinite(S) & (S > 0), S, np.inf)
    c_v = float(np.min(v_joint / S))
    c_a = RESERVE["acceleration"] * float(np.min(np.tile(lim.acceleration, m) / S))
    c_j = RESERVE["jerk"] * float(np.min(np.tile(jerk, m) / S))
    if not all(math.isfinite(c) and c > 0 for c in (c_v, c_a, c_j)):
        c_v, c_a, c_j = 1.0, 1.0, 1.0  # nothing moves a joint: any limit will do
    return {"velocity": c_v * w, "acceleration": c_a * w, "jerk": c_j * w}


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
