"""The PostgreSQL state directly: the migration matches the models, the accepting transaction's
quota condition and constraints, concurrent dispatchers, duplicate deliveries and the reconciler
(adopt a verified committed folder, remove corrupt, stale and stray ones)."""

from __future__ import annotations

import dataclasses
import shutil
import threading
import time
import uuid
from pathlib import Path

import pytest
from sqlalchemy import text
from sqlalchemy.exc import IntegrityError

from cadforge.release.execution import commit_sample, execute_candidate
from cadforge.release.layout import sample_relpath
from cadforge.release.records import SampleSummary
from services.common import store
from services.common.settings import SchedulerSettings, WorkerSettings
from services.common.store import attempts as attempt_store

from .conftest import create_release


def test_migration_matches_the_models(engine):
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext

    from services.common.models import metadata

    with engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn, opts={"compare_type": True}), metadata)
        checks = {r[0] for r in conn.execute(text("SELECT conname FROM pg_constraint WHERE contype = 'c'"))}
        version = conn.execute(text("SELECT version_num FROM alembic_version")).scalar_one()
    assert diff == []
    assert {"ck_quotas_accepted_within_target", "ck_releases_status", "ck_attempts_status"} <= checks
    assert version == "0002"  # 0002: the split named validation


def _scheduler(database, redis_url, **kw) -> Scheduler:  # noqa: F821
    from services.scheduler.service import Scheduler

    settings = SchedulerSettings(database_url=database, broker_url=redis_url, queue=f"cf-state-{uuid.uuid4().hex[:8]}",
                                 **kw)
    return Scheduler(settings)


def _drop_queue(scheduler) -> None:
    from .conftest import purge_queue

    purge_queue(scheduler.settings.broker_url, scheduler.settings.queue)


def test_concurrent_dispatchers_take_each_slot_once(database, engine, redis_url):
    rid = create_release(engine, name="dispatch", samples=60, seed=4)
    schedulers = [_scheduler(database, redis_url, queue_depth=1000) for _ in range(4)]
    for s in schedulers[1:]:
        s.settings = s.settings.model_copy(update={"queue": schedulers[0].settings.queue})
    with engine.begin() as conn:
        store.start_release(conn, rid)
    with engine.connect() as conn:
        releases = [dict(conn.execute(text("SELECT * FROM releases WHERE id = :r"), {"r": rid}).mappings().one())]
    barrier = threading.Barrier(len(schedulers))
    errors = []

    def run(s):
        try:
            barrier.wait()
            for _ in range(5):
                s.dispatch(releases)
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(s,)) for s in schedulers]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    try:
        assert not errors, errors
        with engine.connect() as conn:
            live = conn.execute(text("SELECT slot, count(*) FROM attempts WHERE release_id = :r AND status = 'queued' "
                                     "GROUP BY slot"), {"r": rid}).all()
            dispatches = conn.execute(text("SELECT max(dispatches) FROM attempts WHERE release_id = :r"),
                                      {"r": rid}).scalar_one()
            pending = conn.execute(text("SELECT count(*) FROM slots WHERE release_id = :r AND status = 'pending'"),
                                   {"r": rid}).scalar_one()
        assert len(live) == 60 and {n for _, n in live} == {1} and dispatches == 1 and pending == 0
        assert schedulers[0].redis.llen(schedulers[0].settings.queue) == 60  # one message per slot
        assert sum(s.stats["dispatched"] for s in schedulers) == 60
    finally:
        _drop_queue(schedulers[0])
        with engine.begin() as conn:
            store.cancel_release(conn, rid)


@pytest.fixture
def planned(database, engine, redis_url, tmp_path):
    """A started release of 4 slots with every slot's first attempt planned (no workers)."""
    rid = create_release(engine, name="state", samples=4, seed=12, quotas=(0, 50, 50, 0),
                         templates=["drilled_plate", "spacer_bushing", "l_bracket", "circular_flange"])
    scheduler = _scheduler(database, redis_url, queue_depth=100, storage=tmp_path, claim_signatures_in="scheduler")
    scheduler.tick()
    with engine.connect() as conn:
        attempts = [dict(r) for r in conn.execute(text(
            "SELECT a.*, r.root, r.spec_json FROM attempts a JOIN releases r ON r.id = a.release_id "
            "WHERE a.release_id = :r AND a.status = 'queued' ORDER BY slot"), {"r": rid}).mappings()]
    assert len(attempts) == 4
    yield rid, attempts, scheduler, tmp_path
    _drop_queue(scheduler)
    with engine.begin() as conn:
        store.cancel_release(conn, rid)


def _produce(attempt: dict, storage: Path) -> tuple[Path, SampleSummary]:
    """Run an attempt's candidate in the sandbox and commit its folder, without recording it."""
    root = store.release_dir(storage, attempt["root"])
    result = execute_candidate(store.candidate_of(attempt), attempt["spec_json"], str(root))
    assert result.summary is not None and result.staging is not None, result
    return commit_sample(root, Path(result.staging), attempt["slot"]), result.summary


def test_accepting_is_conditional_and_constrained(engine, planned):
    rid, attempts, _, storage = planned
    first = attempts[0]
    _, result = _produce(first, storage)
    with engine.begin() as conn:
        assert attempt_store.accept(conn, rid, store.candidate_of(first), result, "w", 1.0) == "accepted"
    with engine.begin() as conn:  # the same delivery again: the slot is done, nothing changes
        assert attempt_store.accept(conn, rid, store.candidate_of(first), result, "w", 1.0) == "duplicate"
    level = first["level"]
    with engine.begin() as conn:  # a full level refuses another sample (the UPDATE's condition)
        conn.execute(text("UPDATE quotas SET target = accepted WHERE release_id = :r AND level = :l"),
                     {"r": rid, "l": level})
    other = next(a for a in attempts[1:] if a["level"] == level)
    fake = dataclasses.replace(result, sample_id="cf_x", relpath=sample_relpath(other["slot"]),
                               hashes={**result.hashes, "signature": "f" * 64})
    with engine.begin() as conn:
        assert attempt_store.accept(conn, rid, store.candidate_of(other), fake, "w", 1.0) == "quota_full"
    with engine.connect() as conn:
        n = conn.execute(text("SELECT count(*) FROM samples WHERE release_id = :r"), {"r": rid}).scalar_one()
        assert n == 1
        conn.commit()
        with pytest.raises(IntegrityError):  # the CHECK constraint backs the condition
            with conn.begin():
                conn.execute(text("UPDATE quotas SET accepted = target + 1 WHERE release_id = :r AND level = :l"),
                             {"r": rid, "l": level})
        with pytest.raises(IntegrityError):  # one signature per release
            with conn.begin():
                conn.execute(text("INSERT INTO signatures (release_id, signature, slot) "
                                  "SELECT release_id, signature, slot + 1 FROM signatures WHERE release_id = :r LIMIT 1"),
                             {"r": rid})
    with engine.begin() as conn:
        conn.execute(text("UPDATE quotas SET target = 2 WHERE release_id = :r AND level = :l"), {"r": rid, "l": level})


def test_reconciler_adopts_verified_folders_and_removes_others(database, engine, planned):
    from services.common.reconcile import orphans, reconcile_release
    from services.worker.tasks import process_attempt

    rid, attempts, _, storage = planned
    adopt, corrupt, stale, clean = attempts
    root = store.release_dir(storage, adopt["root"])
    _produce(adopt, storage)                      # committed, then the worker "died" before recording it
    bad, _ = _produce(corrupt, storage)           # committed, then a file changed on disk
    (bad / "program.py").write_text("# tampered\n")
    folder, _ = _produce(stale, storage)          # a folder of another attempt than the slot's live one
    meta = (folder / "metadata.json").read_text().replace('"attempt": 0', '"attempt": 5')
    (folder / "metadata.json").write_text(meta)
    (root / "shard_0000" / "cf_0000999").mkdir()  # not a slot of this release
    (root / "shard_0000" / "stray.txt").write_text("x")
    (root / ".staging" / "cf_0000004.a0").mkdir(parents=True)  # a partial folder
    with engine.connect() as conn:
        release = store.get_release(conn, rid)
    report = reconcile_release(engine, release, storage)
    assert report.as_dict() == {"adopted": 1, "removed": 4, "staging_removed": 1, "busy": 0}
    assert orphans(engine, release, storage) == {"partial": [], "unrecorded": [], "missing": []}
    with engine.connect() as conn:
        rows = conn.execute(text("SELECT slot, worker FROM samples WHERE release_id = :r"), {"r": rid}).all()
        status = conn.execute(text("SELECT status FROM attempts WHERE id = :id"), {"id": adopt["id"]}).scalar_one()
    assert rows == [(adopt["slot"], "reconciler")] and status == "accepted"

    # the workers' view: a duplicate delivery of the adopted attempt does nothing; the others run now
    settings = WorkerSettings(database_url=database, storage=storage)
    assert process_attempt(adopt["id"], "test-worker", settings) == "final"
    for a in (corrupt, stale, clean):
        assert process_attempt(a["id"], "test-worker", settings) == "accepted"
        assert process_attempt(a["id"], "test-worker", settings) == "final"
    # a worker that finds its slot's folder committed but unrecorded adopts it instead of running again
    with engine.begin() as conn:
        conn.execute(text("DELETE FROM samples WHERE release_id = :r AND slot = :s"), {"r": rid, "s": clean["slot"]})
        conn.execute(text("UPDATE quotas SET accepted = accepted - 1 WHERE release_id = :r AND level = :l"),
                     {"r": rid, "l": clean["level"]})
        conn.execute(text("UPDATE attempts SET status = 'running' WHERE id = :id"), {"id": clean["id"]})
        conn.execute(text("UPDATE slots SET status = 'active' WHERE release_id = :r AND slot = :s"),
                     {"r": rid, "s": clean["slot"]})
        # the last accepted sample had handed the release to the packager; unrecorded, it is running again
        conn.execute(text("UPDATE releases SET status = 'running', quotas_met_at = NULL WHERE id = :r"), {"r": rid})
    assert process_attempt(clean["id"], "test-worker", settings) == "adopted"
    with engine.connect() as conn:
        assert conn.execute(text("SELECT sum(accepted) FROM quotas WHERE release_id = :r"), {"r": rid}).scalar_one() == 4
        distributed = dict(conn.execute(text("SELECT slot, hashes FROM samples WHERE release_id = :r"), {"r": rid}).all())
    shutil.rmtree(root)

    # the same spec generated embedded (cadforge generate) gives the same samples
    from cadforge.release.embedded import generate_release
    from cadforge.release.sqlite_store import SqliteReleaseStore

    out = storage / "embedded"
    assert generate_release(out, store.spec_of(release), workers=1, progress=False, package=False).complete
    state = SqliteReleaseStore(out / ".cadforge" / "state.sqlite")
    try:
        assert {r["slot"]: r["hashes"] for r in state.samples()} == distributed
    finally:
        state.close()


def test_poison_attempt_is_recorded_not_looped(database, engine, planned):
    """An attempt whose workers keep dying is a crash after max_deliveries; its slot moves to the next attempt."""
    rid, attempts, scheduler, storage = planned
    victim = attempts[1]
    settings = WorkerSettings(database_url=database, storage=storage, max_deliveries=2)
    with engine.begin() as conn:  # two deliveries that died mid-run
        conn.execute(text("UPDATE attempts SET deliveries = 2, status = 'running', worker = 'gone' WHERE id = :id"),
                     {"id": victim["id"]})
    assert process_attempt_poison(victim["id"], settings) == "poison"
    with engine.connect() as conn:
        row = conn.execute(text("SELECT status, outcome FROM attempts WHERE id = :id"), {"id": victim["id"]}).one()
        slot = conn.execute(text("SELECT status, next_attempt FROM slots WHERE release_id = :r AND slot = :s"),
                            {"r": rid, "s": victim["slot"]}).one()
    assert tuple(row) == ("failed", "crash") and tuple(slot) == ("pending", 1)
    scheduler.tick()  # re-planned with the next attempt
    with engine.connect() as conn:
        nxt = conn.execute(text("SELECT attempt, status FROM attempts WHERE release_id = :r AND slot = :s "
                                "ORDER BY attempt DESC LIMIT 1"), {"r": rid, "s": victim["slot"]}).one()
    assert tuple(nxt) == (1, "queued")


def process_attempt_poison(attempt_id, settings):
    from services.worker.tasks import process_attempt

    return process_attempt(attempt_id, "test-worker", settings)


def test_deferred_commit_overlaps_the_next_candidate_and_holds_the_slot(database, engine, planned):
    """A deferred sample is recorded while the next candidate runs; until then its slot is locked
    (a duplicate delivery is ``busy``) and its attempt is running; the timer records the last one."""
    from services.common.reconcile import orphans
    from services.worker.deferred_commit import DeferredCommit
    from services.worker.tasks import process_attempt

    rid, attempts, _, storage = planned
    settings = WorkerSettings(database_url=database, storage=storage)
    first, second, third = attempts[:3]
    deferred = DeferredCommit(delay_s=60)  # only a fork or a flush finishes the work here

    def status(a):
        with engine.connect() as conn:
            return conn.execute(text("SELECT status FROM attempts WHERE id = :id"), {"id": a["id"]}).scalar_one()

    assert process_attempt(first["id"], "test-worker", settings, deferred) == "committing"
    assert deferred.pending and status(first) == "running"
    assert process_attempt(first["id"], "test-worker", settings, deferred) == "busy"  # the lock goes with the work
    assert process_attempt(second["id"], "test-worker", settings, deferred) == "committing"
    assert status(first) == "accepted" and status(second) == "running"  # recorded after the second one forked
    deferred.flush()
    assert not deferred.pending and status(second) == "accepted"

    quick = DeferredCommit(delay_s=0.05)
    assert process_attempt(third["id"], "test-worker", settings, quick) == "committing"
    deadline = time.monotonic() + 10
    while status(third) != "accepted":
        assert time.monotonic() < deadline, "the timer did not record the sample"
        time.sleep(0.05)
    assert threading.active_count() < 10
    with engine.connect() as conn:
        release = store.get_release(conn, rid)
        held = conn.execute(text("SELECT count(*) FROM pg_locks WHERE locktype = 'advisory' "
                                 "AND database = (SELECT oid FROM pg_database WHERE datname = current_database())")).scalar_one()
    assert held == 0
    assert orphans(engine, release, storage) == {"partial": [], "unrecorded": [], "missing": []}


def test_slot_locks_are_exclusive_and_released(engine, planned):
    from services.common.store.locks import attempt_slot_lock, slot_lock

    rid, attempts, _, _ = planned
    a = attempts[0]
    with slot_lock(engine, rid, a["slot"]) as conn:
        assert conn is not None
        with slot_lock(engine, rid, a["slot"]) as other, attempt_slot_lock(engine, a["id"]) as by_attempt:
            assert other is None and by_attempt is False
        with attempt_slot_lock(engine, 10**9) as missing:
            assert missing is None
    with attempt_slot_lock(engine, a["id"]) as conn:
        assert conn not in (None, False)
        with slot_lock(engine, rid, a["slot"]) as other:
            assert other is None
    with slot_lock(engine, rid, a["slot"]) as conn, engine.connect() as probe:
        assert conn is not None
        held = probe.execute(text("SELECT count(*) FROM pg_locks WHERE locktype = 'advisory' "
                                 "AND database = (SELECT oid FROM pg_database WHERE datname = current_database())")).scalar_one()
        assert held == 1
