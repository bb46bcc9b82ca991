"""Request limits of the API, applied before routing by one ASGI middleware (:class:`RequestGuard`).

In this order, for every HTTP request:

1. **Rate limit** (``POST``/``PUT``/``PATCH``/``DELETE`` only): a token bucket per API key, or per client
   address when the request carries no valid key; an empty bucket is ``429`` with ``Retry-After``.
   The buckets live in this process (one API process, or one bucket set per replica).
2. **API key**: mutating routes always need one, reads too with ``CADFORGE_API_REQUIRE_KEY_FOR_READS``
   (except :data:`OPEN_PATHS`: liveness, the dashboard's page and scripts, the OpenAPI document).
   A missing or wrong key is ``401`` before a byte of the body is read.
3. **Body size**: a ``Content-Length`` above ``CADFORGE_API_MAX_BODY_BYTES`` is ``413`` without reading;
   otherwise the body is read chunk by chunk and ``413`` as soon as it passes the limit (chunked bodies
   too). The application then gets the body from memory; nothing downstream reads the socket.

Rejections close the connection (``Connection: close``), so an unread body is never drained.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Optional

from starlette.datastructures import Headers
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from cadforge.errors import BodyTooLarge

MUTATING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
OPEN_PATHS = frozenset({"/healthz", "/", "/openapi.json", "/docs", "/docs/oauth2-redirect", "/redoc"})
OPEN_PREFIXES = ("/static/",)
KEY_REQUIRED = "a valid API key is required (X-API-Key or Authorization: Bearer)"


def _digest(value: str) -> bytes:
    return hashlib.sha256(value.encode("utf-8", "surrogatepass")).digest()


def key_matches(given: str | None, keys: list[str]) -> bool:
    """Constant-time comparison of ``given`` with every configured key (digests: equal lengths)."""
    if not given or not keys:
        return False
    probe, ok = _digest(given), False
    for key in keys:
        ok |= hmac.compare_digest(probe, _digest(key))
    return ok


def given_key(headers: Headers) -> Optional[str]:
    """The key of ``X-API-Key``, else of ``Authorization: Bearer KEY`` (as the route dependencies read them)."""
    key = headers.get("x-api-key")
    if key:
        return key
    scheme, _, credentials = headers.get("authorization", "").partition(" ")
    return credentials.strip() or None if scheme.lower() == "bearer" else None


def is_open(path: str) -> bool:
    """Paths that never need a key: liveness, the dashboard's page and assets, the API description."""
    return path in OPEN_PATHS or path.startswith(OPEN_PREFIXES)


class TokenBuckets:
    """Token buckets by identity: ``rate`` tokens per second up to ``burst``; ``rate`` 0 disables.

    At most ``max_clients`` buckets are kept (the least recently used is dropped, as if full).
    """

    def __init__(self, rate: float, burst: int, max_clients: int = 50_000,
                 clock: Callable[[], float] = time.monotonic):
        if rate < 0 or burst < 1 or max_clients < 1:
            raise ValueError(f"need rate >= 0, burst >= 1, max_clients >= 1 (got {rate}, {burst}, {max_clients})")
        self.rate, self.burst, self.max_clients, self.clock = float(rate), int(burst), max_clients, clock
        self._buckets: OrderedDict[str, tuple[float, float]] = OrderedDict()
        self._lock = threading.Lock()

    def take(self, identity: str) -> float:
        """Take a token: 0.0 if there was one, else the seconds until there is one (nothing taken)."""
        if self.rate == 0:
            return 0.0
        now = self.clock()
        with self._lock:
            tokens, stamp = self._buckets.pop(identity, (float(self.burst), now))
            tokens = min(float(self.burst), tokens + max(0.0, now - stamp) * self.rate)
            wait = 0.0 if tokens >= 1.0 else (1.0 - tokens) / self.rate
            self._buckets[identity] = (tokens - 1.0 if wait == 0.0 else tokens, now)
            while len(self._buckets) > self.max_clients:
                self._buckets.popitem(last=False)
        return wait

    def __len__(self) -> int:
        return len(self._buckets)




async def read_body(receive: Receive, limit: int) -> Optional[bytes]:
    """The whole body, read as it arrives; :class:`BodyTooLarge` once past ``limit``; None on disconnect."""
    chunks, size = [], 0
    while True:
        message = await receive()
        if message["type"] == "http.disconnect":
            return None
        chunk = message.get("body", b"")
        size += len(chunk)
        if size > limit:
            raise BodyTooLarge(size)
        chunks.append(chunk)
        if not message.get("more_body", False):
            return b"".join(chunks)


def replay(body: bytes, receive: Receive) -> Receive:
    """A ``receive`` that hands over ``body`` once, then waits on the connection (for its disconnect)."""
    given = False

    async def _receive() -> Message:
        nonlocal given
        if not given:
            given = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return _receive


class RequestGuard:
    """The ASGI middleware of the module docstring: rate limit, key, then a bounded body."""

    def __init__(self, app: ASGIApp, keys: list[str], max_body_bytes: int, require_key_for_reads: bool,
                 buckets: TokenBuckets):
        self.app, self.keys, self.max_body = app, keys, max_body_bytes
        self.require_reads, self.buckets = require_key_for_reads, buckets

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        rejection, body = self._check(scope), None
        if rejection is None:
            rejection, body = await self._body(scope, receive)
        if rejection is not None:
            await rejection(scope, receive, send)
            return
        if body is None:
            return  # the client went away
        await self.app(scope, replay(body, receive), send)

    def _check(self, scope: Scope) -> Optional[JSONResponse]:
        headers = Headers(scope=scope)
        mutating = scope["method"].upper() in MUTATING
        needs_key = mutating or (self.require_reads and not is_open(scope["path"]))
        key = given_key(headers) if needs_key else None
        valid = key_matches(key, self.keys)
        if mutating:
            client = scope.get("client")
            identity = ("key:" + _digest(key).hex()) if valid and key else f"addr:{client[0] if client else '?'}"
            wait = self.buckets.take(identity)
            if wait > 0:
                retry = max(1, math.ceil(wait))
                return _error(429, f"rate limit: {self.buckets.rate:g} requests/s, bursts of {self.buckets.burst} "
                                   f"(CADFORGE_API_RATE_PER_S, CADFORGE_API_RATE_BURST); retry in {retry} s",
                              {"Retry-After": str(retry)})
        if needs_key and not valid:
            return _error(401, KEY_REQUIRED, {"WWW-Authenticate": "Bearer"})
        length = headers.get("content-length")
        if length is not None:
            if not length.strip().isdigit():
                return _error(400, f"invalid Content-Length {length[:40]!r}")
            if int(length) > self.max_body:
                return self._too_large(f"Content-Length is {int(length)} bytes")
        return None

    async def _body(self, scope: Scope, receive: Receive) -> tuple[Optional[JSONResponse], Optional[bytes]]:
        try:
            return None, await read_body(receive, self.max_body)
        except BodyTooLarge:
            return self._too_large("the body is longer"), None

    def _too_large(self, what: str) -> JSONResponse:
        return _error(413, f"request body too large: {what}; the limit is {self.max_body} bytes "
                           "(CADFORGE_API_MAX_BODY_BYTES)", extra={"max_body_bytes": self.max_body})


def _error(status: int, detail: str, headers: Optional[dict[str, str]] = None,
           extra: Optional[dict[str, object]] = None) -> JSONResponse:
    """A JSON error that also closes the connection (the body may be left unread)."""
    return JSONResponse({"detail": detail, **(extra or {})}, status_code=status,
                        headers={**(headers or {}), "Connection": "close"})
