"""POST /v1/plan and /v1/plan/compare.

Built by :func:`router` from the request models of the back-ends registered at app creation
(:mod:`app.api_models`). No ``from __future__ import annotations`` here: FastAPI reads the
handlers' annotations, which name those models through this closure.
"""

from typing import Annotated

from fastapi import APIRouter, Request, Response
from hexapose_client import models as m

from .. import examples
from ..api_models import ApiModels
from ..convert import CapExceededError, budget
from ..deps import GateDep, MetricsDep, SettingsDep
from ..jobs import compare_job, plan_job
from ..responses import POST_COMPUTE
from ..service import check_backend
from .base import v1_router
from .running import HeldResponse, backend_lane, run_job


def router(models: ApiModels) -> APIRouter:
    r = v1_router("/plan", tags=["plan"], responses=POST_COMPUTE)
    PlanRequest, CompareRequest = models.PlanRequest, models.CompareRequest

    @r.post("", response_model=m.PlanResponse, response_model_exclude_none=True)
    async def plan_posture(
        request: Request,
        req: Annotated[PlanRequest, examples.body(examples.PLAN)],  # type: ignore[valid-type]
        settings: SettingsDep,
        gate: GateDep,
        metrics: MetricsDep,
    ) -> Response:
        """Plan a posture transition. 200 with a status for every well-formed request, feasible
        or not; the report names the leg, joint, limit and instant of every failure."""
        body: m.PlanRequest = req  # the models built for the registered back-ends
        check_backend(body.backend, ["backend"])
        resp = await run_job(
            request,
            gate,
            plan_job,
            body.model_dump_json(),
            settings,
            lane=backend_lane([body.backend], settings),
            budget_s=budget(body.options.budget_s, settings),
        )
        if isinstance(resp, HeldResponse) and resp.labels:
            metrics.plans.labels(resp.labels["backend"], resp.labels["status"]).inc()
        return resp

    @r.post("/compare", response_model=m.CompareResponse)
    async def compare(
        request: Request,
        req: Annotated[CompareRequest, examples.body(examples.COMPARE)],  # type: ignore[valid-type]
        settings: SettingsDep,
        gate: GateDep,
    ) -> Response:
        """One request on several back-ends, with side-by-side metrics."""
        body: m.CompareRequest = req
        if len(body.backends) > settings.max_compare_backends:
            raise CapExceededError(
                ["backends"],
                f"at most {settings.max_compare_backends} backends (cap max_compare_backends)",
                body.backends,
            )
        for i, name in enumerate(body.backends):
            check_backend(name, ["backends", i])
        return await run_job(
            request,
            gate,
            compare_job,
            body.model_dump_json(),
            settings,
            lane=backend_lane(body.backends, settings),
            budget_s=budget(body.options.budget_s, settings),
        )

    return r
