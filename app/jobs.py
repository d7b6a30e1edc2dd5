"""CPU-heavy jobs as top-level functions of plain data, so that they run in worker processes.

Each takes the validated request as JSON and the settings, calls the service layer
(:mod:`app.service`) and returns a :class:`JobResult`: the response body, or the 422 errors of a
request the core refused (exceptions do not cross the process boundary; values do).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from hexapose_client import models as m
from pydantic import ValidationError

from planners.backends.optimal import CACHE as NLP_CACHE
from planners.backends.optimal import codegen

from . import service
from .convert import RequestError, clean_errors, jsonable
from .settings import Settings


@dataclass(frozen=True)
class JobResult:
    body: bytes = b""
    errors: list[dict[str, Any]] | None = None
    labels: dict[str, str] = field(default_factory=dict)  # for metrics
    cache: dict[str, int] = field(default_factory=dict)  # the worker's NLP cache, for metrics
    timings: dict[str, float] = field(default_factory=dict)  # s by stage: Server-Timing


Job = Callable[[str, Settings, float], JobResult]


def _guarded(fn: Job, req_json: str, settings: Settings, arrival: float | None) -> JobResult:
    """``arrival``: the request's ``time.monotonic()`` on arrival (the machine's clock, shared by
    the worker processes), so that its wait in the queue counts against its budget."""
    spent = 0.0 if arrival is None else max(0.0, time.monotonic() - arrival)
    _configure(settings)
    try:
        out = fn(req_json, settings, spent)
    except RequestError as e:
        out = JobResult(errors=e.errors)
    except ValidationError as e:  # the worker's re-parse can hit limits the route's did not
        out = JobResult(errors=jsonable(clean_errors(e.errors())))
    return replace(out, cache=cache_stats())


def _configure(settings: Settings) -> None:
    """The worker's share of the settings: its NLP cache's bound and its compiled code."""
    NLP_CACHE.configure(settings.nlp_cache_mb * 2**20)
    codegen.configure(
        settings.codegen, settings.codegen_dir, max_bytes=settings.codegen_max_mb * 2**20
    )


def is_heavy(name: str, heavy_backends: list[str]) -> bool:
    """A back-end of the heavy lane: it declares itself heavy, or the settings name it."""
    from planners.planning import get_backend

    return name in heavy_backends or get_backend(name).info.heavy


def cache_stats() -> dict[str, int]:
    """This worker's NLP cache (the optimal back-end's) and its compiled node code
    (``codegen_*``), with the worker's pid."""
    code = {f"codegen_{k}": v for k, v in codegen.stats().items() if isinstance(v, int)}
    return {"worker": os.getpid(), **NLP_CACHE.stats(), **code}


def _plan(req_json: str, settings: Settings, spent: float) -> JobResult:
    req = m.PlanRequest.model_validate_json(req_json)
    body, labels, timings = service.plan_body(req, settings, spent)
    return JobResult(body, labels=labels, timings=timings)


def _compare(req_json: str, settings: Settings, spent: float) -> JobResult:
    out = service.compare(m.CompareRequest.model_validate_json(req_json), settings, spent)
    return JobResult(out.model_dump_json().encode())


def _workspace(req_json: str, settings: Settings, spent: float) -> JobResult:
    out = service.workspace(m.WorkspaceRequest.model_validate_json(req_json), settings, spent)
    return JobResult(out.model_dump_json(exclude_none=True).encode())


def _ranges(req_json: str, settings: Settings, spent: float) -> JobResult:
    out = service.ranges(m.RangesRequest.model_validate_json(req_json))
    return JobResult(out.model_dump_json(exclude_none=True).encode())


def _import_robot(req_json: str, settings: Settings, spent: float) -> JobResult:
    out = service.import_robot(m.RobotImportRequest.model_validate_json(req_json))
    return JobResult(out.model_dump_json().encode())


def import_robot_job(req_json: str, settings: Settings, arrival: float | None = None) -> JobResult:
    return _guarded(_import_robot, req_json, settings, arrival)


def _simulate(req_json: str, settings: Settings, spent: float) -> JobResult:
    out = service.simulate(m.SimulateRequest.model_validate_json(req_json), settings, spent)
    return JobResult(out.model_dump_json(exclude_none=True).encode())


def simulate_job(req_json: str, settings: Settings, arrival: float | None = None) -> JobResult:
    return _guarded(_simulate, req_json, settings, arrival)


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


def ranges_job(req_json: str, settings: Settings, arrival: float | None = None) -> JobResult:
    return _guarded(_ranges, req_json, settings, arrival)


def _lane_backends(lane: str | None, settings: Settings | None) -> list[str] | None:
    """The back-ends of ``lane`` (None: all of them)."""
    from planners.planning import backend_names

    if lane is None:
        return None
    extra = settings.heavy_backends if settings is not None else []
    return [n for n in backend_names() if is_heavy(n, extra) == (lane == "heavy")]


def warm_up(lane: str | None = None, settings: Settings | None = None) -> JobResult:
    """Run once in each new worker process: the back-ends of its lane (all without one) do
    what their first request would otherwise pay for (their ``warm_up``: imports), so the first
    plan of each is fast; the compiled kernels (the joint pass, the verifier's per-leg pass, the
    workspace's grid) are loaded too. Longer warm-ups follow in parts (:func:`warm_up_part`)."""
    from planners import trajectory, verify_legs, workspace
    from planners.planning import warm_up_backends

    if settings is not None:
        _configure(settings)
    warm_up_backends(_lane_backends(lane, settings))
    trajectory.warm_up()  # the compiled joint pass, which every back-end's motion goes through
    verify_legs.warm_up()  # and the verifier's, which every plan ends in
    workspace.warm_up()  # both lanes map workspaces (large grids in the heavy one)
    return JobResult(cache=cache_stats())


def warm_up_parts(lane: str | None, settings: Settings | None) -> list[tuple[str, int]]:
    """The warm-up parts of ``lane``'s back-ends (the optimal back-end's default NLPs, one
    each), for the service to run one job at a time after :func:`warm_up`. Runs in the server:
    counts them without importing anything heavy."""
    from planners.planning import warm_up_parts as parts

    return parts(_lane_backends(lane, settings))


def warm_up_part(name: str, part: int) -> JobResult:
    """One part of back-end ``name``'s warm-up, in a worker."""
    from planners.planning import warm_up_part as run

    run(name, part)
    return JobResult(cache=cache_stats())
