"""The one ``/v1`` prefix and the API key's documentation, for every versioned router."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends

from ..deps import api_key_header
from ..responses import AUTH

V1 = "/v1"


def v1_router(prefix: str = "", **kw: Any) -> APIRouter:
    """A router under ``/v1`` (its routes carry the full path, as metrics label them), the API
    key documented once (it is checked by app.main.Guard, before the body is read)."""
    responses = {**AUTH, **kw.pop("responses", {})}
    return APIRouter(
        prefix=V1 + prefix,
        dependencies=[Depends(api_key_header)],
        responses=responses,
        **kw,
    )
