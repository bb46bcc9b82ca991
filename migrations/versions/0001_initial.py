"""Initial schema: releases, quotas, slots, attempts, signatures, samples, failures.

Revision ID: 0001
Revises:
Create Date: 2025-01-01
"""
from __future__ import annotations

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects.postgresql import JSONB

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None

RELEASE_STATUSES = ("pending", "running", "packaging", "complete", "incomplete", "cancelled", "failed")
SLOT_STATUSES = ("pending", "active", "done", "exhausted")
ATTEMPT_STATUSES = ("queued", "running", "accepted", "failed", "cancelled")
SPLITS = ("train", "val", "test")


def _in(column, values):
    return f"{column} IN ({', '.join(repr(v) for v in values)})"


def _ts(name, nullable=True, default=False):
    return sa.Column(name, sa.DateTime(timezone=True), nullable=nullable,
                     server_default=sa.func.now() if default else None)


def upgrade() -> None:
    """The seven tables, in dependency order."""
    _releases()
    _quotas()
    _slots()
    _attempts()
    _signatures()
    _samples()
    _failures()


def _releases() -> None:
    op.create_table(
        "releases",
        sa.Column("id", sa.BigInteger, sa.Identity(), primary_key=True),
        sa.Column("name", sa.Text, nullable=False),
        sa.Column("spec", JSONB, nullable=False),
        sa.Column("spec_json", sa.Text, nullable=False),
        sa.Column("samples", sa.Integer, nullable=False),
        sa.Column("status", sa.Text, nullable=False, server_default="pending"),
        sa.Column("root", sa.Text, nullable=False, comment="release folder, relative to the storage"),
        sa.Column("error", sa.Text),
        sa.Column("packaged", JSONB),
        _ts("created_at", False, True), _ts("updated_at", False, True), _ts("started_at"), _ts("quotas_met_at"),
        _ts("completed_at"),
        sa.CheckConstraint(_in("status", RELEASE_STATUSES), name=op.f("ck_releases_status")),
        sa.CheckConstraint("samples >= 1", name=op.f("ck_releases_samples_positive")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_releases")),
    )
    op.create_index(op.f("ix_releases_status"), "releases", ["status"])


def _quotas() -> None:
    op.create_table(
        "quotas",
        sa.Column("release_id", sa.BigInteger, nullable=False),
        sa.Column("level", sa.SmallInteger, nullable=False),
        sa.Column("target", sa.Integer, nullable=False),
        sa.Column("accepted", sa.Integer, nullable=False, server_default="0"),
        sa.CheckConstraint("level BETWEEN 1 AND 4", name=op.f("ck_quotas_level")),
        sa.CheckConstraint("accepted >= 0 AND accepted <= target", name=op.f("ck_quotas_accepted_within_target")),
        sa.ForeignKeyConstraint(["release_id"], ["releases.id"], ondelete="CASCADE",
                                name=op.f("fk_quotas_release_id_releases")),
        sa.PrimaryKeyConstraint("release_id", "level", name=op.f("pk_quotas")),
    )


def _slots() -> None:
    op.create_table(
        "slots",
        sa.Column("release_id", sa.BigInteger, nullable=False),
        sa.Column("slot", sa.Integer, nullable=False),
        sa.Column("level", sa.SmallInteger, nullable=False),
        sa.Column("status", sa.Text, nullable=False, server_default="pending"),
        sa.Column("next_attempt", sa.Integer, nullable=False, server_default="0"),
        sa.Column("attempt_id", sa.BigInteger, comment="the live (last dispatched) attempt"),
        _ts("updated_at", False, True),
        sa.CheckConstraint(_in("status", SLOT_STATUSES), name=op.f("ck_slots_status")),
        sa.CheckConstraint("slot >= 1", name=op.f("ck_slots_slot_positive")),
        sa.ForeignKeyConstraint(["release_id"], ["releases.id"], ondelete="CASCADE",
                                name=op.f("fk_slots_release_id_releases")),
        sa.ForeignKeyConstraint(["release_id", "level"], ["quotas.release_id", "quotas.level"], ondelete="CASCADE",
                                name=op.f("fk_slots_release_id_level_quotas")),
        sa.PrimaryKeyConstraint("release_id", "slot", name=op.f("pk_slots")),
    )
    op.create_index(op.f("ix_slots_release_status_slot"), "slots", ["release_id", "status", "slot"])


def _attempts() -> None:
    op.create_table(
        "attempts",
        sa.Column("id", sa.BigInteger, sa.Identity(), nullable=False),
        sa.Column("release_id", sa.BigInteger, nullable=False),
        sa.Column("slot", sa.Integer, nullable=False),
        sa.Column("attempt", sa.Integer, nullable=False),
        sa.Column("level", sa.SmallInteger, nullable=False),
        sa.Column("template", sa.Text, nullable=False),
        sa.Column("seed", sa.BigInteger, nullable=False),
        sa.Column("signature", sa.Text),
        sa.Column("status", sa.Text, nullable=False, server_default="queued"),
        sa.Column("outcome", sa.Text, comment="accepted or a failure reason, once final"),
        sa.Column("message", sa.Text, nullable=False, server_default=""),
        sa.Column("deliveries", sa.Integer, nullable=False, server_default="0", comment="times a worker started it"),
        sa.Column("dispatches", sa.Integer, nullable=False, server_default="0", comment="times it was published"),
        sa.Column("dispatched_by", sa.Text, comment="the scheduler that last published it"),
        sa.Column("worker", sa.Text),
        sa.Column("wall_s", sa.Float),
        _ts("created_at", False, True), _ts("dispatched_at"), _ts("started_at"), _ts("finished_at"),
        sa.CheckConstraint(_in("status", ATTEMPT_STATUSES), name=op.f("ck_attempts_status")),
        sa.CheckConstraint("attempt >= 0", name=op.f("ck_attempts_attempt_nonnegative")),
        sa.UniqueConstraint("release_id", "slot", "attempt", name=op.f("uq_attempts_release_id_slot_attempt")),
        sa.ForeignKeyConstraint(["release_id", "slot"], ["slots.release_id", "slots.slot"], ondelete="CASCADE",
                                name=op.f("fk_attempts_release_id_slot_slots")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_attempts")),
    )
    op.create_index(op.f("ix_attempts_status_dispatched_at"), "attempts", ["status", "dispatched_at"])
    op.create_index(op.f("ix_attempts_release_status"), "attempts", ["release_id", "status"])
    op.create_index(op.f("ix_attempts_release_finished_at"), "attempts", ["release_id", "finished_at"])


def _signatures() -> None:
    op.create_table(
        "signatures",
        sa.Column("release_id", sa.BigInteger, nullable=False),
        sa.Column("signature", sa.Text, nullable=False),
        sa.Column("slot", sa.Integer, nullable=False),
        _ts("created_at", False, True),
        sa.ForeignKeyConstraint(["release_id"], ["releases.id"], ondelete="CASCADE",
                                name=op.f("fk_signatures_release_id_releases")),
        sa.UniqueConstraint("release_id", "signature", name=op.f("uq_signatures_release_signature")),
    )


def _samples() -> None:
    op.create_table(
        "samples",
        sa.Column("release_id", sa.BigInteger, nullable=False),
        sa.Column("slot", sa.Integer, nullable=False),
        sa.Column("sample_id", sa.Text, nullable=False),
        sa.Column("relpath", sa.Text, nullable=False),
        sa.Column("level", sa.SmallInteger, nullable=False),
        sa.Column("template", sa.Text, nullable=False),
        sa.Column("category", sa.Text, nullable=False),
        sa.Column("split", sa.Text),
        sa.Column("attempt", sa.Integer, nullable=False),
        sa.Column("attempt_id", sa.BigInteger, nullable=False),
        sa.Column("seed", sa.BigInteger, nullable=False),
        sa.Column("signature", sa.Text, nullable=False),
        sa.Column("hashes", JSONB, nullable=False),
        sa.Column("timings", JSONB, nullable=False),
        sa.Column("storage_path", sa.Text, nullable=False, comment="sample folder, relative to the storage"),
        sa.Column("worker", sa.Text),
        sa.Column("wall_s", sa.Float),
        _ts("created_at", False, True),
        sa.CheckConstraint(f"split IS NULL OR {_in('split', SPLITS)}", name=op.f("ck_samples_split")),
        sa.UniqueConstraint("release_id", "sample_id", name=op.f("uq_samples_release_id_sample_id")),
        sa.UniqueConstraint("release_id", "relpath", name=op.f("uq_samples_release_id_relpath")),
        sa.UniqueConstraint("release_id", "signature", name=op.f("uq_samples_release_id_signature")),
        sa.ForeignKeyConstraint(["attempt_id"], ["attempts.id"], ondelete="CASCADE",
                                name=op.f("fk_samples_attempt_id_attempts")),
        sa.ForeignKeyConstraint(["release_id", "slot"], ["slots.release_id", "slots.slot"], ondelete="CASCADE",
                                name=op.f("fk_samples_release_id_slot_slots")),
        sa.ForeignKeyConstraint(["release_id", "level"], ["quotas.release_id", "quotas.level"], ondelete="CASCADE",
                                name=op.f("fk_samples_release_id_level_quotas")),
        sa.PrimaryKeyConstraint("release_id", "slot", name=op.f("pk_samples")),
    )
    op.create_index(op.f("ix_samples_release_created_at"), "samples", ["release_id", "created_at"])


def _failures() -> None:
    op.create_table(
        "failures",
        sa.Column("id", sa.BigInteger, sa.Identity(), nullable=False),
        sa.Column("release_id", sa.BigInteger, nullable=False),
        sa.Column("slot", sa.Integer, nullable=False),
        sa.Column("attempt", sa.Integer, nullable=False),
        sa.Column("attempt_id", sa.BigInteger),
        sa.Column("template", sa.Text, nullable=False),
        sa.Column("seed", sa.BigInteger, nullable=False),
        sa.Column("reason", sa.Text, nullable=False),
        sa.Column("message", sa.Text, nullable=False, server_default=""),
        sa.Column("worker", sa.Text),
        sa.Column("final", sa.Boolean, nullable=False, server_default=sa.true(),
                  comment="true: the attempt failed; false: a lost delivery, the attempt was retried"),
        _ts("created_at", False, True),
        sa.ForeignKeyConstraint(["release_id"], ["releases.id"], ondelete="CASCADE",
                                name=op.f("fk_failures_release_id_releases")),
        sa.ForeignKeyConstraint(["attempt_id"], ["attempts.id"], ondelete="CASCADE",
                                name=op.f("fk_failures_attempt_id_attempts")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_failures")),
    )
    op.create_index(op.f("ix_failures_release_reason"), "failures", ["release_id", "reason"])


def downgrade() -> None:
    for table in ("failures", "samples", "signatures", "attempts", "slots", "quotas", "releases"):
        op.drop_table(table)
