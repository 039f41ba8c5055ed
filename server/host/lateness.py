"""Tick lateness of the paced loop as a fixed-bin histogram (O(1) per tick, no growing list)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from engine.pacing import WallClock

BIN_S = 10e-6  # 10 µs bins
N_BINS = 5000  # up to 50 ms; later ticks land in the last bin (max is kept exactly)


@dataclass
class LatenessHistogram:
    counts: NDArray[np.int64] = field(default_factory=lambda: np.zeros(N_BINS, dtype=np.int64))
    max_s: float = 0.0
    n: int = 0

    def add(self, late_s: float) -> None:
        self.counts[min(int(late_s / BIN_S), N_BINS - 1)] += 1
        self.n += 1
        self.max_s = max(self.max_s, late_s)

    def percentile(self, q: float) -> float:
        """Upper edge of the bin holding the q-th percentile (seconds)."""
        if self.n == 0:
            return 0.0
        k = int(np.searchsorted(np.cumsum(self.counts), q / 100.0 * self.n))
        return min((k + 1) * BIN_S, self.max_s)

    def stats(self) -> dict[str, float]:
        return {
            "ticks": self.n,
            "p50_s": self.percentile(50),
            "p99_s": self.percentile(99),
            "max_s": self.max_s,
        }


class MeasuredWallClock(WallClock):
    """The wall-clock pacer, recording every tick's lateness into a histogram."""

    def __init__(self, period_s: float) -> None:
        super().__init__(period_s)
        self.histogram = LatenessHistogram()

    def wait(self, tick: int) -> float:
        late = super().wait(tick)
        self.histogram.add(late)
        return late
