"""What the verifier's per-leg checks read, in one pass over samples and support legs: the
sampled pose's reachability by IK, and at the sampled q the leg Jacobians, the joint torques,
the FK replay's foot drift and the manipulability (docs/verifier.md).

Two forms (:mod:`planners.engines`): ``"compiled"`` (the default; :mod:`planners.verify_kernel`
and the compiled support torques) and ``"numpy"`` (the kinematics, pose and statics functions
one by one). Tests require the same reasons and the same numbers to rounding from both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import engines
from .clearance import BodyClearance
from .engines import kernel_arrays
from .kinematics import fk_from_trig, ik, jacobian_from_trig, leg_trig, normalised_manipulability
from .pose import feet_hip_from_pose, rotate
from .robot import Robot
from .stance import Stance
from .statics import joint_torques, support_torques
from .trajectory import Trajectory


@dataclass(frozen=True)
class LegQuantities:
    """Per sample and support leg (``n`` samples, ``m`` legs in ``stance.support`` order):

    - ``reason (n, m)`` int8: :class:`~planners.kinematics.IKReason` of the sampled pose (the
      body clearance included), not of the back-end's q;
    - ``tau (n, m, 3)`` N·m: joint torques at q holding the plan's foot forces, or the
      minimum-norm distribution of the body's Newton–Euler wrench;
    - ``min_normal_force`` N: the smallest normal (world z) foot force of those;
    - ``drift (n, m)`` m: each planted foot's distance from its point after the FK replay of q
      through the pose;
    - ``manipulability (n, m)``: the normalised manipulability (r / Σl) |sin θ3| of q;
    - ``com (n, 3)`` m, world frame.
    """

    reason: np.ndarray
    tau: np.ndarray
    min_normal_force: float
    drift: np.ndarray
    manipulability: np.ndarray
    com: np.ndarray


def leg_quantities(
    robot: Robot, stance: Stance, traj: Trajectory, engine: str = "compiled"
) -> LegQuantities:
    """:class:`LegQuantities` of ``traj`` (NaN q propagates: it fails the checks)."""
    compiled = engines.compiled(engine)
    idx = stance.leg_index
    L, eta, hip = robot.link_lengths, robot.eta[idx], robot.hip_body[idx]
    com = traj.position + traj.R @ robot.com
    if compiled:
        J, drift, w = _q_legs_compiled(robot, stance, traj)
    else:
        trig = leg_trig(traj.q, L)  # one trigonometric pass: the Jacobian and the FK replay
        J = jacobian_from_trig(trig, L, eta)
        feet = traj.position[:, None, :] + rotate(traj.R, hip + fk_from_trig(trig, L, eta))
        drift = np.linalg.norm(feet - stance.feet_world, axis=-1)
        w = normalised_manipulability(traj.q, L, trig)
    if traj.foot_forces is None:
        fz = np.empty(traj.q.shape[:2])
        motion = (traj.acceleration, traj.omega, traj.omega_dot)
        tau = support_torques(
            robot, stance.feet_world, traj.position, traj.R, J, *motion, engine=engine,
            normal_forces=fz,
        )  # fmt: skip
    else:
        fz, tau = traj.foot_forces[..., 2], joint_torques(J, traj.R, traj.foot_forces)
    clear = robot.clearance(idx)
    if compiled and clear.point_test_applies(float(L[0])):
        reason = _pose_reach_compiled(robot, stance, traj, clear)
    else:  # the numpy form, or a body the kernel's point test does not cover
        feet_hip = feet_hip_from_pose(traj.position, traj.R, stance.feet_world, hip)
        reason = ik(feet_hip, L, eta, clearance=clear).reason
    return LegQuantities(reason, tau, float(np.nanmin(fz)), drift, w, com)


def _q_legs_compiled(
    robot: Robot, stance: Stance, traj: Trajectory
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from .verify_kernel import q_legs

    idx = stance.leg_index
    n, m = traj.q.shape[:2]
    J, drift, w = np.empty((n, m, 3, 3)), np.empty((n, m)), np.empty((n, m))
    q, P, R, feet, hip, eta, L = kernel_arrays(
        traj.q, traj.position, traj.R, stance.feet_world, robot.hip_body[idx], robot.eta[idx],
        robot.link_lengths,
    )  # fmt: skip
    q_legs(q, P, R, feet, hip, eta, L, J, drift, w)
    return J, drift, w


def _pose_reach_compiled(
    robot: Robot, stance: Stance, traj: Trajectory, clear: BodyClearance
) -> np.ndarray:
    """The pose's IK reasons by the kernel, for a body whose clearance its point test decides
    (:meth:`~planners.clearance.BodyClearance.point_test_applies`)."""
    from .verify_kernel import pose_reach

    idx = stance.leg_index
    reason = np.empty(traj.q.shape[:2], dtype=np.int8)
    P, R, feet, hip, eta, L, edge_rows, hip_edge = kernel_arrays(
        traj.position, traj.R, stance.feet_world, robot.hip_body[idx], robot.eta[idx],
        robot.link_lengths, clear.edge_rows, clear.hip_edge,
    )  # fmt: skip
    pose_reach(P, R, feet, hip, eta, L, edge_rows, hip_edge, float(clear.radius), reason)
    return reason


def warm_up() -> None:
    """Load the verifier's compiled passes (from numba's on-disk cache, or compiled into it the
    first time) so that no request pays for them: a worker's warm-up runs this."""
    from .presets import get_preset
    from .report_kernel import RANGE, RATE, TORQUE_SPEED, scan, scan_ratios
    from .trajectory import map_body_motion
    from .verify_kernel import jerk_peak, smooth_consistency

    robot = get_preset("phantomx")
    stance = Stance.default(robot)
    p, z, R = robot.default_body_position[None], np.zeros((1, 3)), np.eye(3)[None]
    traj = map_body_motion(robot, stance, np.zeros(1), p, z, z, R, z, z).trajectory
    leg_quantities(robot, stance, traj)
    scan_ratios(np.zeros((1, 1)))  # the report's scan of each check's ratios
    z = np.zeros((3, 1, 3))  # the consistency check's pass (three samples at least)
    smooth_consistency(
        np.arange(3.0), z, z, z, np.ones(3), np.ones(3), 1.0, 1.0, np.empty((4, *z.shape))
    )
    jerk_peak(np.arange(3.0), z, np.ones(3))  # the numerical jerk's share (kit.jerk_ratio)
    flat, one = np.zeros((1, 3)), np.ones(3)
    for kind in (RATE, TORQUE_SPEED, RANGE):  # the checks that make their ratios as scanned
        scan(kind, flat, flat, one, one)
