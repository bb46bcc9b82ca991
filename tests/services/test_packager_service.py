"""The packager service (:class:`services.packager.service.Packager`) on its own against the real
PostgreSQL: a release whose quotas are met is packaged, its splits written back and it is marked
complete; a re-run gives the same bytes; a slot still locked by a worker, or the release's lock held
by another packager, defers it; a failure marks the release failed with the error."""

from __future__ import annotations

import uuid

import pytest
from sqlalchemy import text

from cadforge.fsio import sha256_file
from cadforge.release.layout import SAMPLE_PREFIX, STAGING_DIR, split_list_path
from services.common import store
from services.common.settings import PackagerSettings, SchedulerSettings, WorkerSettings
from services.common.store.locks import PACKAGE_LOCK_SLOT, slot_lock

from .conftest import check_release_invariants, create_release, purge_queue, release_status

SAMPLES = 4


@pytest.fixture(scope="module")
def packaging_release(database, engine, redis_url, tmp_path_factory):
    """A release of 4 samples run to ``packaging`` in this process: scheduler ticks and worker tasks, no packager."""
    from services.scheduler.service import Scheduler
    from services.worker.tasks import process_attempt

    storage = tmp_path_factory.mktemp("storage")
    rid = create_release(engine, name="pack", samples=SAMPLES, seed=5, quotas=(0, 50, 50, 0), point_count=256,
                         image_size=64, splits=(50, 25, 25), templates=["drilled_plate", "spacer_bushing", "l_bracket", "circular_flange"])
    queue = f"cf-pack-{uuid.uuid4().hex[:8]}"
    scheduler = Scheduler(SchedulerSettings(database_url=database, broker_url=redis_url, queue=queue,
                                            queue_depth=100, storage=storage))
    worker = WorkerSettings(database_url=database, storage=storage)
    for _ in range(20):  # each round: plan the open slots, then run every queued attempt
        scheduler.tick()
        if release_status(engine, rid) != "running":
            break
        with engine.connect() as conn:
            queued = [i for (i,) in conn.execute(text(
                "SELECT id FROM attempts WHERE release_id = :r AND status = 'queued' ORDER BY id"), {"r": rid})]
        for attempt_id in queued:
            process_attempt(attempt_id, "test-worker", worker)
    purge_queue(redis_url, queue)
    assert release_status(engine, rid) == "packaging"
    return rid, PackagerSettings(database_url=database, storage=storage, packager_threads=2)


def _leftover(root):
    """A staging folder of slot 1 left by a worker (killed, or still writing it while it holds the slot's lock)."""
    folder = root / STAGING_DIR / f"{SAMPLE_PREFIX}_{1:07d}.a9"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _digests(root, files):
    return {f: sha256_file(root / f) for f in files}


def test_a_slot_locked_by_a_worker_or_another_packager_defers_it(engine, packaging_release):
    from services.packager.service import Packager

    rid, settings = packaging_release
    packager = Packager(settings)
    with slot_lock(engine, rid, PACKAGE_LOCK_SLOT) as held:  # another packager has the release
        assert held is not None
        assert packager.package(rid) is None and packager.tick() == []
    with engine.connect() as conn:
        root = store.release_dir(settings.storage, store.get_release(conn, rid)["root"])
    leftover = _leftover(root)  # a worker still writes slot 1 (it holds the lock)
    with slot_lock(engine, rid, 1) as held:
        assert held is not None
        assert packager.package(rid) is None
    assert release_status(engine, rid) == "packaging" and leftover.is_dir()  # removed once the lock is free


def test_packages_marks_complete_writes_splits_and_reruns_identically(engine, packaging_release):
    from services.packager.service import Packager

    rid, settings = packaging_release
    packager = Packager(settings)
    with engine.connect() as conn:
        leftover = _leftover(store.release_dir(settings.storage, store.get_release(conn, rid)["root"]))
    assert packager.tick() == [rid]
    assert not leftover.exists()
    assert release_status(engine, rid) == "complete"
    result = check_release_invariants(engine, rid, settings.storage)
    release, root = result["release"], result["root"]
    stored = release["packaged"]
    assert stored["samples"] == SAMPLES and "dataset_manifest.json" in stored["files"]
    assert stored["reconciled"] == {"adopted": 0, "removed": 0, "staging_removed": 1, "busy": 0}  # the leftover
    with engine.connect() as conn:
        splits = dict(conn.execute(text("SELECT relpath, split FROM samples WHERE release_id = :r"), {"r": rid}).all())
    assert set(splits.values()) <= {"train", "validation", "test"} and None not in splits.values()
    for name in ("train", "validation", "test"):
        listed = (root / split_list_path(name)).read_text().split()
        assert sorted(listed) == sorted(p for p, s in splits.items() if s == name)
    before = _digests(root, stored["files"])
    assert packager.package(rid) is None  # complete: nothing to do without force
    again = packager.package(rid, force=True)
    assert again is not None and again.release_id == rid and again.samples == SAMPLES
    assert again.stored()["files"] == stored["files"] and _digests(root, stored["files"]) == before
    assert release_status(engine, rid) == "complete"


def test_a_packaging_failure_marks_the_release_failed(engine, database, tmp_path):
    from services.packager.service import Packager

    rid = create_release(engine, name="broken", samples=2, seed=1)
    with engine.begin() as conn:  # a release in packaging whose folder cannot be made: its root is a file
        conn.execute(text("UPDATE releases SET status = 'packaging' WHERE id = :r"), {"r": rid})
        root = store.get_release(conn, rid)["root"]
    (tmp_path / root).write_text("not a folder")
    packager = Packager(PackagerSettings(database_url=database, storage=tmp_path))
    with pytest.raises(Exception):  # noqa: B017  (whatever the library raises is recorded)
        packager.package(rid)
    with engine.connect() as conn:
        status, error = conn.execute(text("SELECT status, error FROM releases WHERE id = :r"), {"r": rid}).one()
    assert status == "failed" and error.startswith("packaging failed: ")
    assert packager.tick() == []
