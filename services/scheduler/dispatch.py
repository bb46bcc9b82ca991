"""Dispatch: plan new attempts for pending slots and publish one Celery message per attempt.

Planning runs under the dispatch advisory lock (one transaction), pending slots are taken
``FOR UPDATE SKIP LOCKED`` and every update is conditioned on the slot's status, so two schedulers
never dispatch one slot twice. Each slot's next viable attempt comes from the one release engine
(:func:`cadforge.release.engine.plan_attempt`, as in ``cadforge generate``): the planner's candidate,
its signature claimed or a ``duplicate_signature`` failure, up to the spec's ``max_attempts``.
"""

from __future__ import annotations

import logging
from typing import Any

from sqlalchemy import Connection, Engine

from cadforge.release.engine import plan_attempt
from cadforge.release.planner import planner_for
from services.common.broker import TASK_NAME, task_id
from services.common.store import attempts, scheduling, slots
from services.common.store.release_store import PgReleaseStore

log = logging.getLogger("cadforge.scheduler")


class Dispatcher:
    """Plans and publishes attempts for one scheduler (``name``) onto ``queue``."""

    def __init__(self, engine: Engine, celery: Any, queue: str, queue_depth: int, name: str, stats: dict[str, int]):
        self.engine, self.celery, self.queue, self.queue_depth, self.name = engine, celery, queue, queue_depth, name
        self.stats = stats

    def dispatch(self, releases: list[dict[str, Any]]) -> int:
        """Plan and publish new attempts while fewer than ``queue_depth`` are queued."""
        if not releases:
            return 0
        new: list[int] = []
        with self.engine.begin() as conn:
            scheduling.lock_dispatch(conn)
            room = self.queue_depth - scheduling.queued_count(conn)
            for r in releases:
                if room <= 0:
                    break
                if scheduling.release_status_for_share(conn, r["id"]) != "running":
                    continue
                for slot, next_attempt in slots.pending_for_update(conn, r["id"], room):
                    aid = self._plan_slot(conn, int(r["id"]), r["spec_json"], slot, next_attempt)
                    if aid is not None:
                        new.append(aid)
                        room -= 1
        self.publish(new)
        self.stats["dispatched"] += len(new)
        return len(new)

    def _plan_slot(self, conn: Connection, rid: int, spec_json: str, slot: int, attempt: int) -> int | None:
        """The slot's next viable attempt, queued (its id), or None when the slot is exhausted."""
        planned = plan_attempt(PgReleaseStore(conn, rid), planner_for(spec_json), slot, attempt)
        if planned is None:
            return None
        aid = attempts.insert_queued(conn, rid, planned, self.name)
        slots.activate(conn, rid, slot, aid, planned.candidate.attempt + 1)
        return aid

    def publish_undispatched(self) -> int:
        """Publish every queued attempt with no live message (``dispatched_at IS NULL``)."""
        with self.engine.begin() as conn:
            scheduling.lock_dispatch(conn)
            ids = scheduling.take_unpublished(conn, self.name)
        self.publish(ids)
        self.stats["republished"] += len(ids)
        return len(ids)

    def publish(self, attempt_ids: list[int]) -> None:
        """One message per attempt id; on a broker error the attempts are left for re-publishing."""
        if not attempt_ids:
            return
        ids = [int(a) for a in attempt_ids]
        sent: list[int] = []
        try:
            with self.celery.producer_or_acquire() as producer:
                for aid in ids:
                    self.celery.send_task(TASK_NAME, args=[aid], queue=self.queue, producer=producer,
                                          task_id=task_id(aid),
                                          retry=True, retry_policy={"max_retries": 2, "interval_start": 0.2,
                                                                    "interval_step": 0.5, "interval_max": 1.0})
                    sent.append(aid)
        except Exception as exc:
            unsent = [a for a in ids if a not in set(sent)]
            log.warning("broker error publishing %d task(s): %s; they will be re-published", len(unsent), exc)
            with self.engine.begin() as conn:
                scheduling.unpublish(conn, unsent)
