"""Pacing policies, kept outside the loop (ros2_control style).

The loop asks its pacer to wait for tick k. :class:`SimulatedTime` returns at once (virtual tests
run as fast as the CPU allows), :class:`Backpressure` as fast as the consumer of its rows keeps
up; :class:`WallClock` sleeps to an absolute schedule
t0 + k·period, so lateness never accumulates, and counts the deadlines it missed. Wall-clock
jitter never enters the simulated dynamics: the plant always advances by exactly one period.
"""

from __future__ import annotations

import time
from collections.abc import Callable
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


class Backpressure(SimulatedTime):
    """As fast as possible, but never further ahead of the rows' consumer than ``max_backlog``.

    A loop that never sleeps holds the GIL: a consumer thread in the same process (the engine
    process's forwarder) gets it back, after each numpy copy or queue call that released it,
    only when the loop drops it — a fatigue run's forwarder fell seconds behind a fast run.
    While ``backlog()`` (e.g. blocks queued in the recorder) exceeds the limit, the loop sleeps
    ``pause_s`` at a time and the consumer runs unhindered. Simulated time is unaffected.

    Args:
        backlog: the consumer's backlog now.
        max_backlog: the backlog above which the loop pauses.
        pause_s: one pause.
        every: ticks between two looks at the backlog.
    """

    def __init__(
        self,
        backlog: Callable[[], int],
        max_backlog: int,
        *,
        pause_s: float = 0.002,
        every: int = 50,
    ) -> None:
        self._backlog, self._max, self._pause, self._every = backlog, max_backlog, pause_s, every

    def wait(self, tick: int) -> float:
        if tick % self._every == 0:
            while self._backlog() > self._max:
                time.sleep(self._pause)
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
