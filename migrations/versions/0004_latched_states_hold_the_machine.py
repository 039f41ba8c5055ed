"""latched limit trips hold the station's machine too; runs carry their own limit layer

Recreates the partial unique index of 0002 with the safety layer's latched states (held,
cleared, unloading) and adds runs.limits (the run's inner limit layer, engine RunLimits).

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-13
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

BEFORE = ("starting", "armed", "running", "paused", "stopping")
AFTER = (*BEFORE, "held", "cleared", "unloading")


def _where(states: tuple[str, ...]) -> sa.TextClause:
    return sa.text("state IN (" + ", ".join(f"'{s}'" for s in states) + ")")


def _index(states: tuple[str, ...]) -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_index("uq_runs_station_holding")
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.create_index(
            "uq_runs_station_holding",
            ["station"],
            unique=True,
            sqlite_where=_where(states),
            postgresql_where=_where(states),
        )


def upgrade() -> None:
    _index(AFTER)
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.add_column(sa.Column("limits", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_column("limits")
    _index(BEFORE)
