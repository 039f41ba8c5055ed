"""Sample blocks: every control tick of a run, stored as compressed float64 blocks.

A block is ``rows × channels`` float64 in C order (the run's ``channels`` list gives the column
names), little-endian, zlib level 1 (fast; the constant and NaN columns shrink to nothing).
One block per writer commit (~100 ms of samples), so a 10-minute run at 1 kHz is ~6,000 rows in
``sample_blocks`` rather than 600,000 rows × 74 columns.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..db.models import SampleBlock
from . import cycles as cycle_store

Array = NDArray[np.float64]
CODEC = "zlib-f64le"


def encode(block: Array) -> bytes:
    return zlib.compress(np.ascontiguousarray(block, dtype="<f8").tobytes(), 1)


def decode(data: bytes, n_rows: int, n_channels: int, codec: str = CODEC) -> Array:
    if codec != CODEC:
        raise ValueError(f"unknown sample codec {codec!r}")
    raw = np.frombuffer(zlib.decompress(data), dtype="<f8")
    return raw.reshape(n_rows, n_channels)


def add_block(session: Session, run_id: int, seq: int, first_row: int, block: Array) -> None:
    """Queue one block for insertion (the caller commits)."""
    session.add(
        SampleBlock(
            run_id=run_id,
            seq=seq,
            first_row=first_row,
            n_rows=int(block.shape[0]),
            t_start=float(block[0, 0]),
            t_end=float(block[-1, 0]),
            codec=CODEC,
            data=encode(block),
        )
    )


def stored_rows(session: Session, run_id: int) -> int:
    total = session.scalar(
        select(func.coalesce(func.sum(SampleBlock.n_rows), 0)).where(SampleBlock.run_id == run_id)
    )
    return int(total or 0)


def stored_bytes(session: Session, run_id: int) -> int:
    """Compressed sample bytes of a run (the blocks' payload)."""
    total = session.scalar(
        select(func.coalesce(func.sum(func.length(SampleBlock.data)), 0)).where(
            SampleBlock.run_id == run_id
        )
    )
    return int(total or 0)


def waveform_cycles(session: Session, run_id: int) -> int:
    """Cycle rows of a run whose full samples are stored."""
    return cycle_store.waveform_count(session, run_id)


def iter_blocks(
    session: Session,
    run_id: int,
    n_channels: int,
    *,
    t0: float | None = None,
    t1: float | None = None,
    batch: int = 20,
) -> Iterator[Array]:
    """The run's blocks in time order, decoded one at a time (never the whole run in memory).

    Only blocks overlapping [t0, t1] are read; rows are not trimmed here (the exporter does).
    """
    last_seq = -1
    while True:
        q = select(SampleBlock).where(SampleBlock.run_id == run_id, SampleBlock.seq > last_seq)
        if t0 is not None:
            q = q.where(SampleBlock.t_end >= t0)
        if t1 is not None:
            q = q.where(SampleBlock.t_start <= t1)
        rows = session.scalars(q.order_by(SampleBlock.seq).limit(batch)).all()
        if not rows:
            return
        for b in rows:
            last_seq = b.seq
            yield decode(b.data, b.n_rows, n_channels, b.codec)
        session.expunge_all()


def load_all(session: Session, run_id: int, n_channels: int, *, stride: int = 1) -> Array:
    """The whole run (every ``stride``-th row) as one array — for figures and reports."""
    parts: list[Array] = []
    offset = 0
    for block in iter_blocks(session, run_id, n_channels):
        start = (-offset) % stride
        parts.append(block[start::stride].copy())
        offset += block.shape[0]
    if not parts:
        return np.empty((0, n_channels))
    return np.concatenate(parts)
