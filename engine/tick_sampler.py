"""A program sampled at the run loop's ticks, a chunk of ticks at a time.

The loop samples its program at t, t + dt, (t + dt) + dt, … while it runs: six channel calls a
tick in Python (~8 µs). :class:`TickSampler` evaluates the next ``chunk`` of those times in one
:meth:`~engine.commands.Program.sample_many` pass and hands them out one tick at a time; the
times are the loop's own float sums (``np.add.accumulate`` adds in order, as the loop does), so
a tick's command is the one ``Program.sample`` gives for it. Any other time (after a pause, a
resume from a checkpoint) starts a new chunk there.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .commands import Program

Array = NDArray[np.float64]


class TickSampler:
    """``program.sample(t)`` for a clock that advances by ``dt_s`` a tick."""

    def __init__(self, program: Program, dt_s: float, chunk: int = 256) -> None:
        if chunk < 1:
            raise ValueError(f"chunk must be >= 1 tick, got {chunk}")
        self.program, self.dt_s, self.chunk = program, dt_s, chunk
        self._times: Array = np.empty(0)
        self._values: Array = np.empty((0, 6))
        self._next = 0  # the index of the time the next call should ask for

    def sample(self, t: float) -> Array:
        """The (6,) command at program time ``t`` (a new array)."""
        i = self._next
        if i >= self._times.size or self._times[i] != t:
            steps = np.full(self.chunk, self.dt_s)
            steps[0] = t
            self._times = np.add.accumulate(steps)  # t, t + dt, (t + dt) + dt, …
            self._values = self.program.sample_many(self._times)
            i = 0
        self._next = i + 1
        return self._values[i].copy()
