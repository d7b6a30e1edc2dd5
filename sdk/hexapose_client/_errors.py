"""Errors raised by the hexapose client. One root: :class:`HexaposeError`."""

from __future__ import annotations

from typing import Any

import httpx


class HexaposeError(Exception):
    """Root of every error this client raises."""


class APIConnectionError(HexaposeError):
    """The server could not be reached."""


class APITimeoutError(APIConnectionError):
    """The request timed out."""


class APIStatusError(HexaposeError):
    """The server answered with an error status (4xx or 5xx)."""

    status_code: int = 0

    def __init__(self, message: str, *, response: httpx.Response, body: Any) -> None:
        super().__init__(message)
        self.response = response
        self.status_code = response.status_code
        self.body = body
        self.request_id = response.headers.get("x-request-id")


class BadRequestError(APIStatusError):
    status_code = 400


class AuthenticationError(APIStatusError):
    status_code = 401


class NotFoundError(APIStatusError):
    status_code = 404


class PayloadTooLargeError(APIStatusError):
    status_code = 413


class UnprocessableEntityError(APIStatusError):
    """422: the request was malformed; ``body["detail"]`` names the field and value."""

    status_code = 422


class RateLimitError(APIStatusError):
    status_code = 429


class ServiceUnavailableError(APIStatusError):
    """503: the server is saturated; retried automatically, honouring Retry-After."""

    status_code = 503


class InternalServerError(APIStatusError):
    status_code = 500


_BY_STATUS: dict[int, type[APIStatusError]] = {
    c.status_code: c
    for c in (
        BadRequestError,
        AuthenticationError,
        NotFoundError,
        PayloadTooLargeError,
        UnprocessableEntityError,
        RateLimitError,
        ServiceUnavailableError,
    )
}


def error_for(response: httpx.Response) -> APIStatusError:
    try:
        body: Any = response.json()
    except ValueError:
        body = response.text
    detail = body.get("detail") if isinstance(body, dict) else body
    cls = _BY_STATUS.get(response.status_code)
    if cls is None:
        cls = InternalServerError if response.status_code >= 500 else APIStatusError
    return cls(f"HTTP {response.status_code}: {detail}", response=response, body=body)
