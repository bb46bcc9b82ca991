"""The scheduler: plans candidates, claims signatures, keeps the broker queue at a bounded depth.

Each tick, for every running release (in id order):

1. a pending release gets its slots (levels from the deterministic :class:`Planner`);
2. lost tasks are recovered: a *running* attempt whose slot lock is free lost its worker (kill -9,
   node loss) and is queued again (but a database restart frees every lock, live workers' too: an
   attempt running since before the restart counts as lost only ``restart_grace_s`` after it); a
   *queued* attempt that is missing from an empty broker list (a Redis restart drops the list) is
   published again (the broker is read at most once a second);
3. new candidates are planned for pending slots while fewer than ``queue_depth`` tasks are
   queued: ``planner.candidate(slot, attempt)``, its construction signature computed and claimed
   (a signature held by another slot is a ``duplicate_signature`` failure and the slot moves to
   the next attempt, up to the spec's ``max_attempts``), then an attempt row and one Celery
   message carrying its id;
4. the storage reconciler runs every ``reconcile_s``;
5. a release whose quotas are met goes to ``packaging`` (the packager's), one whose open slots
   are all exhausted to ``incomplete``.

Planning and recovery run under one transaction-level advisory lock, and pending slots are taken
``FOR UPDATE SKIP LOCKED`` with conditional updates, so two schedulers never dispatch one slot twice.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import threading
import time

from sqlalchemy import Connection, text

from cadforge.release.planner import planner_for
from cadforge.templates import get_template
from services.common import store
from services.common.broker import TASK_NAME, make_celery, queue_length, redis_client, task_id, waiting_attempt_ids
from services.common.db import DISPATCH_LOCK, Listener, engine_for, try_xact_slot_lock
from services.common.reconcile import reconcile_release
from services.common.settings import SchedulerSettings
from services.health import beat

log = logging.getLogger("cadforge.scheduler")

RECOVER_QUEUED_EVERY_S = 1.0
"""How often a busy scheduler reads the broker for lost messages (each read scans the queue)."""


def signature_of(template: str, seed: int) -> str:
    """The construction signature of a candidate, before any kernel work (as the embedded scheduler does)."""
    return get_template(template).generate(seed).signature()


class Scheduler:
    def __init__(self, settings: SchedulerSettings | None = None, celery_app=None):
        self.settings = settings or SchedulerSettings()
        self.engine = engine_for(self.settings.database_url)
        self.celery = celery_app or make_celery(self.settings)
        self.redis = redis_client(self.settings.broker_url)
        self.listener = Listener(self.settings.database_url)  # a new release wakes the idle loop at once
        self.name = f"{socket.gethostname()}:{os.getpid()}"
        self._reconciled: dict[int, float] = {}
        self._missing: dict[int, float] = {}
        self._queued_checked = 0.0
        self.stop = threading.Event()
        self.stats = {"dispatched": 0, "republished": 0, "recovered": 0, "ticks": 0}

    @staticmethod
    def warm() -> None:
        """Import the template families and what a signature needs once, before the first release."""
        from cadforge.templates import all_templates

        for t in all_templates():
            try:
                signature_of(t.name, 0)
            except Exception:  # noqa: BLE001 - a failing seed is the planner's business, not the warm-up's
                pass

    # the loop -----------------------------------------------------------------------------------
    def connect(self) -> None:
        """Open the database, broker and LISTEN connections before the first release (best effort)."""
        try:
            with self.engine.connect():
                pass
            with self.celery.producer_or_acquire() as producer:
                producer.connection.ensure_connection(max_retries=1)
            self.listener.open()
        except Exception as exc:  # noqa: BLE001 - the loop retries and logs a dead database or broker
            log.warning("scheduler start: %s", exc)

    def run(self) -> None:
        """Tick every ``poll_s``, or at once when a release is created or cancelled, until SIGTERM/SIGINT (or ``stop``)."""
        self.warm()
        self.connect()
        for sig in (signal.SIGTERM, signal.SIGINT):
            if threading.current_thread() is threading.main_thread():
                signal.signal(sig, lambda *_: self.stop.set())
        log.info("scheduler %s: queue %s, depth %d", self.name, self.settings.queue, self.settings.queue_depth)
        while not self.stop.is_set():
            started = time.monotonic()
            beat("scheduler")
            try:
                busy = self.tick()
            except Exception:  # a dead broker or database: log, wait, try again
                log.exception("scheduler tick failed")
                busy = False
            if not busy and not self.stop.is_set():
                self.listener.wait(max(0.0, self.settings.poll_s - (time.monotonic() - started)))
        self.listener.close()
        log.info("scheduler %s stopped: %s", self.name, self.stats)

    def tick(self) -> bool:
        """One pass; True when it dispatched something (the loop then ticks again at once)."""
        self.stats["ticks"] += 1
        with self.engine.connect() as conn:
            releases = [dict(r) for r in conn.execute(text(
                "SELECT id, status, spec_json, root, samples FROM releases WHERE status IN ('pending', 'running') "
                "ORDER BY id")).mappings()]
        for r in releases:
            if r["status"] == "pending":
                with self.engine.begin() as conn:
                    if store.start_release(conn, r["id"]):
                        log.info("release %s started: %d slots", r["id"], r["samples"])
                r["status"] = "running"
        if not releases:
            return False
        self.recover_running()
        if time.monotonic() - self._queued_checked >= RECOVER_QUEUED_EVERY_S:  # a lost message waits lost_grace_s anyway
            self._queued_checked = time.monotonic()
            self.recover_queued()
        published = self.publish_undispatched()
        dispatched = self.dispatch([r for r in releases if r["status"] == "running"])
        now = time.monotonic()
        for r in releases:
            if now - self._reconciled.get(r["id"], 0.0) >= self.settings.reconcile_s:
                self._reconciled[r["id"]] = now
                report = reconcile_release(self.engine, r, self.settings.storage, self.settings.restart_grace_s)
                if report.adopted or report.removed or report.staging_removed:
                    log.info("release %s reconciled: %s", r["id"], report.as_dict())
            self.handoff(r["id"])
        return bool(dispatched or published)

    # recovery -----------------------------------------------------------------------------------
    def recover_running(self) -> int:
        """Queue again every running attempt whose worker is gone (its slot lock is free; after a
        database restart, only once ``restart_grace_s`` has passed for attempts started before it)."""
        with self.engine.connect() as conn:
            rows = store.running_attempts(conn, self.settings.restart_grace_s)
        ids = []
        for aid, rid, slot in rows:
            with self.engine.begin() as conn:
                if not try_xact_slot_lock(conn, rid, slot):
                    continue  # its worker is alive and holds it
                a = store.lock_attempt(conn, aid)
                if a is None or a["status"] != "running":
                    continue  # it finished in between
                store.record_lost_delivery(conn, a, f"worker {a['worker']} lost while running it", a["worker"])
                conn.execute(text("UPDATE attempts SET status = 'queued', dispatched_at = NULL WHERE id = :id"),
                             {"id": aid})
                ids.append(aid)
        if ids:
            log.warning("recovered %d attempt(s) of lost workers: %s", len(ids), ids[:20])
            self.stats["recovered"] += len(ids)
        return len(ids)

    def recover_queued(self) -> int:
        """Mark for re-publishing the queued attempts whose message the broker lost.

        A queued attempt dispatched more than ``lost_grace_s`` ago whose message is not in the
        broker list (a Redis restart empties it; a reserved message is started within the grace)
        is published again; if the list cannot be read, only an empty list counts. Any queued
        attempt older than ``requeue_after_s`` is published again regardless (a duplicate is harmless).
        """
        try:
            waiting = waiting_attempt_ids(self.redis, self.settings.queue)
            empty = queue_length(self.redis, self.settings.queue) == 0
        except Exception as exc:
            log.warning("broker unreachable: %s", exc)
            return 0
        with self.engine.begin() as conn:
            conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": DISPATCH_LOCK})
            stale = conn.execute(text(
                "SELECT id, dispatched_at < now() - make_interval(secs => :after) AS overdue FROM attempts "
                "WHERE status = 'queued' AND dispatched_at < now() - make_interval(secs => :grace)"),
                {"grace": self.settings.lost_grace_s, "after": self.settings.requeue_after_s}).all()
            missing = {aid for aid, overdue in stale if aid not in waiting} if waiting is not None else (
                {aid for aid, _ in stale} if empty else set())
            now = time.monotonic()
            # a message moving from the list to the unacked hash is briefly in neither: a task
            # counts as lost when it is missing at two looks at least a second apart
            confirmed = {aid for aid in missing if now - self._missing.get(aid, now) >= 1.0}
            self._missing = {aid: self._missing.get(aid, now) for aid in missing - confirmed}
            lost = sorted(confirmed | {aid for aid, overdue in stale if overdue})
            if lost:
                conn.execute(text("UPDATE attempts SET dispatched_at = NULL WHERE id = ANY(:ids) AND status = 'queued'"),
                             {"ids": lost})
        if lost:
            log.warning("%d queued attempt(s) missing from the broker; re-publishing: %s", len(lost), lost[:20])
        return len(lost)

    def publish_undispatched(self) -> int:
        """Publish every queued attempt with no live message (``dispatched_at IS NULL``)."""
        with self.engine.begin() as conn:
            conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": DISPATCH_LOCK})
            ids = [r[0] for r in conn.execute(text(
                "UPDATE attempts SET dispatched_at = now(), dispatches = dispatches + 1, dispatched_by = :me "
                "WHERE status = 'queued' AND dispatched_at IS NULL RETURNING id"), {"me": self.name})]
        self._publish(ids)
        self.stats["republished"] += len(ids)
        return len(ids)

    # dispatch -----------------------------------------------------------------------------------
    def dispatch(self, releases: list[dict]) -> int:
        """Plan and publish new attempts while fewer than ``queue_depth`` are queued."""
        if not releases:
            return 0
        new: list[int] = []
        with self.engine.begin() as conn:
            conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": DISPATCH_LOCK})
            queued = conn.execute(text("SELECT count(*) FROM attempts WHERE status = 'queued'")).scalar_one()
            room = self.settings.queue_depth - int(queued)
            for r in releases:
                if room <= 0:
                    break
                status = conn.execute(text("SELECT status FROM releases WHERE id = :id FOR SHARE"),
                                      {"id": r["id"]}).scalar()
                if status != "running":
                    continue
                planner = planner_for(r["spec_json"])
                spec = planner.spec
                rows = conn.execute(text(
                    "SELECT slot, next_attempt FROM slots WHERE release_id = :r AND status = 'pending' "
                    "ORDER BY slot LIMIT :n FOR UPDATE SKIP LOCKED"), {"r": r["id"], "n": room}).all()
                for slot, next_attempt in rows:
                    aid = self._plan_slot(conn, r["id"], planner, slot, next_attempt, spec.max_attempts)
                    if aid is not None:
                        new.append(aid)
                        room -= 1
        self._publish(new)
        self.stats["dispatched"] += len(new)
        return len(new)

    def _plan_slot(self, conn: Connection, rid: int, planner, slot: int, attempt: int, max_attempts: int) -> int | None:
        """The slot's next viable attempt (queued, its signature claimed), or None when it is exhausted."""
        while attempt < max_attempts:
            cand = planner.candidate(slot, attempt)
            row = {"release_id": rid, "slot": slot, "attempt": attempt, "level": cand.level,
                   "template": cand.template, "seed": cand.seed}
            try:
                signature = signature_of(cand.template, cand.seed)
            except Exception as exc:  # a template that cannot even record its construction
                self._failed_attempt(conn, row, None, "exec_error", f"{type(exc).__name__}: {exc}")
                attempt += 1
                continue
            holder = conn.execute(text(
                "INSERT INTO signatures (release_id, signature, slot) VALUES (:r, :sig, :s) "
                "ON CONFLICT ON CONSTRAINT uq_signatures_release_signature DO NOTHING RETURNING slot"),
                {"r": rid, "sig": signature, "s": slot}).scalar()
            if holder is None:
                holder = conn.execute(text("SELECT slot FROM signatures WHERE release_id = :r AND signature = :sig"),
                                      {"r": rid, "sig": signature}).scalar()
            if holder != slot:
                self._failed_attempt(conn, row, signature, "duplicate_signature",
                                     f"signature {signature[:12]} already accepted (slot {holder})")
                attempt += 1
                continue
            aid = conn.execute(text(
                "INSERT INTO attempts (release_id, slot, attempt, level, template, seed, signature, status, "
                "  dispatched_at, dispatches, dispatched_by) "
                "VALUES (:release_id, :slot, :attempt, :level, :template, :seed, :sig, 'queued', now(), 1, :me) "
                "RETURNING id"), {**row, "sig": signature, "me": self.name}).scalar_one()
            conn.execute(text("UPDATE slots SET status = 'active', attempt_id = :aid, next_attempt = :n, "
                              "updated_at = now() WHERE release_id = :r AND slot = :s AND status = 'pending'"),
                         {"aid": aid, "n": attempt + 1, "r": rid, "s": slot})
            return int(aid)
        conn.execute(text("UPDATE slots SET status = 'exhausted', next_attempt = :n, updated_at = now() "
                          "WHERE release_id = :r AND slot = :s"), {"n": attempt, "r": rid, "s": slot})
        return None

    def _failed_attempt(self, conn: Connection, row: dict, signature: str | None, reason: str, message: str) -> None:
        """An attempt that failed in the scheduler (never dispatched): its row and its failure row."""
        aid = conn.execute(text(
            "INSERT INTO attempts (release_id, slot, attempt, level, template, seed, signature, status, outcome, "
            "  message, worker, finished_at) "
            "VALUES (:release_id, :slot, :attempt, :level, :template, :seed, :sig, 'failed', :reason, :msg, :w, now()) "
            "RETURNING id"), {**row, "sig": signature, "reason": reason, "msg": message[:2000], "w": "scheduler"}
        ).scalar_one()
        conn.execute(text("INSERT INTO failures (release_id, slot, attempt, attempt_id, template, seed, reason, message, "
                          "worker, final) VALUES (:release_id, :slot, :attempt, :aid, :template, :seed, :reason, :msg, "
                          "'scheduler', true)"), {**row, "aid": aid, "reason": reason, "msg": message[:2000]})

    def _publish(self, attempt_ids: list) -> None:
        """One message per attempt id; on a broker error the attempts are left for re-publishing."""
        if not attempt_ids:
            return
        ids = [int(a) for a in attempt_ids]
        sent: list[int] = []
        try:
            with self.celery.producer_or_acquire() as producer:
                for aid in ids:
                    self.celery.send_task(TASK_NAME, args=[aid], queue=self.settings.queue, producer=producer,
                                          task_id=task_id(aid),
                                          retry=True, retry_policy={"max_retries": 2, "interval_start": 0.2,
                                                                    "interval_step": 0.5, "interval_max": 1.0})
                    sent.append(aid)
        except Exception as exc:
            unsent = [a for a in ids if a not in set(sent)]
            log.warning("broker error publishing %d task(s): %s; they will be re-published", len(unsent), exc)
            with self.engine.begin() as conn:
                conn.execute(text("UPDATE attempts SET dispatched_at = NULL WHERE id = ANY(:ids) AND status = 'queued'"),
                             {"ids": unsent})

    # hand-off -----------------------------------------------------------------------------------
    def handoff(self, release_id: int) -> str | None:
        """running -> packaging when every quota is met; -> incomplete when no slot can still be filled."""
        with self.engine.begin() as conn:
            if store.hand_off_if_quotas_met(conn, release_id):
                log.info("release %s: quotas met, handed to the packager", release_id)
                return "packaging"
            open_, exhausted = conn.execute(text(
                "SELECT count(*) FILTER (WHERE status IN ('pending', 'active')), count(*) FILTER (WHERE status = 'exhausted') "
                "FROM slots WHERE release_id = :r"), {"r": release_id}).one()
            if open_ == 0 and exhausted:
                row = conn.execute(text("UPDATE releases SET status = 'incomplete', updated_at = now(), error = :e "
                                        "WHERE id = :r AND status = 'running' RETURNING id"),
                                   {"r": release_id, "e": f"{exhausted} slot(s) exhausted their attempts"}).first()
                if row:
                    log.warning("release %s incomplete: %d slot(s) exhausted", release_id, exhausted)
                    return "incomplete"
        return None
