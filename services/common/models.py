"""The PostgreSQL schema (SQLAlchemy 2 Core); ``migrations/`` creates exactly these tables.

It mirrors the embedded SQLite state (:mod:`cadforge.release.sqlite_store`) for many writers:

* ``releases``   spec (JSONB and its canonical text), status, timestamps
* ``quotas``     per-level target and accepted count; ``accepted <= target`` is a CHECK constraint
                 and the accepting transaction updates it with ``WHERE accepted < target``
* ``slots``      slots 1..N of a release with their level, status and next attempt number
* ``attempts``   one row per (slot, attempt): candidate, status, outcome, deliveries, worker
* ``signatures`` construction signatures claimed per release, unique by a constraint
* ``samples``    accepted samples: slot, level, template, split, hashes, storage path
* ``failures``   every failure: the reason, message, attempt and worker (lost deliveries too)
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import (
    BigInteger,
    Boolean,
    CheckConstraint,
    Column,
    DateTime,
    Float,
    ForeignKey,
    ForeignKeyConstraint,
    Identity,
    Index,
    Integer,
    MetaData,
    SmallInteger,
    Table,
    Text,
    UniqueConstraint,
    func,
    true,
)
from sqlalchemy.dialects.postgresql import JSONB

from cadforge.release.layout import SPLITS

RELEASE_STATUSES = ("pending", "running", "packaging", "complete", "incomplete", "cancelled", "failed")
"""pending (created) -> running (scheduled) -> packaging (quotas met) -> complete; or incomplete
(a slot exhausted its attempts), cancelled (by the API) or failed (the packager raised)."""
SLOT_STATUSES = ("pending", "active", "done", "exhausted")
"""pending: needs an attempt; active: its attempt is queued or running; done; exhausted."""
ATTEMPT_STATUSES = ("queued", "running", "accepted", "failed", "cancelled")
FINAL_ATTEMPT_STATUSES = ("accepted", "failed", "cancelled")

metadata = MetaData(naming_convention={
    "ix": "ix_%(table_name)s_%(column_0_N_name)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_N_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
})


def _in(column: str, values: tuple[str, ...]) -> str:
    return f"{column} IN ({', '.join(repr(v) for v in values)})"


def _now() -> Column[Any]:
    return Column("created_at", DateTime(timezone=True), nullable=False, server_default=func.now())


releases = Table(
    "releases", metadata,
    Column("id", BigInteger, Identity(), primary_key=True),
    Column("name", Text, nullable=False),
    Column("spec", JSONB, nullable=False),
    Column("spec_json", Text, nullable=False),
    Column("samples", Integer, nullable=False),
    Column("status", Text, nullable=False, server_default="pending"),
    Column("root", Text, nullable=False, comment="release folder, relative to the storage"),
    Column("error", Text),
    Column("packaged", JSONB),
    _now(),
    Column("updated_at", DateTime(timezone=True), nullable=False, server_default=func.now()),
    Column("started_at", DateTime(timezone=True)),
    Column("quotas_met_at", DateTime(timezone=True)),
    Column("completed_at", DateTime(timezone=True)),
    CheckConstraint(_in("status", RELEASE_STATUSES), name="status"),
    CheckConstraint("samples >= 1", name="samples_positive"),
    Index(None, "status"),
)

quotas = Table(
    "quotas", metadata,
    Column("release_id", BigInteger, ForeignKey("releases.id", ondelete="CASCADE"), primary_key=True),
    Column("level", SmallInteger, primary_key=True),
    Column("target", Integer, nullable=False),
    Column("accepted", Integer, nullable=False, server_default="0"),
    CheckConstraint("level BETWEEN 1 AND 4", name="level"),
    CheckConstraint("accepted >= 0 AND accepted <= target", name="accepted_within_target"),
)

slots = Table(
    "slots", metadata,
    Column("release_id", BigInteger, ForeignKey("releases.id", ondelete="CASCADE"), primary_key=True),
    Column("slot", Integer, primary_key=True),
    Column("level", SmallInteger, nullable=False),
    Column("status", Text, nullable=False, server_default="pending"),
    Column("next_attempt", Integer, nullable=False, server_default="0"),
    Column("attempt_id", BigInteger, comment="the live (last dispatched) attempt"),
    Column("updated_at", DateTime(timezone=True), nullable=False, server_default=func.now()),
    CheckConstraint(_in("status", SLOT_STATUSES), name="status"),
    CheckConstraint("slot >= 1", name="slot_positive"),
    ForeignKeyConstraint(["release_id", "level"], ["quotas.release_id", "quotas.level"], ondelete="CASCADE"),
    Index("ix_slots_release_status_slot", "release_id", "status", "slot"),
)

attempts = Table(
    "attempts", metadata,
    Column("id", BigInteger, Identity(), primary_key=True),
    Column("release_id", BigInteger, nullable=False),
    Column("slot", Integer, nullable=False),
    Column("attempt", Integer, nullable=False),
    Column("level", SmallInteger, nullable=False),
    Column("template", Text, nullable=False),
    Column("seed", BigInteger, nullable=False),
    Column("signature", Text),
    Column("status", Text, nullable=False, server_default="queued"),
    Column("outcome", Text, comment="accepted or a failure reason, once final"),
    Column("message", Text, nullable=False, server_default=""),
    Column("deliveries", Integer, nullable=False, server_default="0", comment="times a worker started it"),
    Column("dispatches", Integer, nullable=False, server_default="0", comment="times it was published"),
    Column("dispatched_by", Text, comment="the scheduler that last published it"),
    Column("worker", Text),
    Column("wall_s", Float),
    _now(),
    Column("dispatched_at", DateTime(timezone=True)),
    Column("started_at", DateTime(timezone=True)),
    Column("finished_at", DateTime(timezone=True)),
    CheckConstraint(_in("status", ATTEMPT_STATUSES), name="status"),
    CheckConstraint("attempt >= 0", name="attempt_nonnegative"),
    UniqueConstraint("release_id", "slot", "attempt"),
    ForeignKeyConstraint(["release_id", "slot"], ["slots.release_id", "slots.slot"], ondelete="CASCADE"),
    Index("ix_attempts_status_dispatched_at", "status", "dispatched_at"),
    Index("ix_attempts_release_status", "release_id", "status"),
    Index("ix_attempts_release_finished_at", "release_id", "finished_at"),
)

signatures = Table(
    "signatures", metadata,
    Column("release_id", BigInteger, ForeignKey("releases.id", ondelete="CASCADE"), nullable=False),
    Column("signature", Text, nullable=False),
    Column("slot", Integer, nullable=False),
    _now(),
    UniqueConstraint("release_id", "signature", name="uq_signatures_release_signature"),
)

samples = Table(
    "samples", metadata,
    Column("release_id", BigInteger, primary_key=True),
    Column("slot", Integer, primary_key=True),
    Column("sample_id", Text, nullable=False),
    Column("relpath", Text, nullable=False),
    Column("level", SmallInteger, nullable=False),
    Column("template", Text, nullable=False),
    Column("category", Text, nullable=False),
    Column("split", Text),
    Column("attempt", Integer, nullable=False),
    Column("attempt_id", BigInteger, ForeignKey("attempts.id", ondelete="CASCADE"), nullable=False),
    Column("seed", BigInteger, nullable=False),
    Column("signature", Text, nullable=False),
    Column("hashes", JSONB, nullable=False),
    Column("timings", JSONB, nullable=False),
    Column("storage_path", Text, nullable=False, comment="sample folder, relative to the storage"),
    Column("worker", Text),
    Column("wall_s", Float),
    _now(),
    CheckConstraint(f"split IS NULL OR {_in('split', SPLITS)}", name="split"),
    UniqueConstraint("release_id", "sample_id"),
    UniqueConstraint("release_id", "relpath"),
    UniqueConstraint("release_id", "signature"),
    ForeignKeyConstraint(["release_id", "slot"], ["slots.release_id", "slots.slot"], ondelete="CASCADE"),
    ForeignKeyConstraint(["release_id", "level"], ["quotas.release_id", "quotas.level"], ondelete="CASCADE"),
    Index("ix_samples_release_created_at", "release_id", "created_at"),
)

failures = Table(
    "failures", metadata,
    Column("id", BigInteger, Identity(), primary_key=True),
    Column("release_id", BigInteger, ForeignKey("releases.id", ondelete="CASCADE"), nullable=False),
    Column("slot", Integer, nullable=False),
    Column("attempt", Integer, nullable=False),
    Column("attempt_id", BigInteger, ForeignKey("attempts.id", ondelete="CASCADE")),
    Column("template", Text, nullable=False),
    Column("seed", BigInteger, nullable=False),
    Column("reason", Text, nullable=False),
    Column("message", Text, nullable=False, server_default=""),
    Column("worker", Text),
    Column("final", Boolean, nullable=False, server_default=true(),
           comment="true: the attempt failed; false: a lost delivery, the attempt was retried"),
    _now(),
    Index("ix_failures_release_reason", "release_id", "reason"),
)
