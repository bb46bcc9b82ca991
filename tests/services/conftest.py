"""Fixtures of the service tests: a per-module PostgreSQL database migrated with Alembic, a Redis
database and queue of this run, and real service processes (scheduler, Celery workers, packager,
API) started as subprocesses.

Nothing is mocked: no SQLite, no eager Celery. Without the service dependencies the tests skip;
without a reachable PostgreSQL or Redis they skip too, unless ``CADFORGE_REQUIRE_SERVICES=1``
(``.ci/run`` sets it), where they fail.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Callable

import pytest

for _module in ("sqlalchemy", "psycopg", "alembic", "celery", "redis", "fastapi", "uvicorn", "pydantic_settings",
                "prometheus_client", "httpx"):
    pytest.importorskip(_module, reason="the service extra is not installed (pip install -e '.[service]')")

from sqlalchemy import create_engine, text  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PG_ADMIN = os.environ.get("CADFORGE_TEST_PG_ADMIN", "postgresql+psycopg://postgres@127.0.0.1:5432/postgres")
REDIS_BASE = os.environ.get("CADFORGE_TEST_REDIS", "redis://127.0.0.1:6379")
REQUIRE = os.environ.get("CADFORGE_REQUIRE_SERVICES") == "1"
API_KEY = "test-key-" + uuid.uuid4().hex[:8]

def unavailable(message: str):
    if REQUIRE:
        pytest.fail(message)
    pytest.skip(message)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def run_id() -> str:
    return uuid.uuid4().hex[:10]


@pytest.fixture(scope="module")
def database(run_id):
    """A fresh database migrated by ``alembic upgrade head``; dropped afterwards."""
    admin = create_engine(PG_ADMIN, isolation_level="AUTOCOMMIT")
    name = f"cadforge_test_{run_id}_{uuid.uuid4().hex[:6]}"
    try:
        with admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"'))
    except Exception as exc:  # noqa: BLE001
        admin.dispose()
        unavailable(f"PostgreSQL is not reachable at {PG_ADMIN}: {exc}")
    url = PG_ADMIN.rsplit("/", 1)[0] + "/" + name
    env = {**os.environ, "CADFORGE_DATABASE_URL": url, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "alembic", "upgrade", "head"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    yield url
    from services.common.db import dispose_all

    dispose_all()
    with admin.connect() as conn:
        conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
    admin.dispose()


@pytest.fixture(scope="module")
def engine(database):
    from services.common.db import engine_for

    return engine_for(database)


@pytest.fixture(scope="module")
def redis_url(run_id):
    """The shared Redis, in a database number of this run (queues are named per run as well)."""
    import redis

    url = f"{REDIS_BASE}/{int(run_id, 16) % 14 + 1}"
    try:
        redis.Redis.from_url(url, socket_connect_timeout=3).ping()
    except Exception as exc:  # noqa: BLE001
        unavailable(f"Redis is not reachable at {url}: {exc}")
    return url


class PrivateRedis:
    """A redis-server process of our own (restartable without disturbing anyone else's)."""

    def __init__(self, folder: Path):
        self.folder, self.port, self.proc = folder, free_port(), None
        folder.mkdir(parents=True, exist_ok=True)

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        import redis

        self.proc = subprocess.Popen(["redis-server", "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
                                      "--appendonly", "no", "--dir", str(self.folder)],
                                     stdout=open(self.folder / "redis.log", "ab"), stderr=subprocess.STDOUT)
        deadline = time.time() + 20
        while time.time() < deadline:
            try:
                if redis.Redis(port=self.port, socket_connect_timeout=1).ping():
                    return
            except Exception:  # noqa: BLE001
                time.sleep(0.1)
        raise AssertionError("redis-server did not start")

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def restart(self) -> None:
        self.stop()
        self.start()


class Stack:
    """Service processes against one database, broker and storage."""

    def __init__(self, tmp: Path, database: str, broker: str, queue: str, **overrides):
        self.tmp, self.logs = tmp, tmp / "logs"
        self.logs.mkdir(parents=True, exist_ok=True)
        self.storage = tmp / "storage"
        self.storage.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}
        self.env = {**os.environ, "PYTHONPATH": str(ROOT), "CADFORGE_DATABASE_URL": database,
                    "CADFORGE_BROKER_URL": broker, "CADFORGE_QUEUE": queue, "CADFORGE_STORAGE": str(self.storage),
                    "CADFORGE_API_KEYS": API_KEY, "CADFORGE_POLL_S": "0.2", "CADFORGE_QUEUE_DEPTH": "4",
                    "CADFORGE_LOST_GRACE_S": "4", "CADFORGE_RECONCILE_S": "5", "CADFORGE_PACKAGER_POLL_S": "0.5",
                    "CADFORGE_PACKAGER_THREADS": "2", "CADFORGE_SOFT_TIME_LIMIT_S": "90", "CADFORGE_TIME_LIMIT_S": "100",
                    "CADFORGE_VISIBILITY_TIMEOUT_S": "120", "CADFORGE_LOG_LEVEL": "INFO", "PYTHONUNBUFFERED": "1"}
        self.env.update({k: str(v) for k, v in overrides.items()})
        self.queue = queue
        self.api_url: str | None = None

    def _start(self, name: str, argv: list[str]) -> subprocess.Popen:
        log = open(self.logs / f"{name}.log", "ab")
        proc = subprocess.Popen(argv, cwd=ROOT, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        self.procs[name] = proc
        return proc

    def worker(self, name: str) -> subprocess.Popen:
        return self._start(name, [sys.executable, "-m", "celery", "-A", "services.worker.app", "worker", "--pool",
                                  "prefork", "--concurrency", "1", "--queues", self.queue, "--hostname",
                                  f"{name}-{self.queue}@%h", "--without-gossip", "--without-mingle",
                                  "--without-heartbeat", "--loglevel", "INFO"])

    def scheduler(self, name: str = "scheduler") -> subprocess.Popen:
        return self._start(name, [sys.executable, "-m", "services.cli", "scheduler"])

    def packager(self, name: str = "packager") -> subprocess.Popen:
        return self._start(name, [sys.executable, "-m", "services.cli", "packager"])

    def api(self, name: str = "api") -> str:
        port = free_port()
        self._start(name, [sys.executable, "-m", "services.cli", "api", "--host", "127.0.0.1", "--port", str(port)])
        self.api_url = f"http://127.0.0.1:{port}"
        wait_for(lambda: _http_ok(self.api_url + "/healthz"), 60, "the API to answer /healthz", self)
        return self.api_url

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Signal the process group (a worker with its pool child and sandbox children)."""
        proc = self.procs[name]
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
        proc.wait(30)

    def stop(self) -> None:
        for name, proc in list(self.procs.items()):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    continue
        deadline = time.time() + 10
        for proc in self.procs.values():
            try:
                proc.wait(max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(10)

    def tails(self, lines: int = 40) -> str:
        out = []
        for path in sorted(self.logs.glob("*.log")):
            text_ = path.read_text(errors="replace").splitlines()[-lines:]
            out.append(f"--- {path.name} ---\n" + "\n".join(text_))
        return "\n".join(out)


def purge_queue(broker: str, queue: str) -> None:
    """Remove what a run's queue left in a shared Redis: the list, kombu's bindings, unacked entries."""
    import json as _json

    import redis

    try:
        client = redis.Redis.from_url(broker, socket_connect_timeout=3)
        client.delete(queue, f"_kombu.binding.{queue}", f"_kombu.binding_permanent.{queue}")
        client.zrem("_kombu.binding_deadlines", queue)
        for tag, raw in client.hscan_iter("unacked"):
            try:
                if _json.loads(raw)[2] == queue:
                    client.hdel("unacked", tag)
                    client.zrem("unacked_index", tag)
            except (ValueError, IndexError, TypeError):
                continue
    except redis.RedisError:
        pass


def _http_ok(url: str) -> bool:
    import httpx

    try:
        return httpx.get(url, timeout=2).status_code == 200
    except httpx.HTTPError:
        return False


def wait_for(predicate: Callable[[], object], timeout: float, what: str, stack: Stack | None = None,
             interval: float = 0.2):
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}\n" + (stack.tails() if stack else ""))


@pytest.fixture
def stack_factory(tmp_path, database, run_id):
    stacks: list[Stack] = []

    def make(broker: str, **overrides) -> Stack:
        queue = f"cadforge-test-{run_id}-{uuid.uuid4().hex[:6]}"
        stack = Stack(tmp_path / f"stack{len(stacks)}", database, broker, queue, **overrides)
        stacks.append(stack)
        return stack

    yield make
    for stack in stacks:
        stack.stop()
        purge_queue(stack.env["CADFORGE_BROKER_URL"], stack.queue)


def release_status(engine, rid: int) -> str:
    with engine.connect() as conn:
        return conn.execute(text("SELECT status FROM releases WHERE id = :r"), {"r": rid}).scalar_one()


def accepted(engine, rid: int) -> int:
    with engine.connect() as conn:
        return int(conn.execute(text("SELECT coalesce(sum(accepted), 0) FROM quotas WHERE release_id = :r"),
                                {"r": rid}).scalar_one())


def create_release(engine, **spec) -> int:
    from cadforge.release.spec import ReleaseSpec
    from services.common import store

    with engine.begin() as conn:
        return store.create_release(conn, ReleaseSpec(**spec))


def wait_complete(engine, rid: int, stack: Stack, timeout: float = 240) -> None:
    def done():
        status = release_status(engine, rid)
        if status in ("failed", "incomplete", "cancelled"):
            raise AssertionError(f"release {rid} ended {status}\n{stack.tails()}")
        return status == "complete"

    wait_for(done, timeout, f"release {rid} to complete", stack, interval=0.5)


def check_release_invariants(engine, rid: int, storage: Path) -> dict:
    """Exactly the quota per level, no duplicate signature, no partial folder, no orphan, verify clean."""
    from cadforge.release.verify import verify_release
    from services.common import store
    from services.common.reconcile import orphans

    with engine.connect() as conn:
        release = store.get_release(conn, rid)
        quotas = {lvl: (t, a) for lvl, t, a in conn.execute(text(
            "SELECT level, target, accepted FROM quotas WHERE release_id = :r"), {"r": rid})}
        per_level = dict(conn.execute(text("SELECT level, count(*) FROM samples WHERE release_id = :r GROUP BY level"),
                                      {"r": rid}).all())
        dup_sig = conn.execute(text("SELECT count(*) - count(DISTINCT signature) FROM samples WHERE release_id = :r"),
                               {"r": rid}).scalar_one()
        accepted_attempts = dict(conn.execute(text(
            "SELECT slot, count(*) FROM attempts WHERE release_id = :r AND status = 'accepted' GROUP BY slot"),
            {"r": rid}).all())
    for lvl, (target, acc) in quotas.items():
        assert acc == target == per_level.get(lvl, 0), (lvl, target, acc, per_level)
    assert dup_sig == 0
    assert set(accepted_attempts.values()) <= {1} and len(accepted_attempts) == release["samples"]
    left = orphans(engine, release, storage)
    assert left == {"partial": [], "unrecorded": [], "missing": []}, left
    root = store.release_dir(storage, release["root"])
    report = verify_release(root, workers=2)
    assert report["ok"], json.dumps(report["problems"][:10], indent=1)
    return {"release": release, "root": root, "verify": report}
