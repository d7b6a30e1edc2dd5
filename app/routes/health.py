"""Liveness, readiness and Prometheus metrics."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from fastapi import APIRouter, Response
from hexapose_client import models as m
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

import planners
from planners.planning import backend_names, get_backend

from ..compute import ComputeGate
from ..deps import GateDep, MetricsDep
from ..responses import SafeJSONResponse

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=m.Health)
async def healthz() -> m.Health:
    """Liveness: the process answers."""
    return m.Health(status="ok", version=planners.__version__)


def _lanes(gate: ComputeGate) -> dict[str, Any]:
    return {name: asdict(lane.state()) for name, lane in gate.lanes.items()}


@router.get("/readyz", response_model=m.Health, responses={503: {"model": m.Health}})
async def readyz(gate: GateDep) -> Response:
    """Readiness: presets load, back-ends import, and the light lane has room (a load balancer
    then sends elsewhere; most requests are light). ``lanes`` gives every lane's capacity, so a
    balancer that routes heavy work can read the heavy lane's too."""
    version = planners.__version__
    try:
        planners.get_preset(planners.DEFAULT_ROBOT)
        for name in backend_names():
            get_backend(name)
    except Exception as e:  # any failure here means "not ready"
        return SafeJSONResponse({"status": f"not ready: {e}", "version": version}, 503)
    lanes = _lanes(gate)
    if gate.full:
        why = "not ready: every light-lane slot and queue place is taken"
        body = {"status": why, "version": version, "lanes": lanes}
        return SafeJSONResponse(body, 503, headers={"Retry-After": "1"})
    return SafeJSONResponse({"status": "ok", "version": version, "lanes": lanes})


@router.get(
    "/metrics", response_class=Response, responses={200: {"content": {CONTENT_TYPE_LATEST: {}}}}
)
async def metrics(metrics: MetricsDep, gate: GateDep) -> Response:
    """Prometheus text format."""
    for name, lane in gate.lanes.items():
        metrics.in_flight.labels(name).set(lane.admitted)
        metrics.queue_length.labels(name).set(lane.waiting)
    return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)
