"""CPU-heavy jobs as top-level functions of plain data, so that they run in worker processes.

Each takes the validated request as JSON and the settings, and returns a :class:`JobResult`:
the response body, or the 422 errors of a request the core refused (exceptions do not cross
the process boundary; values do).
"""

from __future__ import annotations

import base64
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from hexapose_client import models as m
from pydantic import ValidationError

from planners.metrics import trajectory_metrics
from planners.planning import FieldError, PlanningProblem, PlanResult, SampleCapError, plan
from planners.workspace import GridSpec, map_workspace

from .convert import (
    CapExceededError,
    RequestError,
    budget,
    build_limits,
    build_problem,
    build_stance,
    clean_errors,
    jsonable,
    plan_response,
    resolve_robot,
    sample_cap_error,
)
from .settings import Settings


@dataclass(frozen=True)
class JobResult:
    body: bytes = b""
    errors: list[dict[str, Any]] | None = None
    labels: dict[str, str] = field(default_factory=dict)  # for metrics


def _guarded(fn: Any, req_json: str, settings: Settings) -> JobResult:
    try:
        result: JobResult = fn(req_json, settings)
    except RequestError as e:
        return JobResult(errors=e.errors)
    except ValidationError as e:  # the worker's re-parse can hit limits the route's did not
        return JobResult(errors=jsonable(clean_errors(e.errors())))
    return result


def _run(problem: PlanningProblem, backend: str, settings: Settings) -> PlanResult:
    try:
        return plan(problem, backend)
    except SampleCapError as e:
        raise sample_cap_error(e, settings) from None
    except FieldError as e:  # malformed for this back-end, and the core knows the field
        raise RequestError(list(e.loc), f"{backend}: {e.msg}", backend) from None
    except ValueError as e:  # malformed for this back-end (e.g. a moving start)
        raise RequestError(["backend"], f"{backend}: {e}", backend) from None


def _plan(req_json: str, settings: Settings) -> JobResult:
    t0 = time.perf_counter()
    req = m.PlanRequest.model_validate_json(req_json)
    problem = build_problem(req, settings)
    res = _run(problem, req.backend, settings)
    out = plan_response(res, req.output, problem)
    body = out.model_dump_json(exclude_none=True).encode()
    spent = time.perf_counter() - t0
    if spent > problem.options.budget_s and out.status != "budget_exceeded":
        # the budget covers the whole request, serialisation included; no trajectory then
        out = m.PlanResponse(
            backend=out.backend, status="budget_exceeded", details=out.details,
            message=f"took {spent:.3f} s of a {problem.options.budget_s:g} s budget "
            f"(planning {res.compute_time:.3f} s, the rest serialising the output)",
            compute_time_s=spent,
        )  # fmt: skip
        body = out.model_dump_json(exclude_none=True).encode()
    return JobResult(body, labels={"backend": out.backend, "status": out.status})


def _compare(req_json: str, settings: Settings) -> JobResult:
    t0 = time.perf_counter()
    req = m.CompareRequest.model_validate_json(req_json)
    problem = build_problem(req, settings)
    deadline = t0 + problem.options.budget_s
    rows = []
    for i, name in enumerate(req.backends):
        # the budget covers the whole compare: each back-end gets an equal share of what is left
        share = (deadline - time.perf_counter()) / (len(req.backends) - i)
        if share <= 0:
            rows.append(m.CompareRow(
                backend=name, status="budget_exceeded", duration_s=None,
                peak_velocity_ratio=None, rms_jerk=None, energy_j=None,
                min_stability_margin_m=None, compute_time_s=0.0,
                message="the compare's budget was spent before this back-end",
            ))  # fmt: skip
            continue
        opts = replace(problem.options, budget_s=share)
        res = _run(replace(problem, options=opts), name, settings)
        row: dict[str, Any] = {
            "backend": name, "status": res.status.value, "compute_time_s": res.compute_time,
            "message": res.message, "duration_s": None, "peak_velocity_ratio": None,
            "rms_jerk": None, "energy_j": None, "min_stability_margin_m": None,
        }  # fmt: skip
        if res.trajectory is not None:
            mt = trajectory_metrics(problem.robot, problem.stance, res.trajectory, problem.limits)
            row.update(duration_s=mt.duration, peak_velocity_ratio=mt.peak_velocity_ratio,
                       rms_jerk=mt.rms_jerk, energy_j=mt.energy,
                       min_stability_margin_m=mt.min_stability_margin)  # fmt: skip
        rows.append(m.CompareRow.model_validate(jsonable(row)))
    return JobResult(m.CompareResponse(rows=rows).model_dump_json().encode())


def _axis(a: m.Axis | m.TranslationAxis, loc: str) -> np.ndarray:
    if a.max < a.min:
        raise RequestError(["grid", loc], f"max ({a.max}) < min ({a.min})", a.model_dump())
    return np.linspace(a.min, a.max, a.num)


def _workspace(req_json: str, settings: Settings) -> JobResult:
    t0 = time.perf_counter()
    req = m.WorkspaceRequest.model_validate_json(req_json)
    g = req.grid
    n = g.yaw.num * g.pitch.num * g.roll.num * g.dx.num * g.dy.num * g.dz.num
    if n > settings.max_grid_points:
        raise CapExceededError(["grid"], f"{n} grid points exceed the cap max_grid_points = "
                               f"{settings.max_grid_points}", n)  # fmt: skip
    if req.png_yaw_index is not None and req.png_yaw_index >= g.yaw.num:
        raise RequestError(["png_yaw_index"], f"must be < grid.yaw.num = {g.yaw.num}",
                           req.png_yaw_index)  # fmt: skip
    b = budget(req.budget_s, settings)
    robot = resolve_robot(req.robot)
    stance = build_stance(robot, req.stance)
    limits = build_limits(robot, req.limits)
    spec = GridSpec(
        yaw=_axis(g.yaw, "yaw"), pitch=_axis(g.pitch, "pitch"), roll=_axis(g.roll, "roll"),
        dx=_axis(g.dx, "dx"), dy=_axis(g.dy, "dy"), dz=_axis(g.dz, "dz"),
        base_position=None if req.base_position is None else np.array(req.base_position),
    )  # fmt: skip
    ws = map_workspace(robot, stance, spec, limits, deadline=t0 + b)
    png = None
    if req.png:
        from planners.plot import workspace_slice_png

        png = base64.b64encode(workspace_slice_png(ws, yaw_index=req.png_yaw_index)).decode()
    out = m.WorkspaceResponse(
        status="ok" if ws.complete else "budget_exceeded",
        shape=list(spec.shape),
        evaluated_fraction=ws.evaluated_fraction,
        feasible_fraction=ws.feasible_fraction,
        failure_counts=ws.failure_counts(),
        compute_time_s=time.perf_counter() - t0,
        png_base64=png,
        mask_bits_base64=(
            base64.b64encode(np.packbits(ws.mask.ravel()).tobytes()).decode() if req.mask else None
        ),
    )
    return JobResult(out.model_dump_json(exclude_none=True).encode())


def plan_job(req_json: str, settings: Settings) -> JobResult:
    return _guarded(_plan, req_json, settings)


def compare_job(req_json: str, settings: Settings) -> JobResult:
    return _guarded(_compare, req_json, settings)


def workspace_job(req_json: str, settings: Settings) -> JobResult:
    return _guarded(_workspace, req_json, settings)


def warm_up() -> bool:
    """Run once in each new worker process: imports are done, the first plan is fast."""
    import planners.backends.quintic
    import planners.backends.ruckig  # noqa: F401
    from planners.backends import optimal, toppra

    toppra._toppra()  # toppra imports matplotlib at import: pay it here, not in a request
    optimal._casadi()  # casadi's import, 0.16 s; the NLPs are built by their first request
    return True
