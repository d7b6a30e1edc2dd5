"""POST /v1/plan and /v1/plan/compare."""

from __future__ import annotations

import asyncio
import contextlib
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request, Response
from hexapose_client import models as m
from starlette.types import Receive, Scope, Send

from planners.planning import backend_names

from .. import examples
from ..compute import ComputeGate, SaturatedError, Ticket
from ..convert import CapExceededError, RequestError
from ..deps import GateDep, MetricsDep, SettingsDep, require_api_key
from ..jobs import JobResult, compare_job, plan_job
from ..responses import POST_COMPUTE, SafeJSONResponse

router = APIRouter(
    prefix="/v1/plan",
    tags=["plan"],
    dependencies=[Depends(require_api_key)],
    responses=POST_COMPUTE,
)


def _check_backend(name: str, loc: list[str | int]) -> None:
    if name not in backend_names():
        raise RequestError(loc, f"unknown backend {name!r}; backends are {backend_names()}", name)


CHUNK = 256 * 1024  # bytes per body message


class HeldResponse(Response):
    """A job's response that keeps the job's admission until its last byte is sent."""

    def __init__(self, result: JobResult, ticket: Ticket) -> None:
        self.ticket, self.labels = ticket, result.labels
        if result.errors is not None:
            body, status = SafeJSONResponse({"detail": result.errors}).body, 422
        else:
            body, status = result.body, 200
        super().__init__(body, status_code=status, media_type="application/json")

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Send the body in chunks: the server waits for the client to read each one (its write
        flow control applies before every send), so a client that does not read holds this
        request's place, and the body stays here, not in an unbounded transport buffer."""
        try:
            await send({"type": "http.response.start", "status": self.status_code,
                        "headers": self.raw_headers})  # fmt: skip
            body = memoryview(self.body)
            for start in range(0, max(len(body), 1), CHUNK):
                part = bytes(body[start : start + CHUNK])
                await send({"type": "http.response.body", "body": part,
                            "more_body": start + CHUNK < len(body)})  # fmt: skip
        finally:
            self.ticket.release()


async def _disconnected(request: Request) -> None:
    while (await request.receive())["type"] != "http.disconnect":
        pass


def settings_retry(request: Request) -> int:
    return int(request.app.state.settings.retry_after_s)


async def run_job(request: Request, gate: ComputeGate, fn: Any, *args: Any) -> Response:
    """Run a job, answer with its body (serialised by pydantic in the worker: FastAPI's generic
    encoder costs ~20x more on the trajectory's float lists) or its 422. A client that leaves
    first cancels it: dropped if still queued, ended at its budget if running."""
    job = asyncio.ensure_future(gate.run_held(fn, *args))
    gone = asyncio.ensure_future(_disconnected(request))
    try:
        done, _ = await asyncio.wait({job, gone}, return_when=asyncio.FIRST_COMPLETED)
    except asyncio.CancelledError:
        if not gate.stopping:
            raise
        job.cancel()  # the server is being torn down after a forced stop: still answer
        return SafeJSONResponse({"detail": "the server is shutting down; retry"}, 503,
                                headers={"Retry-After": str(settings_retry(request))})  # fmt: skip
    if job not in done:
        job.cancel()
        with contextlib.suppress(asyncio.CancelledError, SaturatedError):
            await job
        # the client left, or the server is stopping (it then ends every connection)
        return SafeJSONResponse({"detail": "the request ended before its job: the client left "
                                 "or the server is shutting down; retry"}, 503,
                                headers={"Retry-After": str(settings_retry(request))})  # fmt: skip
    gone.cancel()
    result, ticket = job.result()
    return HeldResponse(result, ticket)


@router.post("", response_model=m.PlanResponse, response_model_exclude_none=True)
async def plan_posture(
    request: Request,
    req: Annotated[m.PlanRequest, examples.body(examples.PLAN)],
    settings: SettingsDep,
    gate: GateDep,
    metrics: MetricsDep,
) -> Response:
    """Plan a posture transition. 200 with a status for every well-formed request, feasible or
    not; the report names the leg, joint, limit and instant of every failure."""
    _check_backend(req.backend, ["backend"])
    resp = await run_job(request, gate, plan_job, req.model_dump_json(), settings)
    if isinstance(resp, HeldResponse) and resp.labels:
        metrics.plans.labels(resp.labels["backend"], resp.labels["status"]).inc()
    return resp


@router.post("/compare", response_model=m.CompareResponse)
async def compare(
    request: Request,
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
    return await run_job(request, gate, compare_job, req.model_dump_json(), settings)
