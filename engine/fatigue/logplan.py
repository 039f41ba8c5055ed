"""Which cycles get full waveforms, and what a fatigue test stores.

Commercial consoles log full waveforms on a logarithmic cycle list (1-2-5 or 1…9 per decade)
plus a per-cycle summary of every cycle. :class:`LogSchedule` is that list: cycle c is logged
when c = m·10^k for a mantissa m of the schedule. :class:`CycleLogPlan` is the storage math:

    waveform bytes per logged cycle  W = ⌈f_s/f⌉ · channels · bytes_per_value
    waveform bytes per decade        = len(mantissas) · W          (constant: grows with log N)
    summary bytes per cycle          S = index_bytes + summary_channels · values · bytes_per_value
    summary bytes in decade k        = 9·10^k · S                 (grows with N)
    total for N cycles               = (logged cycles ≤ N) · W + N · S

For the issue's HCF case (10^7 cycles at 20 Hz, 74 float64 channels at 1 kHz, a summary of
one cycled channel with the 10 values of :class:`engine.cycles.CycleRecord` plus an 8-byte
cycle index): W = 50·74·8 = 29 600 B, 88 800 B of waveforms per decade, 22 logged cycles
(651 200 B) and 880 000 000 B of summaries: 880.65 MB in all, the summaries dominating.

That is the payload. Stored (SQLite, tests/server/test_fatigue_runs.py): a logged cycle's
waveform compresses to ~20.9 kB (zlib; measured noise barely compresses), and a summary row
of the console's cycle table takes ~115 B with its unique index (12 float64 values, the keys and
SQLite's record overhead) — ~1.15 GB of summaries for 10^7 cycles of one channel.
:class:`.recording.WaveformLog` is the filter that applies the schedule to a run's rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

DEFAULT_MANTISSAS = (1, 2, 5)


@dataclass(frozen=True, slots=True)
class LogSchedule:
    """Cycles m·10^k (k ≥ 0) for each mantissa m; ``(1, 2, 5)`` by default, ``range(1, 10)``
    for every 1…9."""

    mantissas: tuple[int, ...] = DEFAULT_MANTISSAS

    def __post_init__(self) -> None:
        ms = self.mantissas
        if not ms or any(not 1 <= m <= 9 for m in ms) or list(ms) != sorted(set(ms)):
            raise ValueError(f"mantissas {ms} must be distinct integers 1…9 in increasing order")

    @property
    def per_decade(self) -> int:
        return len(self.mantissas)

    def is_logged(self, cycle: int) -> bool:
        """True for cycle = m·10^k (1-based cycle numbers)."""
        if cycle < 1:
            return False
        scale = 10 ** (len(str(cycle)) - 1)
        return cycle % scale == 0 and cycle // scale in self.mantissas

    def next_logged(self, after: int) -> int:
        """The first logged cycle > ``after``."""
        k = max(0, len(str(max(after, 1))) - 1)
        while True:
            for m in self.mantissas:
                c = m * 10**k
                if c > after:
                    return c
            k += 1

    def logged_up_to(self, last: int) -> list[int]:
        """Every logged cycle ≤ ``last``, in order."""
        out: list[int] = []
        c = self.next_logged(0)
        while c <= last:
            out.append(c)
            c = self.next_logged(c)
        return out


@dataclass(frozen=True, slots=True)
class CycleLogPlan:
    """Storage of a cyclic test: waveforms on a :class:`LogSchedule` plus per-cycle summaries.

    Attributes:
        frequency_hz: test frequency.
        sample_rate_hz: recorded sample rate (the control rate).
        waveform_channels: columns of a recorded row (74 in :mod:`engine.channels`).
        bytes_per_value: 8 for float64.
        summary_channels: cycled channels with a per-cycle summary.
        summary_values: values per channel and cycle (10 as in ``CycleRecord``).
        index_bytes: bytes of the cycle number per summary row.
        schedule: which cycles get full waveforms.
    """

    frequency_hz: float
    sample_rate_hz: float = 1000.0
    waveform_channels: int = 74
    bytes_per_value: int = 8
    summary_channels: int = 1
    summary_values: int = 10
    index_bytes: int = 8
    schedule: LogSchedule = field(default_factory=LogSchedule)

    def __post_init__(self) -> None:
        if not (self.frequency_hz > 0 and self.sample_rate_hz >= self.frequency_hz):
            raise ValueError("need 0 < frequency_hz <= sample_rate_hz")

    @property
    def samples_per_cycle(self) -> int:
        return math.ceil(self.sample_rate_hz / self.frequency_hz - 1e-9)

    @property
    def waveform_bytes_per_cycle(self) -> int:
        return self.samples_per_cycle * self.waveform_channels * self.bytes_per_value

    @property
    def summary_bytes_per_cycle(self) -> int:
        return self.index_bytes + self.summary_channels * self.summary_values * self.bytes_per_value

    @property
    def waveform_bytes_per_decade(self) -> int:
        return self.schedule.per_decade * self.waveform_bytes_per_cycle

    def bytes_in_decade(self, k: int) -> int:
        """Waveforms plus summaries of cycles 10^k … 10^(k+1) − 1."""
        return self.waveform_bytes_per_decade + 9 * 10**k * self.summary_bytes_per_cycle

    def logged_cycles(self, cycles: int) -> int:
        return len(self.schedule.logged_up_to(cycles))

    def total_bytes(self, cycles: int) -> int:
        """Everything stored for a test of ``cycles`` cycles."""
        waveforms = self.logged_cycles(cycles) * self.waveform_bytes_per_cycle
        return waveforms + cycles * self.summary_bytes_per_cycle
