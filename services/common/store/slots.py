"""Slot rows (``slots``): pending slots to plan, their activation, exhaustion and open/exhausted counts.

Updates are conditioned on the slot's status, so a second scheduler that planned the same slot
concurrently changes nothing (pending slots are taken ``FOR UPDATE SKIP LOCKED`` in the first place).
"""

from __future__ import annotations

from sqlalchemy import Connection, text


def pending_for_update(conn: Connection, release_id: int, limit: int) -> list[tuple[int, int]]:
    """(slot, next_attempt) of up to ``limit`` pending slots in slot order, locked; slots another
    transaction holds are skipped; none while the release is not running, whose row is share-locked (a
    concurrent cancel waits for the caller's transaction). One statement."""
    rows = conn.execute(text(
        "WITH r AS (SELECT status FROM releases WHERE id = :r FOR SHARE) "
        "SELECT slot, next_attempt FROM slots WHERE release_id = :r AND status = 'pending' "
        "AND (SELECT status FROM r) = 'running' ORDER BY slot LIMIT :n FOR UPDATE SKIP LOCKED"),
        {"r": release_id, "n": limit}).all()
    return [(int(s), int(n)) for s, n in rows]


def exhaust(conn: Connection, release_id: int, slot: int, next_attempt: int) -> None:
    conn.execute(text("UPDATE slots SET status = 'exhausted', next_attempt = :n, updated_at = now() "
                      "WHERE release_id = :r AND slot = :s"), {"n": next_attempt, "r": release_id, "s": slot})


def has_open(conn: Connection, release_id: int) -> bool:
    """Whether a slot of the release is still pending or active (an index probe, not a count)."""
    return bool(conn.execute(text(
        "SELECT EXISTS (SELECT 1 FROM slots WHERE release_id = :r AND status IN ('pending', 'active'))"),
        {"r": release_id}).scalar())


def exhausted_count(conn: Connection, release_id: int) -> int:
    return int(conn.execute(text("SELECT count(*) FROM slots WHERE release_id = :r AND status = 'exhausted'"),
                            {"r": release_id}).scalar_one())


def open_and_exhausted(conn: Connection, release_id: int) -> tuple[int, int]:
    """(slots still pending or active, slots exhausted) of a release."""
    open_, exhausted = conn.execute(text(
        "SELECT count(*) FILTER (WHERE status IN ('pending', 'active')), count(*) FILTER (WHERE status = 'exhausted') "
        "FROM slots WHERE release_id = :r"), {"r": release_id}).one()
    return int(open_), int(exhausted)
