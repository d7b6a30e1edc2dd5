"""GET /v1/simulator and POST /v1/simulate: whether the physics replay is available, and a plan
replayed.

Built by :func:`router` from the request models of the registered back-ends, like
:mod:`app.routes.plan` (and, like it, without ``from __future__ import annotations``).
"""

from typing import Annotated

from fastapi import APIRouter, Request, Response
from hexapose_client import models as m

from .. import examples, service
from ..api_models import ApiModels
from ..convert import budget
from ..deps import GateDep, SettingsDep
from ..jobs import simulate_job
from ..responses import POST_COMPUTE
from ..service import check_backend
from .base import v1_router
from .running import backend_lane, run_job


def router(models: ApiModels) -> APIRouter:
    r = v1_router(tags=["simulate"])
    SimulateRequest = models.SimulateRequest

    @r.get("/simulator", response_model=m.SimulatorInfo, response_model_exclude_none=True)
    async def simulator() -> m.SimulatorInfo:
        """Whether plans can be replayed here (the ``sim`` extra: MuJoCo), and its version."""
        return service.simulator_info()

    @r.post(
        "/simulate",
        response_model=m.SimulateResponse,
        response_model_exclude_none=True,
        responses=POST_COMPUTE,
    )
    async def simulate(
        request: Request,
        req: Annotated[SimulateRequest, examples.body(examples.SIMULATE)],  # type: ignore[valid-type]
        settings: SettingsDep,
        gate: GateDep,
    ) -> Response:
        """Plan, then replay the plan on a MuJoCo model of the robot (servos, contacts,
        friction): body tracking, peak angular acceleration, residual oscillation, foot slip
        and lift-off, torques against their limits and against the plan's prediction under
        both load-sharing rules. Within the request's budget: a replay that cannot end in time
        is refused before it starts, with why."""
        body: m.SimulateRequest = req  # the model built for the registered back-ends
        check_backend(body.backend, ["backend"])
        return await run_job(
            request,
            gate,
            simulate_job,
            body.model_dump_json(),
            settings,
            lane=backend_lane([body.backend], settings),
            budget_s=budget(body.options.budget_s, settings),
        )

    return r
