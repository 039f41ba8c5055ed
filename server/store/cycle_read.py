"""The readers' side of the packed cycle summaries: decode only the blocks holding the rows asked
for (see :mod:`server.store.cycles`)."""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..db.models import CycleBlock, CycleWaveform
from .cycle_codec import Cycle, Ints, cycles_of, decode


# -- the readers' side -----------------------------------------------------------------------
@dataclass
class _Index:
    """The blocks of one channel, in cycle order: id, first and last cycle."""

    ids: Ints
    starts: Ints
    ends: Ints


def block_index(
    session: Session, run_id: int, channel: str | None, first: int | None, last: int | None
) -> dict[str, _Index]:
    q = select(CycleBlock.id, CycleBlock.channel, CycleBlock.first_cycle, CycleBlock.n).where(
        CycleBlock.run_id == run_id
    )
    if channel:
        q = q.where(CycleBlock.channel == channel)
    if first is not None:
        q = q.where(CycleBlock.first_cycle + CycleBlock.n - 1 >= first)
    if last is not None:
        q = q.where(CycleBlock.first_cycle <= last)
    rows: dict[str, list[tuple[int, int, int]]] = {}
    for id_, ch, start, n in session.execute(
        q.order_by(CycleBlock.channel, CycleBlock.first_cycle)
    ):
        rows.setdefault(ch, []).append((id_, start, start + n - 1))
    out = {}
    for ch, found in rows.items():
        a = np.array(found, dtype=np.int64).reshape(-1, 3)
        out[ch] = _Index(a[:, 0], a[:, 1], a[:, 2])
    return out


def inside(numbers: Ints, index: _Index) -> NDArray[np.bool_]:
    j = np.searchsorted(index.starts, numbers, side="right") - 1
    ok = j >= 0
    ok[ok] = numbers[ok] <= index.ends[j[ok]]
    return ok


@dataclass
class _Selection:
    """The cycles of one channel that a query selects, countable without decoding a block.

    Either an explicit sorted array of stored cycle numbers (``pick``), or every multiple of
    ``every`` in the stored ranges within [lo, hi], less the cycle numbers in ``skip``.
    """

    channel: str
    index: _Index
    lo: int
    hi: int
    every: int = 1
    pick: Ints | None = None
    skip: Ints = field(default_factory=lambda: np.empty(0, dtype=np.int64))

    def count_below(self, c: int) -> int:
        """Selected cycles numbered below c."""
        if self.pick is not None:
            return int(np.searchsorted(self.pick, c))
        a = np.maximum(self.index.starts, self.lo)
        b = np.minimum(self.index.ends, min(self.hi, c - 1))
        k = self.every
        n = np.where(b >= a, b // k - (a - 1) // k, 0)
        return int(n.sum()) - int(np.searchsorted(self.skip, c))

    def in_block(self, j: int, start: int) -> Ints:
        """The selected cycle numbers of block j from ``start`` on."""
        a = max(int(self.index.starts[j]), self.lo, start)
        b = min(int(self.index.ends[j]), self.hi)
        if self.pick is not None:
            return self.pick[np.searchsorted(self.pick, a) : np.searchsorted(self.pick, b, "right")]
        k = self.every
        got = np.arange(-(-a // k) * k, b + 1, k, dtype=np.int64)
        if self.skip.size:
            got = got[~np.isin(got, self.skip)]
        return got


def _selections(
    session: Session,
    run_id: int,
    *,
    channel: str | None,
    first: int | None,
    last: int | None,
    every: int,
    numbers: Sequence[int] | None,
    waveform: bool | None,
) -> tuple[list[_Selection], dict[str, set[int]]]:
    index = block_index(session, run_id, channel, first, last)
    flagged: dict[str, set[int]] = {}
    if index:
        q = select(CycleWaveform.channel, CycleWaveform.cycle).where(
            CycleWaveform.run_id == run_id, CycleWaveform.channel.in_(list(index))
        )
        if first is not None:
            q = q.where(CycleWaveform.cycle >= first)
        if last is not None:
            q = q.where(CycleWaveform.cycle <= last)
        for ch, n in session.execute(q):
            flagged.setdefault(ch, set()).add(int(n))
    picked = None if numbers is None else np.unique(np.asarray(list(numbers), dtype=np.int64))
    out = []
    for ch in sorted(index):
        idx = index[ch]
        lo = int(idx.starts[0]) if first is None else max(first, int(idx.starts[0]))
        hi = int(idx.ends[-1]) if last is None else min(last, int(idx.ends[-1]))
        flags = np.array(sorted(flagged.get(ch, ())), dtype=np.int64)
        flags = flags[inside(flags, idx)] if flags.size else flags
        sel = _Selection(ch, idx, lo, hi, every=every)
        pick = picked
        if waveform:
            pick = flags if pick is None else np.intersect1d(pick, flags)
        if pick is not None:
            pick = pick[(pick >= lo) & (pick <= hi) & (pick % every == 0)]
            if waveform is False:
                pick = np.setdiff1d(pick, flags)
            sel.pick = pick[inside(pick, idx)] if pick.size else pick
        elif waveform is False:
            sel.skip = flags[flags % every == 0]
        out.append(sel)
    return out, flagged


def _stream(
    session: Session, run_id: int, sel: _Selection, start: int, flagged: set[int]
) -> Iterator[Cycle]:
    """The selected cycles of one channel from cycle ``start`` on, decoding block by block."""
    idx = sel.index
    for j in range(int(np.searchsorted(idx.ends, start)), idx.ids.size):
        if idx.starts[j] > sel.hi:
            return
        pick = sel.in_block(j, start)
        if not pick.size:
            continue  # nothing selected in it: not read
        b = session.get_one(CycleBlock, int(idx.ids[j]))
        block = decode(b.codec, b.data, b.n)
        session.expunge(b)
        yield from cycles_of(run_id, sel.channel, b.first_cycle, block, pick=pick, flagged=flagged)


def read(
    session: Session,
    run_id: int,
    *,
    channel: str | None = None,
    first: int | None = None,
    last: int | None = None,
    limit: int = 1000,
    offset: int = 0,
    every: int = 1,
    numbers: Sequence[int] | None = None,
    waveform: bool | None = None,
) -> list[Cycle]:
    """Cycle summaries in cycle order (then channel).

    Args:
        every: only cycles that are multiples of it (1: all).
        numbers: only these cycle numbers (a log-spaced pick; at most a few thousand).
        waveform: only cycles whose full samples are (True) or are not (False) stored.

    The summaries are packed in blocks; only the blocks holding the
    rows asked for are decoded (offset, every, numbers and waveform are counted without them).
    """
    sels, flagged = _selections(session, run_id, channel=channel, first=first, last=last,
                                every=every, numbers=numbers, waveform=waveform)  # fmt: skip
    if not sels or limit <= 0:
        return []
    lo, hi = min(s.lo for s in sels), max(s.hi for s in sels)

    def below(c: int) -> int:
        return sum(s.count_below(c) for s in sels)

    start, skip = lo, offset
    if offset:
        if below(hi + 1) <= offset:
            return []
        # the first cycle number holding the offset-th selected row: below(start + 1) > offset
        a, b = lo, hi
        while a < b:
            m = (a + b) // 2
            if below(m + 1) > offset:
                b = m
            else:
                a = m + 1
        start, skip = a, offset - below(a)
    merged = heapq.merge(
        *(_stream(session, run_id, s, start, flagged.get(s.channel, set())) for s in sels),
        key=lambda c: (c.cycle, c.channel),
    )
    return list(itertools.islice(merged, skip, skip + limit))


def last_cycle(session: Session, run_id: int, channel: str | None = None) -> int:
    """The highest cycle number stored for a run (0: none)."""
    q = select(func.max(CycleBlock.first_cycle + CycleBlock.n - 1)).where(
        CycleBlock.run_id == run_id
    )
    if channel:
        q = q.where(CycleBlock.channel == channel)
    return int(session.scalar(q) or 0)


def count(session: Session, run_id: int, channel: str | None = None) -> int:
    """Cycle summaries stored for a run (all channels unless one is given)."""
    q = select(func.coalesce(func.sum(CycleBlock.n), 0)).where(CycleBlock.run_id == run_id)
    if channel:
        q = q.where(CycleBlock.channel == channel)
    return int(session.scalar(q) or 0)


def waveform_count(session: Session, run_id: int) -> int:
    """Cycle summaries of a run whose full samples are stored."""
    q = select(func.count()).where(CycleWaveform.run_id == run_id)
    return int(session.scalar(q) or 0)
