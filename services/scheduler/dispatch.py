"""Dispatch: plan new attempts for pending slots and publish one Celery message per attempt.

Planning runs under the dispatch advisory lock (one transaction), pending slots are taken
``FOR UPDATE SKIP LOCKED`` and every update is conditioned on the slot's status, so two schedulers
never dispatch one slot twice. Each slot's next viable attempt comes from the one release engine
(:func:`cadforge.release.engine.plan_attempt`, as in ``cadforge generate``): the planner's candidate,
its signature claimed or a ``duplicate_signature`` failure, up to the spec's ``max_attempts``.

A dispatch plans a batch of slots with a few statements, not a few per slot: the first attempts'
signatures are computed and claimed in one statement (:class:`PlanningStore` answers the engine's
claims from it, in slot order), and the attempt rows are written with their slots' activation in one
statement; the dispatch lock, the re-publishing with the queue's count, and each release's pending slots
(with the release's status) take one statement each.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from sqlalchemy import Connection, Engine

from cadforge.release.engine import plan_attempt, signature_of
from cadforge.release.planner import Planner, planner_for
from cadforge.release.records import Candidate, Planned
from services.common.broker import TaskPublisher
from services.common.store import attempts, scheduling, signatures, slots
from services.common.store.release_store import PgReleaseStore

log = logging.getLogger("cadforge.scheduler")


class PlanningStore(PgReleaseStore):
    """The release store of one dispatch, whose first-attempt signatures were claimed in bulk beforehand.

    ``claimed`` holds each bulk claim's answer (the holder slot), ``fresh`` the pairs the bulk statement
    claimed. A claim made later in the dispatch (a slot's next attempt after a duplicate) that collides
    with the fresh bulk claim of a slot planned after it takes the signature over, so the outcome is
    that of claiming one slot after the other in slot order, as ``cadforge generate`` plans.
    """

    def __init__(self, conn: Connection, release_id: int,
                 bulk: tuple[dict[tuple[int, str], int], set[tuple[int, str]]]):
        super().__init__(conn, release_id)
        self.claimed, self.fresh = bulk

    def claim_signature(self, slot: int, signature: str) -> int:
        pre = self.claimed.pop((slot, signature), None)
        if pre is not None:
            return pre
        holder = super().claim_signature(slot, signature)
        if holder != slot and (holder, signature) in self.fresh and (holder, signature) in self.claimed \
                and signatures.transfer(self.conn, self.release_id, signature, holder, slot):
            self.claimed[(holder, signature)] = slot  # that later slot now finds it held
            self.fresh.discard((holder, signature))
            return slot
        return holder


def _cached_signatures(candidates: list[Candidate]) -> Callable[[Candidate], str]:
    """Every candidate's signature computed once (an exception is kept and raised again when asked)."""
    known: dict[Candidate, str | Exception] = {}
    for cand in candidates:
        try:
            known[cand] = signature_of(cand)
        except Exception as exc:  # noqa: BLE001 - plan_attempt records it as that candidate's failure
            known[cand] = exc

    def signature(cand: Candidate) -> str:
        got = known.get(cand)
        if got is None:
            return signature_of(cand)
        if isinstance(got, Exception):
            raise got
        return got

    return signature


class Dispatcher:
    """Plans and publishes attempts for one scheduler (``name``) onto ``queue``.

    A dispatch plans only when at least ``batch`` tasks are missing from the queue (half its depth), so
    each planning transaction is shared by that many samples; it republishes first the
    queued attempts whose message was lost, under the same lock.
    """

    def __init__(self, engine: Engine, publisher: TaskPublisher, queue_depth: int, name: str, stats: dict[str, int],
                 claim_signatures: bool = True):
        self.engine, self.publisher, self.queue_depth, self.name = engine, publisher, queue_depth, name
        self.stats, self.claim_signatures = stats, claim_signatures

    @property
    def batch(self) -> int:
        return max(1, self.queue_depth // 2)

    def dispatch(self, releases: list[dict[str, Any]]) -> int:
        """Publish again what lost its message; plan and publish new attempts while fewer than ``queue_depth``
        are queued (once at least ``batch`` are missing). Returns the new attempts."""
        if not releases:
            return 0
        new: list[int] = []
        with self.engine.begin() as conn:
            scheduling.lock_dispatch(conn)
            again, queued = scheduling.take_unpublished(conn, self.name)
            room = self.queue_depth - queued
            for r in releases if room >= self.batch else []:
                if room <= 0:
                    break
                planned = self._plan(conn, int(r["id"]), r["spec_json"], room)
                new += planned
                room -= len(planned)
        self.publish(again + new)
        self.stats["republished"] += len(again)
        self.stats["dispatched"] += len(new)
        return len(new)

    def _plan(self, conn: Connection, rid: int, spec_json: str, room: int) -> list[int]:
        """Up to ``room`` pending slots' next viable attempts queued, in slot order; their attempt ids."""
        pending = slots.pending_for_update(conn, rid, room)  # none unless the release is running (share-locked)
        if not pending:
            return []
        planner = planner_for(spec_json)
        if not self.claim_signatures:
            planned = self._unclaimed(PgReleaseStore(conn, rid), planner, pending)
        else:
            planned = self._claimed(conn, rid, planner, pending)
        ids = attempts.queue_planned(conn, rid, planned, self.name)
        return [ids[p.candidate.slot] for p in planned]

    @staticmethod
    def _unclaimed(store: PgReleaseStore, planner: Planner, pending: list[tuple[int, int]]) -> list[Planned]:
        """The slots' next candidates, their signatures left to the worker that runs them (which claims
        them holding the slot's lock); a slot past the spec's ``max_attempts`` is exhausted."""
        planned = []
        for slot, attempt in pending:
            if attempt < planner.spec.max_attempts:
                planned.append(Planned(planner.candidate(slot, attempt), None))
            else:
                store.exhaust(slot, attempt)
        return planned

    @staticmethod
    def _claimed(conn: Connection, rid: int, planner: Planner, pending: list[tuple[int, int]]) -> list[Planned]:
        """The slots' next viable attempts through the engine's :func:`plan_attempt`, signatures claimed here."""
        first = [planner.candidate(slot, attempt) for slot, attempt in pending if attempt < planner.spec.max_attempts]
        signature = _cached_signatures(first)
        claims: list[tuple[int, str]] = []
        for cand in first:
            try:
                claims.append((cand.slot, signature(cand)))
            except Exception:  # noqa: BLE001 - plan_attempt records it
                continue
        store = PlanningStore(conn, rid, signatures.claim_many(conn, rid, claims))
        return [p for slot, attempt in pending
                if (p := plan_attempt(store, planner, slot, attempt, signature=signature)) is not None]

    def publish_undispatched(self) -> int:
        """Publish every queued attempt with no live message (``dispatched_at IS NULL``)."""
        with self.engine.begin() as conn:
            scheduling.lock_dispatch(conn)
            ids, _queued = scheduling.take_unpublished(conn, self.name)
        self.publish(ids)
        self.stats["republished"] += len(ids)
        return len(ids)

    def publish(self, attempt_ids: list[int]) -> None:
        """One message per attempt id, all in one broker command; on a broker error the attempts are left
        for re-publishing."""
        if not attempt_ids:
            return
        ids = [int(a) for a in attempt_ids]
        try:
            self.publisher.publish(ids)
        except Exception as exc:
            log.warning("broker error publishing %d task(s): %s; they will be re-published", len(ids), exc)
            with self.engine.begin() as conn:
                scheduling.unpublish(conn, ids)
