"""Fixtures of the service tests: a per-module PostgreSQL database migrated with Alembic, a Redis
database and queue of this run, and real service processes (scheduler, Celery workers, packager,
API) started as subprocesses (launched by :mod:`bench.stack`, which the benchmarks share).

Nothing is mocked: no SQLite, no eager Celery. Without the service dependencies the tests skip;
without a reachable PostgreSQL or Redis they skip too, unless ``CADFORGE_REQUIRE_SERVICES=1``
(``.ci/run`` sets it), where they fail.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

for _module in ("sqlalchemy", "psycopg", "alembic", "celery", "redis", "fastapi", "uvicorn", "pydantic_settings",
                "prometheus_client", "httpx"):
    pytest.importorskip(_module, reason="the service extra is not installed (pip install -e '.[service]')")

from sqlalchemy import create_engine, text  # noqa: E402

from bench.stack import PrivateRedis, Stack, free_port, http_ok, purge_queue, wait_for  # noqa: E402,F401

ROOT = Path(__file__).resolve().parents[2]
PG_ADMIN = os.environ.get("CADFORGE_TEST_PG_ADMIN", "postgresql+psycopg://postgres@127.0.0.1:5432/postgres")
REDIS_BASE = os.environ.get("CADFORGE_TEST_REDIS", "redis://127.0.0.1:6379")
REQUIRE = os.environ.get("CADFORGE_REQUIRE_SERVICES") == "1"
API_KEY = "test-key-" + uuid.uuid4().hex[:8]

def unavailable(message: str):
    if REQUIRE:
        pytest.fail(message)
    pytest.skip(message)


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


@pytest.fixture
def stack_factory(tmp_path, database, run_id):
    stacks: list[Stack] = []

    def make(broker: str, **overrides) -> Stack:
        queue = f"cadforge-test-{run_id}-{uuid.uuid4().hex[:6]}"
        stack = Stack(tmp_path / f"stack{len(stacks)}", database, broker, queue, api_key=API_KEY, **overrides)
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


def check_release_invariants(engine, rid: int, storage: Path | str) -> dict:
    """Exactly the quota per level, no duplicate signature, no partial folder, no orphan, verify clean
    (``storage``: a folder, or a URL; ``root`` is then the release's URL)."""
    from cadforge.release.storage import is_url, storage_for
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
    root = (storage_for(storage, release["root"]).location if is_url(storage)
            else store.release_dir(Path(storage), release["root"]))
    report = verify_release(root, workers=2)
    assert report["ok"], json.dumps(report["problems"][:10], indent=1)
    return {"release": release, "root": root, "verify": report}
