"""The posture workspace Q_N on a grid of poses, with its binding constraints."""

from __future__ import annotations

import base64
import time

import numpy as np
from hexapose_client import models as m

from planners.workspace import GridSpec, map_workspace
from planners.workspace.ranges import Binding, binding_of, default_spans, posture_ranges

from ..convert import (
    CapExceededError,
    RequestError,
    body_state,
    budget,
    build_limits,
    build_stance,
    resolve_robot,
)
from ..settings import Settings


def _axis(a: m.Axis | m.TranslationAxis, loc: str) -> np.ndarray:
    if a.max < a.min:
        raise RequestError(["grid", loc], f"max ({a.max}) < min ({a.min})", a.model_dump())
    return np.linspace(a.min, a.max, a.num)


def grid_spec(req: m.WorkspaceRequest, settings: Settings) -> GridSpec:
    """The request's grid, refused over ``max_grid_points``."""
    g = req.grid
    n = g.yaw.num * g.pitch.num * g.roll.num * g.dx.num * g.dy.num * g.dz.num
    if n > settings.max_grid_points:
        raise CapExceededError(
            ["grid"],
            f"{n} grid points exceed the cap max_grid_points = {settings.max_grid_points}",
            n,
        )
    if req.png_yaw_index is not None and req.png_yaw_index >= g.yaw.num:
        raise RequestError(
            ["png_yaw_index"], f"must be < grid.yaw.num = {g.yaw.num}", req.png_yaw_index
        )
    return GridSpec(
        yaw=_axis(g.yaw, "yaw"),
        pitch=_axis(g.pitch, "pitch"),
        roll=_axis(g.roll, "roll"),
        dx=_axis(g.dx, "dx"),
        dy=_axis(g.dy, "dy"),
        dz=_axis(g.dz, "dz"),
        base_position=None if req.base_position is None else np.array(req.base_position),
    )


def workspace(
    req: m.WorkspaceRequest, settings: Settings, spent: float = 0.0
) -> m.WorkspaceResponse:
    """Map Q_N over the request's grid within its budget, counted from the request's arrival
    (``spent`` seconds ago): a partial map past it, marked ``budget_exceeded``."""
    t0 = time.perf_counter() - spent
    spec = grid_spec(req, settings)
    b = budget(req.budget_s, settings)
    robot = resolve_robot(req.robot)
    stance = build_stance(robot, req.stance)
    limits = build_limits(robot, req.limits)
    ws = map_workspace(robot, stance, spec, limits, deadline=t0 + b)
    png = None
    if req.png:
        from planners.plot import workspace_slice_png

        png = base64.b64encode(workspace_slice_png(ws, yaw_index=req.png_yaw_index)).decode()
    mask = None
    if req.mask:
        mask = base64.b64encode(np.packbits(ws.mask.ravel()).tobytes()).decode()
    return m.WorkspaceResponse(
        status="ok" if ws.complete else "budget_exceeded",
        shape=list(spec.shape),
        evaluated_fraction=ws.evaluated_fraction,
        feasible_fraction=ws.feasible_fraction,
        failure_counts=ws.failure_counts(),
        compute_time_s=time.perf_counter() - t0,
        png_base64=png,
        mask_bits_base64=mask,
    )


RANGES_TOL = 1e-9  # rad or m: how close each end is to its boundary


def _binding(b: Binding | None) -> m.Binding | None:
    if b is None:
        return None
    return m.Binding(check=b.check, leg=b.leg, joint=b.joint, failures=list(b.failures))  # type: ignore[arg-type]


def ranges(req: m.RangesRequest) -> m.RangesResponse:
    """Each body axis's feasible interval around the request's pose, the others held; the pose
    infeasible → status ``infeasible`` with its failures."""
    t0 = time.perf_counter()
    robot = resolve_robot(req.robot)
    stance = build_stance(robot, req.stance)
    limits = build_limits(robot, req.limits)
    bs = body_state(robot, req.pose, "pose")
    spans = default_spans(robot)
    spans[:3] = req.angle_span
    if req.shift_span is not None:
        spans[3:] = req.shift_span
    res = posture_ranges(robot, stance, bs.position, bs.euler, limits, spans=spans, tol=RANGES_TOL)
    axes = None
    if res.feasible:
        axes = {
            r.axis: m.AxisRange(
                value=r.value,
                min=r.low,
                max=r.high,
                unit="rad" if k < 3 else "m",
                min_binding=_binding(r.low_binding),
                max_binding=_binding(r.high_binding),
            )
            for k, r in enumerate(res.ranges)
        }
    first = None
    if not res.feasible:
        first = _binding(binding_of(res.failures))
    return m.RangesResponse(
        status="ok" if res.feasible else "infeasible",
        position=bs.position.tolist(),
        euler=bs.euler.tolist(),
        ranges=axes,  # type: ignore[arg-type]
        failures=list(res.failures),
        binding=first,
        tolerance=RANGES_TOL,
        compute_time_s=time.perf_counter() - t0,
    )
