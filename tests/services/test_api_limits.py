"""The API's limits (``services.api.limits``), in-process over ASGI and against a real uvicorn server:
the key is checked before a byte of the body is read (401), bodies over the limit are 413 by
Content-Length or while they are read, mutating routes are rate limited per key or address (429 with
Retry-After), and reads can be made to need a key, the dashboard included."""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import math
import socket
import threading
import time

import httpx
import pytest

from .conftest import API_KEY, wait_for

try:
    from .test_dashboard import browser  # noqa: F401  (headless Chromium)
except pytest.skip.Exception:
    @pytest.fixture
    def browser():
        pytest.skip("selenium is not installed")

pytest.importorskip("fastapi")
from fastapi.testclient import TestClient  # noqa: E402

KEY = {"X-API-Key": API_KEY}
LIMIT = 64 * 1024
PNG_1X1 = "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="


@pytest.fixture(scope="module")
def storage(tmp_path_factory):
    return tmp_path_factory.mktemp("storage")


@pytest.fixture(scope="module")
def make_app(database, redis_url, storage):
    from services.api.app import create_app
    from services.common.settings import ApiSettings

    def make(**overrides):
        settings = {"database_url": database, "broker_url": redis_url, "storage": storage, "api_keys": API_KEY,
                    "queue": "cadforge-limits-test", "api_max_body_bytes": LIMIT, "api_rate_per_s": 0, **overrides}
        return create_app(ApiSettings(**settings))

    return make


@pytest.fixture(scope="module")
def app(make_app):
    return make_app()


class Body:
    """An ASGI ``receive`` sending ``chunks`` chunks of ``size`` bytes; counts what was taken."""

    def __init__(self, chunks: int, size: int = 16 * 1024):
        self.chunks, self.size, self.taken = chunks, size, 0

    async def __call__(self):
        if self.taken >= self.chunks:
            await asyncio.sleep(3600)  # the client waits for the response (an app waiting here hangs the test)
        self.taken += 1
        return {"type": "http.request", "body": b"x" * self.size, "more_body": self.taken < self.chunks}


def asgi_call(app, method: str, path: str, headers: dict[str, str], receive) -> tuple[int, dict, bytes]:
    """One request straight into the ASGI app; returns status, headers, body."""
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": method, "path": path,
             "raw_path": path.encode(), "query_string": b"", "root_path": "", "scheme": "http",
             "server": ("127.0.0.1", 80), "client": ("127.0.0.9", 5555),
             "headers": [(k.lower().encode(), v.encode()) for k, v in headers.items()]}
    sent: list[dict] = []

    async def send(message):
        sent.append(message)

    asyncio.run(asyncio.wait_for(app(scope, receive, send), 30))
    start = next(m for m in sent if m["type"] == "http.response.start")
    body = b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    return start["status"], {k.decode(): v.decode() for k, v in start["headers"]}, body


# --- body size and key order, in-process ------------------------------------------------------------------------

def test_no_key_is_401_before_the_body_is_read(app):
    """A body that would be a 413 (by length or as it streams) gets 401 without a key; receive is never called."""
    for headers in ({"content-type": "application/json", "content-length": str(100 * 2**20)},
                    {"content-type": "application/json", "transfer-encoding": "chunked"},
                    {"content-type": "application/json", "content-length": "20", "x-api-key": "wrong"}):
        body = Body(chunks=10_000)
        status, response_headers, payload = asgi_call(app, "POST", "/releases", headers, body)
        assert status == 401, payload
        assert body.taken == 0, body.taken
        assert "API key" in json.loads(payload)["detail"] and response_headers["connection"] == "close"


def test_oversized_body_is_413_by_content_length_without_reading(app):
    body = Body(chunks=10_000)
    status, headers, payload = asgi_call(app, "POST", "/releases", {**KEY, "content-length": str(LIMIT + 1)}, body)
    assert status == 413 and body.taken == 0
    error = json.loads(payload)
    assert error["max_body_bytes"] == LIMIT and "CADFORGE_API_MAX_BODY_BYTES" in error["detail"]
    assert headers["connection"] == "close"


def test_streamed_body_is_413_as_soon_as_it_passes_the_limit(app):
    body = Body(chunks=10_000, size=16 * 1024)
    status, _, payload = asgi_call(app, "POST", "/releases", {**KEY, "transfer-encoding": "chunked"}, body)
    assert status == 413, payload
    assert body.taken == LIMIT // (16 * 1024) + 1  # read up to the limit, not a chunk further


def test_413_without_a_key_on_an_open_route(app):
    """A route that needs no key still refuses a body over the limit (before the route runs)."""
    status, _, _ = asgi_call(app, "GET", "/releases", {"content-length": str(LIMIT + 1)}, Body(chunks=0))
    assert status == 413
    body = Body(chunks=8, size=16 * 1024)
    status, _, _ = asgi_call(app, "GET", "/releases", {"transfer-encoding": "chunked"}, body)
    assert status == 413 and body.taken == 5


def test_bodies_under_the_limit_reach_the_route(app):
    with TestClient(app) as client:
        assert client.post("/releases", json={"name": "limits", "samples": 2, "splits": [100, 0, 0]}, headers=KEY).status_code == 201
        padded = json.dumps({"samples": 2, "splits": [100, 0, 0], "name": "x" * (LIMIT - 120)})
        assert client.post("/releases", content=padded, headers={**KEY, "content-type": "application/json"}
                           ).status_code == 422  # read whole and parsed: the name is too long
        huge = json.dumps({"samples": 2, "name": "x" * LIMIT})
        response = client.post("/releases", content=huge, headers={**KEY, "content-type": "application/json"})
        assert response.status_code == 413 and "limit is 65536 bytes" in response.json()["detail"]


# --- rate limit ---------------------------------------------------------------------------------------------------

def test_token_buckets():
    from services.api.limits import TokenBuckets

    now = [100.0]
    buckets = TokenBuckets(rate=2.0, burst=3, max_clients=2, clock=lambda: now[0])
    assert [buckets.take("a") for _ in range(4)] == [0.0, 0.0, 0.0, 0.5]
    assert buckets.take("b") == 0.0  # its own bucket
    now[0] += 0.25
    assert buckets.take("a") == pytest.approx(0.25)  # half a token back: a quarter second to a full one
    now[0] += 0.25
    assert buckets.take("a") == 0.0 and buckets.take("a") > 0
    now[0] += 60
    assert [buckets.take("a") for _ in range(4)][-1] > 0  # refilled to the burst, not beyond
    buckets.take("c")
    assert len(buckets) == 2  # the least recently used bucket ("b") was dropped
    assert TokenBuckets(rate=0, burst=1).take("a") == 0.0 and TokenBuckets(rate=0, burst=1).take("a") == 0.0
    with pytest.raises(ValueError):
        TokenBuckets(rate=-1, burst=1)


def test_burst_of_mutating_requests_gets_429_with_retry_after(make_app):
    app = make_app(api_rate_per_s=2.0, api_rate_burst=5, api_keys=f"{API_KEY},second-key")
    now = [0.0]
    app.state.buckets.clock = lambda: now[0]  # a stopped clock: no token comes back however slow the requests
    with TestClient(app) as client:
        codes = [client.post("/releases/999999/cancel", headers=KEY).status_code for _ in range(8)]
        assert codes == [404] * 5 + [429] * 3, codes
        refused = client.post("/releases/999999/cancel", headers=KEY)
        assert refused.status_code == 429 and refused.headers["retry-after"] == "1"
        assert "CADFORGE_API_RATE_PER_S" in refused.json()["detail"]
        assert client.post("/releases", json={"samples": 1, "splits": [100, 0, 0]}, headers=KEY).status_code == 429  # every mutating route
        assert client.get("/releases", headers=KEY).status_code == 200  # reads are not limited
        assert client.post("/releases/999999/cancel", headers={"X-API-Key": "second-key"}).status_code == 404
        keyless = [client.post("/releases/999999/cancel").status_code for _ in range(7)]
        assert keyless == [401] * 5 + [429] * 2, keyless  # per address without a valid key
        now[0] += 0.5  # one token back
        assert [client.post("/releases/999999/cancel", headers=KEY).status_code for _ in range(2)] == [404, 429]


# --- keys for reads ---------------------------------------------------------------------------------------------

def test_reads_need_a_key_when_configured(make_app, storage):
    app = make_app(api_require_key_for_reads=True)
    with TestClient(app) as client:
        rid = client.post("/releases", json={"samples": 2, "splits": [100, 0, 0]}, headers=KEY).json()["id"]
        root = storage / f"release-{rid:06d}"
        root.mkdir(parents=True, exist_ok=True)
        (root / "dataset_manifest.json").write_text("{}\n")
        for path in ("/releases", f"/releases/{rid}", f"/releases/{rid}/files/dataset_manifest.json", "/metrics",
                     "/releases/987654", "/no/such/route"):
            assert client.get(path).status_code == 401, path
            assert client.get(path, headers={"X-API-Key": "wrong"}).status_code == 401, path
            expected = 404 if "987654" in path or "such" in path else 200
            assert client.get(path, headers=KEY).status_code == expected, path
            assert client.get(path, headers={"Authorization": f"Bearer {API_KEY}"}).status_code == expected, path
        for path in ("/healthz", "/", "/static/dashboard.js", "/openapi.json", "/docs"):
            assert client.get(path).status_code == 200, path
        schema = client.get("/openapi.json").json()
        for path in ("/releases", "/releases/{release_id}", "/releases/{release_id}/files/{path}", "/metrics"):
            assert schema["paths"][path]["get"].get("security"), path
        assert not schema["paths"]["/healthz"]["get"].get("security")


def test_reads_are_open_by_default(app):
    with TestClient(app) as client:
        for path in ("/releases", "/metrics", "/healthz"):
            assert client.get(path).status_code == 200, path
        assert not client.get("/openapi.json").json()["paths"]["/releases"]["get"].get("security")


# --- a real server ------------------------------------------------------------------------------------------------

def _rss_mb(pid: int) -> float:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def _raw_request(url: str, head: str, chunks, timeout: float = 20.0) -> tuple[int, str, float, int]:
    """Send ``head`` and ``chunks`` (from a thread, until the server closes) while reading the reply:
    its status, its text, the seconds to its first byte and the body bytes sent by then."""
    host, port = url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)), timeout=timeout)
    sent = [0]

    def feed():
        try:
            sock.sendall(head.encode())
            for chunk in chunks:
                sock.sendall(chunk)
                sent[0] += len(chunk)
        except OSError:
            pass

    started, first, reply, sent_then = time.perf_counter(), None, b"", 0
    sender = threading.Thread(target=feed, daemon=True)
    sender.start()
    try:
        while part := sock.recv(65536):
            if first is None:
                first, sent_then = time.perf_counter() - started, sent[0]
            reply += part
    except (TimeoutError, ConnectionResetError):
        pass
    finally:
        with contextlib.suppress(OSError):
            sock.shutdown(socket.SHUT_RDWR)
        sender.join(30)
        sock.close()
    text = reply.decode("latin-1")
    assert text.startswith("HTTP/1.1 "), (text[:200], sent[0])
    return int(text.split()[1]), text, first, sent_then


def _head(method: str, path: str, length: int | None, extra: str = "") -> str:
    framing = f"Content-Length: {length}\r\n" if length is not None else "Transfer-Encoding: chunked\r\n"
    return f"{method} {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n{framing}{extra}\r\n"


def test_real_server_refuses_before_reading(stack_factory, redis_url):
    """uvicorn: an unauthenticated 100 MB POST is 401 after its first 64 KB (the rest is never sent), a keyed
    one over the limit 413 by Content-Length; a chunked one is cut off at the limit; the server's RSS stays flat."""
    stack = stack_factory(redis_url, CADFORGE_API_MAX_BODY_BYTES=str(2**20), CADFORGE_API_RATE_PER_S="0")
    url = stack.api()
    pid = stack.procs["api"].pid
    size, chunk = 100 * 2**20, b"[" * 65536
    before = _rss_mb(pid)
    # only the first 64 KB of the announced 100 MB is ever sent: a server waiting for the body would time out
    status, reply, delay, _ = _raw_request(url, _head("POST", "/releases", size), [chunk], timeout=15)
    assert status == 401 and "connection: close" in reply.lower() and delay < 5, reply
    status, reply, delay, _ = _raw_request(url, _head("POST", "/releases", size, f"X-API-Key: {API_KEY}\r\n"), [])
    assert status == 413 and "CADFORGE_API_MAX_BODY_BYTES" in reply and delay < 5, reply
    framed = (f"{len(chunk):x}\r\n".encode() + chunk + b"\r\n" for _ in range(size // len(chunk)))
    status, reply, delay, sent = _raw_request(url, _head("POST", "/releases", None, f"X-API-Key: {API_KEY}\r\n"),
                                              framed)
    assert status == 413 and sent < 16 * 2**20, sent  # cut off near 1 MiB (plus socket buffers), not 100 MB
    # the whole 100 MB offered, unauthenticated: the answer comes at once and the server's memory does not grow
    status, _, delay, sent = _raw_request(url, _head("POST", "/releases", size), [chunk] * (size // len(chunk)))
    after = _rss_mb(pid)
    assert status == 401 and after - before < 40, (before, after)
    print(f"\nAPI RSS {before:.1f} -> {after:.1f} MB; unauthenticated 100 MB POST: 401 after {delay * 1000:.1f} ms "
          f"with {sent / 2**20:.1f} MB of the body sent")
    ok = httpx.post(url + "/releases", headers=KEY, json={"samples": 1, "splits": [100, 0, 0]}, timeout=10)
    assert ok.status_code == 201, ok.text


def test_real_server_default_burst(stack_factory, redis_url):
    """The defaults (1 request/s, burst 20): 30 quick POSTs give 20 answers and 10 429s with Retry-After."""
    stack = stack_factory(redis_url)
    url = stack.api()
    with httpx.Client(base_url=url, headers=KEY, timeout=10) as client:
        started = time.perf_counter()
        responses = [client.post("/releases/999999/cancel") for _ in range(30)]
        took = time.perf_counter() - started
    codes = [r.status_code for r in responses]
    answered = codes.count(404)
    assert 20 <= answered <= 20 + math.ceil(took) and codes.count(429) == 30 - answered, (codes, took)
    assert codes[:20] == [404] * 20, codes
    assert all(r.headers["retry-after"] == "1" for r in responses if r.status_code == 429)
    print(f"\n30 POSTs in {took:.2f} s: {codes.count(404)} answered, {codes.count(429)} x 429")


def test_generate_cli_refuses_out_of_range_values(tmp_path):
    from tests import cli_zygote  # a child of the warm cadforge server

    for args, message in ((["--samples", "20000000"], "samples"), (["--template", "x" * 65], "templates")):
        res = cli_zygote.run(["generate", "--out", str(tmp_path / "out"), "--no-progress", "--samples", "5", *args],
                             timeout=300)
        assert res.returncode == 2 and "invalid release spec" in res.stderr and message in res.stderr, res.stderr
        assert not (tmp_path / "out").exists()


def test_dashboard_works_with_keyed_reads(stack_factory, redis_url, browser):
    """With keys required for reads the dashboard takes the key from the fragment (never sent to the server),
    drops it from the address bar and shows the release; without a key it asks for one."""
    from selenium.webdriver.common.by import By

    stack = stack_factory(redis_url, CADFORGE_API_REQUIRE_KEY_FOR_READS="true")
    url = stack.api()
    rid = httpx.post(url + "/releases", headers=KEY, json={"name": "keyed", "samples": 4, "splits": [100, 0, 0]}, timeout=10).json()["id"]
    browser.get(f"{url}/?release={rid}")
    wait_for(lambda: browser.find_element(By.ID, "key-form").is_displayed(), 30, "the key form", stack)
    assert not browser.find_element(By.ID, "release").is_displayed()
    browser.get(f"{url}/?release={rid}#key={API_KEY}")
    wait_for(lambda: browser.find_element(By.ID, "release-status").text == "pending", 30, "the release", stack)
    assert API_KEY not in browser.current_url and browser.current_url.endswith(f"?release={rid}")
    wait_for(lambda: any(r.get_attribute("data-id") == str(rid)
                         for r in browser.find_elements(By.CSS_SELECTOR, "#releases tbody tr")), 10, "the list", stack)
    assert not browser.find_element(By.ID, "key-form").is_displayed()
    # images come with the key too (an <img src> cannot send a header: fetched, then shown from a blob URL)
    (stack.storage / f"release-{rid:06d}").mkdir(parents=True, exist_ok=True)
    (stack.storage / f"release-{rid:06d}" / "view.png").write_bytes(base64.b64decode(PNG_1X1))
    width = browser.execute_async_script(
        "const done = arguments[arguments.length - 1], img = document.createElement('img');"
        "document.body.append(img);"
        f"showImage(img, '/releases/{rid}/files/view.png').then(() => img.decode())"
        ".then(() => done(img.naturalWidth + ' ' + img.src.slice(0, 5)), (e) => done(String(e)));")
    assert width == "1 blob:", width
