"""POST /v1/kinematics/fk, /v1/kinematics/ik, /v1/pose/estimate."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated

import numpy as np
from fastapi import APIRouter, Depends
from hexapose_client import models as m

from planners import JOINT_NAMES, LEG_NAMES
from planners.kinematics import IK_REASON_TEXT, IKReason, fk, ik
from planners.pose import estimate_pose, feet_hip_from_pose
from planners.rotations import euler_to_matrix, matrix_to_euler

from .. import examples
from ..convert import RequestError, body_state, build_stance, joint_values, resolve_robot
from ..deps import require_api_key
from ..responses import POST_DIRECT

router = APIRouter(
    tags=["kinematics"],
    dependencies=[Depends(require_api_key)],
    responses=POST_DIRECT,
)


def _q(values: Mapping[m.LegName, m.JointValues]) -> tuple[list[str], np.ndarray]:
    legs = [leg for leg in LEG_NAMES if leg in values]
    return legs, np.array([[getattr(values[leg], j) for j in JOINT_NAMES] for leg in legs])  # type: ignore[index]


@router.post("/v1/kinematics/fk", response_model=m.FKResponse, response_model_exclude_none=True)
def forward_kinematics(req: Annotated[m.FKRequest, examples.body(examples.FK)]) -> m.FKResponse:
    """Feet of the given legs in the hip frame, the body frame and (with a pose) the world."""
    robot = resolve_robot(req.robot)
    legs, q = _q(req.q)
    idx = [LEG_NAMES.index(leg) for leg in legs]
    hip = fk(q, robot.link_lengths, robot.eta[idx])
    body = hip + robot.hip_body[idx]
    world = None
    if req.pose is not None:
        bs = body_state(robot, req.pose, "pose")
        world = bs.position + body @ euler_to_matrix(bs.euler).T
    return m.FKResponse(feet={
        leg: m.FootOut(hip=hip[i].tolist(), body=body[i].tolist(),
                       world=None if world is None else world[i].tolist())
        for i, leg in enumerate(legs)
    })  # fmt: skip


@router.post("/v1/kinematics/ik", response_model=m.IKResponse)
def inverse_kinematics(req: Annotated[m.IKRequest, examples.body(examples.IK)]) -> m.IKResponse:
    """Joint angles for hip-frame foot points, or for every support leg at a body pose."""
    robot = resolve_robot(req.robot)
    if (req.feet_hip is None) == (req.pose is None):
        raise RequestError(["feet_hip"], "give exactly one of feet_hip or pose", None)
    legs: list[str]
    if req.feet_hip is not None:
        legs = [leg for leg in LEG_NAMES if leg in req.feet_hip]
        p = np.array([req.feet_hip[leg] for leg in legs])  # type: ignore[index]
    else:
        assert req.pose is not None
        stance = build_stance(robot, req.stance)
        legs = [str(leg) for leg in stance.support]
        bs = body_state(robot, req.pose, "pose")
        p = feet_hip_from_pose(bs.position, euler_to_matrix(bs.euler), stance.feet_world,
                               robot.hip_body[stance.leg_index])  # fmt: skip
    idx = [LEG_NAMES.index(leg) for leg in legs]
    sol = ik(p, robot.link_lengths, robot.eta[idx])
    out: dict[str, m.LegIK] = {}
    for i, leg in enumerate(legs):
        ok = bool(sol.reachable[i])
        bad = [] if not ok else [
            f"{leg}.{j}" for k, j in enumerate(JOINT_NAMES)
            if not robot.q_min[idx[i], k] <= sol.q[i, k] <= robot.q_max[idx[i], k]
        ]  # fmt: skip
        out[leg] = m.LegIK(reachable=ok, reason=IK_REASON_TEXT[IKReason(int(sol.reason[i]))],
                           q=joint_values(sol.q[i]) if ok else None,
                           within_limits=ok and not bad, violated_joints=bad)  # fmt: skip
    return m.IKResponse(legs=out)


@router.post("/v1/pose/estimate", response_model=m.PoseEstimateResponse)
def pose_estimate(
    req: Annotated[m.PoseEstimateRequest, examples.body(examples.POSE_ESTIMATE)],
) -> m.PoseEstimateResponse:
    """Body pose from measured joint angles and world feet (Kabsch over ≥ 3 legs)."""
    robot = resolve_robot(req.robot)
    legs = [leg for leg in LEG_NAMES if leg in req.q and leg in req.feet_world]
    missing = sorted(set(req.q) ^ set(req.feet_world))
    if missing:
        raise RequestError(["feet_world"], f"q and feet_world must name the same legs; "
                           f"only in one: {missing}", missing)  # fmt: skip
    if len(legs) < 3:
        raise RequestError(["q"], f"at least 3 legs are needed, got {legs}", legs)
    idx = [LEG_NAMES.index(leg) for leg in legs]
    _, q = _q(req.q)
    feet_body = robot.hip_body[idx] + fk(q, robot.link_lengths, robot.eta[idx])
    try:
        p, R, rms = estimate_pose(np.array([req.feet_world[leg] for leg in legs]), feet_body)
    except ValueError as e:
        raise RequestError(["feet_world"], str(e), None) from None
    return m.PoseEstimateResponse(position=p.tolist(), euler=matrix_to_euler(R).tolist(),
                                  rms_residual_m=rms)  # fmt: skip
