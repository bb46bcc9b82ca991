"""The distributed release on object storage: ``CADFORGE_STORAGE=s3://...`` with real Celery workers, scheduler
and packager processes, PostgreSQL, Redis and a SeaweedFS S3 server; the workers share no folder.

One small release (8 samples, 16 points, 64 px views) with two faults: the first worker's pool child is killed
with -9 between a sample's upload and its record (``CADFORGE_CRASH_AT=commit.synced:1``), and the S3 server
is restarted mid-run. The release completes with exactly its quotas, no orphan or partial prefix after
reconciliation (the uploaded sample was adopted: its hashes verify), the bucket verifies clean, and
its sample hashes equal those of the same spec generated on a local path.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from sqlalchemy import text

from cadforge.crashpoint import ENV as CRASH_ENV
from cadforge.release.storage import ObjectStorage, list_files, storage_for
from services.worker.commit_target import commit_target, process_work_dir
from tests.storage_fixtures import s3_bucket, s3_server  # noqa: F401 - the fixtures

from .conftest import accepted, check_release_invariants, create_release, wait_complete, wait_for

SPEC = {"name": "bucket", "samples": 8, "seed": 23, "quotas": (25, 25, 25, 25), "splits": (50, 25, 25),
        "point_count": 16, "image_size": 64}


def _pool_child_killed(stack) -> bool:
    log = (stack.logs / "w1.log").read_text(errors="replace")
    return "exited with 'signal 9 (SIGKILL)'" in log


def test_distributed_release_on_a_bucket_survives_a_kill_and_a_server_restart(
        stack_factory, engine, redis_url, s3_server, s3_bucket, tmp_path):  # noqa: F811
    url = f"{s3_bucket}/releases"
    work = tmp_path / "work"
    stack = stack_factory(redis_url, CADFORGE_STORAGE=url, CADFORGE_WORK_DIR=work, CADFORGE_LOST_GRACE_S=3)
    stack.env[CRASH_ENV] = "commit.synced:1"  # w1's pool child dies after its first upload, before the record
    stack.worker("w1")
    del stack.env[CRASH_ENV]
    stack.worker("w2")
    stack.scheduler()
    stack.packager()
    rid = create_release(engine, **SPEC)

    wait_for(lambda: _pool_child_killed(stack), 180, "w1's pool child to be killed at commit.synced", stack)
    stack.kill("w1")  # and the worker with it (its next pool child would crash again), then restarted
    stack.worker("w1")
    wait_for(lambda: accepted(engine, rid) >= 3, 180, "3 accepted samples", stack)
    s3_server.stop()  # uploads fail meanwhile; their attempts are queued again
    time.sleep(2)
    s3_server.start()
    wait_complete(engine, rid, stack, timeout=240)

    # quotas, no orphan or partial prefix, and cadforge verify's check of the release read from the bucket
    # (the command itself on a URL: tests/release/test_storage.py)
    result = check_release_invariants(engine, rid, url)
    release_url = result["root"]
    assert release_url == f"{url}/{result['release']['root']}"
    assert result["verify"]["ok"] and result["verify"]["samples"] == SPEC["samples"]
    assert result["verify"]["checks"]["files_hashed"] > 10 * SPEC["samples"]
    bucket = storage_for(release_url)
    assert isinstance(bucket, ObjectStorage)
    assert not any(rel.startswith(".staging") for rel in list_files(bucket.root))  # staging stays on the workers
    assert [p.name for p in work.glob(f"*/{result['release']['root']}/.staging")]  # the workers staged here

    with engine.connect() as conn:
        lost = conn.execute(text("SELECT count(*) FROM failures WHERE release_id = :r AND reason = 'worker_lost'"),
                            {"r": rid}).scalar_one()
        adopted = conn.execute(text("SELECT count(*) FROM samples WHERE release_id = :r AND worker = 'reconciler'"),
                               {"r": rid}).scalar_one()
        hashes = dict(conn.execute(text("SELECT slot, hashes FROM samples WHERE release_id = :r"), {"r": rid}).all())
        storage_paths = conn.execute(text("SELECT storage_path FROM samples WHERE release_id = :r"),
                                     {"r": rid}).scalars().all()
    assert lost >= 1 and adopted >= 1, (lost, adopted)  # the killed upload was adopted, not run again
    assert all(bucket.exists(p.split("/", 1)[1]) for p in storage_paths)
    stack.stop()  # the CPUs to the local generation

    # the same spec on a local path (cadforge generate) gives byte-identical samples
    from cadforge.release.embedded import generate_release
    from cadforge.release.spec import ReleaseSpec
    from cadforge.release.sqlite_store import SqliteReleaseStore

    out = tmp_path / "local"
    assert generate_release(out, ReleaseSpec(**SPEC), workers=1, progress=False, package=False).complete
    state = SqliteReleaseStore(out / ".cadforge" / "state.sqlite")
    try:
        assert {r["slot"]: r["hashes"] for r in state.samples()} == hashes
    finally:
        state.close()


def test_work_folder_per_process_and_stale_ones_removed(tmp_path, monkeypatch):
    """A bucket's staging is local, in this process's folder; folders of gone processes are removed at first use."""
    from services.worker import commit_target as module

    monkeypatch.setattr(module, "_process_dirs", {})
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = tmp_path / gone.stdout.strip()
    (dead / "release-000001" / ".staging" / "cf_0000001.a0").mkdir(parents=True)
    live = tmp_path / str(os.getppid())  # a live process's folder (pytest's parent) is kept
    live.mkdir()
    stale_own = tmp_path / str(os.getpid())
    (stale_own / "old").mkdir(parents=True)

    mine = process_work_dir(tmp_path)
    assert mine == stale_own and not (mine / "old").exists() and not dead.exists() and live.is_dir()
    assert process_work_dir(tmp_path) == mine  # made once per process
    target = commit_target("s3://some-bucket/releases", "release-000007", str(tmp_path))
    assert isinstance(target.storage, ObjectStorage) and target.storage.location == "s3://some-bucket/releases/release-000007"
    assert target.staging(3, 1) == mine / "release-000007" / ".staging" / "cf_0000003.a1"
    local = commit_target(str(tmp_path / "mounted"), "release-000007", str(tmp_path))
    assert local.staging_root == Path(tmp_path / "mounted" / "release-000007")  # a folder: staged beside it (rename)
