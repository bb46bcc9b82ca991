"""Read-only queries of the API and its metrics: release lists, the figures of a release's progress,
counts of the shared state. Nothing here writes; every function takes the caller's ``Connection``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from typing import Optional

from pydantic import BaseModel
from sqlalchemy import Connection, text


class ReleaseRow(BaseModel):
    """A release and its accepted samples (sum over its levels): a row of ``GET /releases``, whose
    ``ReleaseSummary`` schema is this model."""

    id: int
    name: str
    status: str
    samples: int
    accepted: int
    created_at: datetime
    started_at: Optional[datetime] = None
    completed_at: Optional[datetime] = None


@dataclass(frozen=True)
class LevelCount:
    level: int
    target: int
    accepted: int


@dataclass(frozen=True)
class RecentRow:
    sample_id: str
    relpath: str
    level: int
    template: str


@dataclass
class StateCounts:
    """The gauges of ``/metrics``: releases and accepted samples by release status, attempts by status,
    failures by reason."""

    releases: dict[str, int] = field(default_factory=dict)
    accepted: dict[str, float] = field(default_factory=dict)
    attempts: dict[str, int] = field(default_factory=dict)
    failures: dict[str, int] = field(default_factory=dict)


def list_releases(conn: Connection, status: str | None, limit: int) -> list[ReleaseRow]:
    """Releases (of ``status``, or all), newest first."""
    rows = conn.execute(text(
        "SELECT r.id, r.name, r.status, r.samples, r.created_at, r.started_at, r.completed_at, "
        "  coalesce((SELECT sum(accepted) FROM quotas q WHERE q.release_id = r.id), 0) AS accepted "
        "FROM releases r WHERE (CAST(:st AS text) IS NULL OR r.status = :st) ORDER BY r.id DESC LIMIT :n"),
        {"st": status, "n": limit}).mappings().all()
    return [ReleaseRow(id=r["id"], name=r["name"], status=r["status"], samples=r["samples"], accepted=int(r["accepted"]),
                       created_at=r["created_at"], started_at=r["started_at"], completed_at=r["completed_at"]) for r in rows]


def level_counts(conn: Connection, release_id: int) -> list[LevelCount]:
    return [LevelCount(int(lvl), int(t), int(a)) for lvl, t, a in conn.execute(text(
        "SELECT level, target, accepted FROM quotas WHERE release_id = :r ORDER BY level"), {"r": release_id})]


def samples_since(conn: Connection, release_id: int, since: datetime) -> int:
    """Samples of the release recorded after ``since``."""
    return int(conn.execute(text("SELECT count(*) FROM samples WHERE release_id = :r AND created_at > :t"),
                            {"r": release_id, "t": since}).scalar_one())


def attempt_counts(conn: Connection, release_id: int) -> dict[str, int]:
    return {s: int(n) for s, n in conn.execute(text(
        "SELECT status, count(*) FROM attempts WHERE release_id = :r GROUP BY status"), {"r": release_id})}


def failure_counts(conn: Connection, release_id: int) -> dict[str, int]:
    return {reason: int(n) for reason, n in conn.execute(text(
        "SELECT reason, count(*) FROM failures WHERE release_id = :r GROUP BY reason ORDER BY reason"), {"r": release_id})}


def active_workers(conn: Connection, release_id: int) -> list[str]:
    """Worker nodes running an attempt of the release, or that finished one in the last 30 s."""
    return [str(w) for (w,) in conn.execute(text(
        "SELECT DISTINCT worker FROM attempts WHERE release_id = :r AND worker IS NOT NULL "
        "AND worker NOT IN ('scheduler', 'reconciler') "
        "AND (status = 'running' OR finished_at > now() - interval '30 seconds') ORDER BY worker"), {"r": release_id})]


def samples_per_bucket(conn: Connection, release_id: int, started: datetime, bucket_s: float) -> list[tuple[int, int]]:
    """``(bucket index, samples)`` of the release, in buckets of ``bucket_s`` seconds from ``started``."""
    return [(int(b), int(n)) for b, n in conn.execute(text(
        "SELECT floor(extract(epoch FROM created_at - :t0) / :b) AS k, count(*) FROM samples "
        "WHERE release_id = :r GROUP BY k ORDER BY k"), {"r": release_id, "t0": started, "b": bucket_s})]


def recent_samples(conn: Connection, release_id: int, limit: int = 8) -> list[RecentRow]:
    return [RecentRow(str(sid), str(rel), int(lvl), str(tpl)) for sid, rel, lvl, tpl in conn.execute(text(
        "SELECT sample_id, relpath, level, template FROM samples WHERE release_id = :r "
        "ORDER BY created_at DESC, slot DESC LIMIT :n"), {"r": release_id, "n": limit})]


def database_answers(conn: Connection) -> bool:
    return bool(conn.execute(text("SELECT 1")).scalar() == 1)


def state_counts(conn: Connection) -> StateCounts:
    """Counts over every release, for the metrics gauges."""
    counts = StateCounts()
    counts.releases = {s: int(n) for s, n in conn.execute(text("SELECT status, count(*) FROM releases GROUP BY status"))}
    counts.accepted = {s: float(n) for s, n in conn.execute(text(
        "SELECT r.status, coalesce(sum(q.accepted), 0) FROM releases r JOIN quotas q "
        "ON q.release_id = r.id GROUP BY r.status"))}
    counts.attempts = {s: int(n) for s, n in conn.execute(text("SELECT status, count(*) FROM attempts GROUP BY status"))}
    counts.failures = {r: int(n) for r, n in conn.execute(text("SELECT reason, count(*) FROM failures GROUP BY reason"))}
    return counts
