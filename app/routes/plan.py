"""POST /v1/plan and /v1/plan/compare."""

from __future__ import annotations

from fastapi import APIRouter, Depends
from hexapose_client import models as m

from planners.metrics import trajectory_metrics
from planners.planning import PlanningProblem, PlanResult, backend_names, plan

from ..convert import CapExceededError, RequestError, build_problem, jsonable, plan_response
from ..deps import GateDep, MetricsDep, SettingsDep, require_api_key

router = APIRouter(prefix="/v1/plan", tags=["plan"], dependencies=[Depends(require_api_key)])


def _check_backend(name: str, loc: list[str | int]) -> None:
    if name not in backend_names():
        raise RequestError(loc, f"unknown backend {name!r}; backends are {backend_names()}", name)


def _run(problem: PlanningProblem, backend: str) -> PlanResult:
    try:
        return plan(problem, backend)
    except ValueError as e:  # malformed for this back-end (e.g. a moving start)
        raise RequestError(["backend"], f"{backend}: {e}", backend) from None


@router.post("", response_model=m.PlanResponse, response_model_exclude_none=True)
async def plan_posture(
    req: m.PlanRequest, settings: SettingsDep, gate: GateDep, metrics: MetricsDep
) -> m.PlanResponse:
    """Plan a posture transition. 200 with a status for every well-formed request, feasible or
    not; the report names the leg, joint, limit and instant of every failure."""
    _check_backend(req.backend, ["backend"])

    def job() -> m.PlanResponse:
        res = _run(build_problem(req, settings), req.backend)
        return plan_response(res, req.output)

    out = await gate.run(job)
    metrics.plans.labels(out.backend, out.status).inc()
    return out


@router.post("/compare", response_model=m.CompareResponse)
async def compare(req: m.CompareRequest, settings: SettingsDep, gate: GateDep) -> m.CompareResponse:
    """One request on several back-ends, with side-by-side metrics."""
    if len(req.backends) > settings.max_compare_backends:
        raise CapExceededError(["backends"], f"at most {settings.max_compare_backends} backends "
                          "(cap max_compare_backends)", req.backends)  # fmt: skip
    for i, name in enumerate(req.backends):
        _check_backend(name, ["backends", i])

    def job() -> m.CompareResponse:
        problem = build_problem(req, settings)
        rows = []
        for name in req.backends:
            res = _run(problem, name)
            row = {"backend": name, "status": res.status.value, "compute_time_s": res.compute_time,
                   "message": res.message, "duration_s": None, "peak_velocity_ratio": None,
                   "rms_jerk": None, "energy_j": None, "min_stability_margin_m": None}  # fmt: skip
            if res.trajectory is not None:
                mt = trajectory_metrics(problem.robot, problem.stance, res.trajectory,
                                        problem.limits)  # fmt: skip
                row.update(duration_s=mt.duration, peak_velocity_ratio=mt.peak_velocity_ratio,
                           rms_jerk=mt.rms_jerk, energy_j=mt.energy,
                           min_stability_margin_m=mt.min_stability_margin)  # fmt: skip
            rows.append(m.CompareRow.model_validate(jsonable(row)))
        return m.CompareResponse(rows=rows)

    return await gate.run(job)
