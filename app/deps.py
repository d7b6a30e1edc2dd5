"""Shared dependencies as ``Annotated`` aliases."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Header, Request

from .compute import ComputeGate
from .metrics import Metrics
from .settings import Settings


async def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def get_gate(request: Request) -> ComputeGate:
    gate: ComputeGate = request.app.state.gate
    return gate


async def get_metrics(request: Request) -> Metrics:
    metrics: Metrics = request.app.state.metrics
    return metrics


SettingsDep = Annotated[Settings, Depends(get_settings)]
GateDep = Annotated[ComputeGate, Depends(get_gate)]
MetricsDep = Annotated[Metrics, Depends(get_metrics)]


async def api_key_header(
    x_api_key: Annotated[
        str | None, Header(description="required on /v1 when the server sets HEXAPOSE_API_KEY")
    ] = None,
) -> None:
    """Documents the optional ``X-API-Key`` header on every /v1 operation. It checks nothing:
    the key is checked in one place, before the body is read (app.main.Guard)."""
