"""POST /v1/workspace and /v1/workspace/ranges."""

from __future__ import annotations

from typing import Annotated

from fastapi import Request, Response
from hexapose_client import models as m

from .. import examples
from ..convert import budget
from ..deps import GateDep, SettingsDep
from ..jobs import ranges_job, workspace_job
from ..responses import POST_COMPUTE
from .base import v1_router
from .running import run_job, run_light

router = v1_router(tags=["workspace"], responses=POST_COMPUTE)


@router.post("/workspace", response_model=m.WorkspaceResponse, response_model_exclude_none=True)
async def workspace(
    request: Request,
    req: Annotated[m.WorkspaceRequest, examples.body(examples.WORKSPACE)],
    settings: SettingsDep,
    gate: GateDep,
) -> Response:
    """Map the feasible posture workspace Q_N over a grid of (ψ, θ, φ) and translations, with the
    binding constraints and (when asked) a PNG slice."""
    g = req.grid
    points = g.yaw.num * g.pitch.num * g.roll.num * g.dx.num * g.dy.num * g.dz.num
    return await run_job(
        request,
        gate,
        workspace_job,
        req.model_dump_json(),
        settings,
        lane="heavy" if points > settings.heavy_grid_points else "light",
        budget_s=budget(req.budget_s, settings),
    )


@router.post("/workspace/ranges", response_model=m.RangesResponse, response_model_exclude_none=True)
async def posture_ranges(
    request: Request,
    req: Annotated[m.RangesRequest, examples.body(examples.RANGES)],
    settings: SettingsDep,
    gate: GateDep,
) -> Response:
    """Each body axis's feasible interval (ψ, θ, φ, x, y, z) around a pose with the other five
    held, each end with the check, leg and joint that bind past it; a pose that is itself
    infeasible answers status `infeasible` with its failures."""
    return await run_light(request, gate, ranges_job, req, settings)
