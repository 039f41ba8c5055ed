"""cycles: a waveform flag per cycle (fatigue runs store full samples only for logged cycles),
and no separate run_id index (the (run_id, channel, cycle) unique index serves it: ~10 bytes
less per cycle row, 10^7 rows in a fatigue test)

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-14
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("cycles", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column("waveform", sa.Boolean(), server_default=sa.false(), nullable=False)
        )
        batch_op.drop_index(batch_op.f("ix_cycles_run_id"))


def downgrade() -> None:
    with op.batch_alter_table("cycles", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_cycles_run_id"), ["run_id"], unique=False)
        batch_op.drop_column("waveform")
