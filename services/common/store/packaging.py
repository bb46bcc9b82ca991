"""The packager's statements: releases waiting to be packaged, their completion or failure, and the
split of every sample written back. Each runs in the caller's transaction and is conditioned on the
``packaging`` status, so a late or duplicate packager changes nothing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from sqlalchemy import Connection, text


def releases_to_package(conn: Connection) -> list[int]:
    """Ids of the releases whose quotas are met (status ``packaging``), oldest first."""
    return [int(r[0]) for r in conn.execute(text("SELECT id FROM releases WHERE status = 'packaging' ORDER BY id"))]


def record_splits(conn: Connection, release_id: int, splits: Mapping[str, Sequence[str]]) -> None:
    """Write ``{split: relpaths}`` to the release's sample rows."""
    relpaths = [p for name in splits for p in splits[name]]
    names = [name for name in splits for _ in splits[name]]
    conn.execute(text("UPDATE samples s SET split = v.split FROM unnest(CAST(:p AS text[]), CAST(:n AS text[])) "
                      "AS v(relpath, split) WHERE s.release_id = :r AND s.relpath = v.relpath"),
                 {"p": relpaths, "n": names, "r": release_id})


def mark_complete(conn: Connection, release_id: int, packaged_json: str) -> None:
    """packaging -> complete, with the packaging summary (JSON) stored on the row."""
    conn.execute(text("UPDATE releases SET status = 'complete', completed_at = now(), updated_at = now(), "
                      "packaged = CAST(:s AS jsonb), error = NULL WHERE id = :r AND status = 'packaging'"),
                 {"r": release_id, "s": packaged_json})


def mark_packaging_failed(conn: Connection, release_id: int, error: str) -> None:
    """packaging -> failed, with the error (first 2000 characters)."""
    conn.execute(text("UPDATE releases SET status = 'failed', error = :e, updated_at = now() "
                      "WHERE id = :r AND status = 'packaging'"), {"r": release_id, "e": error[:2000]})
