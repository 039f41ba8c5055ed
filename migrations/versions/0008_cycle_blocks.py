"""cycle_blocks: the per-cycle summaries packed in blocks of consecutive cycles (~20 B a cycle
instead of a 115 B row: a 10^7-cycle fatigue test fits in well under 1 GB), the waveform flags in
cycle_waveforms; the cycles table's rows are converted and the table dropped (the downgrade
unpacks them back)

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-15
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import sqlalchemy as sa
from alembic import op

from server.store.cycles import BLOCK, VALUES, decode, encode

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

BATCH = 20_000  # cycle rows read at a time (a 10^7-row table is never in memory at once)
COLUMNS = ("run_id", "channel", "cycle", "t_start", "t_end", *VALUES)

_cycles = sa.table(
    "cycles",
    sa.column("id", sa.Integer),
    sa.column("waveform", sa.Boolean),
    *(sa.column(c) for c in COLUMNS),
)
_blocks = sa.table(
    "cycle_blocks",
    *(sa.column(c) for c in ("id", "run_id", "channel", "first_cycle", "n", "codec", "data")),
)
_flags = sa.table("cycle_waveforms", *(sa.column(c) for c in ("run_id", "channel", "cycle")))


def _rows(conn: sa.Connection) -> Iterator[sa.Row[Any]]:
    """The cycle rows in (run_id, channel, cycle) order, in batches by keyset."""
    key: tuple[int, str, int] | None = None
    cols = [getattr(_cycles.c, c) for c in COLUMNS] + [_cycles.c.waveform]
    while True:
        q = sa.select(*cols)
        if key is not None:
            q = q.where(sa.tuple_(_cycles.c.run_id, _cycles.c.channel, _cycles.c.cycle) > key)
        q = q.order_by(_cycles.c.run_id, _cycles.c.channel, _cycles.c.cycle).limit(BATCH)
        batch = conn.execute(q).all()
        if not batch:
            return
        yield from batch
        last = batch[-1]
        key = (last.run_id, last.channel, last.cycle)


def _pack(conn: sa.Connection, block: list[sa.Row[Any]]) -> None:
    first = block[0]
    values = np.array(
        [[np.nan if r._mapping[c] is None else r._mapping[c] for c in VALUES] for r in block]
    ).T
    codec, data = encode(
        np.array([r.t_start for r in block]), np.array([r.t_end for r in block]), values
    )
    conn.execute(
        _blocks.insert(),
        [{"run_id": first.run_id, "channel": first.channel, "first_cycle": first.cycle,
          "n": len(block), "codec": codec, "data": data}],
    )  # fmt: skip


def upgrade() -> None:
    op.create_table(
        "cycle_blocks",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("channel", sa.String(length=8), nullable=False),
        sa.Column("first_cycle", sa.BigInteger(), nullable=False),
        sa.Column("n", sa.Integer(), nullable=False),
        sa.Column("codec", sa.String(length=16), nullable=False),
        sa.Column("data", sa.LargeBinary(), nullable=False),
        sa.ForeignKeyConstraint(["run_id"], ["runs.id"], name=op.f("fk_cycle_blocks_run_id_runs")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_cycle_blocks")),
        sa.UniqueConstraint(
            "run_id", "channel", "first_cycle", name=op.f("uq_cycle_blocks_run_id")
        ),
    )
    op.create_table(
        "cycle_waveforms",
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("channel", sa.String(length=8), nullable=False),
        sa.Column("cycle", sa.BigInteger(), nullable=False),
        sa.ForeignKeyConstraint(
            ["run_id"], ["runs.id"], name=op.f("fk_cycle_waveforms_run_id_runs")
        ),
        sa.PrimaryKeyConstraint("run_id", "channel", "cycle", name=op.f("pk_cycle_waveforms")),
    )
    conn = op.get_bind()
    block: list[sa.Row[Any]] = []
    flags: list[dict[str, Any]] = []
    for r in _rows(conn):
        if block and (
            (r.run_id, r.channel) != (block[0].run_id, block[0].channel)
            or r.cycle != block[-1].cycle + 1
            or len(block) >= BLOCK
        ):
            _pack(conn, block)
            block = []
        block.append(r)
        if r.waveform:
            flags.append({"run_id": r.run_id, "channel": r.channel, "cycle": r.cycle})
    if block:
        _pack(conn, block)
    if flags:
        conn.execute(_flags.insert(), flags)
    op.drop_table("cycles")


def downgrade() -> None:
    op.create_table(
        "cycles",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("channel", sa.String(length=8), nullable=False),
        sa.Column("cycle", sa.BigInteger(), nullable=False),
        sa.Column("t_start", sa.Float(), nullable=False),
        sa.Column("t_end", sa.Float(), nullable=False),
        sa.Column("peak", sa.Float(), nullable=False),
        sa.Column("valley", sa.Float(), nullable=False),
        sa.Column("cmd_peak", sa.Float(), nullable=False),
        sa.Column("cmd_valley", sa.Float(), nullable=False),
        sa.Column("disp_peak", sa.Float(), nullable=False),
        sa.Column("disp_valley", sa.Float(), nullable=False),
        sa.Column("stiffness", sa.Float(), nullable=True),
        sa.Column("energy", sa.Float(), nullable=False),
        sa.Column("waveform", sa.Boolean(), server_default=sa.false(), nullable=False),
        sa.ForeignKeyConstraint(["run_id"], ["runs.id"], name=op.f("fk_cycles_run_id_runs")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_cycles")),
        sa.UniqueConstraint("run_id", "channel", "cycle", name=op.f("uq_cycles_run_id")),
    )
    conn = op.get_bind()
    flagged = {tuple(r) for r in conn.execute(sa.select(_flags))}
    last_id = 0
    while True:
        found = conn.execute(
            sa.select(_blocks).where(_blocks.c.id > last_id).order_by(_blocks.c.id).limit(50)
        ).all()
        if not found:
            break
        for b in found:
            last_id = b.id
            t_start, t_end, values = decode(b.codec, b.data, b.n)
            cols = values.astype(np.float64).tolist()
            rows = []
            for i in range(b.n):
                n = b.first_cycle + i
                row = {"run_id": b.run_id, "channel": b.channel, "cycle": n,
                       "t_start": float(t_start[i]), "t_end": float(t_end[i]),
                       "waveform": (b.run_id, b.channel, n) in flagged}  # fmt: skip
                for k, name in enumerate(VALUES):
                    v = cols[k][i]
                    row[name] = None if math.isnan(v) else v  # NaN: no stiffness
                rows.append(row)
            conn.execute(_cycles.insert(), rows)
    op.drop_table("cycle_waveforms")
    op.drop_table("cycle_blocks")
