"""POST /v1/workspace."""

from __future__ import annotations

import base64
import time

import numpy as np
from fastapi import APIRouter, Depends
from hexapose_client import models as m

from planners.workspace import GridSpec, map_workspace

from ..convert import (
    CapExceededError,
    RequestError,
    budget,
    build_limits,
    build_stance,
    resolve_robot,
)
from ..deps import GateDep, SettingsDep, require_api_key

router = APIRouter(prefix="/v1", tags=["workspace"], dependencies=[Depends(require_api_key)])


def _axis(a: m.Axis | m.TranslationAxis, loc: str) -> np.ndarray:
    if a.max < a.min:
        raise RequestError(["grid", loc], f"max ({a.max}) < min ({a.min})", a.model_dump())
    return np.linspace(a.min, a.max, a.num)


@router.post("/workspace", response_model=m.WorkspaceResponse, response_model_exclude_none=True)
async def workspace(
    req: m.WorkspaceRequest, settings: SettingsDep, gate: GateDep
) -> m.WorkspaceResponse:
    """Map the feasible posture workspace Q_N over a grid of (ψ, θ, φ) and translations."""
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

    def job() -> m.WorkspaceResponse:
        t0 = time.perf_counter()
        ws = map_workspace(robot, stance, spec, limits, deadline=t0 + b)
        png = None
        if req.png:
            from planners.plot import workspace_slice_png

            png = base64.b64encode(workspace_slice_png(ws, yaw_index=req.png_yaw_index)).decode()
        return m.WorkspaceResponse(
            status="ok" if ws.complete else "budget_exceeded",
            shape=list(spec.shape),
            evaluated_fraction=ws.evaluated_fraction,
            feasible_fraction=ws.feasible_fraction,
            failure_counts=ws.failure_counts(),
            compute_time_s=time.perf_counter() - t0,
            png_base64=png,
        )

    return await gate.run(job)
