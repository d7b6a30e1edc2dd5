"""POST /v1/batch."""

from __future__ import annotations

from typing import Annotated

from fastapi import Body, Request, Response
from hexapose_client import models as m

from ..convert import budget
from ..deps import GateDep, SettingsDep
from ..jobs import batch_job
from ..responses import POST_COMPUTE
from .base import v1_router
from .running import run_job

router = v1_router(tags=["batch"], responses=POST_COMPUTE)
EXAMPLE = {
    "robots": [{"preset": "phantomx", "vary": {"femur": [0.06, 0.065]}}],
    "goals": {"list": [[0.05, 0.07, -0.1]]},
    "backends": ["quintic", "toppra"],
    "compute": ["plan", "workspace"],
}


@router.post("/batch", response_model=m.BatchResponse)
async def batch(
    request: Request,
    req: Annotated[
        m.SweepSpec,
        Body(
            openapi_examples={
                "sweep": {
                    "summary": "two femurs, two back-ends, and each one's workspace",
                    "value": EXAMPLE,
                }
            }
        ),
    ],
    settings: SettingsDep,
    gate: GateDep,
) -> Response:
    """A small sweep (docs/sweeps.md): every item's row, on the same code as ``hexapose sweep``,
    capped at ``max_batch_items`` items (larger ones: the CLI on a cluster). Runs in the heavy
    lane."""
    return await run_job(
        request,
        gate,
        batch_job,
        req.model_dump_json(by_alias=True),
        settings,
        lane="heavy",
        budget_s=budget(req.options.get("budget_s"), settings),
    )
