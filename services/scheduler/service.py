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
from collections import deque
from typing import Any

from cadforge.release.engine import signature_of
from cadforge.release.records import Candidate
from services.common.broker import TaskPublisher, redis_client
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
RECOVER_RUNNING_EVERY_S = 0.5
"""How often a busy scheduler looks for running attempts of lost workers (one statement)."""
HANDOFF_EVERY_S = 1.0
"""How often a busy scheduler checks a release's hand-off (the sample meeting the last quota hands off at once)."""


class Pace:
    """How long a busy scheduler waits between ticks: about the time its queue takes to lose a dispatch
    batch (from the rate it dispatched at over the last seconds), between ``floor_s`` and ``poll_s``.

    Ticking at once after each dispatch made every tick plan one or two samples; at this pace a tick
    plans a batch, and a slow release ticks every ``poll_s`` as an idle one does.
    """

    WINDOW_S = 3.0

    def __init__(self, batch: int, poll_s: float, floor_s: float = 0.01):
        self.batch, self.poll_s, self.floor_s = batch, poll_s, floor_s
        self._events: deque[tuple[float, int]] = deque()

    def dispatched(self, n: int) -> None:
        now = time.monotonic()
        if n:
            self._events.append((now, n))
        while self._events and now - self._events[0][0] > self.WINDOW_S:
            self._events.popleft()

    @property
    def recent(self) -> bool:
        """Whether anything was dispatched within the window."""
        self.dispatched(0)
        return bool(self._events)

    def wait_s(self) -> float:
        self.dispatched(0)
        if not self._events:
            return self.poll_s
        span = max(time.monotonic() - self._events[0][0], 0.5)
        rate = sum(n for _, n in self._events) / span
        return min(self.poll_s, max(self.floor_s, self.batch / rate / 2))


class Scheduler:
    def __init__(self, settings: SchedulerSettings | None = None):
        self.settings = settings or SchedulerSettings()
        self.engine = engine_for(self.settings.database_url)
        self.redis = redis_client(self.settings.broker_url)
        self.listener = Listener(self.settings.database_url)  # a new release wakes the idle loop at once
        self.name = f"{socket.gethostname()}:{os.getpid()}"
        self._reconciled: dict[int, float] = {}
        self._queued_checked = self._running_checked = 0.0
        self._handed: dict[int, float] = {}
        self.stop = threading.Event()
        self.stats = {"dispatched": 0, "republished": 0, "recovered": 0, "ticks": 0}
        self.recovery = Recovery(self.engine, self.redis, self.settings, self.stats)
        self.pace = Pace(self.dispatcher.batch, self.settings.poll_s)

    @property
    def dispatcher(self) -> Dispatcher:
        """Reads the settings at each use (a test may swap the queue after construction)."""
        return Dispatcher(self.engine, TaskPublisher(self.redis, self.settings.queue), self.settings.queue_depth,
                          self.name, self.stats, claim_signatures=self.settings.claim_signatures_in == "scheduler")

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
            self.redis.ping()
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
            if not self.stop.is_set():
                pause = self.pace.wait_s() if busy or self.pace.recent else self.settings.poll_s
                self.listener.wait(max(0.0, pause - (time.monotonic() - started)))
        self.listener.close()
        log.info("scheduler %s stopped: %s", self.name, self.stats)

    def tick(self) -> bool:
        """One pass; True when it dispatched something."""
        self.stats["ticks"] += 1
        with self.engine.connect() as conn:
            releases = scheduling.active_releases(conn)
            needed = self.dispatcher.needed(conn) if releases else False
        for r in releases:
            if r["status"] == "pending":
                with self.engine.begin() as conn:
                    if start_release(conn, r["id"]):
                        log.info("release %s started: %d slots", r["id"], r["samples"])
                r["status"] = "running"
                needed = True
        if not releases:
            return False
        now = time.monotonic()
        if now - self._running_checked >= RECOVER_RUNNING_EVERY_S:
            self._running_checked = now
            needed = self.recover_running() > 0 or needed
        if now - self._queued_checked >= RECOVER_QUEUED_EVERY_S:  # a lost message waits lost_grace_s anyway
            self._queued_checked = now
            needed = self.recover_queued() > 0 or needed
        dispatched = self.dispatch([r for r in releases if r["status"] == "running"]) if needed else 0
        self.pace.dispatched(dispatched)
        for r in releases:
            if now - self._reconciled.get(r["id"], 0.0) >= self.settings.reconcile_s:
                self._reconciled[r["id"]] = now
                report = reconcile_release(self.engine, r, self.settings.storage, self.settings.restart_grace_s)
                if report.adopted or report.removed or report.staging_removed:
                    log.info("release %s reconciled: %s", r["id"], report.as_dict())
            if now - self._handed.get(r["id"], 0.0) >= HANDOFF_EVERY_S:  # a last sample hands off itself
                self._handed[r["id"]] = now
                self.handoff(r["id"])
        return dispatched > 0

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
