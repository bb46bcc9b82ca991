"""Dependencies of the API routes, as ``Annotated`` aliases: the settings, the engine, a connection,
the broker client, the API-key guard, and the release id of a path.

``create_app`` keeps the settings, engine, broker client and metrics in ``app.state``; the routes
receive them from here, so a route module holds no state of its own.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Annotated, Any, Optional

from fastapi import Depends, HTTPException, Request
from fastapi import Path as PathParam
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer
from redis import Redis
from sqlalchemy import Connection, Engine

from cadforge.errors import ReleaseNotFound
from services.common import store
from services.common.settings import ApiSettings

from .limits import KEY_REQUIRED, key_matches
from .metrics import HttpMetrics

MAX_ID = 2**63 - 1
ReleaseId = Annotated[int, PathParam(ge=1, le=MAX_ID, description="release id")]

_api_key = APIKeyHeader(name="X-API-Key", auto_error=False, description="an API key of CADFORGE_API_KEYS")
_bearer = HTTPBearer(auto_error=False, description="an API key of CADFORGE_API_KEYS as a bearer token")


def _app_state(name: str) -> Callable[[Request], Any]:
    """A dependency returning ``app.state.<name>`` (set once by ``create_app``)."""
    def get(request: Request) -> Any:
        return getattr(request.app.state, name)

    get.__name__ = f"get_{name}"
    return get


SettingsDep = Annotated[ApiSettings, Depends(_app_state("settings"))]
EngineDep = Annotated[Engine, Depends(_app_state("engine"))]
RedisDep = Annotated[Redis, Depends(_app_state("redis"))]
MetricsDep = Annotated[HttpMetrics, Depends(_app_state("metrics"))]


def get_conn(engine: EngineDep) -> Iterator[Connection]:
    """A connection for the reads of one request (routes that write open their own transaction)."""
    with engine.connect() as conn:
        yield conn


ConnDep = Annotated[Connection, Depends(get_conn)]


def require_key(settings: SettingsDep, key: Annotated[Optional[str], Depends(_api_key)] = None,
                bearer: Annotated[Optional[HTTPAuthorizationCredentials], Depends(_bearer)] = None) -> None:
    """401 unless the request carries a key of ``CADFORGE_API_KEYS`` (``X-API-Key`` or a bearer token).

    :class:`~services.api.limits.RequestGuard` checks keys before the body is read; this dependency
    documents them in the OpenAPI schema (and checks them once more).
    """
    given = key or (bearer.credentials if bearer else None)
    if not key_matches(given, settings.keys):
        raise HTTPException(401, KEY_REQUIRED, headers={"WWW-Authenticate": "Bearer"})


KEYED = [Depends(require_key)]
UNAUTHORIZED: dict[int | str, dict[str, Any]] = {401: {"description": "missing or wrong API key"}}
GUARDED: dict[int | str, dict[str, Any]] = {
    **UNAUTHORIZED, 413: {"description": "body over CADFORGE_API_MAX_BODY_BYTES"},
    429: {"description": "rate limit of the key (or address); see Retry-After"}}
NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"description": "no such release"}}


def release_or_404(conn: Connection, release_id: int) -> dict[str, Any]:
    """The release row, or 404."""
    try:
        return store.get_release(conn, release_id)
    except ReleaseNotFound:
        raise HTTPException(404, f"no release {release_id}") from None
