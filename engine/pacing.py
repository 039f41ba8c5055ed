"""Pacing policies, kept outside the loop (ros2_control style).

The loop asks its pacer to wait for tick k. :class:`SimulatedTime` returns at once (virtual tests
run as fast as the CPU allows); :class:`WallClock` sleeps to an absolute schedule
t0 + k·period, so lateness never accumulates, and counts the deadlines it missed. Wall-clock
jitter never enters the simulated dynamics: the plant always advances by exactly one period.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol


class Pacer(Protocol):
    def start(self) -> None: ...
    def wait(self, tick: int) -> float:
        """Block until tick ``tick`` is due; return its lateness in seconds (0 if on time)."""
        ...


class SimulatedTime:
    """No waiting: simulated time runs as fast as the computation."""

    missed = 0

    def start(self) -> None:
        return None

    def wait(self, tick: int) -> float:
        return 0.0


@dataclass
class WallClock:
    """Absolute-schedule pacing to the wall clock.

    Args:
        period_s: the control period.
        miss_after_s: lateness beyond which a tick counts as a missed deadline
            (default: one period).
    """

    period_s: float
    miss_after_s: float | None = None
    missed: int = 0
    lateness: list[float] = field(default_factory=list)
    keep_lateness: bool = False
    _t0: float = 0.0

    def start(self) -> None:
        self._t0 = time.perf_counter()
        self.missed = 0

    def wait(self, tick: int) -> float:
        due = self._t0 + tick * self.period_s
        now = time.perf_counter()
        if due - now > 0.0002:
            time.sleep(due - now - 0.0001)
        while (now := time.perf_counter()) < due:
            pass
        late = now - due
        if late > (self.miss_after_s if self.miss_after_s is not None else self.period_s):
            self.missed += 1
        if self.keep_lateness:
            self.lateness.append(late)
        return late
