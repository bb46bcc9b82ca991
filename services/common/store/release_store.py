"""The PostgreSQL :class:`~cadforge.release.store.ReleaseStore` of one release, on one connection.

The engine (:mod:`cadforge.release.engine`) plans, records and adopts through it, as ``cadforge generate``
does through SQLite. Each method runs in the connection's current transaction when there is one
(the scheduler's dispatch transaction, under the dispatch lock) and in a transaction of its own
otherwise (a worker or the reconciler, holding the slot's session lock). Recording locks the attempt
and slot rows and is conditioned on the attempt still being live (see :mod:`.attempts`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from sqlalchemy import Connection
from sqlalchemy.exc import IntegrityError

from cadforge.release.planner import planner_for
from cadforge.release.records import Candidate, SampleSummary
from cadforge.release.store import Recorded
from services.common.store import attempts, signatures, slots
from services.common.store.locks import autocommit


class PgReleaseStore:
    """The state of release ``release_id`` as the engine sees it."""

    duplicate_message = "signature {short} already accepted (slot {holder})"

    def __init__(self, conn: Connection, release_id: int):
        self.conn, self.release_id = conn, int(release_id)

    @contextmanager
    def _transaction(self) -> Iterator[Connection]:
        if self.conn.in_transaction():
            yield self.conn
        else:
            with self.conn.begin():
                yield self.conn

    # planning (inside the scheduler's dispatch transaction) ---------------------------------------
    def claim_signature(self, slot: int, signature: str) -> int:
        with self._transaction() as conn:
            return signatures.claim(conn, self.release_id, signature, slot)

    def record_unplanned(self, candidate: Candidate, signature: str | None, reason: str, message: str) -> None:
        with self._transaction() as conn:
            attempts.insert_unplanned_failure(conn, self.release_id, candidate, signature, reason, message)

    def exhaust(self, slot: int, next_attempt: int) -> None:
        with self._transaction() as conn:
            slots.exhaust(conn, self.release_id, slot, next_attempt)

    # recording (by the holder of the slot's lock) ---------------------------------------------------
    def record_failure(self, candidate: Candidate, signature: str | None, reason: str, message: str,
                       wall_s: float | None, worker: str | None, max_attempts: int) -> bool:
        with self._transaction() as conn:
            a = attempts.lock_attempt_at(conn, self.release_id, candidate.slot, candidate.attempt)
            return a is not None and attempts.record_failure(conn, a, reason, message, worker, wall_s, max_attempts)

    def record_sample(self, candidate: Candidate, summary: SampleSummary, wall_s: float | None,
                      worker: str | None) -> Recorded:
        """One statement (:func:`attempts.accept`), outside a transaction when the connection has none (a
        worker's hot path: no BEGIN and COMMIT); a signature held by another sample is recorded as that
        attempt's ``duplicate_signature`` failure."""
        try:
            if self.conn.in_transaction():
                with self.conn.begin_nested():
                    outcome = attempts.accept(self.conn, self.release_id, candidate, summary, worker, wall_s)
            else:
                with autocommit(self.conn):
                    outcome = attempts.accept(self.conn, self.release_id, candidate, summary, worker, wall_s)
        except IntegrityError as exc:  # the signature is held by another sample: never two of one construction
            with self._transaction() as conn:
                a = attempts.lock_attempt_at(conn, self.release_id, candidate.slot, candidate.attempt)
                if a is None or attempts.is_final(a):
                    return "duplicate"
                attempts.record_failure(conn, a, "duplicate_signature", f"at record time: {exc.orig}", worker, wall_s,
                                        planner_for(a["spec_json"]).spec.max_attempts)
            return "duplicate_signature"
        if outcome == "accepted":
            return "accepted"
        return "quota_full" if outcome == "quota_full" else "duplicate"

    def recorded_relpaths(self) -> set[str]:
        with self._transaction() as conn:
            return attempts.recorded_relpaths(conn, self.release_id)
