"""The task: run one attempt in the pipeline's sandbox, commit its folder, record it in one transaction.

Delivery is at least once (acks_late, reject_on_worker_lost, Redis visibility timeout); the
database makes it effectively once:

* a session advisory lock on (release, slot) is held from before the attempt is marked running
  until its outcome is committed; a second delivery that finds it held does nothing, and a
  worker killed with -9 frees it with its connection (the scheduler then re-queues the attempt);
* ``deliveries`` counts starts: an attempt whose workers keep dying is recorded as a crash
  after ``CADFORGE_MAX_DELIVERIES`` and its slot re-planned with the next attempt;
* a delivery of a final attempt, or of a slot that is done, returns at once.

An accepted sample is committed and recorded while the worker's next candidate runs
(:mod:`services.worker.deferred_commit`): the task returns ``committing``, and the outcome is
logged when it is recorded. ``CADFORGE_COMMIT_DELAY_S=0`` commits inside the task instead.
"""

from __future__ import annotations

import logging
import os
import shutil
from contextlib import ExitStack, nullcontext
from functools import partial
from pathlib import Path

from celery import signals
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy import text
from sqlalchemy.exc import IntegrityError

from cadforge.release.execution import commit_sample, preload_pipeline, staging_path, start_candidate
from cadforge.release.layout import sample_relpath
from cadforge.release.spec import ReleaseSpec
from services.common import store
from services.common.broker import TASK_NAME
from services.common.db import attempt_slot_lock, engine_for
from services.common.models import FINAL_ATTEMPT_STATUSES
from services.common.reconcile import adopt_or_remove
from services.common.settings import WorkerSettings

from .app import app
from .app import settings as _settings
from .deferred_commit import DeferredCommit

log = logging.getLogger("cadforge.worker")


def preload() -> None:
    """Import the kernel and every pipeline module once, before the pool forks."""
    preload_pipeline()


if os.environ.get("CADFORGE_WORKER_PRELOAD", "1") != "0":
    preload()

DEFERRED = DeferredCommit(_settings.commit_delay_s)
"""This worker process's sample waiting to be committed (one per pool child: forked empty)."""


@signals.worker_process_init.connect
def _connect_on_start(**_kwargs) -> None:  # a pool child's first task then finds its database connection open
    try:
        with engine_for(_settings.database_url).connect():
            pass
    except Exception as exc:  # noqa: BLE001 - the first task reports a dead database
        log.warning("worker start: %s", exc)


@signals.worker_process_shutdown.connect
def _flush_on_exit(**_kwargs) -> None:  # a pool child retiring (max tasks per child) or shutting down
    DEFERRED.flush()


@app.task(name=TASK_NAME, bind=True, acks_late=True, reject_on_worker_lost=True, ignore_result=True)
def run_attempt(self, attempt_id: int) -> str:
    worker = f"{self.request.hostname or 'worker'}/{os.getpid()}"
    outcome = process_attempt(int(attempt_id), worker, _settings, DEFERRED)
    log.info("attempt %s: %s", attempt_id, outcome)
    return outcome


def process_attempt(attempt_id: int, worker: str, settings: WorkerSettings,
                    deferred: DeferredCommit | None = None) -> str:
    """Run attempt ``attempt_id`` unless it is done or running elsewhere; returns what happened.

    With ``deferred``, the previous deferred sample is finished right after this candidate's
    child is forked, and this attempt's sample, if accepted, is left to ``deferred``
    (returns ``"committing"``); without it, the sample is committed and recorded here.
    """
    engine = engine_for(settings.database_url)
    with ExitStack() as held:
        conn = held.enter_context(attempt_slot_lock(engine, attempt_id))
        if conn is None:
            return "missing"
        if conn is False:
            return "busy"  # another delivery runs this slot; it will record the outcome
        a = store.lock_attempt(conn, attempt_id)  # in the lock's transaction: one round trip less
        if a is None:
            return "missing"
        if a["status"] in FINAL_ATTEMPT_STATUSES or a["slot_status"] == "done":
            return "final"
        if a["live_attempt_id"] != a["id"]:
            return "stale"
        if a["release_status"] != "running":
            return "inactive"
        if a["status"] == "running" and store.in_doubt(conn, attempt_id, settings.time_limit_s):
            return "busy"  # running when the database restarted (which freed its lock): its worker may be alive
        spec = ReleaseSpec.model_validate_json(a["spec_json"])
        if a["deliveries"] >= settings.max_deliveries:
            store.record_failure(conn, a, "crash", f"its worker was lost {a['deliveries']} time(s) while running "
                                 "it (a candidate that kills its worker?)", a["worker"], None, spec.max_attempts)
            conn.commit()
            return "poison"
        conn.execute(text("UPDATE attempts SET status = 'running', deliveries = deliveries + 1, started_at = now(), "
                          "worker = :w WHERE id = :id"), {"id": attempt_id, "w": worker})
        conn.commit()
        root = store.release_dir(settings.storage, a["root"])
        final = root / sample_relpath(a["slot"])
        if final.exists():  # committed by a delivery that died before recording it
            if adopt_or_remove(conn, a, root, final) == "adopted":
                return "adopted"
        running = None
        try:
            with deferred.forking() if deferred is not None else nullcontext() as previous:
                running = start_candidate(store.candidate_of(a), a["spec_json"], str(root))
            if previous is not None:
                previous()  # the last task's sample, committed while this candidate computes
            result = running.result()
        except SoftTimeLimitExceeded:
            if running is not None:
                running.abandon()  # kills the child and removes its staging folder
            else:
                shutil.rmtree(staging_path(root, a["slot"], a["attempt"]), ignore_errors=True)
            result = {"status": "failed", "reason": "timeout", "wall_s": settings.soft_time_limit_s,
                      "message": f"exceeded the worker's soft time limit of {settings.soft_time_limit_s:g} s"}
        except BaseException:
            if running is not None:
                running.abandon()  # never leave a child behind (a no-op once it was waited for)
            raise
        if result.get("status") == "ok":
            if deferred is None:
                return _accept(conn, attempt_id, a["slot"], root, final, result, worker, a["root"], spec)
            # the slot lock and its connection go with the work; it releases them when done
            deferred.defer(partial(_accept_deferred, held.pop_all(), conn, attempt_id, a["slot"], root, final, result,
                                   worker, a["root"], spec))
            return "committing"
        with conn.begin():
            a = store.lock_attempt(conn, attempt_id)
            if a is not None:
                store.record_failure(conn, a, result.get("reason", "crash"), result.get("message", ""), worker,
                                     result.get("wall_s"), spec.max_attempts)
        return f"failed:{result.get('reason', 'crash')}"


def _accept_deferred(held: ExitStack, conn, attempt_id: int, *args) -> None:
    """:func:`_accept` for a deferred sample; then releases its slot lock. Never raises."""
    with held:
        try:
            outcome = _accept(conn, attempt_id, *args)
        except Exception:  # noqa: BLE001 - the attempt stays running; freeing its lock lets the scheduler re-queue it
            log.exception("attempt %s: committing its sample failed; the scheduler will queue it again", attempt_id)
            return
    log.info("attempt %s: %s", attempt_id, outcome)


def _accept(conn, attempt_id: int, slot: int, root: Path, final: Path, result: dict, worker: str,
            release_root: str, spec: ReleaseSpec) -> str:
    """Commit the staging folder (fsync, rename: complete or absent), then record it in one transaction.

    Only the holder of the slot's lock renames into or removes the slot's folder, so this never
    replaces a recorded sample.
    """
    commit_sample(root, Path(result["staging"]), slot)
    storage_path = f"{release_root}/{result['relpath']}"
    try:
        with conn.begin():
            a = store.lock_attempt(conn, attempt_id)
            if a is None or a["status"] in FINAL_ATTEMPT_STATUSES:
                outcome = "duplicate"
            else:
                outcome = store.record_accepted(conn, a, result, worker, result.get("wall_s"), storage_path)
    except IntegrityError as exc:  # the signature is held by another sample: never two of one construction
        shutil.rmtree(final, ignore_errors=True)
        with conn.begin():
            a = store.lock_attempt(conn, attempt_id)
            if a is not None:
                store.record_failure(conn, a, "duplicate_signature", f"at record time: {exc.orig}", worker,
                                     result.get("wall_s"), spec.max_attempts)
        return "failed:duplicate_signature"
    if outcome == "quota_full":
        shutil.rmtree(final, ignore_errors=True)
        with conn.begin():
            a = store.lock_attempt(conn, attempt_id)
            if a is not None:
                store.record_failure(conn, a, "quota_full", "the level's quota was met already", worker,
                                     result.get("wall_s"), 0)
    return outcome
