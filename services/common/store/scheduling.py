"""The scheduler's statements over releases and attempts: what to schedule, the queue's depth and
publishing state (``dispatched_at``), and the hand-off of a release with exhausted slots.

Every statement that changes the publishing state runs under :data:`~services.common.store.locks.DISPATCH_LOCK`
(:func:`lock_dispatch`), so two schedulers never publish one attempt twice at once.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import Connection, text

from services.common.store.locks import DISPATCH_LOCK


def lock_dispatch(conn: Connection) -> None:
    """The dispatch lock, for the rest of the current transaction (serialises every scheduler)."""
    conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": DISPATCH_LOCK})


def active_releases(conn: Connection) -> list[dict[str, Any]]:
    """Pending and running releases in id order (id, status, spec_json, root, samples)."""
    return [dict(r) for r in conn.execute(text(
        "SELECT id, status, spec_json, root, samples FROM releases WHERE status IN ('pending', 'running') "
        "ORDER BY id")).mappings()]


def release_status_for_share(conn: Connection, release_id: int) -> str | None:
    """The release's status, its row share-locked (a concurrent cancel waits for this transaction)."""
    status = conn.execute(text("SELECT status FROM releases WHERE id = :id FOR SHARE"), {"id": release_id}).scalar()
    return None if status is None else str(status)


def queued_count(conn: Connection) -> int:
    return int(conn.execute(text("SELECT count(*) FROM attempts WHERE status = 'queued'")).scalar_one())


def queue_state(conn: Connection) -> tuple[int, int]:
    """(queued attempts without a live message, queued attempts), in one index scan."""
    unpublished, queued = conn.execute(text(
        "SELECT count(*) FILTER (WHERE dispatched_at IS NULL), count(*) FROM attempts WHERE status = 'queued'")).one()
    return int(unpublished), int(queued)


def stale_queued(conn: Connection, grace_s: float, overdue_s: float) -> list[tuple[int, bool]]:
    """(attempt id, overdue) of the queued attempts published more than ``grace_s`` ago; overdue: more
    than ``overdue_s`` ago."""
    rows = conn.execute(text(
        "SELECT id, dispatched_at < now() - make_interval(secs => :after) AS overdue FROM attempts "
        "WHERE status = 'queued' AND dispatched_at < now() - make_interval(secs => :grace)"),
        {"grace": grace_s, "after": overdue_s}).all()
    return [(int(a), bool(o)) for a, o in rows]


def any_stale_queued(conn: Connection, grace_s: float) -> bool:
    """Whether a queued attempt was published more than ``grace_s`` ago (an index probe)."""
    return bool(conn.execute(text(
        "SELECT EXISTS (SELECT 1 FROM attempts WHERE status = 'queued' "
        "AND dispatched_at < now() - make_interval(secs => :grace))"), {"grace": grace_s}).scalar())


def unpublish(conn: Connection, attempt_ids: list[int]) -> None:
    """Queued attempts whose message is lost (or was never sent): to be published again."""
    conn.execute(text("UPDATE attempts SET dispatched_at = NULL WHERE id = ANY(:ids) AND status = 'queued'"),
                 {"ids": attempt_ids})


def take_unpublished(conn: Connection, dispatched_by: str) -> list[int]:
    """Mark every queued attempt without a live message as published now; returns their ids."""
    return [int(r[0]) for r in conn.execute(text(
        "UPDATE attempts SET dispatched_at = now(), dispatches = dispatches + 1, dispatched_by = :me "
        "WHERE status = 'queued' AND dispatched_at IS NULL RETURNING id"), {"me": dispatched_by})]


def mark_incomplete(conn: Connection, release_id: int, error: str) -> bool:
    """running -> incomplete; True when this call moved it."""
    return conn.execute(text("UPDATE releases SET status = 'incomplete', updated_at = now(), error = :e "
                             "WHERE id = :r AND status = 'running' RETURNING id"),
                        {"r": release_id, "e": error}).first() is not None
