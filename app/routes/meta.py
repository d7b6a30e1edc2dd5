"""GET /v1/robots, /v1/robots/{name}, /v1/backends (HTTP only; app.service)."""

from __future__ import annotations

from typing import Any

from hexapose_client import models as m

from .. import service
from .base import v1_router

router = v1_router(tags=["meta"])


@router.get("/robots", response_model=list[m.RobotSummary])
async def robots() -> list[m.RobotSummary]:
    """The built-in robot presets."""
    return service.robots()


@router.get("/robots/{name}", responses={404: {"model": m.ErrorResponse}})
async def robot(name: str) -> dict[str, Any]:
    """A preset's full description (usable as ``robot`` in any request), with its sources."""
    return service.robot_description(name)


@router.get("/backends", response_model=list[m.BackendInfo])
async def backends() -> list[m.BackendInfo]:
    """Registered planning back-ends, what each supports, and each one's own options."""
    return service.backends()
