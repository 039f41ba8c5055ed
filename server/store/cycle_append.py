"""The writer's side of the packed cycle summaries: the open block of each channel (see
:mod:`server.store.cycles`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sqlalchemy import insert, select, update
from sqlalchemy.orm import Session

from ..db.models import CycleBlock, CycleWaveform
from .cycle_codec import BLOCK, VALUES, decode, encode
from .cycle_read import block_index, inside


# -- the writer's side -----------------------------------------------------------------------
@dataclass
class _Open:
    """The last block of one channel: its first cycle and the cycles in it (in memory)."""

    first: int
    t_start: list[float] = field(default_factory=list)
    t_end: list[float] = field(default_factory=list)
    values: list[list[float]] = field(default_factory=list)
    stored: bool = False  # a row exists for it (UPDATE, not INSERT)

    @property
    def next(self) -> int:
        return self.first + len(self.t_end)

    def copy(self) -> _Open:
        return _Open(self.first, list(self.t_start), list(self.t_end), list(self.values),
                     self.stored)  # fmt: skip


def _value(c: Mapping[str, Any], name: str) -> float:
    v = c[name]
    return float("nan") if v is None else float(v)


class Appender:
    """The open block of each channel of one run, for the writer.

    :meth:`add` writes the commit's cycles into the session (rewriting the open block, inserting
    new ones as blocks fill); :meth:`committed` adopts the new state once the transaction is
    committed. A writer of a run that already has blocks (a resumed run) loads the last one and
    continues it, so the numbering and the blocks carry on seamlessly.
    """

    def __init__(self, run_id: int, *, block: int = BLOCK) -> None:
        self.run_id, self.block = run_id, block
        self._open: dict[str, _Open] = {}
        self._pending: dict[str, _Open] = {}

    def _load(self, session: Session, channel: str) -> _Open | None:
        b = session.scalar(
            select(CycleBlock)
            .where(CycleBlock.run_id == self.run_id, CycleBlock.channel == channel)
            .order_by(CycleBlock.first_cycle.desc())
            .limit(1)
        )
        if b is None:
            return None
        t_start, t_end, values = decode(b.codec, b.data, b.n)
        return _Open(b.first_cycle, t_start.tolist(), t_end.tolist(),
                     values.astype(np.float64).T.tolist(), stored=True)  # fmt: skip

    def _current(self, session: Session, channel: str) -> _Open | None:
        if channel in self._pending:
            return self._pending[channel]
        if channel not in self._open:
            loaded = self._load(session, channel)
            if loaded is None:
                return None
            self._open[channel] = loaded
        return self._open[channel].copy()

    def add(self, session: Session, cycles: Sequence[Mapping[str, Any]]) -> None:
        """Write these cycles (dicts with the Cycle fields, optional ``waveform``) in the session.

        Raises:
            ValueError: a cycle number not after the channel's last stored one.
        """
        by_channel: dict[str, list[Mapping[str, Any]]] = {}
        for c in cycles:
            by_channel.setdefault(str(c["channel"]), []).append(c)
        flags: list[tuple[str, int]] = []
        for channel, rows in by_channel.items():
            blk = self._current(session, channel)
            touched: list[_Open] = []
            for c in rows:
                n = int(c["cycle"])
                if blk is not None and n < blk.next:
                    raise ValueError(
                        f"run {self.run_id} {channel}: cycle {n} is already stored "
                        f"(the last is {blk.next - 1})"
                    )
                if blk is None or n != blk.next or len(blk.t_end) >= self.block:
                    blk = _Open(n)  # full, or a gap in the numbering: a new block
                if not touched or touched[-1] is not blk:
                    touched.append(blk)
                blk.t_start.append(float(c["t_start"]))
                blk.t_end.append(float(c["t_end"]))
                blk.values.append([_value(c, v) for v in VALUES])
                if c.get("waveform"):
                    flags.append((channel, n))
            for t in touched:
                self._write(session, channel, t)
            assert blk is not None
            self._pending[channel] = blk
        if flags:
            session.execute(
                insert(CycleWaveform),
                [{"run_id": self.run_id, "channel": ch, "cycle": n} for ch, n in flags],
            )

    def _write(self, session: Session, channel: str, blk: _Open) -> None:
        values = np.array(blk.values, dtype=np.float64).T
        codec, data = encode(np.array(blk.t_start), np.array(blk.t_end), values)
        row = {"n": len(blk.t_end), "codec": codec, "data": data}
        if blk.stored:
            session.execute(
                update(CycleBlock)
                .where(
                    CycleBlock.run_id == self.run_id,
                    CycleBlock.channel == channel,
                    CycleBlock.first_cycle == blk.first,
                )
                .values(**row)
            )
        else:
            session.execute(
                insert(CycleBlock),
                [{"run_id": self.run_id, "channel": channel, "first_cycle": blk.first, **row}],
            )
            blk.stored = True

    def flag(self, session: Session, channel: str, numbers: Sequence[int]) -> None:
        """Mark stored cycles of a channel as having their full samples kept (cycles not stored
        or already marked are left alone). Call after :meth:`add` in the same session."""
        wanted = sorted({int(n) for n in numbers})
        if not wanted:
            return
        stored = set(_existing(session, self.run_id, channel, wanted))
        marked = set(
            session.scalars(
                select(CycleWaveform.cycle).where(
                    CycleWaveform.run_id == self.run_id,
                    CycleWaveform.channel == channel,
                    CycleWaveform.cycle.in_(wanted),
                )
            )
        )
        new = [n for n in wanted if n in stored and n not in marked]
        if new:
            session.execute(
                insert(CycleWaveform),
                [{"run_id": self.run_id, "channel": channel, "cycle": n} for n in new],
            )

    def committed(self) -> None:
        """The transaction holding the last :meth:`add` committed: its blocks are the state."""
        self._open.update(self._pending)
        self._pending = {}

    def rolled_back(self) -> None:
        self._pending = {}


def _existing(session: Session, run_id: int, channel: str, numbers: Sequence[int]) -> list[int]:
    """Those of the (sorted) numbers that are stored cycles of the channel."""
    index = block_index(session, run_id, channel, numbers[0], numbers[-1]).get(channel)
    if index is None:
        return []
    want = np.asarray(numbers, dtype=np.int64)
    return want[inside(want, index)].tolist()
