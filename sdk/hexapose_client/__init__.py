"""Python client for the hexapose service. Needs only httpx and pydantic.

from hexapose_client import Client, models
with Client("http://127.0.0.1:8000") as c:
    r = c.plan(models.PlanRequest(goal=models.Pose(euler=[0.0, 0.05, -0.08])))
    print(r.status, r.details["T"])
"""

from typing import TYPE_CHECKING

from . import models
from ._errors import (
    APIConnectionError,
    APIStatusError,
    APITimeoutError,
    AuthenticationError,
    BadRequestError,
    HexaposeError,
    InternalServerError,
    NotFoundError,
    PayloadTooLargeError,
    RateLimitError,
    ServiceUnavailableError,
    UnprocessableEntityError,
    UnsupportedMediaTypeError,
)

__all__ = [
    "APIConnectionError",
    "APIStatusError",
    "APITimeoutError",
    "AsyncClient",
    "AuthenticationError",
    "BadRequestError",
    "Client",
    "HexaposeError",
    "InternalServerError",
    "NotFoundError",
    "PayloadTooLargeError",
    "RateLimitError",
    "ServiceUnavailableError",
    "UnprocessableEntityError",
    "UnsupportedMediaTypeError",
    "models",
]
__version__ = "0.1.0"

if TYPE_CHECKING:
    from ._client import AsyncClient, Client


def __getattr__(name: str) -> object:
    # The clients need httpx: loaded on first use, so that code that needs only the models and
    # errors (the service and its workers, the command line in-process) does not import it.
    if name in ("AsyncClient", "Client"):
        from . import _client

        return getattr(_client, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
