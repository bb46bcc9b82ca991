"""The scheduler's pieces on their own, against the real PostgreSQL and Redis: dispatch (planning through
the release engine: duplicate signatures, exhaustion, the queue depth), recovery of lost tasks, hand-off."""

from __future__ import annotations

import uuid

import pytest
from sqlalchemy import text

from cadforge.release.engine import signature_of
from cadforge.release.planner import planner_for
from services.common import store
from services.common.settings import SchedulerSettings

from .conftest import create_release, purge_queue


@pytest.fixture
def scheduler(database, redis_url, tmp_path):
    from services.scheduler.service import Scheduler

    settings = SchedulerSettings(database_url=database, broker_url=redis_url, queue=f"cf-sched-{uuid.uuid4().hex[:8]}",
                                 queue_depth=100, storage=tmp_path, lost_grace_s=0.05, requeue_after_s=3600.0,
                                 claim_signatures_in="scheduler")  # planning's claims are tested here
    s = Scheduler(settings)
    yield s
    purge_queue(settings.broker_url, settings.queue)


@pytest.fixture
def release(engine):
    rid = create_release(engine, name="sched", samples=4, seed=21, max_attempts=3)
    with engine.begin() as conn:
        store.start_release(conn, rid)
        row = dict(conn.execute(text("SELECT * FROM releases WHERE id = :r"), {"r": rid}).mappings().one())
    yield row
    with engine.begin() as conn:
        store.cancel_release(conn, rid)


def _rows(engine, sql: str, **params):
    with engine.connect() as conn:
        return [tuple(r) for r in conn.execute(text(sql), params)]


def test_dispatch_queues_one_attempt_per_slot_up_to_the_depth(engine, scheduler, release):
    scheduler.settings = scheduler.settings.model_copy(update={"queue_depth": 3})
    assert scheduler.dispatch([release]) == 3
    assert scheduler.dispatch([release]) == 0  # the queue is full
    rows = _rows(engine, "SELECT slot, attempt, status, dispatches FROM attempts WHERE release_id = :r ORDER BY slot",
                 r=release["id"])
    assert rows == [(1, 0, "queued", 1), (2, 0, "queued", 1), (3, 0, "queued", 1)]
    assert scheduler.redis.llen(scheduler.settings.queue) == 3
    planner = planner_for(release["spec_json"])
    [(sig,)] = _rows(engine, "SELECT signature FROM attempts WHERE release_id = :r AND slot = 1", r=release["id"])
    assert sig == signature_of(planner.candidate(1, 0))
    assert _rows(engine, "SELECT status, next_attempt FROM slots WHERE release_id = :r ORDER BY slot",
                 r=release["id"]) == [("active", 1), ("active", 1), ("active", 1), ("pending", 0)]


def test_a_held_signature_is_a_duplicate_then_the_slot_is_exhausted(engine, scheduler, release):
    rid = release["id"]
    planner = planner_for(release["spec_json"])
    held = signature_of(planner.candidate(1, 0))
    with engine.begin() as conn:  # slot 4 holds slot 1's first signature
        conn.execute(text("INSERT INTO signatures (release_id, signature, slot) VALUES (:r, :s, 4)"),
                     {"r": rid, "s": held})
    scheduler.dispatch([release])
    rows = _rows(engine, "SELECT attempt, status, outcome, message FROM attempts WHERE release_id = :r AND slot = 1 "
                 "ORDER BY attempt", r=rid)
    assert rows[0] == (0, "failed", "duplicate_signature", f"signature {held[:12]} already accepted (slot 4)")
    assert rows[1][:2] == (1, "queued")
    assert _rows(engine, "SELECT reason, worker, final FROM failures WHERE release_id = :r", r=rid) == [
        ("duplicate_signature", "scheduler", True)]
    # every attempt of slot 2 collides: it is exhausted, never dispatched
    with engine.begin() as conn:
        conn.execute(text("UPDATE slots SET status = 'pending', next_attempt = 0 WHERE release_id = :r AND slot = 2"),
                     {"r": rid})
        conn.execute(text("DELETE FROM attempts WHERE release_id = :r AND slot = 2"), {"r": rid})
        conn.execute(text("DELETE FROM signatures WHERE release_id = :r AND slot = 2"), {"r": rid})
        for a in range(3):
            conn.execute(text("INSERT INTO signatures (release_id, signature, slot) VALUES (:r, :s, 3) "
                              "ON CONFLICT DO NOTHING"), {"r": rid, "s": signature_of(planner.candidate(2, a))})
    scheduler.dispatch([release])
    assert _rows(engine, "SELECT status, next_attempt FROM slots WHERE release_id = :r AND slot = 2", r=rid) == [
        ("exhausted", 3)]
    assert [r[0] for r in _rows(engine, "SELECT outcome FROM attempts WHERE release_id = :r AND slot = 2", r=rid)] == [
        "duplicate_signature"] * 3


def test_recovery_requeues_a_running_attempt_whose_worker_is_gone(engine, scheduler, release):
    scheduler.dispatch([release])
    rid = release["id"]
    [(aid,)] = _rows(engine, "SELECT id FROM attempts WHERE release_id = :r AND slot = 1", r=rid)
    with engine.begin() as conn:
        conn.execute(text("UPDATE attempts SET status = 'running', started_at = now(), worker = 'gone' WHERE id = :id"),
                     {"id": aid})
    assert scheduler.recover_running() == 1
    assert _rows(engine, "SELECT status, dispatched_at IS NULL FROM attempts WHERE id = :id", id=aid) == [
        ("queued", True)]
    assert _rows(engine, "SELECT reason, final FROM failures WHERE attempt_id = :id", id=aid) == [("worker_lost", False)]
    assert scheduler.publish_undispatched() == 1
    assert _rows(engine, "SELECT dispatches FROM attempts WHERE id = :id", id=aid) == [(2,)]


def test_recovery_republishes_a_queued_attempt_missing_from_the_broker(engine, scheduler, release):
    import time

    scheduler.dispatch([release])
    purge_queue(scheduler.settings.broker_url, scheduler.settings.queue)  # a Redis restart lost the messages
    time.sleep(0.2)  # past lost_grace_s
    assert scheduler.recover_queued() == 0  # missing at one look only
    time.sleep(1.1)
    assert scheduler.recover_queued() == 4
    assert scheduler.publish_undispatched() == 4
    assert scheduler.redis.llen(scheduler.settings.queue) == 4


def test_handoff_to_packaging_or_incomplete(engine, scheduler, release):
    rid = release["id"]
    assert scheduler.handoff(rid) is None
    with engine.begin() as conn:
        conn.execute(text("UPDATE slots SET status = 'exhausted' WHERE release_id = :r"), {"r": rid})
    assert scheduler.handoff(rid) == "incomplete"
    assert _rows(engine, "SELECT status, error FROM releases WHERE id = :r", r=rid) == [
        ("incomplete", "4 slot(s) exhausted their attempts")]
    with engine.begin() as conn:
        conn.execute(text("UPDATE releases SET status = 'running' WHERE id = :r"), {"r": rid})
        conn.execute(text("UPDATE quotas SET accepted = target WHERE release_id = :r"), {"r": rid})
    assert scheduler.handoff(rid) == "packaging"
    assert scheduler.handoff(rid) is None  # once
