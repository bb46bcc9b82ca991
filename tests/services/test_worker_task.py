"""The worker task (:func:`services.worker.tasks.process_attempt`) on its own against the real PostgreSQL:
what a delivery refuses (missing, busy, stale, inactive, final), an accepted sample, a failure that moves
the slot on, and a sample refused by a full quota."""

from __future__ import annotations

import uuid

import pytest
from sqlalchemy import text

from cadforge.release.layout import sample_relpath
from services.common import store
from services.common.settings import SchedulerSettings, WorkerSettings
from services.common.store.locks import slot_lock

from .conftest import create_release, purge_queue


@pytest.fixture
def planned(database, engine, redis_url, tmp_path):
    """A started release of 3 slots with every slot's first attempt queued (no workers)."""
    from services.scheduler.service import Scheduler

    rid = create_release(engine, name="task", samples=3, seed=31, quotas=(0, 50, 50, 0),
                         templates=["drilled_plate", "spacer_bushing", "l_bracket", "circular_flange"])
    settings = SchedulerSettings(database_url=database, broker_url=redis_url, queue=f"cf-task-{uuid.uuid4().hex[:8]}",
                                 queue_depth=100, storage=tmp_path)
    Scheduler(settings).tick()
    with engine.connect() as conn:
        attempts = [dict(r) for r in conn.execute(text(
            "SELECT a.*, r.root FROM attempts a JOIN releases r ON r.id = a.release_id "
            "WHERE a.release_id = :r ORDER BY slot"), {"r": rid}).mappings()]
    assert [a["status"] for a in attempts] == ["queued"] * 3
    yield rid, attempts, WorkerSettings(database_url=database, storage=tmp_path), tmp_path
    purge_queue(redis_url, settings.queue)
    with engine.begin() as conn:
        store.cancel_release(conn, rid)


def _process(attempt_id: int, settings: WorkerSettings) -> str:
    from services.worker.tasks import process_attempt

    return process_attempt(attempt_id, "test-worker", settings)


def _one(engine, sql: str, **params):
    with engine.connect() as conn:
        return tuple(conn.execute(text(sql), params).one())


def test_refusals(engine, planned):
    rid, attempts, settings, _ = planned
    first, second, third = attempts
    assert _process(10**9, settings) == "missing"
    with slot_lock(engine, rid, first["slot"]) as held:  # another delivery runs this slot
        assert held is not None
        assert _process(first["id"], settings) == "busy"
    with engine.begin() as conn:  # the slot's live attempt is another one
        conn.execute(text("UPDATE slots SET attempt_id = NULL WHERE release_id = :r AND slot = :s"),
                     {"r": rid, "s": second["slot"]})
    assert _process(second["id"], settings) == "stale"
    with engine.begin() as conn:
        conn.execute(text("UPDATE releases SET status = 'packaging' WHERE id = :r"), {"r": rid})
    assert _process(third["id"], settings) == "inactive"
    with engine.begin() as conn:
        conn.execute(text("UPDATE releases SET status = 'running' WHERE id = :r"), {"r": rid})
        store.cancel_release(conn, rid)
    assert _process(third["id"], settings) == "final"
    assert _one(engine, "SELECT status, deliveries FROM attempts WHERE id = :id", id=third["id"]) == ("cancelled", 0)


def test_an_accepted_sample_is_committed_and_recorded_once(engine, planned):
    rid, attempts, settings, storage = planned
    a = attempts[0]
    assert _process(a["id"], settings) == "accepted"
    assert _process(a["id"], settings) == "final"
    assert _one(engine, "SELECT status, outcome, deliveries, worker FROM attempts WHERE id = :id", id=a["id"]) == (
        "accepted", "accepted", 1, "test-worker")
    assert _one(engine, "SELECT relpath, worker, storage_path FROM samples WHERE release_id = :r", r=rid) == (
        sample_relpath(a["slot"]), "test-worker", f"{a['root']}/{sample_relpath(a['slot'])}")
    assert _one(engine, "SELECT status FROM slots WHERE release_id = :r AND slot = :s", r=rid, s=a["slot"]) == ("done",)
    root = store.release_dir(storage, a["root"])
    assert (root / sample_relpath(a["slot"]) / "metadata.json").is_file()
    assert not any((root / ".staging").iterdir())


def test_a_failure_moves_the_slot_on_and_releases_its_signature(engine, planned):
    rid, attempts, settings, storage = planned
    a = attempts[1]
    with engine.begin() as conn:  # a candidate whose program cannot run
        conn.execute(text("UPDATE attempts SET template = 'no_such_family' WHERE id = :id"), {"id": a["id"]})
    assert _process(a["id"], settings) == "failed:exec_error"
    assert _one(engine, "SELECT status, outcome, worker FROM attempts WHERE id = :id", id=a["id"]) == (
        "failed", "exec_error", "test-worker")
    assert _one(engine, "SELECT status, next_attempt FROM slots WHERE release_id = :r AND slot = :s",
                r=rid, s=a["slot"]) == ("pending", 1)
    assert _one(engine, "SELECT count(*) FROM signatures WHERE release_id = :r AND slot = :s", r=rid, s=a["slot"]) == (0,)
    assert _one(engine, "SELECT reason, final FROM failures WHERE attempt_id = :id", id=a["id"]) == ("exec_error", True)
    assert not (store.release_dir(storage, a["root"]) / sample_relpath(a["slot"])).exists()


def test_a_full_quota_refuses_the_sample_and_removes_its_folder(engine, planned):
    rid, attempts, settings, storage = planned
    a = attempts[2]
    with engine.begin() as conn:
        conn.execute(text("UPDATE quotas SET target = accepted WHERE release_id = :r AND level = :l"),
                     {"r": rid, "l": a["level"]})
    assert _process(a["id"], settings) == "quota_full"
    assert _one(engine, "SELECT status, outcome FROM attempts WHERE id = :id", id=a["id"]) == ("failed", "quota_full")
    assert _one(engine, "SELECT status FROM slots WHERE release_id = :r AND slot = :s", r=rid, s=a["slot"]) == (
        "exhausted",)
    assert not (store.release_dir(storage, a["root"]) / sample_relpath(a["slot"])).exists()
    assert _one(engine, "SELECT count(*) FROM samples WHERE release_id = :r", r=rid) == (0,)


def test_the_worker_claims_the_signature_or_moves_the_slot_on(engine, planned):
    """Planned without signatures (CADFORGE_CLAIM_SIGNATURES_IN=worker, the default), the worker claims a
    candidate's signature holding the slot's lock: one held by another slot is a ``duplicate_signature``
    failure that moves the slot on; a claimed one is recorded on the attempt and the sample."""
    from cadforge.release.engine import signature_of

    rid, attempts, settings, _ = planned
    dup, ran, other = attempts
    assert dup["signature"] is None and ran["signature"] is None
    held = signature_of(store.candidate_of(dup))
    with engine.begin() as conn:  # the other slot holds dup's signature
        conn.execute(text("INSERT INTO signatures (release_id, signature, slot) VALUES (:r, :s, :o)"),
                     {"r": rid, "s": held, "o": other["slot"]})
    assert _process(dup["id"], settings) == "failed:duplicate_signature"
    assert _one(engine, "SELECT status, outcome, message, deliveries FROM attempts WHERE id = :id", id=dup["id"]) == (
        "failed", "duplicate_signature", f"signature {held[:12]} already accepted (slot {other['slot']})", 1)
    assert _one(engine, "SELECT status, next_attempt FROM slots WHERE release_id = :r AND slot = :s",
                r=rid, s=dup["slot"]) == ("pending", 1)
    assert _one(engine, "SELECT slot FROM signatures WHERE release_id = :r AND signature = :s", r=rid, s=held) == (
        other["slot"],)
    assert _process(ran["id"], settings) == "accepted"
    sig = signature_of(store.candidate_of(ran))
    assert _one(engine, "SELECT a.signature, s.signature FROM attempts a JOIN samples s ON s.attempt_id = a.id "
                "WHERE a.id = :id", id=ran["id"]) == (sig, sig)
    assert _one(engine, "SELECT slot FROM signatures WHERE release_id = :r AND signature = :s", r=rid, s=sig) == (
        ran["slot"],)
