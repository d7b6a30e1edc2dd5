"""The response's outputs: the report, the trajectory as columns, as a ROS JointTrajectory in
the robot's vendor joint space, as servo commands, and the robot's shape for drawing."""

from __future__ import annotations

import math

import numpy as np
from hexapose_client import models as m

from planners import Robot
from planners.metrics import trajectory_torques
from planners.planning import PlanningProblem, PlanResult
from planners.servo import UNIT_NAMES, commands_of, servo_for, speed_commands
from planners.skeleton import skeleton
from planners.trajectory import Trajectory
from planners.vendor import vendor_columns
from planners.verify import FeasibilityReport

from .convert import jsonable


def _rows(a: np.ndarray) -> list[list[float | None]]:
    a = np.asarray(a, dtype=float).reshape(len(a), -1)
    if np.isfinite(a).all():
        return a.tolist()
    return [[v if math.isfinite(v) else None for v in row] for row in a.tolist()]


def report_model(rep: FeasibilityReport) -> m.Report:
    checks = []
    for c in rep.checks:
        w = None
        if c.worst is not None:
            w = m.WorstCase.model_validate(jsonable(c.worst.__dict__))
        checks.append(
            m.Check(
                name=c.name,
                status=c.status,
                worst=w,
                n_failed=c.n_failed,
                n_samples=c.n_samples,
                first_failure_time=c.first_failure_time,
                detail=c.detail,
            )
        )
    return m.Report(
        feasible=rep.feasible,
        summary=rep.summary(),
        checks=checks,
        min_normal_force=jsonable(rep.min_normal_force),
        torque_model=rep.torque_model,  # type: ignore[arg-type]
    )


def columns(traj: Trajectory) -> m.TrajectoryColumns:
    return m.TrajectoryColumns.model_construct(
        joint_names=traj.joint_names,
        times=traj.t.tolist(),
        positions=_rows(traj.q),
        velocities=_rows(traj.qd),
        accelerations=_rows(traj.qdd),
        body=m.BodyTrajectory.model_construct(
            position=_rows(traj.position),
            euler=_rows(traj.euler),
            omega=_rows(traj.omega),
            velocity=_rows(traj.velocity),
            acceleration=_rows(traj.acceleration),
            omega_dot=_rows(traj.omega_dot),
        ),
    )


def ros_trajectory(traj: Trajectory, effort: np.ndarray, robot: Robot) -> m.JointTrajectory:
    """ROS ``trajectory_msgs/JointTrajectory`` shape: a header (frame id, zero stamp: the
    trajectory starts when it is sent), the robot's own joint names where it has them, values
    in its vendor joint space (``robot.joint_zero``: zero and sign per joint), and the
    quasi-static joint torques as ``effort``."""
    zero, sign = vendor_columns(robot.joint_zero, traj.joint_names)
    n = len(traj.t)
    q = _rows(sign * (traj.q.reshape(n, -1) - zero))
    qd, qdd = _rows(sign * traj.qd.reshape(n, -1)), _rows(sign * traj.qdd.reshape(n, -1))
    tau = _rows(sign * np.asarray(effort).reshape(n, -1))
    names = robot.joint_names
    points = []
    for k, t in enumerate(traj.t.tolist()):
        ns_total = round(t * 1e9)
        points.append(
            m.JointTrajectoryPoint.model_construct(
                positions=q[k],
                velocities=qd[k],
                accelerations=qdd[k],
                effort=tau[k],
                time_from_start=m.Duration.model_construct(
                    sec=ns_total // 10**9, nanosec=ns_total % 10**9
                ),
            )
        )
    joint_names = [names.get(n, n) for n in traj.joint_names] if names else traj.joint_names
    return m.JointTrajectory.model_construct(
        header=m.Header.model_construct(
            frame_id=ROS_FRAME_ID, stamp=m.Duration.model_construct(sec=0, nanosec=0)
        ),
        joint_names=joint_names,
        points=points,
    )


ROS_FRAME_ID = "base_link"


def servo_trajectory(traj: Trajectory, robot: Robot) -> m.ServoTrajectory:
    """The trajectory as integer servo commands (planners.servo), the robot's joint names."""
    names = traj.joint_names
    n = len(traj.t)
    servos = robot.servos or {}
    zero, sign = vendor_columns(robot.joint_zero, names)
    q = sign * (traj.q.reshape(n, -1) - zero)
    speeds = speed_commands(sign * traj.qd.reshape(n, -1), servos, names)
    kinds = [servo_for(servos, name).kind for name in names]  # type: ignore[union-attr]
    return m.ServoTrajectory(
        joint_names=[(robot.joint_names or {}).get(k, k) for k in names],
        units=[UNIT_NAMES[k] for k in kinds],
        times=traj.t.tolist(),
        positions=np.rint(commands_of(q, servos, names)).astype(np.int64).tolist(),
        speeds=None if speeds is None else speeds.astype(np.int64).tolist(),
    )


def geometry_model(traj: Trajectory, problem: PlanningProblem) -> m.Geometry:
    """The robot's shape at the output samples (planners.skeleton), for the viewer."""
    sk = skeleton(problem.robot, problem.stance, traj)
    n = len(traj.t)
    points = sk.points.reshape(n, -1, 12)
    return m.Geometry(
        times=traj.t.tolist(),
        legs=list(traj.support),  # type: ignore[arg-type]
        points=[
            [[leg[k : k + 3] for k in range(0, 12, 3)] for leg in legs]
            for legs in map(_rows, points)  # per sample: each leg's 4 points, flat
        ],
        body_outline=sk.outline.tolist(),
        com=sk.com.tolist(),
        support_polygon=sk.support.tolist(),
        stability_margin=sk.margin.tolist(),
        joint_torques=_rows(trajectory_torques(problem.robot, problem.stance, traj)),
    )


def plan_response(
    res: PlanResult, output: str, problem: PlanningProblem, geometry: bool = False
) -> m.PlanResponse:
    traj = res.trajectory
    ros = servo = None
    if traj is not None and output in ("ros", "both"):
        tau = trajectory_torques(problem.robot, problem.stance, traj)
        ros = ros_trajectory(traj, tau, problem.robot)
    if traj is not None and output == "servo":
        servo = servo_trajectory(traj, problem.robot)
    shape = None
    if traj is not None and geometry:
        shape = geometry_model(traj, problem)
    return m.PlanResponse(
        backend=res.backend,
        status=res.status.value,
        message=res.message,
        details=jsonable(res.details),
        compute_time_s=res.compute_time,
        report=report_model(res.report) if res.report is not None else None,
        trajectory=columns(traj) if traj is not None and output in ("columns", "both") else None,
        ros=ros,
        servo=servo,
        geometry=shape,
    )
