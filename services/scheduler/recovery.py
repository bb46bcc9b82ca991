"""Recovery of lost tasks: running attempts of dead workers, and queued attempts whose message is lost.

* a *running* attempt whose slot lock is free lost its worker (kill -9, node loss) and is queued
  again (but a database restart frees every lock, live workers' too: an attempt running since before
  the restart counts as lost only ``restart_grace_s`` after it);
* a *queued* attempt that is missing from the broker list (a Redis restart drops the list) is marked
  for publishing again.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from sqlalchemy import Engine

from services.common.broker import queue_length, waiting_attempt_ids
from services.common.settings import SchedulerSettings
from services.common.store import attempts, scheduling

log = logging.getLogger("cadforge.scheduler")


class Recovery:
    """The lost-task recovery of one scheduler (it remembers which queued attempts it saw missing)."""

    def __init__(self, engine: Engine, redis: Any, settings: SchedulerSettings, stats: dict[str, int]):
        self.engine, self.redis, self.settings, self.stats = engine, redis, settings, stats
        self._missing: dict[int, float] = {}

    def recover_running(self) -> int:
        """Queue again every running attempt whose worker is gone (its slot lock is free; after a
        database restart, only once ``restart_grace_s`` has passed for attempts started before it)."""
        ids = []
        with self.engine.begin() as conn:  # one statement finds them and takes their slot locks
            for aid in attempts.lock_lost_running(conn, self.settings.restart_grace_s):
                a = attempts.lock_attempt(conn, aid)
                if a is None or a["status"] != "running":
                    continue  # it finished in between
                attempts.record_lost_delivery(conn, a, f"worker {a['worker']} lost while running it", a["worker"])
                attempts.requeue(conn, aid)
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
        The broker is read only when some queued attempt is past the grace (a flowing queue: never).
        """
        with self.engine.connect() as conn:
            if not scheduling.any_stale_queued(conn, self.settings.lost_grace_s):
                self._missing.clear()
                return 0
        try:
            waiting = waiting_attempt_ids(self.redis, self.settings.queue)
            empty = queue_length(self.redis, self.settings.queue) == 0
        except Exception as exc:
            log.warning("broker unreachable: %s", exc)
            return 0
        with self.engine.begin() as conn:
            scheduling.lock_dispatch(conn)
            stale = scheduling.stale_queued(conn, self.settings.lost_grace_s, self.settings.requeue_after_s)
            missing = {aid for aid, overdue in stale if aid not in waiting} if waiting is not None else (
                {aid for aid, _ in stale} if empty else set())
            now = time.monotonic()
            # a message moving from the list to the unacked hash is briefly in neither: a task
            # counts as lost when it is missing at two looks at least a second apart
            confirmed = {aid for aid in missing if now - self._missing.get(aid, now) >= 1.0}
            self._missing = {aid: self._missing.get(aid, now) for aid in missing - confirmed}
            lost = sorted(confirmed | {aid for aid, overdue in stale if overdue})
            if lost:
                scheduling.unpublish(conn, lost)
        if lost:
            log.warning("%d queued attempt(s) missing from the broker; re-publishing: %s", len(lost), lost[:20])
        return len(lost)
