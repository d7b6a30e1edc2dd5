"""The error statuses each operation can return, for its OpenAPI entry (and nothing more)."""

from __future__ import annotations

import json
from typing import Any

from fastapi.responses import JSONResponse
from hexapose_client.models import ErrorResponse

Responses = dict[int | str, dict[str, Any]]

AUTH: Responses = {
    401: {"model": ErrorResponse, "description": "missing or wrong X-API-Key (when one is set)"},
}
BODY: Responses = {
    400: {"model": ErrorResponse, "description": "the body is not text (bytes that are not UTF-8)"},
    413: {"model": ErrorResponse, "description": "request body over the configured size"},
    415: {"model": ErrorResponse, "description": "the body is not application/json"},
    422: {"model": ErrorResponse, "description": "malformed input; names the field and value"},
}
COMPUTE: Responses = {
    503: {"model": ErrorResponse, "description": "saturated; retry after Retry-After seconds"},
}
POST_COMPUTE: Responses = {**AUTH, **BODY, **COMPUTE}  # plan, compare, workspace
POST_DIRECT: Responses = {**AUTH, **BODY}  # kinematics: answered on the event loop


class SafeJSONResponse(JSONResponse):
    """JSON with non-ASCII escaped: a lone surrogate echoed from the input (``"\\ud800"``)
    stays valid JSON instead of failing to encode (a 500)."""

    def render(self, content: Any) -> bytes:
        return json.dumps(
            content, ensure_ascii=True, allow_nan=False, separators=(",", ":")
        ).encode()
