"""GET /v1/robots, /v1/robots/{name}, POST /v1/robots/import, GET /v1/backends."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Request, Response
from hexapose_client import models as m

from .. import examples, service
from ..deps import GateDep, SettingsDep
from ..jobs import import_robot_job
from ..responses import POST_COMPUTE
from .base import v1_router
from .running import run_light

router = v1_router(tags=["meta"])


@router.get("/robots", response_model=list[m.RobotSummary])
async def robots() -> list[m.RobotSummary]:
    """The built-in robot presets."""
    return service.robots()


@router.post("/robots/import", response_model=m.RobotImportResponse, responses=POST_COMPUTE)
async def import_robot(
    request: Request,
    req: Annotated[m.RobotImportRequest, examples.body(examples.ROBOT_IMPORT)],
    settings: SettingsDep,
    gate: GateDep,
) -> Response:
    """A robot description from its URDF: the six coxa–femur–tibia chains, lengths, mounts,
    each joint's vendor zero and sign, limits and masses; what the URDF does not say is assumed
    and listed in `warnings`. The answer's `robot` works as `robot` in any request."""
    return await run_light(request, gate, import_robot_job, req, settings)


@router.get("/robots/{name}", responses={404: {"model": m.ErrorResponse}})
async def robot(name: str) -> dict[str, Any]:
    """A preset's full description (usable as ``robot`` in any request), with its sources."""
    return service.robot_description(name)


@router.get("/backends", response_model=list[m.BackendInfo])
async def backends() -> list[m.BackendInfo]:
    """Registered planning back-ends, what each supports, and each one's own options."""
    return service.backends()
