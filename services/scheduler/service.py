"""The scheduler: plans candidates, claims signatures, keeps the broker queue at a bounded depth.

Each tick reads what it decides on in one statement (:func:`scheduling.tick_state`, on the scheduler's own
connection) and runs the steps below only where that shows work; for every running release (in id order):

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

from sqlalchemy import Connection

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
    """How long a busy scheduler waits between ticks: about the time its queue takes to lose the tasks still
    missing for a dispatch batch to fit (a batch after a dispatch), at the rate it dispatched at over the
    last seconds, between ``floor_s`` and ``poll_s``.

    Ticking at once after each dispatch made every tick plan one or two samples; at this pace a tick
    plans a batch, a full queue is not read again before it can take one, and a slow release ticks every
    ``poll_s`` as an idle one does.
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

    def wait_s(self, missing: int | None = None) -> float:
        """``missing``: tasks to be taken from the queue before a batch fits (None: a batch)."""
        self.dispatched(0)
        if not self._events:
            return self.poll_s
        span = max(time.monotonic() - self._events[0][0], 0.5)
        rate = sum(n for _, n in self._events) / span
        need = self.batch if missing is None else max(1, missing)
        return min(self.poll_s, max(self.floor_s, need / rate))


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
        self._conn: Connection | None = None  # the tick's reads (see _state)
        self._missing: int | None = None  # tasks to be taken before a dispatch batch fits, at the last tick
        self._dispatcher: tuple[tuple[str, int, str], Dispatcher] | None = None
        self.pace = Pace(self.dispatcher.batch, self.settings.poll_s)

    @property
    def dispatcher(self) -> Dispatcher:
        """Follows the settings (a test may swap the queue after construction); built again when they change."""
        key = (self.settings.queue, self.settings.queue_depth, self.settings.claim_signatures_in)
        if self._dispatcher is None or self._dispatcher[0] != key:
            self._dispatcher = key, Dispatcher(self.engine, TaskPublisher(self.redis, self.settings.queue),
                                               self.settings.queue_depth, self.name, self.stats,
                                               claim_signatures=self.settings.claim_signatures_in == "scheduler")
        return self._dispatcher[1]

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
                pause = self.pace.wait_s(None if busy else self._missing) if busy or self.pace.recent \
                    else self.settings.poll_s
                self.listener.wait(max(0.0, pause - (time.monotonic() - started)))
        self.listener.close()
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        log.info("scheduler %s stopped: %s", self.name, self.stats)

    def tick(self) -> bool:
        """One pass; True when it dispatched something.

        One statement (:func:`scheduling.tick_state`, on the scheduler's own connection) reads what the pass
        decides on; a steady pass with a full queue does nothing else. The other statements run only when
        they have work: starting a pending release, recovering lost running attempts (looked for every
        ``RECOVER_RUNNING_EVERY_S``) or queued ones (once some was published a lost grace ago), dispatching
        (room for a batch, or attempts to publish again), reconciling (every ``reconcile_s``), handing off
        (quotas met, or no open slot left).
        """
        self.stats["ticks"] += 1
        now = time.monotonic()
        check_running = now - self._running_checked >= RECOVER_RUNNING_EVERY_S
        state = self._state(check_running)
        releases = state.releases
        if not releases:
            return False
        self._missing = self.dispatcher.batch - (self.settings.queue_depth - state.queued)
        needed = state.unpublished > 0 or self._missing <= 0
        for r in releases:
            if r["status"] == "pending":
                with self.engine.begin() as conn:
                    if start_release(conn, r["id"]):
                        log.info("release %s started: %d slots", r["id"], r["samples"])
                r["status"], r["open"] = "running", True
                needed = True
        if check_running:
            self._running_checked = now
            if any(r["lost"] for r in releases):
                needed = self.recover_running() > 0 or needed
        if state.stale and now - self._queued_checked >= RECOVER_QUEUED_EVERY_S:  # a lost message waits lost_grace_s anyway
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
            if (r["met"] or not r["open"]) and now - self._handed.get(r["id"], 0.0) >= HANDOFF_EVERY_S:
                self._handed[r["id"]] = now  # the sample meeting the last quota hands off itself: this catches the rest
                self.handoff(r["id"])
        return dispatched > 0

    def _state(self, lost: bool) -> scheduling.TickState:
        """:func:`scheduling.tick_state` on the scheduler's own connection (autocommit: one round trip, no
        pool check-out or ping); a failed connection is dropped and opened again on the next tick."""
        if self._conn is None:
            self._conn = self.engine.connect().execution_options(isolation_level="AUTOCOMMIT")
        try:
            return scheduling.tick_state(self._conn, self.settings.lost_grace_s, self.settings.restart_grace_s, lost)
        except Exception:
            conn, self._conn = self._conn, None
            try:
                conn.invalidate()
                conn.close()
            except Exception:  # noqa: BLE001 - it is gone either way
                pass
            raise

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
