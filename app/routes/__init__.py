"""HTTP routes: one router per resource, all under the one ``/v1`` prefix of
:func:`app.routes.base.v1_router`; the probes and the viewer page at the root."""

from __future__ import annotations

from fastapi import APIRouter

from ..api_models import ApiModels
from . import batch, health, kinematics, meta, plan, simulate, viewer, workspace


def routers(models: ApiModels) -> list[APIRouter]:
    """Every router of the service, for the request models of the registered back-ends."""
    return [
        plan.router(models),
        workspace.router,
        batch.router,
        simulate.router(models),
        kinematics.router,
        meta.router,
        health.router,
        viewer.router,
    ]


__all__ = ["routers"]
