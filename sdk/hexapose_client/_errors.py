"""Errors raised by the hexapose client. One root: :class:`HexaposeError`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # annotations only: the errors load without httpx (hexapose_client.__init__)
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


class UnsupportedMediaTypeError(APIStatusError):
    """415: the body was not sent as application/json."""

    status_code = 415


class UnprocessableEntityError(APIStatusError):
    """422: the request was malformed. ``errors`` lists every problem (``loc``, ``msg``,
    ``input``); ``field`` is the first one's location as a dotted path without the leading
    ``body`` (e.g. ``"options.dt"``) and ``value`` the input it refused."""

    status_code = 422

    def __init__(self, message: str, *, response: httpx.Response, body: Any) -> None:
        super().__init__(message, response=response, body=body)
        detail = body.get("detail") if isinstance(body, dict) else None
        self.errors: list[dict[str, Any]] = (
            [e for e in detail if isinstance(e, dict)] if (isinstance(detail, list)) else []
        )
        first = self.errors[0] if self.errors else {}
        loc = [str(x) for x in first.get("loc", [])]
        self.field: str | None = ".".join(loc[1:] if loc[:1] == ["body"] else loc) or None
        self.value: Any = first.get("input")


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
        UnsupportedMediaTypeError,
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
