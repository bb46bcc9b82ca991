"""Faults during one run: a worker killed with -9 twice (and restarted), one task delivered twice on
purpose, Redis restarted once. The release completes with exactly the quota per level, no duplicate
signature, no partial folder and no orphan after reconciliation, and passes verify."""

from __future__ import annotations

import re

from sqlalchemy import text

from services.common.broker import TASK_NAME, make_celery
from services.common.settings import CommonSettings

from .conftest import PrivateRedis, accepted, check_release_invariants, create_release, wait_complete, wait_for

SAMPLES = 40


def _running_on(engine, rid: int, node: str):
    with engine.connect() as conn:
        return conn.execute(text("SELECT id FROM attempts WHERE release_id = :r AND status = 'running' "
                                 "AND worker LIKE :w ORDER BY id LIMIT 1"), {"r": rid, "w": f"{node}-%"}).scalar()


def _kill(stack, engine, name: str, attempt_id: int, killed: list[int]) -> None:
    """kill -9 the worker's process group and restart it; the attempt counts if it was still running."""
    stack.kill(name)
    with engine.connect() as conn:
        status = conn.execute(text("SELECT status FROM attempts WHERE id = :id"), {"id": attempt_id}).scalar_one()
    if status == "running":  # else it finished in the instant before the kill
        killed.append(attempt_id)
    stack.worker(name)


def test_kill_workers_duplicate_delivery_and_redis_restart(stack_factory, engine, tmp_path):
    redis = PrivateRedis(tmp_path / "redis")
    redis.start()
    try:
        stack = stack_factory(redis.url, CADFORGE_LOST_GRACE_S=3)
        for name in ("w1", "w2"):
            stack.worker(name)
        stack.scheduler()
        stack.packager()
        rid = create_release(engine, name="faults", samples=SAMPLES, seed=21, quotas=(10, 20, 40, 30))
        producer = make_celery(CommonSettings(broker_url=redis.url, queue=stack.queue))

        # 1. kill -9 the first worker (with its pool and sandbox children) while it runs an attempt
        killed: list[int] = []
        _kill(stack, engine, "w1", wait_for(lambda: accepted(engine, rid) >= 3 and _running_on(engine, rid, "w1"), 120,
                                            "w1 to run an attempt", stack, interval=0.05), killed)

        # 2. deliver tasks twice on purpose: one that runs now, one that is accepted already
        running = wait_for(lambda: _running_on(engine, rid, "w2") or _running_on(engine, rid, "w1"), 120,
                           "an attempt to run", stack, interval=0.05)
        with engine.connect() as conn:
            done = conn.execute(text("SELECT id FROM attempts WHERE release_id = :r AND status = 'accepted' "
                                     "ORDER BY id LIMIT 1"), {"r": rid}).scalar_one()
        for aid in (running, done):
            producer.send_task(TASK_NAME, args=[aid], queue=stack.queue)

        # 3. restart Redis once (its lists, queued tasks included, are lost: nothing is persisted)
        wait_for(lambda: accepted(engine, rid) >= 14, 180, "14 accepted samples", stack)
        redis.restart()

        # 4. kill -9 the second worker while it runs an attempt
        _kill(stack, engine, "w2", wait_for(lambda: accepted(engine, rid) >= 22 and _running_on(engine, rid, "w2"), 180,
                                            "w2 to run an attempt", stack, interval=0.05), killed)

        wait_complete(engine, rid, stack, timeout=300)
        check_release_invariants(engine, rid, stack.storage)

        with engine.connect() as conn:
            lost = conn.execute(text("SELECT attempt_id FROM failures WHERE release_id = :r AND reason = 'worker_lost'"),
                                {"r": rid}).scalars().all()
            deliveries = dict(conn.execute(text("SELECT id, deliveries FROM attempts WHERE id = ANY(:ids)"),
                                           {"ids": killed + [running, done]}).all())
            statuses = dict(conn.execute(text("SELECT id, status FROM attempts WHERE id = ANY(:ids)"),
                                         {"ids": killed + [running, done]}).all())
            republished = conn.execute(text("SELECT count(*) FROM attempts WHERE release_id = :r AND dispatches > 1"),
                                       {"r": rid}).scalar_one()
            adopted = set(conn.execute(text("SELECT attempt_id FROM samples WHERE release_id = :r AND worker = 'reconciler'"),
                                       {"r": rid}).scalars().all())
        # the killed attempts were recovered (re-queued after their worker died) and then accepted: run
        # again by a second delivery, or, when the kill fell between a deferred commit's rename and its
        # record, adopted by the reconciler (its folder verified) before a second delivery started
        assert killed and set(killed) <= set(lost), (killed, lost)
        assert all(statuses[a] == "accepted" for a in killed + [running, done]), statuses
        assert all(deliveries[a] >= 2 or (a in adopted and deliveries[a] == 1) for a in killed), (deliveries, adopted)
        assert deliveries[done] == 1  # the duplicate of a finished attempt did nothing
        assert republished >= len(killed)
        logs = "".join(p.read_text(errors="replace") for p in stack.logs.glob("w*.log"))
        assert re.search(rf"attempt {done}: final", logs), "the duplicate delivery was not seen as done"
        assert re.search(rf"attempt {running}: (busy|final)", logs), "the duplicate of a running task ran again"
    finally:
        redis.stop()
