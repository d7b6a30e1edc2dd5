"""Sync and async clients for the hexapose service (httpx + pydantic only)."""

from __future__ import annotations

import asyncio
import random
import time
from typing import Any, TypeVar

import httpx
from pydantic import BaseModel, TypeAdapter

from . import models as m
from ._errors import APIConnectionError, APITimeoutError, error_for

T = TypeVar("T", bound=BaseModel)
RETRY_STATUSES = frozenset({429, 503})
DEFAULT_TIMEOUT = 30.0


def _retry_delay(attempt: int, response: httpx.Response | None) -> float:
    """Retry-After (seconds) if the server gave one, else exponential backoff with jitter."""
    if response is not None:
        ra = response.headers.get("retry-after")
        if ra is not None:
            try:
                return min(max(float(ra), 0.0), 60.0)
            except ValueError:
                pass
    return min(0.25 * 2**attempt, 8.0) * (0.5 + random.random() / 2)


def _dump(body: BaseModel | dict[str, Any]) -> Any:
    if isinstance(body, BaseModel):
        return body.model_dump(mode="json", exclude_none=True)
    return body


class _Base:
    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        api_key: str | None = None,
        timeout: float = DEFAULT_TIMEOUT,
        max_retries: int = 2,
    ) -> None:
        self.base_url = base_url.rstrip("/")
        self.max_retries = max_retries
        self.timeout = timeout
        self.headers = {"x-api-key": api_key} if api_key else {}

    def _should_retry(self, attempt: int, response: httpx.Response | None) -> bool:
        if attempt >= self.max_retries:
            return False
        return response is None or response.status_code in RETRY_STATUSES


class Client(_Base):
    """Blocking client. ``with Client(url) as c: c.plan(PlanRequest(goal=Pose(...)))``."""

    def __init__(self, base_url: str = "http://127.0.0.1:8000", **kw: Any) -> None:
        transport = kw.pop("transport", None)
        super().__init__(base_url, **kw)
        self._http = httpx.Client(
            base_url=self.base_url, headers=self.headers, timeout=self.timeout, transport=transport
        )

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    def _request(
        self, method: str, path: str, body: Any = None, timeout: float | None = None
    ) -> httpx.Response:
        attempt = 0
        while True:
            response: httpx.Response | None = None
            try:
                response = self._http.request(
                    method, path, json=body, timeout=timeout or self.timeout
                )
            except httpx.TimeoutException as e:
                if not self._should_retry(attempt, None):
                    raise APITimeoutError(f"{method} {path} timed out") from e
            except httpx.TransportError as e:
                if not self._should_retry(attempt, None):
                    raise APIConnectionError(f"{method} {path}: {e}") from e
            else:
                if response.is_success:
                    return response
                if not self._should_retry(attempt, response):
                    raise error_for(response)
            time.sleep(_retry_delay(attempt, response))
            attempt += 1

    def _call(self, method: str, path: str, out: type[T], body: Any = None, **kw: Any) -> T:
        return out.model_validate(self._request(method, path, body, **kw).json())

    def plan(
        self, request: m.PlanRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.PlanResponse:
        return self._call("POST", "/v1/plan", m.PlanResponse, _dump(request), timeout=timeout)

    def compare(
        self, request: m.CompareRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.CompareResponse:
        return self._call(
            "POST", "/v1/plan/compare", m.CompareResponse, _dump(request), timeout=timeout
        )

    def workspace(
        self, request: m.WorkspaceRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.WorkspaceResponse:
        return self._call(
            "POST", "/v1/workspace", m.WorkspaceResponse, _dump(request), timeout=timeout
        )

    def ranges(
        self, request: m.RangesRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.RangesResponse:
        """Each body axis's feasible interval around a pose, and what binds at each end."""
        return self._call(
            "POST", "/v1/workspace/ranges", m.RangesResponse, _dump(request), timeout=timeout
        )

    def import_robot(
        self, request: m.RobotImportRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.RobotImportResponse:
        """A robot description from a URDF, with what was found and what was assumed."""
        return self._call(
            "POST", "/v1/robots/import", m.RobotImportResponse, _dump(request), timeout=timeout
        )

    def simulate(
        self, request: m.SimulateRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.SimulateResponse:
        """Plan, then replay the plan on the physics model (the service's ``sim`` extra)."""
        return self._call(
            "POST", "/v1/simulate", m.SimulateResponse, _dump(request), timeout=timeout
        )

    def simulator(self) -> m.SimulatorInfo:
        return self._call("GET", "/v1/simulator", m.SimulatorInfo)

    def batch(
        self, request: m.SweepSpec | dict[str, Any], *, timeout: float | None = None
    ) -> m.BatchResponse:
        body = (
            request.model_dump(mode="json", by_alias=True, exclude_none=True)
            if isinstance(request, m.SweepSpec)
            else request
        )
        return self._call("POST", "/v1/batch", m.BatchResponse, body, timeout=timeout)

    def fk(self, request: m.FKRequest | dict[str, Any]) -> m.FKResponse:
        return self._call("POST", "/v1/kinematics/fk", m.FKResponse, _dump(request))

    def ik(self, request: m.IKRequest | dict[str, Any]) -> m.IKResponse:
        return self._call("POST", "/v1/kinematics/ik", m.IKResponse, _dump(request))

    def estimate_pose(
        self, request: m.PoseEstimateRequest | dict[str, Any]
    ) -> m.PoseEstimateResponse:
        return self._call("POST", "/v1/pose/estimate", m.PoseEstimateResponse, _dump(request))

    def robots(self) -> list[m.RobotSummary]:
        return _ROBOTS.validate_python(self._request("GET", "/v1/robots").json())

    def robot(self, name: str) -> dict[str, Any]:
        data: dict[str, Any] = self._request("GET", f"/v1/robots/{name}").json()
        return data

    def backends(self) -> list[m.BackendInfo]:
        return _BACKENDS.validate_python(self._request("GET", "/v1/backends").json())

    def health(self) -> m.Health:
        return self._call("GET", "/healthz", m.Health)


class AsyncClient(_Base):
    """Asynchronous twin of :class:`Client`."""

    def __init__(self, base_url: str = "http://127.0.0.1:8000", **kw: Any) -> None:
        transport = kw.pop("transport", None)
        super().__init__(base_url, **kw)
        self._http = httpx.AsyncClient(
            base_url=self.base_url, headers=self.headers, timeout=self.timeout, transport=transport
        )

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    async def aclose(self) -> None:
        await self._http.aclose()

    async def _request(
        self, method: str, path: str, body: Any = None, timeout: float | None = None
    ) -> httpx.Response:
        attempt = 0
        while True:
            response: httpx.Response | None = None
            try:
                response = await self._http.request(
                    method, path, json=body, timeout=timeout or self.timeout
                )
            except httpx.TimeoutException as e:
                if not self._should_retry(attempt, None):
                    raise APITimeoutError(f"{method} {path} timed out") from e
            except httpx.TransportError as e:
                if not self._should_retry(attempt, None):
                    raise APIConnectionError(f"{method} {path}: {e}") from e
            else:
                if response.is_success:
                    return response
                if not self._should_retry(attempt, response):
                    raise error_for(response)
            await asyncio.sleep(_retry_delay(attempt, response))
            attempt += 1

    async def _call(self, method: str, path: str, out: type[T], body: Any = None, **kw: Any) -> T:
        return out.model_validate((await self._request(method, path, body, **kw)).json())

    async def plan(
        self, request: m.PlanRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.PlanResponse:
        return await self._call("POST", "/v1/plan", m.PlanResponse, _dump(request), timeout=timeout)

    async def compare(
        self, request: m.CompareRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.CompareResponse:
        return await self._call(
            "POST", "/v1/plan/compare", m.CompareResponse, _dump(request), timeout=timeout
        )

    async def workspace(
        self, request: m.WorkspaceRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.WorkspaceResponse:
        return await self._call(
            "POST", "/v1/workspace", m.WorkspaceResponse, _dump(request), timeout=timeout
        )

    async def ranges(
        self, request: m.RangesRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.RangesResponse:
        """Each body axis's feasible interval around a pose, and what binds at each end."""
        return await self._call(
            "POST", "/v1/workspace/ranges", m.RangesResponse, _dump(request), timeout=timeout
        )

    async def import_robot(
        self, request: m.RobotImportRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.RobotImportResponse:
        """A robot description from a URDF, with what was found and what was assumed."""
        return await self._call(
            "POST", "/v1/robots/import", m.RobotImportResponse, _dump(request), timeout=timeout
        )

    async def simulate(
        self, request: m.SimulateRequest | dict[str, Any], *, timeout: float | None = None
    ) -> m.SimulateResponse:
        """Plan, then replay the plan on the physics model (the service's ``sim`` extra)."""
        return await self._call(
            "POST", "/v1/simulate", m.SimulateResponse, _dump(request), timeout=timeout
        )

    async def fk(self, request: m.FKRequest | dict[str, Any]) -> m.FKResponse:
        return await self._call("POST", "/v1/kinematics/fk", m.FKResponse, _dump(request))

    async def ik(self, request: m.IKRequest | dict[str, Any]) -> m.IKResponse:
        return await self._call("POST", "/v1/kinematics/ik", m.IKResponse, _dump(request))

    async def estimate_pose(
        self, request: m.PoseEstimateRequest | dict[str, Any]
    ) -> m.PoseEstimateResponse:
        return await self._call("POST", "/v1/pose/estimate", m.PoseEstimateResponse, _dump(request))

    async def robots(self) -> list[m.RobotSummary]:
        return _ROBOTS.validate_python((await self._request("GET", "/v1/robots")).json())

    async def robot(self, name: str) -> dict[str, Any]:
        data: dict[str, Any] = (await self._request("GET", f"/v1/robots/{name}")).json()
        return data

    async def backends(self) -> list[m.BackendInfo]:
        return _BACKENDS.validate_python((await self._request("GET", "/v1/backends")).json())

    async def health(self) -> m.Health:
        return await self._call("GET", "/healthz", m.Health)


_ROBOTS = TypeAdapter(list[m.RobotSummary])
_BACKENDS = TypeAdapter(list[m.BackendInfo])
