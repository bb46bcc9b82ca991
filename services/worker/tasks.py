"""The task: run one attempt in the pipeline's sandbox, commit its folder, record it in one transaction.

Delivery is at least once (acks_late, reject_on_worker_lost, Redis visibility timeout); the
database makes it effectively once:

* a session advisory lock on (release, slot) is held from before the attempt is marked running
  until its outcome is committed; a second delivery that finds it held does nothing, and a
  worker killed with -9 frees it with its connection (the scheduler then re-queues the attempt);
* ``deliveries`` counts starts: an attempt whose workers keep dying is recorded as a crash
  after ``CADFORGE_MAX_DELIVERIES`` and its slot re-planned with the next attempt;
* a delivery of a final attempt, or of a slot that is done, returns at once.

An accepted delivery takes four statements and no explicit transaction: the slot's lock with the attempt's
row (:func:`~services.common.store.locks.delivery_lock`), the start (signature claimed, marked running:
:func:`~services.common.store.attempts.start`), the accepting statement, and the unlock.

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
from typing import Any

from celery import signals
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy import Connection

from cadforge.crashpoint import rearm as _rearm_crash_points
from cadforge.release.engine import record_outcome, signature_of
from cadforge.release.execution import RunningCandidate, preload_pipeline, start_candidate
from cadforge.release.layout import sample_relpath
from cadforge.release.records import AttemptOutcome
from cadforge.release.spec import ReleaseSpec
from services.common.broker import TASK_NAME
from services.common.db import engine_for
from services.common.reconcile import adopt_or_remove
from services.common.settings import WorkerSettings
from services.common.store import attempts
from services.common.store.locks import autocommit, delivery_lock
from services.common.store.release_store import PgReleaseStore

from .app import app
from .app import settings as _settings
from .commit_target import CommitTarget, commit_target, preload_storage
from .deferred_commit import DeferredCommit

log = logging.getLogger("cadforge.worker")


def preload() -> None:
    """Import the kernel and every pipeline module once, before the pool forks (and s3fs for a bucket)."""
    preload_pipeline()
    preload_storage(_settings.storage)


if os.environ.get("CADFORGE_WORKER_PRELOAD", "1") != "0":
    preload()

DEFERRED = DeferredCommit(_settings.commit_delay_s)
"""This worker process's sample waiting to be committed (one per pool child: forked empty)."""


@signals.worker_process_init.connect
def _connect_on_start(**_kwargs: Any) -> None:  # a pool child's first task then finds its database connection open
    _rearm_crash_points()  # tests' CADFORGE_CRASH_AT: the pool child is the process that commits
    try:
        with engine_for(_settings.database_url).connect():
            pass
    except Exception as exc:  # noqa: BLE001 - the first task reports a dead database
        log.warning("worker start: %s", exc)


@signals.worker_process_shutdown.connect
def _flush_on_exit(**_kwargs: Any) -> None:  # a pool child retiring (max tasks per child) or shutting down
    DEFERRED.flush()


@app.task(name=TASK_NAME, bind=True, acks_late=True, reject_on_worker_lost=True, ignore_result=True)
def run_attempt(self: Any, attempt_id: int) -> str:
    worker = f"{self.request.hostname or 'worker'}/{os.getpid()}"
    outcome = process_attempt(int(attempt_id), worker, _settings, DEFERRED)
    log.info("attempt %s: %s", attempt_id, outcome)
    return outcome


def _refusal(a: dict[str, Any] | None) -> str | None:
    """Why this delivery does nothing (the attempt is gone, final, stale, inactive, or maybe running), or None."""
    if a is None:
        return "missing"
    if attempts.is_final(a) or a["slot_status"] == "done":
        return "final"
    if a["live_attempt_id"] != a["id"]:
        return "stale"
    if a["release_status"] != "running":
        return "inactive"
    if a["in_doubt"]:
        return "busy"  # running when the database restarted (which freed its lock): its worker may be alive
    return None


def process_attempt(attempt_id: int, worker: str, settings: WorkerSettings,
                    deferred: DeferredCommit | None = None) -> str:
    """Run attempt ``attempt_id`` unless it is done or running elsewhere; returns what happened.

    With ``deferred``, the previous deferred sample is finished right after this candidate's
    child is forked, and this attempt's sample, if accepted, is left to ``deferred``
    (returns ``"committing"``); without it, the sample is committed and recorded here.
    """
    engine = engine_for(settings.database_url)
    with ExitStack() as held:
        conn, a = held.enter_context(delivery_lock(engine, attempt_id, settings.time_limit_s))  # one statement
        if conn is None or conn is False:
            return "missing" if conn is None else "busy"  # busy: another delivery runs this slot and records it
        assert isinstance(conn, Connection)
        refused = _refusal(a)
        if refused is not None or a is None:
            return refused or "missing"
        spec = ReleaseSpec.model_validate_json(a["spec_json"])
        if a["deliveries"] >= settings.max_deliveries:
            return _refuse_start(conn, a, a["worker"], "crash", f"its worker was lost {a['deliveries']} time(s) while "
                                 "running it (a candidate that kills its worker?)", spec.max_attempts, counted=False)
        not_started = _start(conn, a, worker, spec.max_attempts)
        if not_started is not None:
            return not_started
        target = commit_target(settings.storage, a["root"], settings.work_dir)  # a folder, or a bucket's prefix
        if target.committed(a["slot"]) and adopt_or_remove(conn, a, sample_relpath(a["slot"]), "reconciler",
                                                           storage=target.storage) == "adopted":
            return "adopted"  # committed by a delivery that died before recording it
        ran = _run(a, target, settings, deferred)
        outcome = ran.ran(ran.wall_s, worker, ran.staging)  # recorded as this task's worker
        store = PgReleaseStore(conn, int(a["release_id"]))
        record = partial(record_outcome, store, target.storage, attempts.planned_of(a), outcome, spec.max_attempts)
        if not outcome.accepted or deferred is None:
            return record()
        # the slot lock and its connection go with the work; it releases them when done
        deferred.defer(partial(_record_deferred, held.pop_all(), attempt_id, record))
        return "committing"


def _start(conn: Connection, a: dict[str, Any], worker: str, max_attempts: int) -> str | None:
    """Claim the attempt's construction signature for its slot and mark it running, in one statement (the
    caller holds the slot's lock); sets ``a["signature"]`` and returns None, or returns why it did not start:
    ``final`` (cancelled meanwhile), or the failure it recorded: ``exec_error`` (the template cannot record
    its construction) or ``duplicate_signature`` (another slot holds it; the slot moves on to its next
    attempt, as when the scheduler finds it). Planned without it (CADFORGE_CLAIM_SIGNATURES_IN=worker, the
    default), the signature is computed here; planned with it, the statement finds it held by the slot."""
    signature = a["signature"]
    if signature is None:
        try:
            signature = signature_of(attempts.candidate_of(a))
        except Exception as exc:  # noqa: BLE001 - a candidate's failure, recorded as the scheduler would
            return _refuse_start(conn, a, worker, "exec_error", f"{type(exc).__name__}: {exc}", max_attempts)
    with autocommit(conn):
        holder = attempts.start(conn, a, signature, worker)
    if holder is None:
        return "final"
    if holder != a["slot"]:
        return _refuse_start(conn, a, worker, "duplicate_signature",
                             PgReleaseStore.duplicate_message.format(short=signature[:12], holder=holder), max_attempts)
    a["signature"] = signature
    return None


def _refuse_start(conn: Connection, a: dict[str, Any], worker: str | None, reason: str, message: str,
                  max_attempts: int, counted: bool = True) -> str:
    """Record the failure of an attempt that does not start (one transaction, its rows locked); ``counted``:
    as a delivery that started it first. Returns ``failed:<reason>`` (``poison`` for a crash), or ``final``
    when it turned final meanwhile."""
    with conn.begin():
        locked = attempts.lock_attempt(conn, int(a["id"]))
        if locked is None or attempts.is_final(locked):
            return "final"
        if counted:
            attempts.mark_running(conn, int(a["id"]), worker or "")
        attempts.record_failure(conn, locked, reason, message, worker, None, max_attempts)
    return "poison" if reason == "crash" else f"failed:{reason}"


def _run(a: dict[str, Any], target: CommitTarget, settings: WorkerSettings,
         deferred: DeferredCommit | None) -> AttemptOutcome:
    """Fork the attempt's child (staging on ``target``'s local folder), finish the previous deferred sample
    while it computes, and wait for it."""
    running: RunningCandidate | None = None
    try:
        with deferred.forking() if deferred is not None else nullcontext() as previous:
            running = start_candidate(attempts.candidate_of(a), a["spec_json"], str(target.staging_root))
        if previous is not None:
            previous()  # the last task's sample, committed while this candidate computes
        return running.result()
    except SoftTimeLimitExceeded:
        if running is not None:
            running.abandon()  # kills the child and removes its staging folder
        else:
            shutil.rmtree(target.staging(a["slot"], a["attempt"]), ignore_errors=True)
        return AttemptOutcome.failed("timeout", f"exceeded the worker's soft time limit of {settings.soft_time_limit_s:g} s",
                                     wall_s=settings.soft_time_limit_s)
    except BaseException:
        if running is not None:
            running.abandon()  # never leave a child behind (a no-op once it was waited for)
        raise


def _record_deferred(held: ExitStack, attempt_id: int, record: partial[str]) -> None:
    """Commit and record a deferred sample; then release its slot lock. Never raises."""
    with held:
        try:
            outcome = record()
        except Exception:  # noqa: BLE001 - the attempt stays running; freeing its lock lets the scheduler re-queue it
            log.exception("attempt %s: committing its sample failed; the scheduler will queue it again", attempt_id)
            return
    log.info("attempt %s: %s", attempt_id, outcome)
