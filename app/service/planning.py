"""Planning: one request on one back-end, or on several side by side."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

from hexapose_client import models as m
from pydantic import BaseModel

from planners.metrics import trajectory_metrics
from planners.planning import (
    FieldError,
    PlanningProblem,
    PlanResult,
    SampleCapError,
    UnknownNameError,
    backend_names,
)
from planners.planning import plan as plan_problem
from planners.provenance import effective_options, robot_sha256, sha256_json, versions

from ..convert import (
    RequestError,
    budget,
    build_problem,
    jsonable,
    sample_cap_error,
)
from ..outputs import plan_response
from ..settings import Settings
from .replay import replay_plan, require_simulator


@dataclass(frozen=True)
class PlanOutcome:
    """The API's answer, with the core's result and problem behind it (for figures and files)."""

    response: m.PlanResponse
    result: PlanResult
    problem: PlanningProblem


def check_backend(name: str, loc: list[str | int]) -> None:
    """A registered back-end's name, else a request error on ``loc``."""
    if name not in backend_names():
        raise RequestError(loc, f"unknown backend {name!r}; backends are {backend_names()}", name)


def run(problem: PlanningProblem, backend: str, settings: Settings) -> PlanResult:
    """The core's :func:`~planners.planning.plan`, its refusals as request errors (422)."""
    try:
        return plan_problem(problem, backend)
    except SampleCapError as e:
        raise sample_cap_error(e, settings) from None
    except UnknownNameError as e:  # a back-end registered nowhere
        raise RequestError(list(e.loc), e.msg, backend) from None
    except FieldError as e:  # malformed for this back-end, and the core knows the field
        raise RequestError(list(e.loc), f"{backend}: {e.msg}", backend) from None
    except ValueError as e:  # malformed for this back-end, field unknown to the core
        raise RequestError(["backend"], f"{backend}: {e}", backend) from None


def plan(req: m.PlanRequest, settings: Settings, spent: float = 0.0) -> PlanOutcome:
    """Plan one request with its back-end, with what is left of its budget after ``spent``
    seconds (its wait in the queue)."""
    t0 = time.perf_counter()
    problem = build_problem(req, settings, spent)
    problem_s = time.perf_counter() - t0
    res = run(problem, req.backend, settings)
    resp = plan_response(res, req.output, problem, req.geometry)
    resp.provenance = provenance(req, problem, res, problem_s)
    return PlanOutcome(resp, res, problem)


def provenance(
    req: BaseModel, problem: PlanningProblem, res: PlanResult, problem_s: float
) -> m.Provenance:
    """How this answer was made (docs/api.md, "Provenance")."""
    return m.Provenance(
        versions=versions(),
        robot_sha256=robot_sha256(problem.robot),
        request_sha256=sha256_json(req.model_dump(mode="json")),
        options=jsonable(effective_options(problem, res.backend)),
        verified_on=jsonable(res.details.get("verified_on")),
        timings_s={"problem": problem_s, **res.timings},
    )


def server_timing(timings: dict[str, float]) -> str:
    """An HTTP ``Server-Timing`` header's value: each stage's duration in milliseconds."""
    return ", ".join(f"{name};dur={1e3 * s:.3f}" for name, s in timings.items())


def never_started(backend: str, spent: float, total: float) -> m.PlanResponse:
    return m.PlanResponse(
        backend=backend,
        status="budget_exceeded",
        message=f"never started: the {total:g} s budget was spent waiting ({spent:.3f} s)",
        details={"queue_wait_s": spent},
        compute_time_s=spent,
    )


def plan_body(
    req: m.PlanRequest, settings: Settings, spent: float = 0.0
) -> tuple[bytes, dict[str, str], dict[str, float]]:
    """The JSON body of :func:`plan`, its metric labels and its seconds by stage (for the
    ``Server-Timing`` header: the body's own ``provenance.timings_s`` and its serialisation).
    The budget covers the whole request from its arrival, ``spent`` seconds ago (the queue), to
    its serialisation: past it, the answer is ``budget_exceeded`` without a trajectory."""
    t0 = time.perf_counter() - spent
    total = budget(req.options.budget_s, settings)
    if total - spent <= 0.0:
        resp = never_started(req.backend, spent, total)
        labels = {"backend": req.backend, "status": resp.status}
        return resp.model_dump_json(exclude_none=True).encode(), labels, {"queue": spent}
    out = plan(req, settings, spent)
    resp = out.response
    if spent > 0:
        resp.details["queue_wait_s"] = spent
    t_ser = time.perf_counter()
    body = resp.model_dump_json(exclude_none=True).encode()
    timings = {"queue": spent, **(resp.provenance.timings_s if resp.provenance else {})}
    timings["serialisation"] = time.perf_counter() - t_ser
    elapsed = time.perf_counter() - t0
    if elapsed > total and resp.status != "budget_exceeded":
        resp = m.PlanResponse(
            backend=resp.backend,
            status="budget_exceeded",
            details=resp.details,
            message=f"took {elapsed:.3f} s of a {total:g} s budget (waiting {spent:.3f} s, "
            f"planning {out.result.compute_time:.3f} s, the rest serialising the output)",
            compute_time_s=elapsed,
            provenance=resp.provenance,
        )
        body = resp.model_dump_json(exclude_none=True).encode()
    return body, {"backend": resp.backend, "status": resp.status}, timings


def _row(
    problem: PlanningProblem, name: str, res: PlanResult | None, prov: m.Provenance | None = None
) -> m.CompareRow:
    row: dict[str, Any] = {
        "backend": name,
        "status": "budget_exceeded" if res is None else res.status.value,
        "compute_time_s": 0.0 if res is None else res.compute_time,
        "message": "the compare's budget was spent before this back-end"
        if res is None
        else res.message,
        "duration_s": None,
        "peak_velocity_ratio": None,
        "rms_jerk": None,
        "energy_j": None,
        "min_stability_margin_m": None,
        "provenance": None if prov is None else prov.model_dump(mode="json"),
    }
    if res is not None and res.trajectory is not None:
        mt = trajectory_metrics(problem.robot, problem.stance, res.trajectory, problem.limits)
        row.update(
            duration_s=mt.duration,
            peak_velocity_ratio=mt.peak_velocity_ratio,
            rms_jerk=mt.rms_jerk,
            energy_j=mt.energy,
            min_stability_margin_m=mt.min_stability_margin,
        )
    return m.CompareRow.model_validate(jsonable(row))


def compare(req: m.CompareRequest, settings: Settings, spent: float = 0.0) -> m.CompareResponse:
    """One request on several back-ends: each gets an equal share of what is left of the
    budget, counted from the request's arrival (``spent`` seconds ago: its wait in the queue)."""
    for i, name in enumerate(req.backends):
        check_backend(name, ["backends", i])
    if req.simulate:
        require_simulator()
    deadline = time.perf_counter() - spent + budget(req.options.budget_s, settings)
    t0 = time.perf_counter()
    problem = build_problem(req, settings, spent)
    problem_s = time.perf_counter() - t0
    rows = []
    for i, name in enumerate(req.backends):
        share = (deadline - time.perf_counter()) / (len(req.backends) - i)
        if share <= 0:
            rows.append(_row(problem, name, None))
            continue
        opts = replace(problem.options, budget_s=share)
        res = run(replace(problem, options=opts), name, settings)
        row = _row(problem, name, res, provenance(req, problem, res, problem_s))
        if req.simulate:  # within this back-end's share of the budget
            left = share - res.compute_time
            row.simulation, why = replay_plan(problem, res, req.simulation, left)
            row.message = "; ".join(s for s in (row.message, why) if s)
        rows.append(row)
    return m.CompareResponse(rows=rows)


def simulate(req: m.SimulateRequest, settings: Settings, spent: float = 0.0) -> m.SimulateResponse:
    """Plan the request, then replay the plan on the physics model within what is left of the
    budget, counted from the request's arrival (``spent`` seconds ago)."""
    require_simulator()
    t0 = time.perf_counter() - spent
    total = budget(req.options.budget_s, settings)
    out = plan(req, settings, spent)
    left = total - (time.perf_counter() - t0)
    report, why = replay_plan(out.problem, out.result, req.simulation, left)
    return m.SimulateResponse(plan=out.response, simulation=report, message=why)
