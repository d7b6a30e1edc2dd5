"""POST /v1/plan and /v1/plan/compare."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Response
from fastapi.responses import JSONResponse
from hexapose_client import models as m

from planners.planning import backend_names

from .. import examples
from ..convert import CapExceededError, RequestError
from ..deps import GateDep, MetricsDep, SettingsDep, require_api_key
from ..jobs import JobResult, compare_job, plan_job
from ..responses import POST_COMPUTE

router = APIRouter(
    prefix="/v1/plan",
    tags=["plan"],
    dependencies=[Depends(require_api_key)],
    responses=POST_COMPUTE,
)


def _check_backend(name: str, loc: list[str | int]) -> None:
    if name not in backend_names():
        raise RequestError(loc, f"unknown backend {name!r}; backends are {backend_names()}", name)


def job_response(result: JobResult) -> Response:
    """The job's body as is (serialised by pydantic in the worker; FastAPI's generic encoder
    costs ~20x more on the trajectory's float lists), or its 422. The routes'
    ``response_model`` still documents the schema."""
    if result.errors is not None:
        return JSONResponse({"detail": result.errors}, 422)
    return Response(result.body, media_type="application/json")


@router.post("", response_model=m.PlanResponse, response_model_exclude_none=True)
async def plan_posture(
    req: Annotated[m.PlanRequest, examples.body(examples.PLAN)],
    settings: SettingsDep,
    gate: GateDep,
    metrics: MetricsDep,
) -> Response:
    """Plan a posture transition. 200 with a status for every well-formed request, feasible or
    not; the report names the leg, joint, limit and instant of every failure."""
    _check_backend(req.backend, ["backend"])
    result = await gate.run(plan_job, req.model_dump_json(), settings)
    if result.labels:
        metrics.plans.labels(result.labels["backend"], result.labels["status"]).inc()
    return job_response(result)


@router.post("/compare", response_model=m.CompareResponse)
async def compare(
    req: Annotated[m.CompareRequest, examples.body(examples.COMPARE)],
    settings: SettingsDep,
    gate: GateDep,
) -> Response:
    """One request on several back-ends, with side-by-side metrics."""
    if len(req.backends) > settings.max_compare_backends:
        raise CapExceededError(["backends"], f"at most {settings.max_compare_backends} backends "
                               "(cap max_compare_backends)", req.backends)  # fmt: skip
    for i, name in enumerate(req.backends):
        _check_backend(name, ["backends", i])
    return job_response(await gate.run(compare_job, req.model_dump_json(), settings))
