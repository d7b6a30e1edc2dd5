"""CPU-heavy jobs as top-level functions of plain data, so that they run in worker processes.

Each takes the validated request as JSON and the settings, calls the service layer
(:mod:`app.service`) and returns a :class:`JobResult`: the response body, or the 422 errors of a
request the core refused (exceptions do not cross the process boundary; values do).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from hexapose_client import models as m
from pydantic import ValidationError

from . import service
from .convert import RequestError, clean_errors, jsonable
from .settings import Settings


@dataclass(frozen=True)
class JobResult:
    body: bytes = b""
    errors: list[dict[str, Any]] | None = None
    labels: dict[str, str] = field(default_factory=dict)  # for metrics


Job = Callable[[str, Settings, float], JobResult]


def _guarded(fn: Job, req_json: str, settings: Settings, arrival: float | None) -> JobResult:
    """``arrival``: the request's ``time.monotonic()`` on arrival (the machine's clock, shared by
    the worker processes), so that its wait in the queue counts against its budget."""
    spent = 0.0 if arrival is None else max(0.0, time.monotonic() - arrival)
    try:
        return fn(req_json, settings, spent)
    except RequestError as e:
        return JobResult(errors=e.errors)
    except ValidationError as e:  # the worker's re-parse can hit limits the route's did not
        return JobResult(errors=jsonable(clean_errors(e.errors())))


def _plan(req_json: str, settings: Settings, spent: float) -> JobResult:
    req = m.PlanRequest.model_validate_json(req_json)
    body, labels = service.plan_body(req, settings, spent)
    return JobResult(body, labels=labels)


def _compare(req_json: str, settings: Settings, spent: float) -> JobResult:
    out = service.compare(m.CompareRequest.model_validate_json(req_json), settings, spent)
    return JobResult(out.model_dump_json().encode())


def _workspace(req_json: str, settings: Settings, spent: float) -> JobResult:
    out = service.workspace(m.WorkspaceRequest.model_validate_json(req_json), settings, spent)
    return JobResult(out.model_dump_json(exclude_none=True).encode())


def _batch(req_json: str, settings: Settings, spent: float) -> JobResult:
    out = service.batch(m.SweepSpec.model_validate_json(req_json), settings, spent)
    return JobResult(out.model_dump_json().encode())


def batch_job(req_json: str, settings: Settings, arrival: float | None = None) -> JobResult:
    return _guarded(_batch, req_json, settings, arrival)


def plan_job(req_json: str, settings: Settings, arrival: float | None = None) -> JobResult:
    return _guarded(_plan, req_json, settings, arrival)


def compare_job(req_json: str, settings: Settings, arrival: float | None = None) -> JobResult:
    return _guarded(_compare, req_json, settings, arrival)


def workspace_job(req_json: str, settings: Settings, arrival: float | None = None) -> JobResult:
    return _guarded(_workspace, req_json, settings, arrival)


def warm_up() -> bool:
    """Run once in each new worker process: every back-end's imports are done (its
    ``warm_up``), so the first plan of each is fast."""
    from planners.planning import warm_up_backends

    warm_up_backends()
    return True
