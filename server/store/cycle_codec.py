"""The codec of the packed cycle summaries (import :mod:`server.store.cycles`): one
``cycle_blocks`` row per run, channel and run of consecutive cycles.

A fatigue test has up to 10^7 cycles; one table row per cycle was 115 B on SQLite (~1.15 GB).
A block holds up to :data:`BLOCK` consecutive cycles of one channel (``first_cycle`` … ``first_cycle
+ n - 1``) as little-endian columns: the times as float64 (float32 would lose 0.03 s at 5·10^5 s),
the eight measured values as float32 (7 significant digits, ample for a load cell; a missing
stiffness is NaN). Each column's bytes are shuffled (all first bytes, then all second bytes, …) and
the whole is zlib-compressed: the sign, exponent and leading mantissa bytes of a cycle's
values hardly change from cycle to cycle and shrink to little, the noisy low bytes stay (measured in
tests/server/test_fatigue_runs.py: 15.7 B a cycle all-in, 40 B raw). A cycle starts where the one
before ended (engine.cycles), so a "chained" block stores t_start of its first cycle and t_end of
each; a block where that does not hold stores both ("paired").

The writer keeps the run's last block *open* (:class:`Appender`): each commit rewrites it with the
cycles so far, and a full block is never written again, so what a commit wrote is on disk at once,
as with a row per cycle. 1,024 cycles a block (measured on 10^5 noisy cycles): 256 is 32 B a cycle
(half an overflow page lost per block), 1,024 is 24 B, 4,096 is 20 B but each commit rewrites up to
80 kB instead of 20 kB (1.3–1.9 ms a commit at 1,024). The waveform flags (cycles whose full
samples are stored: a few per decade) are rows of ``cycle_waveforms``. Readers (:func:`read`)
decode only the blocks holding the rows asked for: the bounds, ``every``, an offset, an explicit
pick and the flags are counted from the block index alone.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

BLOCK = 1024  # cycles per block: ~20 kB compressed, rewritten by each commit while it fills
VALUES = ("peak", "valley", "cmd_peak", "cmd_valley", "disp_peak", "disp_valley", "stiffness",
          "energy")  # fmt: skip
CHAINED = "zs1-chained"  # times: t_start of the first cycle, then t_end of each
PAIRED = "zs1-paired"  # times: t_start of each, then t_end of each

Ints = NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class Cycle:
    """The summary of one cycle of one channel, as read back (mean and range are derived)."""

    run_id: int
    channel: str
    cycle: int
    t_start: float
    t_end: float
    peak: float
    valley: float
    cmd_peak: float
    cmd_valley: float
    disp_peak: float
    disp_valley: float
    stiffness: float | None
    energy: float
    waveform: bool = False

    @property
    def mean(self) -> float:
        return 0.5 * (self.peak + self.valley)

    @property
    def range(self) -> float:
        return self.peak - self.valley


# -- the codec -------------------------------------------------------------------------------
def _shuffle(a: np.ndarray) -> bytes:
    """The bytes of a 1-D array, byte k of every element together (k = 0, 1, …)."""
    return np.frombuffer(a.tobytes(), np.uint8).reshape(a.size, a.itemsize).T.tobytes()


def _unshuffle(raw: bytes, dtype: str, size: int) -> np.ndarray:
    width = np.dtype(dtype).itemsize
    b = np.frombuffer(raw, np.uint8).reshape(width, size).T
    return np.ascontiguousarray(b).view(dtype).reshape(size)


def encode(t_start: np.ndarray, t_end: np.ndarray, values: np.ndarray) -> tuple[str, bytes]:
    """(codec, data) of n cycles: times (n,) float64, values (8, n) in :data:`VALUES` order."""
    t_start = np.asarray(t_start, dtype="<f8")
    t_end = np.asarray(t_end, dtype="<f8")
    chained = bool(np.array_equal(t_start[1:], t_end[:-1]))
    times = np.concatenate([t_start[:1], t_end] if chained else [t_start, t_end])
    cols = np.asarray(values, dtype="<f4")
    raw = _shuffle(times) + b"".join(_shuffle(c) for c in cols)
    return (CHAINED if chained else PAIRED), zlib.compress(raw, 6)


def decode(codec: str, data: bytes, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t_start, t_end, values (8, n) float32) of a block."""
    if codec not in (CHAINED, PAIRED):
        raise ValueError(f"unknown cycle codec {codec!r}")
    raw = zlib.decompress(data)
    n_times = n + 1 if codec == CHAINED else 2 * n
    times = _unshuffle(raw[: 8 * n_times], "<f8", n_times)
    if codec == CHAINED:
        t_start, t_end = times[:-1], times[1:]
    else:
        t_start, t_end = times[:n], times[n:]
    rest = raw[8 * n_times :]
    values = np.stack(
        [_unshuffle(rest[4 * n * k : 4 * n * (k + 1)], "<f4", n) for k in range(len(VALUES))]
    )
    return t_start, t_end, values


def cycles_of(
    run_id: int,
    channel: str,
    first: int,
    block: tuple[np.ndarray, np.ndarray, np.ndarray],
    *,
    pick: Ints,
    flagged: set[int],
) -> Iterator[Cycle]:
    """The picked cycle numbers of a decoded block as Cycles."""
    t_start, t_end, values = block
    i = pick - first
    ts, te = t_start[i].tolist(), t_end[i].tolist()
    cols = values[:, i].astype(np.float64).tolist()
    for k, n in enumerate(pick.tolist()):
        stiffness = cols[6][k]
        yield Cycle(
            run_id, channel, n, ts[k], te[k], cols[0][k], cols[1][k], cols[2][k], cols[3][k],
            cols[4][k], cols[5][k], None if math.isnan(stiffness) else stiffness, cols[7][k],
            n in flagged,
        )  # fmt: skip
