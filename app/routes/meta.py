"""GET /v1/robots, /v1/robots/{name}, /v1/backends."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, HTTPException
from hexapose_client import models as m

from planners import PRESETS, get_preset
from planners.planning import list_backends

from ..deps import require_api_key
from ..responses import AUTH

router = APIRouter(
    prefix="/v1",
    tags=["meta"],
    dependencies=[Depends(require_api_key)],
    responses=AUTH,
)


@router.get("/robots", response_model=list[m.RobotSummary])
async def robots() -> list[m.RobotSummary]:
    """The built-in robot presets."""
    return [
        m.RobotSummary(name=n, description=get_preset(n).description, mass_kg=get_preset(n).mass)
        for n in sorted(PRESETS)
    ]


@router.get("/robots/{name}", responses={404: {"model": m.ErrorResponse}})
async def robot(name: str) -> dict[str, Any]:
    """A preset's full description (usable as ``robot`` in any request), with its sources."""
    if name not in PRESETS:
        raise HTTPException(404, f"unknown robot {name!r}; presets are {sorted(PRESETS)}")
    return get_preset(name).to_dict()


@router.get("/backends", response_model=list[m.BackendInfo])
async def backends() -> list[m.BackendInfo]:
    """Registered planning back-ends and what each supports."""
    return [
        m.BackendInfo(
            name=i.name,
            summary=i.summary,
            baseline=i.baseline,
            fixed_duration=i.fixed_duration,
            minimal_duration=i.minimal_duration,
            moving_start=i.moving_start,
            paths=list(i.paths),
            jerk_limits=i.jerk_limits,
        )
        for i in list_backends()
    ]
