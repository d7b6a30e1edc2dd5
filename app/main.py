"""The hexapose service: ``uvicorn app.main:app`` or ``hexapose serve``."""

from __future__ import annotations

import hmac
import re
import signal
import threading
import time
import uuid
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.routing import APIRoute
from fastapi_offline import FastAPIOffline
from starlette.types import ASGIApp, Message, Receive, Scope, Send

import planners

from .api_models import build_models
from .compute import ComputeGate, SaturatedError
from .convert import NotFoundError, RequestError, clean_errors, jsonable
from .metrics import Metrics
from .responses import SafeJSONResponse
from .routes import routers
from .settings import Settings, get_settings


class JsonOnly:
    """POST bodies must be JSON: any other (or no) content type gets 415 before parsing."""

    def __init__(self, app: ASGIApp, post_paths: frozenset[str]) -> None:
        self.app, self.post_paths = app, post_paths

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        is_post = scope["type"] == "http" and scope["method"] == "POST"
        if is_post and scope["path"] in self.post_paths:  # elsewhere the router answers 405
            ctype = dict(scope["headers"]).get(b"content-type", b"").split(b";")[0].strip()
            if not (ctype == b"application/json" or ctype.endswith(b"+json")):
                shown = ctype.decode("latin-1")[:64] or "none"
                resp = SafeJSONResponse(
                    {"detail": f"content type {shown!r} is not supported; send application/json"},
                    415,
                )
                await resp(scope, receive, send)
                return
        await self.app(scope, receive, send)


class BodyLimit:
    """Refuse bodies over ``max_bytes`` with 413, by Content-Length or by counting a chunked
    body: the body is read here (at most ``max_bytes`` + one chunk) and replayed to the app, so
    an oversized stream is a 413 before anything parses it."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            await _too_large(self.max_bytes, scope, receive, send)
            return
        chunks: list[bytes] = []
        seen = 0
        while True:
            msg = await receive()
            if msg["type"] != "http.request":  # the client left: let the app see it
                replay: list[Message] = [msg]
                break
            body = msg.get("body", b"")
            seen += len(body)
            if seen > self.max_bytes:
                await _too_large(self.max_bytes, scope, receive, send)
                return
            chunks.append(body)
            if not msg.get("more_body", False):
                replay = [{"type": "http.request", "body": b"".join(chunks), "more_body": False}]
                break

        async def replayed() -> Message:
            return replay.pop(0) if replay else await receive()

        await self.app(scope, replayed, send)


class Guard:
    """Before any parsing: the API key on ``/v1`` (constant-time compare; probes stay open),
    then security headers on every answer — ``nosniff``, ``X-Frame-Options: DENY``, a CSP for
    the docs pages and the viewer that allows only the service itself, ``Cache-Control:
    no-store`` on ``/v1``."""

    DOCS_CSP = (
        b"default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; "
        b"script-src 'self' 'unsafe-inline'; frame-ancestors 'none'"
    )
    # the viewer: only the service's own scripts (no inline script); plotly sets inline styles
    VIEWER_CSP = (
        b"default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; "
        b"script-src 'self'; connect-src 'self'; frame-ancestors 'none'"
    )

    def __init__(self, app: ASGIApp, api_key: bytes | None) -> None:
        self.app, self.api_key = app, api_key

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path: str = scope["path"]
        api = path.startswith("/v1/") or path == "/v1"
        if api and self.api_key is not None:
            given = dict(scope["headers"]).get(b"x-api-key", b"")
            if not hmac.compare_digest(given, self.api_key):
                resp = SafeJSONResponse(
                    {"detail": "missing or wrong X-API-Key"},
                    401,
                    headers={"WWW-Authenticate": "ApiKey"},
                )
                await resp(scope, receive, self._headers(send, api, path))
                return
        await self.app(scope, receive, self._headers(send, api, path))

    def _headers(self, send: Send, api: bool, path: str) -> Send:
        docs = path in ("/docs", "/redoc") or path.startswith("/static-offline-docs")
        viewer = path == "/viewer" or path.startswith("/viewer/")

        async def with_headers(msg: Message) -> None:
            if msg["type"] == "http.response.start":
                h = [(k, v) for k, v in msg.get("headers", []) if k.lower() != b"server"]
                h += [(b"x-content-type-options", b"nosniff"), (b"x-frame-options", b"DENY")]
                if api:
                    h.append((b"cache-control", b"no-store"))
                if docs:
                    h.append((b"content-security-policy", self.DOCS_CSP))
                elif viewer:
                    h.append((b"content-security-policy", self.VIEWER_CSP))
                msg["headers"] = h
            await send(msg)

        return with_headers


_REQUEST_ID = re.compile(rb"^[A-Za-z0-9._:-]{1,64}$")


class Observe:
    """Request id and Prometheus metrics, as a pure ASGI middleware: it passes the response's
    messages through untouched (Starlette's BaseHTTPMiddleware re-streams them, which splits
    headers from body and costs a delayed-ACK stall of ~40 ms per request)."""

    def __init__(self, app: ASGIApp, metrics: Metrics) -> None:
        self.app, self.metrics = app, metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        t0 = time.perf_counter()
        scope.setdefault("state", {})["arrival"] = time.monotonic()  # the budget counts from here
        given = dict(scope["headers"]).get(b"x-request-id", b"")
        rid = given if _REQUEST_ID.match(given) else uuid.uuid4().hex.encode()  # short and plain
        status = 500

        async def send_with_id(msg: Message) -> None:
            nonlocal status
            if msg["type"] == "http.response.start":
                status = msg["status"]
                msg["headers"] = [*msg.get("headers", []), (b"x-request-id", rid)]
            await send(msg)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            route = getattr(scope.get("route"), "path", "unmatched")
            self.metrics.requests.labels(scope["method"], route, str(status)).inc()
            self.metrics.latency.labels(route).observe(time.perf_counter() - t0)


async def _too_large(limit: int, scope: Scope, receive: Receive, send: Send) -> None:
    resp = SafeJSONResponse({"detail": f"request body over the limit of {limit} bytes"}, 413)
    await resp(scope, receive, send)


def _second_signal_stops(gate: ComputeGate) -> None:
    """On a second SIGINT/SIGTERM the server exits without its lifespan shutdown (uvicorn's
    forced exit): stop the workers then, so running jobs are answered 503 and the process does
    not wait for them. The server's own handler still runs."""
    if threading.current_thread() is not threading.main_thread():
        return  # in-process test clients run the app off the main thread: no signals there
    seen = {"n": 0}

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous = signal.getsignal(sig)

        def handler(signum: int, frame: Any, previous: Any = previous) -> None:
            seen["n"] += 1
            if seen["n"] >= 2:
                gate.force_stop()
            if callable(previous):
                previous(signum, frame)

        signal.signal(sig, handler)


def _unique_id(route: APIRoute) -> str:
    return f"{route.tags[0]}-{route.name}" if route.tags else route.name


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        await app.state.gate.warm_up(settings)
        _second_signal_stops(app.state.gate)
        yield
        app.state.gate.shutdown()

    app = FastAPIOffline(
        title="hexapose",
        version=planners.__version__,
        summary="Steady body-posture transitions for six-legged robots",
        description=(
            "Plans joint trajectories that keep the feet planted and stay inside joint position, "
            "speed, acceleration and torque limits, with a feasibility report naming the leg, "
            "joint, limit and instant that fails. SI units and radians."
        ),
        generate_unique_id_function=_unique_id,
        default_response_class=SafeJSONResponse,
        lifespan=lifespan,
        swagger_ui_parameters={"syntaxHighlight": False},
    )
    app.state.settings = settings
    app.state.gate = gate = ComputeGate(
        settings.max_concurrency,
        settings.max_queue,
        settings.retry_after_s,
        settings.compute,
        settings.heavy_concurrency,
        settings.heavy_queue,
    )
    app.state.metrics = metrics = Metrics()
    gate.on_wait = lambda lane, s: metrics.queue_wait.labels(lane).observe(s)
    gate.on_result = metrics.record_cache

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> SafeJSONResponse:
        return SafeJSONResponse({"detail": jsonable(clean_errors(exc.errors()))}, 422)

    @app.exception_handler(RequestError)
    async def request_error(request: Request, exc: RequestError) -> SafeJSONResponse:
        return SafeJSONResponse({"detail": exc.errors}, 422)

    @app.exception_handler(SaturatedError)
    async def saturated(request: Request, exc: SaturatedError) -> SafeJSONResponse:
        metrics.rejected.labels(exc.reason, exc.lane).inc()
        return SafeJSONResponse(
            {"detail": str(exc)},
            503,
            headers={"Retry-After": str(exc.retry_after)},
        )

    @app.exception_handler(NotFoundError)
    async def not_found(request: Request, exc: NotFoundError) -> SafeJSONResponse:
        return SafeJSONResponse({"detail": str(exc)}, 404)

    post_paths = set()
    for router in routers(build_models()):
        app.include_router(router)
        post_paths |= {
            r.path for r in router.routes if isinstance(r, APIRoute) and "POST" in (r.methods or ())
        }
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["content-type", "x-api-key"],
        )
    app.add_middleware(JsonOnly, post_paths=frozenset(post_paths))
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    key = settings.api_key.get_secret_value().encode() if settings.api_key is not None else None
    app.add_middleware(Guard, api_key=key)
    app.add_middleware(Observe, metrics=metrics)
    return app


app = create_app()
