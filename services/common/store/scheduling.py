"""The scheduler's statements over releases and attempts: what to schedule, the queue's depth and
publishing state (``dispatched_at``), and the hand-off of a release with exhausted slots.

Every statement that changes the publishing state runs under :data:`~services.common.store.locks.DISPATCH_LOCK`
(:func:`lock_dispatch`), so two schedulers never publish one attempt twice at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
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


@dataclass
class TickState:
    """What one scheduler tick decides on, read by :func:`tick_state` in one statement."""

    releases: list[dict[str, Any]] = field(default_factory=list)
    """Pending and running releases in id order: id, status, spec_json, root, samples; ``met`` (every quota
    met), ``open`` (a slot still pending or active), ``lost`` (running attempts whose slot lock is free, when
    asked for; else None)."""
    unpublished: int = 0
    """Queued attempts without a live message (``dispatched_at IS NULL``)."""
    queued: int = 0
    stale: bool = False
    """Whether a queued attempt was published more than the lost grace ago (:func:`any_stale_queued`)."""


_TICK = (
    "SELECT r.id, r.status, r.spec_json, r.root, r.samples, "
    "  coalesce((SELECT sum(accepted) = sum(target) AND sum(target) > 0 FROM quotas q WHERE q.release_id = r.id), "
    "    false) AS met, "
    "  EXISTS (SELECT 1 FROM slots s WHERE s.release_id = r.id AND s.status IN ('pending', 'active')) AS open, "
    "  CASE WHEN CAST(%(lost)s AS boolean) THEN (SELECT count(*) FROM (SELECT a.release_id, a.slot FROM attempts a "
    "    WHERE a.release_id = r.id AND a.status = 'running' AND r.status = 'running' "
    "    AND (a.started_at >= pg_postmaster_start_time() "
    "      OR now() >= pg_postmaster_start_time() + make_interval(secs => %(restart)s)) OFFSET 0) t "
    "    WHERE pg_try_advisory_xact_lock(CAST(t.release_id AS integer), t.slot)) END AS lost, "
    "  q.unpublished, q.queued, q.stale "
    "FROM releases r, (SELECT count(*) FILTER (WHERE dispatched_at IS NULL) AS unpublished, count(*) AS queued, "
    "  coalesce(bool_or(dispatched_at < now() - make_interval(secs => %(grace)s)), false) AS stale "
    "  FROM attempts WHERE status = 'queued') q "
    "WHERE r.status IN ('pending', 'running') ORDER BY r.id")


def tick_state(conn: Connection, lost_grace_s: float, restart_grace_s: float, lost: bool) -> TickState:
    """The active releases with their hand-off state, the queue's state and, with ``lost``, each release's
    count of running attempts whose worker is gone (their slot lock is free, as :func:`attempts.lock_lost_running`
    finds them; each lock is taken only for the statement): one statement, the scheduler's tick.

    ``conn`` must be in autocommit. The statement runs on its driver connection: SQLAlchemy's result set-up
    costs the scheduler more CPU than the round trip itself (~0.8 vs ~0.2 ms), several times a second."""
    from psycopg.rows import dict_row

    with conn.connection.driver_connection.cursor(row_factory=dict_row) as cur:  # type: ignore[union-attr]
        cur.execute(_TICK, {"grace": float(lost_grace_s), "restart": float(restart_grace_s), "lost": bool(lost)})
        rows = cur.fetchall()
    if not rows:
        return TickState()
    first = rows[0]
    return TickState([{k: v for k, v in r.items() if k not in ("unpublished", "queued", "stale")} for r in rows],
                     int(first["unpublished"]), int(first["queued"]), bool(first["stale"]))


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


def take_unpublished(conn: Connection, dispatched_by: str) -> tuple[list[int], int]:
    """Mark every queued attempt without a live message as published now; returns their ids and the count of
    queued attempts (one statement)."""
    rows = conn.execute(text(
        "WITH taken AS (UPDATE attempts SET dispatched_at = now(), dispatches = dispatches + 1, dispatched_by = :me "
        "  WHERE status = 'queued' AND dispatched_at IS NULL RETURNING id) "
        "SELECT (SELECT count(*) FROM attempts WHERE status = 'queued'), "
        "  coalesce((SELECT array_agg(id ORDER BY id) FROM taken), '{}')"), {"me": dispatched_by}).one()
    return [int(a) for a in rows[1]], int(rows[0])


def mark_incomplete(conn: Connection, release_id: int, error: str) -> bool:
    """running -> incomplete; True when this call moved it."""
    return conn.execute(text("UPDATE releases SET status = 'incomplete', updated_at = now(), error = :e "
                             "WHERE id = :r AND status = 'running' RETURNING id"),
                        {"r": release_id, "e": error}).first() is not None
