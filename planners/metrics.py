"""Side-by-side metrics of a trajectory (for comparing back-ends)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .kinematics import jacobian
from .limits import Limits
from .robot import Robot
from .stance import Stance
from .statics import joint_torques, support_forces
from .trajectory import Trajectory


@dataclass(frozen=True)
class TrajectoryMetrics:
    """``peak_velocity_ratio``: max |q̇| over the velocity limit; ``rms_jerk``: RMS over joints
    and samples of the numerical jerk (rad/s³); ``energy``: Σ over joints of ∫ |τ q̇| dt with
    the verifier's torques (J); ``copper_loss``: Σ over joints of ∫ τ² dt (N²·m²·s, the
    ``min_energy`` objective); ``min_stability_margin``: m."""

    duration: float
    peak_velocity_ratio: float
    peak_to_mean_velocity: float
    rms_jerk: float
    energy: float
    min_stability_margin: float
    copper_loss: float = math.nan


def peak_to_mean_velocity(traj: Trajectory) -> float:
    """Peak |q̇| over mean |q̇| for the joint that moves furthest (1.875 for a quintic on a
    straight joint path); NaN when nothing moves."""
    dq = np.abs(traj.q[-1] - traj.q[0]).ravel()
    if not np.isfinite(dq).any() or traj.duration <= 0:
        return math.nan
    j = int(np.nanargmax(dq))
    mean = dq[j] / traj.duration
    peak = float(np.nanmax(np.abs(traj.qd.reshape(traj.n, -1)[:, j])))
    return peak / mean if mean > 0 else math.nan


def trajectory_torques(robot: Robot, stance: Stance, traj: Trajectory) -> np.ndarray:
    """Joint torques ``(n, m, 3)`` N·m at the trajectory's q, with the verifier's model: the
    body's Newton–Euler wrench through the trajectory's foot forces, or else the minimum-norm
    ones."""
    idx = stance.leg_index
    R = traj.R
    forces = traj.foot_forces
    if forces is None:
        forces = support_forces(
            robot,
            stance.feet_world,
            traj.position,
            R,
            traj.acceleration,
            traj.omega,
            traj.omega_dot,
        )
    return joint_torques(jacobian(traj.q, robot.link_lengths, robot.eta[idx]), R, forces)


def trajectory_metrics(
    robot: Robot, stance: Stance, traj: Trajectory, limits: Limits
) -> TrajectoryMetrics:
    t, qd, qdd = traj.t, traj.qd, traj.qdd
    com = traj.position + traj.R @ robot.com
    tau = trajectory_torques(robot, stance, traj)
    power = np.abs(tau * qd).reshape(len(t), -1).sum(axis=1)
    energy = float(np.trapezoid(power, t)) if len(t) > 1 else 0.0
    tau2 = (tau * tau).reshape(len(t), -1).sum(axis=1)
    copper = float(np.trapezoid(tau2, t)) if len(t) > 1 else 0.0
    jerk = np.gradient(qdd, t, axis=0, edge_order=2) if len(t) >= 3 else np.zeros_like(qdd)
    return TrajectoryMetrics(
        duration=traj.duration,
        peak_velocity_ratio=_nan_max(np.abs(qd) / limits.velocity),
        peak_to_mean_velocity=peak_to_mean_velocity(traj),
        rms_jerk=_nan_rms(jerk),
        energy=energy,
        min_stability_margin=float(np.min(stance.stability_margin(com))),
        copper_loss=copper,
    )


def _nan_rms(a: np.ndarray) -> float:
    """RMS over the finite entries; NaN when there are none (every foot unreachable)."""
    finite = a[np.isfinite(a)]
    return float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan


def _nan_max(a: np.ndarray) -> float:
    finite = a[np.isfinite(a)]
    return float(finite.max()) if finite.size else math.nan
