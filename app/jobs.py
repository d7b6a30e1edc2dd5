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


def _guarded(
    fn: Callable[[str, Settings], JobResult], req_json: str, settings: Settings
) -> JobResult:
    try:
        return fn(req_json, settings)
    except RequestError as e:
        return JobResult(errors=e.errors)
    except ValidationError as e:  # the worker's re-parse can hit limits the route's did not
        return JobResult(errors=jsonable(clean_errors(e.errors())))


def _plan(req_json: str, settings: Settings) -> JobResult:
    t0 = time.perf_counter()
    body, labels = service.plan_body(m.PlanRequest.model_validate_json(req_json), settings, t0)
    return JobResult(body, labels=labels)


def _compare(req_json: str, settings: Settings) -> JobResult:
    t0 = time.perf_counter()
    out = service.compare(m.CompareRequest.model_validate_json(req_json), settings, t0)
    return JobResult(out.model_dump_json().encode())


def _workspace(req_json: str, settings: Settings) -> JobResult:
    t0 = time.perf_counter()
    out = service.workspace(m.WorkspaceRequest.model_validate_json(req_json), settings, t0)
    return JobResult(out.model_dump_json(exclude_none=True).encode())


def plan_job(req_json: str, settings: Settings) -> JobResult:
    return _guarded(_plan, req_json, settings)


def compare_job(req_json: str, settings: Settings) -> JobResult:
    return _guarded(_compare, req_json, settings)


def workspace_job(req_json: str, settings: Settings) -> JobResult:
    return _guarded(_workspace, req_json, settings)


def warm_up() -> bool:
    """Run once in each new worker process: every back-end's imports are done (its
    ``warm_up``), so the first plan of each is fast."""
    from planners.planning import warm_up_backends

    warm_up_backends()
    return True
