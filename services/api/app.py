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

import logging
import math
import mimetypes
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Annotated, Any, Optional

from fastapi import Depends, FastAPI, HTTPException, Query, Request, Response
from fastapi import Path as PathParam
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer
from fastapi.staticfiles import StaticFiles
from sqlalchemy import text

from cadforge.geometry.views import VIEW_NAMES
from cadforge.release.layout import STAGING_DIR
from services.common import store
from services.common.broker import redis_client
from services.common.db import engine_for
from services.common.settings import ApiSettings

from .limits import KEY_REQUIRED, RequestGuard, TokenBuckets, key_matches
from .metrics import make_registry
from .schemas import (
    Health,
    LevelProgress,
    RecentSample,
    ReleaseCreated,
    ReleaseDetail,
    ReleaseList,
    ReleaseRequest,
    ReleaseSummary,
    ThroughputPoint,
)

log = logging.getLogger("cadforge.api")
STATIC = Path(__file__).parent / "static"
ISO_VIEW = next(v for v in VIEW_NAMES if "iso" in v)
MAX_ID = 2**63 - 1
ReleaseId = Annotated[int, PathParam(ge=1, le=MAX_ID, description="release id")]

_api_key = APIKeyHeader(name="X-API-Key", auto_error=False, description="an API key of CADFORGE_API_KEYS")
_bearer = HTTPBearer(auto_error=False, description="an API key of CADFORGE_API_KEYS as a bearer token")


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


def _message(errors: list[dict]) -> str:
    parts = []
    for err in errors[:5]:
        loc = [str(p) for p in err.get("loc", ()) if p not in ("body", "query", "path", "header")]
        parts.append(f"{'.'.join(loc) or 'body'}: {err.get('msg', 'invalid')}")
    return "; ".join(parts)


def create_app(settings: ApiSettings | None = None) -> FastAPI:
    settings = settings or ApiSettings()
    from cadforge.templates import all_templates

    all_templates()  # import the families now, not in the first POST /releases
    engine = engine_for(settings.database_url)
    redis = redis_client(settings.broker_url)
    registry, requests_total, latency = make_registry(engine, redis, settings.queue)
    storage = Path(settings.storage)

    app = FastAPI(title="cadforge generation service", version="1.0",
                  description="Distributed generation of code-native CAD datasets: releases, progress, files.")
    app.state.settings = settings
    app.state.engine = engine

    def require_key(key: Annotated[Optional[str], Depends(_api_key)] = None,
                    bearer: Annotated[Optional[HTTPAuthorizationCredentials], Depends(_bearer)] = None) -> None:
        given = key or (bearer.credentials if bearer else None)
        if not key_matches(given, settings.keys):
            raise HTTPException(401, KEY_REQUIRED, headers={"WWW-Authenticate": "Bearer"})

    # the guard checks keys and limits before the body is read; the dependencies document the keys in the
    # OpenAPI schema (and check them once more)
    app.state.buckets = TokenBuckets(settings.api_rate_per_s, settings.api_rate_burst)
    app.add_middleware(RequestGuard, keys=settings.keys, max_body_bytes=settings.api_max_body_bytes,
                       require_key_for_reads=settings.api_require_key_for_reads, buckets=app.state.buckets)
    keyed = [Depends(require_key)]
    reads = keyed if settings.api_require_key_for_reads else []
    unauthorized = {401: {"description": "missing or wrong API key"}}
    guarded = {**unauthorized, 413: {"description": "body over CADFORGE_API_MAX_BODY_BYTES"},
               429: {"description": "rate limit of the key (or address); see Retry-After"}}
    read_errors = unauthorized if reads else {}

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError):
        errors = jsonable_encoder([_plain(err) for err in exc.errors()])
        return JSONResponse({"detail": errors, "message": _message(errors)}, status_code=422)

    @app.middleware("http")
    async def _count(request: Request, call_next):
        started = time.perf_counter()
        response = await call_next(request)
        route = getattr(request.scope.get("route"), "path", "unmatched")
        requests_total.labels(request.method, route, str(response.status_code)).inc()
        latency.labels(request.method, route).observe(time.perf_counter() - started)
        return response

    # releases -----------------------------------------------------------------------------------
    @app.post("/releases", status_code=201, response_model=ReleaseCreated, dependencies=keyed,
              responses={**guarded, 422: {"description": "invalid spec; the message names the field"}})
    def create(body: ReleaseRequest, response: Response) -> ReleaseCreated:
        """Create a release from its spec; the scheduler starts it."""
        if body.samples > settings.max_samples:
            raise RequestValidationError([{"type": "less_than_equal", "loc": ("body", "samples"),
                                           "msg": f"Input should be less than or equal to {settings.max_samples} "
                                                  "(the service's cap)", "input": body.samples,
                                           "ctx": {"le": settings.max_samples}}])
        with engine.begin() as conn:
            rid = store.create_release(conn, body.to_spec())
        response.headers["Location"] = f"/releases/{rid}"
        return ReleaseCreated(id=rid, status="pending", url=f"/releases/{rid}")

    @app.get("/releases", response_model=ReleaseList, dependencies=reads, responses=read_errors)
    def list_releases(limit: Annotated[int, Query(ge=1, le=1000)] = 100,
                      status: Annotated[Optional[str], Query(pattern=r"^[a-z]{1,20}$")] = None) -> ReleaseList:
        """Releases, newest first."""
        with engine.connect() as conn:
            rows = conn.execute(text(
                "SELECT r.id, r.name, r.status, r.samples, r.created_at, r.started_at, r.completed_at, "
                "  coalesce((SELECT sum(accepted) FROM quotas q WHERE q.release_id = r.id), 0) AS accepted "
                "FROM releases r WHERE (CAST(:st AS text) IS NULL OR r.status = :st) ORDER BY r.id DESC LIMIT :n"),
                {"st": status, "n": limit}).mappings().all()
        return ReleaseList(releases=[ReleaseSummary(**{**r, "accepted": int(r["accepted"])}) for r in rows])

    @app.get("/releases/{release_id}", response_model=ReleaseDetail, dependencies=reads,
             responses={**read_errors, 404: {"description": "no such release"}})
    def detail(release_id: ReleaseId) -> ReleaseDetail:
        """Status, per-level progress, rate, ETA, failures by reason, active workers, throughput, recent samples."""
        with engine.connect() as conn:
            return ReleaseDetail(**release_detail(conn, release_id, settings.rate_window_s))

    @app.post("/releases/{release_id}/cancel", response_model=ReleaseSummary, dependencies=keyed,
              responses={**guarded, 404: {"description": "no such release"},
                         409: {"description": "the release is finished"}})
    def cancel(release_id: ReleaseId) -> ReleaseSummary:
        """Cancel a pending or running release (queued tasks are dropped; workers finish what they run)."""
        with engine.begin() as conn:
            _release_or_404(conn, release_id)
            if store.cancel_release(conn, release_id) is None:
                status = store.get_release(conn, release_id)["status"]
                raise HTTPException(409, f"release {release_id} is {status}; only pending or running releases "
                                         "can be cancelled")
        with engine.connect() as conn:
            d = release_detail(conn, release_id, settings.rate_window_s)
        return ReleaseSummary(**{k: d[k] for k in ReleaseSummary.model_fields})

    @app.get("/releases/{release_id}/files/{path:path}", response_class=FileResponse, dependencies=reads,
             responses={**read_errors, 404: {"description": "no such file"}})
    def release_file(release_id: ReleaseId, path: str):
        """A file of the release folder; anything outside it (or hidden, or partial) is 404."""
        with engine.connect() as conn:
            release = _release_or_404(conn, release_id)
        target = safe_release_path(store.release_dir(storage, release["root"]), path)
        if target is None:
            raise HTTPException(404, "no such file in this release")
        media = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        return FileResponse(target, media_type=media)

    # service --------------------------------------------------------------------------------------
    @app.get("/healthz", response_model=Health, responses={503: {"description": "the database is unreachable"}})
    def healthz(response: Response) -> Health:
        """200 while the database answers (the broker's state is reported alongside)."""
        database = broker = False
        try:
            with engine.connect() as conn:
                database = conn.execute(text("SELECT 1")).scalar() == 1
        except Exception as exc:
            log.warning("healthz: database: %s", exc)
        try:
            broker = bool(redis.ping())
        except Exception as exc:
            log.warning("healthz: broker: %s", exc)
        if not database:
            response.status_code = 503
        return Health(status="ok" if database and broker else "degraded" if database else "down",
                      database=database, broker=broker)

    @app.get("/metrics", response_class=Response, dependencies=reads,
             responses={**read_errors, 200: {"content": {"text/plain": {}}}})
    def metrics() -> Response:
        """Prometheus metrics."""
        from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

        return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def dashboard() -> HTMLResponse:
        return HTMLResponse((STATIC / "index.html").read_text(encoding="utf-8"))

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    return app


def _release_or_404(conn, release_id: int) -> dict:
    try:
        return store.get_release(conn, release_id)
    except store.ReleaseNotFound:
        raise HTTPException(404, f"no release {release_id}") from None


def safe_release_path(root: Path, path: str) -> Path | None:
    """``root/path`` if it is a regular file inside ``root`` (no traversal, no hidden parts, no escaping link)."""
    if not path or "\x00" in path or "\\" in path or path.startswith("/"):
        return None
    parts = path.split("/")
    if any(p in ("", ".", "..") or p.startswith(".") for p in parts):
        return None  # also hides .staging (partial folders) and .cadforge
    try:
        base = root.resolve(strict=True)
        target = (base / Path(*parts)).resolve(strict=True)
    except (OSError, RuntimeError, ValueError):
        return None
    if not target.is_relative_to(base) or not target.is_file() or STAGING_DIR in target.relative_to(base).parts:
        return None
    return target


def release_detail(conn, release_id: int, window_s: float = 60.0) -> dict[str, Any]:
    """Everything ``GET /releases/{id}`` and the dashboard show, from the database."""
    r = _release_or_404(conn, release_id)
    levels = [LevelProgress(level=lvl, target=t, accepted=a, share=round(a / t, 6) if t else 1.0)
              for lvl, t, a in conn.execute(text("SELECT level, target, accepted FROM quotas WHERE release_id = :r "
                                                 "ORDER BY level"), {"r": release_id})]
    accepted = sum(level.accepted for level in levels)
    now = datetime.now(timezone.utc)
    started = r["started_at"]
    end = r["quotas_met_at"] or r["completed_at"] or now
    elapsed = (end - started).total_seconds() if started else None
    window_end = end if r["status"] not in ("pending", "running") else now
    recent_n = conn.execute(text("SELECT count(*) FROM samples WHERE release_id = :r AND created_at > :t"),
                            {"r": release_id, "t": window_end - timedelta(seconds=window_s)}).scalar_one()
    span = min(window_s, elapsed) if elapsed else None
    rate = recent_n / span if span and span > 0 else 0.0
    if r["status"] not in ("pending", "running") and elapsed:
        rate = accepted / elapsed if elapsed > 0 else 0.0
    remaining = r["samples"] - accepted
    eta = remaining / rate if rate > 0 and remaining > 0 and r["status"] == "running" else (0.0 if remaining == 0 else None)
    attempts = {s: int(n) for s, n in conn.execute(text("SELECT status, count(*) FROM attempts WHERE release_id = :r "
                                                        "GROUP BY status"), {"r": release_id})}
    failures = {reason: int(n) for reason, n in conn.execute(text(
        "SELECT reason, count(*) FROM failures WHERE release_id = :r GROUP BY reason ORDER BY reason"), {"r": release_id})}
    workers = [w for (w,) in conn.execute(text(
        "SELECT DISTINCT worker FROM attempts WHERE release_id = :r AND worker IS NOT NULL "
        "AND worker NOT IN ('scheduler', 'reconciler') "
        "AND (status = 'running' OR finished_at > now() - interval '30 seconds') ORDER BY worker"), {"r": release_id})]
    throughput: list[ThroughputPoint] = []
    if started and accepted:
        bucket = max(2.0, math.ceil((elapsed or 1.0) / 40.0))
        for b, n in conn.execute(text(
                "SELECT floor(extract(epoch FROM created_at - :t0) / :b) AS k, count(*) FROM samples "
                "WHERE release_id = :r GROUP BY k ORDER BY k"), {"r": release_id, "t0": started, "b": bucket}):
            throughput.append(ThroughputPoint(t=float(b) * bucket, samples=int(n), rate=round(n / bucket, 4)))
    recent = [RecentSample(sample_id=sid, level=lvl, template=tpl,
                           image=f"/releases/{release_id}/files/{rel}/images/canonical/{ISO_VIEW}")
              for sid, rel, lvl, tpl in conn.execute(text(
                  "SELECT sample_id, relpath, level, template FROM samples WHERE release_id = :r "
                  "ORDER BY created_at DESC, slot DESC LIMIT 8"), {"r": release_id})]
    files = list((r["packaged"] or {}).get("files", [])) if r["status"] == "complete" else []
    return {"id": r["id"], "name": r["name"], "status": r["status"], "samples": r["samples"], "accepted": accepted,
            "created_at": r["created_at"], "started_at": started, "completed_at": r["completed_at"], "spec": r["spec"],
            "levels": levels, "rate": round(rate, 4), "eta_s": round(eta, 1) if eta is not None else None,
            "elapsed_s": round(elapsed, 3) if elapsed is not None else None, "attempts": attempts,
            "failures": failures, "active_workers": workers, "queued": attempts.get("queued", 0),
            "throughput": throughput, "recent": recent, "error": r["error"], "files": files}
