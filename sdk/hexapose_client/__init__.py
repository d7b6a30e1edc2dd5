"""Python client for the hexapose service. Needs only httpx and pydantic.

from hexapose_client import Client, models
with Client("http://127.0.0.1:8000") as c:
    r = c.plan(models.PlanRequest(goal=models.Pose(euler=[0.0, 0.05, -0.08])))
    print(r.status, r.details["T"])
"""

from . import models
from ._client import AsyncClient, Client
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
