"""The REST API (FastAPI) and the dashboard at ``/``.

==========================================  ==========================================================
``POST /releases``                          a :class:`~cadforge.release.spec.ReleaseSpec` (JSON); 201 + id
``GET /releases``                           every release, newest first
``GET /releases/{id}``                      status, per-level progress, rate, ETA, failures, workers
``POST /releases/{id}/cancel``              cancel a pending or running release
``GET /releases/{id}/files/{path}``         a file of the release folder (nothing outside it)
``GET /healthz``, ``GET /metrics``          health (database, broker) and Prometheus metrics
==========================================  ==========================================================

Mutating routes need an API key (``X-API-Key: KEY`` or ``Authorization: Bearer KEY``) listed in
``CADFORGE_API_KEYS``; keys are compared in constant time. With ``CADFORGE_API_REQUIRE_KEY_FOR_READS``
every route does, except ``/healthz``, the dashboard's page and assets and the OpenAPI document. The key
check, a per-key rate limit of mutating routes (429) and the body size limit (413) run in
:class:`~services.api.limits.RequestGuard` before the body is read.
"""

from __future__ import annotations

import math
import time
from collections.abc import Awaitable, Callable
from typing import Any

from fastapi import FastAPI, Request, Response
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from services.common.broker import redis_client
from services.common.db import engine_for
from services.common.settings import ApiSettings

from .deps import GUARDED, KEYED, UNAUTHORIZED
from .limits import RequestGuard, TokenBuckets
from .metrics import HttpMetrics, make_registry
from .routes import dashboard, files, health, metrics, releases
from .routes.dashboard import STATIC
from .routes.files import safe_release_path

__all__ = ["create_app", "safe_release_path"]


def create_app(settings: ApiSettings | None = None) -> FastAPI:
    settings = settings or ApiSettings()
    from cadforge.templates import all_templates

    all_templates()  # import the families now, not in the first POST /releases
    app = FastAPI(title="cadforge generation service", version="1.0",
                  description="Distributed generation of code-native CAD datasets: releases, progress, files.")
    app.state.settings = settings
    app.state.engine = engine_for(settings.database_url)
    app.state.redis = redis_client(settings.broker_url)
    app.state.metrics = make_registry(app.state.engine, app.state.redis, settings.queue)
    # the guard checks keys and limits before the body is read; the routes' key dependency documents the
    # keys in the OpenAPI schema (and checks them once more)
    app.state.buckets = TokenBuckets(settings.api_rate_per_s, settings.api_rate_burst)
    app.add_middleware(RequestGuard, keys=settings.keys, max_body_bytes=settings.api_max_body_bytes,
                       require_key_for_reads=settings.api_require_key_for_reads, buckets=app.state.buckets)
    app.middleware("http")(_count)
    app.add_exception_handler(RequestValidationError, _validation)  # type: ignore[arg-type]  # narrower than Exception

    reads, read_errors = (KEYED, UNAUTHORIZED) if settings.api_require_key_for_reads else ([], {})
    app.include_router(releases.writes, dependencies=KEYED, responses=GUARDED)
    for router in (releases.reads, files.router, metrics.router):
        app.include_router(router, dependencies=reads, responses=read_errors)
    app.include_router(health.router)
    app.include_router(dashboard.router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    return app


async def _count(request: Request, call_next: Callable[[Request], Awaitable[Response]]) -> Response:
    """Count every request and its latency by method, route template and status."""
    http: HttpMetrics = request.app.state.metrics
    started = time.perf_counter()
    response = await call_next(request)
    route = getattr(request.scope.get("route"), "path", "unmatched")
    http.requests.labels(request.method, route, str(response.status_code)).inc()
    http.latency.labels(request.method, route).observe(time.perf_counter() - started)
    return response


async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
    """422 with the errors (JSON-safe) and a one-line message naming the fields."""
    errors = jsonable_encoder([_plain(err) for err in exc.errors()])
    return JSONResponse({"detail": errors, "message": _message(errors)}, status_code=422)


def _plain(value: Any) -> Any:
    """An error entry with only JSON-safe values (bytes decoded, exceptions as text)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).decode("utf-8", "replace")
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return str(value)


def _message(errors: list[dict[str, Any]]) -> str:
    parts = []
    for err in errors[:5]:
        loc = [str(p) for p in err.get("loc", ()) if p not in ("body", "query", "path", "header")]
        parts.append(f"{'.'.join(loc) or 'body'}: {err.get('msg', 'invalid')}")
    return "; ".join(parts)
