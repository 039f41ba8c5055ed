"""What a fatigue run records: full waveforms of the logged cycles, a summary of every cycle.

A 10^7-cycle HCF test at 20 Hz is 5·10^8 control ticks; storing each (74 float64 channels) is
~300 GB. Commercial consoles store instead the full waveform of the cycles on a logarithmic list
and a per-cycle summary of every cycle (:mod:`.logplan`). :class:`WaveformLog` is that filter,
fed block by block with the recorded rows (:mod:`engine.channels` layout) in time order:

* the cycles are counted by :class:`engine.cycles.CycleCounter` on every loaded periodic channel
  (peak, valley, command and displacement peaks and valleys, stiffness, hysteresis energy); every
  completed cycle comes back as a :class:`~engine.cycles.CycleRecord` — the summary table;
* a row belongs to cycle c of the log channel when t_start(c) ≤ t < t_end(c) (the upward command
  crossing that closes cycle c opens c + 1); the rows of the cycles on the
  :class:`~.logplan.LogSchedule` are kept;
* so is the end of the test: the last ``final_cycles`` cycles before the run leaves
  RUNNING/PAUSED (end of test, a stop, a trip) are held back in a bounded buffer and kept once it
  does, and the rows recorded while stopping or unloading are always kept.

Kept rows come out in time order. Pure: no clock, no I/O; the caller ships what comes out.
"""

from __future__ import annotations

import re
from collections import deque
from dataclasses import replace
from typing import Annotated

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .. import channels as ch
from ..commands import Program
from ..cycles import CycleCounter, CycleRecord
from ..states import STATE_CODES, RunState
from .logplan import LogSchedule
from .windows import periodic_spans

Array = NDArray[np.float64]
_STATE = ch.INDEX["state"]
_CYCLING = np.array([STATE_CODES[RunState.RUNNING], STATE_CODES[RunState.PAUSED]], dtype=float)
_ALWAYS = np.array([STATE_CODES[RunState.STOPPING], STATE_CODES[RunState.UNLOADING]], dtype=float)
MAX_HELD_ROWS = 60_000  # the final-cycles buffer: 60 s at 1 kHz, ~35 MB, whatever the cycle
_MANTISSAS = re.compile(r"^[1-9](?:-[1-9])*$")


class WaveformLogSpec(BaseModel):
    """``fatigue.log``: which cycles keep their full waveform.

    Attributes:
        waveforms: the mantissas of the logged cycles m·10^k, joined by "-": "1-2-5" (default:
            cycles 1, 2, 5, 10, 20, 50, …) or "1-2-3-4-5-6-7-8-9".
        final_cycles: cycles before the end of the test (or a stop or trip) also kept.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    waveforms: str = "1-2-5"
    final_cycles: Annotated[int, Field(ge=0, le=100)] = 3

    @field_validator("waveforms")
    @classmethod
    def _mantissas(cls, value: str) -> str:
        if not _MANTISSAS.match(value):
            raise ValueError(
                f"waveforms {value!r}: give the mantissas 1…9 joined by '-', e.g. '1-2-5'"
            )
        LogSchedule(tuple(int(m) for m in value.split("-")))  # increasing and distinct
        return value

    def schedule(self) -> LogSchedule:
        return LogSchedule(tuple(int(m) for m in self.waveforms.split("-")))


class WaveformLog:
    """Keeps the rows of the logged cycles and summarises every cycle.

    Args:
        program: the command program (its periodic channels are counted).
        channel: the cycled channel whose cycle numbers select the waveforms (``"Fz"``).
        schedule: the logged cycles.
        final_cycles: cycles held back and kept when the run leaves RUNNING/PAUSED.
        max_held_rows: bound of that buffer, in rows.

    Raises:
        ValueError: the channel does not cycle in the program.
    """

    def __init__(
        self,
        program: Program,
        channel: str,
        schedule: LogSchedule | None = None,
        *,
        final_cycles: int = 3,
        max_held_rows: int = MAX_HELD_ROWS,
    ) -> None:
        self.counter = CycleCounter(program)
        names = {info.name for info in program.channel_info()}
        if channel not in names or self.counter.primary is None:
            raise ValueError(f"{channel}: not a cycled channel of the program")
        self.channel = channel
        # A ramp or hold before a channel's first periodic segment (the preload) is "cycle 1" of
        # the crossing counter; here it is cycle 0: not summarised, its rows always kept, so
        # cycle numbers are those of the end-of-test monitor (cycle 1 = the first whole period).
        self._preload_end: dict[str, float] = {}
        for info in program.channel_info():
            spans = periodic_spans(program, info.name)
            if spans and spans[0].first_window_s() > 0:
                self._preload_end[info.name] = (
                    spans[0].first_window_s() + 0.25 / spans[0].frequency_hz
                )
        self._preloaded: set[str] = set()
        self.schedule = schedule or LogSchedule()
        self.final_cycles = final_cycles
        self._max_held = max_held_rows
        self._held: deque[tuple[int, Array]] = deque()  # (cycle, rows) not kept (yet)
        self._held_rows = 0
        self._was_cycling = False
        self._released: set[int] = set()
        self._raw_done = 0
        self.cycles_done = 0  # completed cycles of the log channel
        self.rows_seen = 0
        self.rows_kept = 0

    def feed(self, block: Array) -> tuple[Array, list[CycleRecord]]:
        """The rows of ``block`` to store, in time order, and the cycles completed in it."""
        if block.shape[0] == 0:
            return block, []
        self.rows_seen += block.shape[0]
        raw_first = self._raw_done + 1  # the crossing counter's numbering (preload = 1)
        raw = self.counter.feed(block)
        ends = np.array([r.t_end for r in raw if r.channel == self.channel])
        records = self._renumber(raw)
        self._raw_done += ends.size
        offset = (
            1
            if self.channel in self._preloaded
            or (self._raw_done == 0 and self.channel in self._preload_end)
            else 0
        )
        self.cycles_done = max(0, self._raw_done - offset)
        # each row's cycle: t_start(c) <= t < t_end(c); 0 in the preload
        cycle = raw_first - offset + np.searchsorted(ends, block[:, 0], side="right")
        state = block[:, _STATE]
        cycling = np.isin(state, _CYCLING)
        logged = np.zeros(block.shape[0], dtype=bool)
        for c in np.unique(cycle):
            if self.schedule.is_logged(int(c)):
                logged |= cycle == c
        keep = np.isin(state, _ALWAYS) | logged | (cycle == 0)
        parts: list[Array] = []
        # runs of rows with the same cycle, keep flag and cycling flag
        key = np.stack([cycle, keep, cycling]).astype(np.int64)
        change = np.flatnonzero(np.any(np.diff(key, axis=1) != 0, axis=0)) + 1
        for lo, hi in zip(np.r_[0, change], np.r_[change, block.shape[0]], strict=True):
            chunk = block[lo:hi]
            if not cycling[lo] and self._was_cycling:
                parts.extend(self._release())  # the run left RUNNING/PAUSED: keep its last cycles
            self._was_cycling = bool(cycling[lo])
            if keep[lo]:
                self._drop_held()  # older than what is kept now: never stored out of order
                parts.append(chunk)
            else:
                self._held.append((int(cycle[lo]), chunk))
                self._held_rows += chunk.shape[0]
                self._trim(int(cycle[lo]))
        out = np.concatenate(parts) if len(parts) > 1 else parts[0] if parts else block[:0]
        self.rows_kept += out.shape[0]
        return out, records

    def _renumber(self, records: list[CycleRecord]) -> list[CycleRecord]:
        out: list[CycleRecord] = []
        for r in records:
            end = self._preload_end.get(r.channel)
            if end is None:
                out.append(r)
            elif r.channel not in self._preloaded and r.t_end <= end:
                self._preloaded.add(r.channel)  # the preload: no summary row
            else:
                out.append(replace(r, cycle=r.cycle - 1))
        return out

    def finish(self) -> Array:
        """The held-back final cycles (call once, after the last block)."""
        parts = self._release()
        out = np.concatenate(parts) if parts else np.empty((0, ch.N_CHANNELS))
        self.rows_kept += out.shape[0]
        return out

    def _trim(self, current: int) -> None:
        oldest = current - self.final_cycles
        while self._held and (self._held[0][0] < oldest or self._held_rows > self._max_held):
            _, chunk = self._held.popleft()
            self._held_rows -= chunk.shape[0]

    def _drop_held(self) -> None:
        self._held.clear()
        self._held_rows = 0

    def _release(self) -> list[Array]:
        self._released.update(c for c, _ in self._held if c >= 1)
        out = [chunk for _, chunk in self._held]
        self._drop_held()
        return out

    def stores_waveform(self, record: CycleRecord) -> bool:
        """True when the record's cycle is on the schedule (its full waveform is stored)."""
        return record.channel == self.channel and self.schedule.is_logged(record.cycle)

    def take_released(self) -> list[int]:
        """Cycles of the log channel whose rows were kept as final cycles since the last call."""
        out = sorted(self._released)
        self._released.clear()
        return out
