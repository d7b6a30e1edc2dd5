"""POST /v1/kinematics/fk, /v1/kinematics/ik, /v1/pose/estimate (HTTP only; app.service)."""

from __future__ import annotations

from typing import Annotated

from hexapose_client import models as m

from .. import examples, service
from ..responses import POST_DIRECT
from .base import v1_router

router = v1_router(tags=["kinematics"], responses=POST_DIRECT)


@router.post("/kinematics/fk", response_model=m.FKResponse, response_model_exclude_none=True)
def forward_kinematics(req: Annotated[m.FKRequest, examples.body(examples.FK)]) -> m.FKResponse:
    """Feet of the given legs in the hip frame, the body frame and (with a pose) the world."""
    return service.fk(req)


@router.post("/kinematics/ik", response_model=m.IKResponse)
def inverse_kinematics(req: Annotated[m.IKRequest, examples.body(examples.IK)]) -> m.IKResponse:
    """Joint angles for hip-frame foot points, or for every support leg at a body pose."""
    return service.ik(req)


@router.post("/pose/estimate", response_model=m.PoseEstimateResponse)
def pose_estimate(
    req: Annotated[m.PoseEstimateRequest, examples.body(examples.POSE_ESTIMATE)],
) -> m.PoseEstimateResponse:
    """Body pose from measured joint angles and world feet (Kabsch over ≥ 3 legs)."""
    return service.pose_estimate(req)
