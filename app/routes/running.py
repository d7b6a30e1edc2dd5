"""Running a job for a request: admission, the client leaving, and holding the admission until
the response's last byte is sent."""

from __future__ import annotations

import asyncio
import contextlib
import time
from typing import Any

from fastapi import Request, Response
from pydantic import BaseModel
from starlette.types import Receive, Scope, Send

from ..compute import ComputeGate, SaturatedError, Ticket
from ..convert import budget
from ..jobs import JobResult, is_heavy
from ..responses import SafeJSONResponse
from ..service.planning import server_timing
from ..settings import Settings

CHUNK = 256 * 1024  # bytes per body message


class HeldResponse(Response):
    """A job's response that keeps the job's admission until its last byte is sent."""

    def __init__(self, result: JobResult, ticket: Ticket) -> None:
        self.ticket, self.labels = ticket, result.labels
        if result.errors is not None:
            body, status = SafeJSONResponse({"detail": result.errors}).body, 422
        else:
            body, status = result.body, 200
        headers = {"Server-Timing": server_timing(result.timings)} if result.timings else None
        super().__init__(body, status_code=status, media_type="application/json", headers=headers)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Send the body in chunks: the server waits for the client to read each one (its write
        flow control applies before every send), so a client that does not read holds this
        request's place, and the body stays here, not in an unbounded transport buffer."""
        try:
            await send(
                {
                    "type": "http.response.start",
                    "status": self.status_code,
                    "headers": self.raw_headers,
                }
            )
            body = memoryview(self.body)
            for start in range(0, max(len(body), 1), CHUNK):
                part = bytes(body[start : start + CHUNK])
                more = start + CHUNK < len(body)
                await send({"type": "http.response.body", "body": part, "more_body": more})
        finally:
            self.ticket.release()


async def _disconnected(request: Request) -> None:
    while (await request.receive())["type"] != "http.disconnect":
        pass


def _retry(request: Request, why: str) -> SafeJSONResponse:
    retry = str(int(request.app.state.settings.retry_after_s))
    return SafeJSONResponse({"detail": why}, 503, headers={"Retry-After": retry})


def backend_lane(names: list[str], settings: Settings) -> str:
    """The lane of a request on these back-ends: ``heavy`` when any of them is (it declares so,
    or the settings name it), else ``light``."""
    return "heavy" if any(is_heavy(n, settings.heavy_backends) for n in names) else "light"


def arrival(request: Request) -> float:
    """The request's ``time.monotonic()`` on arrival (set by app.main.Observe)."""
    t: float = request.scope.get("state", {}).get("arrival", time.monotonic())
    return t


async def run_light(
    request: Request, gate: ComputeGate, fn: Any, req: BaseModel, settings: Settings
) -> Response:
    """:func:`run_job` in the light lane with the default budget: a bounded computation."""
    return await run_job(
        request,
        gate,
        fn,
        req.model_dump_json(),
        settings,
        lane="light",
        budget_s=budget(None, settings),
    )


async def run_job(
    request: Request,
    gate: ComputeGate,
    fn: Any,
    req_json: str,
    settings: Settings,
    *,
    lane: str,
    budget_s: float,
) -> Response:
    """Run a job in ``lane``, answer with its body (serialised by pydantic in the worker:
    FastAPI's generic encoder costs ~20x more on the trajectory's float lists) or its 422. The
    request's budget counts from its arrival: the job gets the arrival time, and the admission
    refuses a request that cannot start within its budget. A client that leaves first cancels
    it: dropped if still queued, ended at its budget if running."""
    t_arrival = arrival(request)
    job = asyncio.ensure_future(
        gate.run_held(fn, req_json, settings, t_arrival, lane=lane, deadline=t_arrival + budget_s)
    )
    gone = asyncio.ensure_future(_disconnected(request))
    try:
        done, _ = await asyncio.wait({job, gone}, return_when=asyncio.FIRST_COMPLETED)
    except asyncio.CancelledError:
        if not gate.stopping:
            raise
        job.cancel()  # the server is being torn down after a forced stop: still answer
        return _retry(request, "the server is shutting down; retry")
    if job not in done:
        job.cancel()
        with contextlib.suppress(asyncio.CancelledError, SaturatedError):
            await job
        # the client left, or the server is stopping (it then ends every connection)
        return _retry(
            request,
            "the request ended before its job: the client left or the server is shutting "
            "down; retry",
        )
    gone.cancel()
    result, ticket = job.result()
    return HeldResponse(result, ticket)
