"""A PostgreSQL restart frees every advisory lock, live workers' included. Before the fix the scheduler
took the free slot lock of an attempt still running on a live worker for a dead worker: it queued the
attempt again (a ``worker_lost`` failure, a second delivery running the same staging folder beside the
first) and the reconciler removed the live attempt's staging folder. Now an attempt running since before
the restart is left alone for ``CADFORGE_RESTART_GRACE_S``; its committed folder is adopted.

Runs against a private PostgreSQL cluster (``bench.stack.PrivatePostgres``) so that restarting it
disturbs no one; the broker is the shared Redis of the run.
"""

from __future__ import annotations

import shutil
import tempfile
import uuid
from pathlib import Path

import pytest
from sqlalchemy import text

from bench.stack import PrivatePostgres, Stack, purge_queue, wait_for

from .conftest import API_KEY, check_release_invariants, create_release, unavailable, wait_complete


@pytest.fixture
def private_pg():
    # not under tmp_path: pytest makes /tmp/pytest-of-<user> 0700 at every session start, which would
    # lock the server's own user out of its folder
    folder = Path(tempfile.mkdtemp(prefix="cadforge-test-pg-"))
    pg = PrivatePostgres(folder / "pg")
    try:
        pg.start()
    except (RuntimeError, OSError) as exc:
        unavailable(f"cannot start a private PostgreSQL: {exc}")
    yield pg
    from services.common.db import dispose_all

    dispose_all()
    pg.stop()
    shutil.rmtree(folder, ignore_errors=True)


def _running(engine, rid: int):
    with engine.connect() as conn:
        return conn.execute(text("SELECT id FROM attempts WHERE release_id = :r AND status = 'running' ORDER BY id "
                                 "LIMIT 1"), {"r": rid}).scalar()


def test_attempt_running_across_a_database_restart_is_not_requeued(private_pg, redis_url, tmp_path):
    from services.common.db import engine_for

    url = private_pg.create_database("cadforge")
    engine = engine_for(url)
    # an accepted sample waits up to 10 s for the worker's next task before it is committed and
    # recorded: the attempt is still running (its lock held) when the database restarts
    stack = Stack(tmp_path / "stack", url, redis_url, f"cadforge-test-restart-{uuid.uuid4().hex[:6]}",
                  api_key=API_KEY, CADFORGE_COMMIT_DELAY_S=10, CADFORGE_RESTART_GRACE_S=100)
    try:
        stack.worker("w1")
        stack.scheduler()
        stack.packager()
        rid = create_release(engine, name="restart", samples=2, seed=0, quotas=(10, 20, 40, 30), splits=(50, 50, 0))
        running = wait_for(lambda: _running(engine, rid), 300, "an attempt to run", stack, interval=0.05)
        private_pg.restart()
        wait_complete(engine, rid, stack, timeout=300)
        check_release_invariants(engine, rid, stack.storage)
        with engine.connect() as conn:
            lost = conn.execute(text("SELECT attempt_id, message FROM failures WHERE release_id = :r "
                                     "AND reason = 'worker_lost'"), {"r": rid}).all()
            deliveries = dict(conn.execute(text("SELECT id, deliveries FROM attempts WHERE release_id = :r "
                                                "AND status = 'accepted'"), {"r": rid}).all())
        assert not lost, f"an attempt of a live worker was queued again after the restart: {lost}"
        assert deliveries.get(running) == 1, deliveries
    finally:
        stack.stop()
        purge_queue(redis_url, stack.queue)
