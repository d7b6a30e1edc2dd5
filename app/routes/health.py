"""Liveness, readiness and Prometheus metrics."""

from __future__ import annotations

from fastapi import APIRouter, Response
from hexapose_client import models as m
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

import planners
from planners.planning import backend_names, get_backend

from ..deps import GateDep, MetricsDep
from ..responses import SafeJSONResponse

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=m.Health)
async def healthz() -> m.Health:
    """Liveness: the process answers."""
    return m.Health(status="ok", version=planners.__version__)


@router.get("/readyz", response_model=m.Health, responses={503: {"model": m.Health}})
async def readyz(gate: GateDep) -> Response:
    """Readiness: presets load, back-ends import, and there is compute capacity left."""
    try:
        planners.get_preset(planners.DEFAULT_ROBOT)
        for name in backend_names():
            get_backend(name)
    except Exception as e:  # any failure here means "not ready"
        return SafeJSONResponse({"status": f"not ready: {e}", "version": planners.__version__}, 503)
    if gate.full:  # a load balancer should send elsewhere until there is room
        return SafeJSONResponse(
            {
                "status": "not ready: every compute slot and queue place is taken",
                "version": planners.__version__,
            },
            503,
            headers={"Retry-After": "1"},
        )
    return SafeJSONResponse({"status": "ok", "version": planners.__version__})


@router.get(
    "/metrics", response_class=Response, responses={200: {"content": {CONTENT_TYPE_LATEST: {}}}}
)
async def metrics(metrics: MetricsDep, gate: GateDep) -> Response:
    """Prometheus text format."""
    metrics.in_flight.set(gate.in_flight)
    return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)
