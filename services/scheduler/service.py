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

The pieces: :mod:`.dispatch` (planning through the one release engine, and publishing),
:mod:`.recovery` (lost tasks) and :mod:`.handoff`; this module is the loop.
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
from typing import Any

from cadforge.release.engine import signature_of
from cadforge.release.records import Candidate
from services.common.broker import make_celery, redis_client
from services.common.db import engine_for
from services.common.reconcile import reconcile_release
from services.common.settings import SchedulerSettings
from services.common.store import scheduling
from services.common.store.locks import Listener
from services.common.store.releases import start_release
from services.health import beat

from .dispatch import Dispatcher
from .handoff import handoff
from .recovery import Recovery

log = logging.getLogger("cadforge.scheduler")

RECOVER_QUEUED_EVERY_S = 1.0
"""How often a busy scheduler reads the broker for lost messages (each read scans the queue)."""


class Scheduler:
    def __init__(self, settings: SchedulerSettings | None = None, celery_app: Any = None):
        self.settings = settings or SchedulerSettings()
        self.engine = engine_for(self.settings.database_url)
        self.celery = celery_app or make_celery(self.settings)
        self.redis = redis_client(self.settings.broker_url)
        self.listener = Listener(self.settings.database_url)  # a new release wakes the idle loop at once
        self.name = f"{socket.gethostname()}:{os.getpid()}"
        self._reconciled: dict[int, float] = {}
        self._queued_checked = 0.0
        self.stop = threading.Event()
        self.stats = {"dispatched": 0, "republished": 0, "recovered": 0, "ticks": 0}
        self.recovery = Recovery(self.engine, self.redis, self.settings, self.stats)

    @property
    def dispatcher(self) -> Dispatcher:
        """Reads the settings at each use (a test may swap the queue after construction)."""
        return Dispatcher(self.engine, self.celery, self.settings.queue, self.settings.queue_depth, self.name,
                          self.stats)

    @staticmethod
    def warm() -> None:
        """Import the template families and what a signature needs once, before the first release."""
        from cadforge.templates import all_templates

        for t in all_templates():
            try:
                signature_of(Candidate(slot=1, attempt=0, level=t.level, template=t.name, seed=0))
            except Exception:  # noqa: BLE001 - a failing seed is the planner's business, not the warm-up's
                pass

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
            releases = scheduling.active_releases(conn)
        for r in releases:
            if r["status"] == "pending":
                with self.engine.begin() as conn:
                    if start_release(conn, r["id"]):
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

    # the pieces (kept as methods: tests and benchmarks call them) -------------------------------------
    def recover_running(self) -> int:
        self.recovery.settings = self.settings
        return self.recovery.recover_running()

    def recover_queued(self) -> int:
        self.recovery.settings = self.settings
        return self.recovery.recover_queued()

    def publish_undispatched(self) -> int:
        return self.dispatcher.publish_undispatched()

    def dispatch(self, releases: list[dict[str, Any]]) -> int:
        return self.dispatcher.dispatch(releases)

    def handoff(self, release_id: int) -> str | None:
        return handoff(self.engine, release_id)
