"""Forward and inverse kinematics of single legs, and the body pose from measured legs."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from hexapose_client import models as m

from planners import JOINT_NAMES, LEG_NAMES, Robot
from planners.kinematics import IK_REASON_TEXT, IKReason
from planners.kinematics import fk as leg_fk
from planners.kinematics import ik as leg_ik
from planners.pose import estimate_pose, feet_hip_from_pose
from planners.rotations import euler_to_matrix, matrix_to_euler

from ..convert import RequestError, body_state, build_stance, joint_values, resolve_robot


def _q(values: Mapping[Any, m.JointValues]) -> tuple[list[str], np.ndarray]:
    legs = [leg for leg in LEG_NAMES if leg in values]
    q = np.array([[getattr(values[leg], j) for j in JOINT_NAMES] for leg in legs])
    return legs, q


def fk(req: m.FKRequest) -> m.FKResponse:
    """Feet of the given legs in the hip frame, the body frame and (with a pose) the world."""
    robot = resolve_robot(req.robot)
    legs, q = _q(req.q)
    idx = [LEG_NAMES.index(leg) for leg in legs]
    hip = leg_fk(q, robot.link_lengths, robot.eta[idx])
    body = hip + robot.hip_body[idx]
    world = None
    if req.pose is not None:
        bs = body_state(robot, req.pose, "pose")
        world = bs.position + body @ euler_to_matrix(bs.euler).T
    feet = {
        leg: m.FootOut(
            hip=hip[i].tolist(),
            body=body[i].tolist(),
            world=None if world is None else world[i].tolist(),
        )
        for i, leg in enumerate(legs)
    }
    return m.FKResponse(feet=feet)


def _ik_points(robot: Robot, req: m.IKRequest) -> tuple[list[str], np.ndarray]:
    """The legs and their hip-frame foot points: given, or those of a body pose."""
    if req.feet_hip is not None:
        feet: Mapping[Any, list[float]] = req.feet_hip
        legs = [leg for leg in LEG_NAMES if leg in feet]
        return legs, np.array([feet[leg] for leg in legs])
    if req.pose is None:
        raise RequestError(["feet_hip"], "give exactly one of feet_hip or pose", None)
    stance = build_stance(robot, req.stance)
    bs = body_state(robot, req.pose, "pose")
    p = feet_hip_from_pose(
        bs.position, euler_to_matrix(bs.euler), stance.feet_world, robot.hip_body[stance.leg_index]
    )
    return [str(leg) for leg in stance.support], p


def outside_limits(robot: Robot, leg: str, q: np.ndarray) -> list[str]:
    """The joints of ``leg`` whose angle ``q (3,)`` lies outside the robot's limits."""
    i = LEG_NAMES.index(leg)
    return [
        f"{leg}.{j}"
        for k, j in enumerate(JOINT_NAMES)
        if not robot.q_min[i, k] <= q[k] <= robot.q_max[i, k]
    ]


def ik(req: m.IKRequest) -> m.IKResponse:
    """Joint angles for hip-frame foot points, or for every support leg at a body pose."""
    robot = resolve_robot(req.robot)
    if (req.feet_hip is None) == (req.pose is None):
        raise RequestError(["feet_hip"], "give exactly one of feet_hip or pose", None)
    legs, p = _ik_points(robot, req)
    idx = [LEG_NAMES.index(leg) for leg in legs]
    sol = leg_ik(p, robot.link_lengths, robot.eta[idx])
    out: dict[str, m.LegIK] = {}
    for i, leg in enumerate(legs):
        ok = bool(sol.reachable[i])
        bad = outside_limits(robot, leg, sol.q[i]) if ok else []
        out[leg] = m.LegIK(
            reachable=ok,
            reason=IK_REASON_TEXT[IKReason(int(sol.reason[i]))],
            q=joint_values(sol.q[i]) if ok else None,
            within_limits=ok and not bad,
            violated_joints=bad,
        )
    return m.IKResponse(legs=out)


def pose_estimate(req: m.PoseEstimateRequest) -> m.PoseEstimateResponse:
    """Body pose from measured joint angles and world feet (Kabsch over ≥ 3 legs)."""
    robot = resolve_robot(req.robot)
    legs = [leg for leg in LEG_NAMES if leg in req.q and leg in req.feet_world]
    missing = sorted(set(req.q) ^ set(req.feet_world))
    if missing:
        raise RequestError(
            ["feet_world"],
            f"q and feet_world must name the same legs; only in one: {missing}",
            missing,
        )
    if len(legs) < 3:
        raise RequestError(["q"], f"at least 3 legs are needed, got {legs}", legs)
    idx = [LEG_NAMES.index(leg) for leg in legs]
    _, q = _q(req.q)
    feet_body = robot.hip_body[idx] + leg_fk(q, robot.link_lengths, robot.eta[idx])
    try:
        p, R, rms = estimate_pose(np.array([req.feet_world[leg] for leg in legs]), feet_body)
    except ValueError as e:
        raise RequestError(["feet_world"], str(e), None) from None
    return m.PoseEstimateResponse(
        position=p.tolist(), euler=matrix_to_euler(R).tolist(), rms_residual_m=rms
    )
