"""POST /v1/workspace."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response
from hexapose_client import models as m

from .. import examples
from ..deps import GateDep, SettingsDep, require_api_key
from ..jobs import workspace_job
from ..responses import POST_COMPUTE
from .plan import run_job

router = APIRouter(
    prefix="/v1",
    tags=["workspace"],
    dependencies=[Depends(require_api_key)],
    responses=POST_COMPUTE,
)


@router.post("/workspace", response_model=m.WorkspaceResponse, response_model_exclude_none=True)
async def workspace(
    request: Request,
    req: Annotated[m.WorkspaceRequest, examples.body(examples.WORKSPACE)],
    settings: SettingsDep,
    gate: GateDep,
) -> Response:
    """Map the feasible posture workspace Q_N over a grid of (ψ, θ, φ) and translations, with the
    binding constraints and (when asked) a PNG slice."""
    return await run_job(request, gate, workspace_job, req.model_dump_json(), settings)
