"""The validation split is named ``validation`` (was ``val``); its files keep the real layout's stem ``val``.

Revision ID: 0002
Revises: 0001
Create Date: 2025-06-01
"""
from __future__ import annotations

from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def _check(values: tuple[str, ...]) -> str:
    return f"split IS NULL OR split IN ({', '.join(repr(v) for v in values)})"


def upgrade() -> None:
    op.drop_constraint(op.f("ck_samples_split"), "samples", type_="check")
    op.execute("UPDATE samples SET split = 'validation' WHERE split = 'val'")
    op.create_check_constraint(op.f("ck_samples_split"), "samples", _check(("train", "validation", "test")))


def downgrade() -> None:
    op.drop_constraint(op.f("ck_samples_split"), "samples", type_="check")
    op.execute("UPDATE samples SET split = 'val' WHERE split = 'validation'")
    op.create_check_constraint(op.f("ck_samples_split"), "samples", _check(("train", "val", "test")))
