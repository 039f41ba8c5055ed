"""Cycle counting on the recorded samples, block by block (for the per-cycle table and progress).

A cycle of a loaded channel runs from one upward crossing of its command through the command's
mean to the next (with a hysteresis of 5 % of the amplitude, so noise or a plateau at the mean
does not split a cycle). The first cycle starts with the first sample. The program's end (the
first row that is STOPPING) closes the open cycle too if it has run a whole command period and
been below the band: a program of whole cycles ends on its last crossing, which is never
sampled (that instant is the unload's first). A stop part-way through a cycle leaves it open
(the period is judged on the program's running time: a pause does not fill it); the unload's
own crossings are not cycles. Per cycle and channel: peak and valley of the measured wrench, of
the command and of the displacement, the secant stiffness (range of force over range of
displacement) and the hysteresis energy ∮ F dx.

Pure and incremental: :meth:`CycleCounter.feed` takes the next block of sample rows (the layout
of :mod:`engine.channels`) and returns the cycles completed in it. The fatigue issue replaces the
crossing rule by rainflow counting for spectra; this one is exact for constant-amplitude waves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import channels as ch
from .commands import Program
from .states import STATE_CODES, RunState

Array = NDArray[np.float64]
HYSTERESIS = 0.05
_RUNNING, _PAUSED = STATE_CODES[RunState.RUNNING], STATE_CODES[RunState.PAUSED]
_STOPPING = STATE_CODES[RunState.STOPPING]
_NO_STATE = STATE_CODES[RunState.IDLE]  # 0: rows built without a state column
WHOLE = 0.99  # a cycle open at the program's end is closed if it has run this much of a period


@dataclass(frozen=True, slots=True)
class CycleRecord:
    channel: str
    cycle: int  # 1-based
    t_start: float
    t_end: float
    peak: float
    valley: float
    cmd_peak: float
    cmd_valley: float
    disp_peak: float
    disp_valley: float
    stiffness: float | None  # N/m or N·m/rad; None when the displacement range is ~0
    energy: float  # J (or N·m·rad): area of the load–deformation loop

    @property
    def mean(self) -> float:
        return 0.5 * (self.peak + self.valley)

    @property
    def range(self) -> float:
        return self.peak - self.valley


class _Channel:
    def __init__(self, dof: int, name: str, mean: float, amplitude: float, period_s: float) -> None:
        self.cmd_col = ch.span("cmd").start + dof
        self.meas_col = ch.span("meas").start + dof
        self.disp_col = ch.span("disp").start + dof
        self.name, self.mean, self.hyst = name, mean, HYSTERESIS * amplitude
        self.period_s = period_s
        self.count = 0
        self.armed = False
        self.prev_cmd: float | None = None
        self.prev_in_program = self.prev_running = False
        self.prev_t: float | None = None
        self.ran_s = 0.0  # the program's running time in the open cycle, before this block
        self.prev_f = self.prev_x = 0.0
        self._reset(None)

    def _reset(self, t_start: float | None) -> None:
        self.t_start = t_start
        self.peak = self.cmd_peak = self.disp_peak = -np.inf
        self.valley = self.cmd_valley = self.disp_valley = np.inf
        self.energy = 0.0
        self.x_start: float | None = None
        self.f_start = 0.0

    def _accumulate(self, t: Array, c: Array, f: Array, x: Array) -> None:
        if t.size == 0:
            return
        if self.t_start is None:
            self.t_start = float(t[0])
        self.peak, self.valley = max(self.peak, f.max()), min(self.valley, f.min())
        self.cmd_peak, self.cmd_valley = max(self.cmd_peak, c.max()), min(self.cmd_valley, c.min())
        self.disp_peak = max(self.disp_peak, x.max())
        self.disp_valley = min(self.disp_valley, x.min())
        fs = np.concatenate(([self.prev_f], f)) if self.prev_cmd is not None else f
        xs = np.concatenate(([self.prev_x], x)) if self.prev_cmd is not None else x
        if self.x_start is None:
            self.x_start, self.f_start = float(xs[0]), float(fs[0])
        self.energy += float(np.sum(0.5 * (fs[1:] + fs[:-1]) * np.diff(xs)))  # trapezoid ∮F dx
        self.prev_f, self.prev_x = float(f[-1]), float(x[-1])

    def _close(self, t_end: float) -> CycleRecord:
        self.count += 1
        dx = self.disp_peak - self.disp_valley
        # The measured loop does not close exactly (drift, noise, a cycle a sample longer or
        # shorter): ∫F dx then carries the force times the gap, which on an HCF mean load of
        # 34 kN and 10 nm of noise outweighs a near-elastic loop's area. Close the polygon with
        # the straight segment from the last point back to the first:
        if self.x_start is not None:
            self.energy += 0.5 * (self.prev_f + self.f_start) * (self.x_start - self.prev_x)
        rec = CycleRecord(
            self.name,
            self.count,
            float(self.t_start if self.t_start is not None else t_end),
            t_end,
            float(self.peak),
            float(self.valley),
            float(self.cmd_peak),
            float(self.cmd_valley),
            float(self.disp_peak),
            float(self.disp_valley),
            float((self.peak - self.valley) / dx) if dx > 1e-12 else None,
            self.energy,
        )
        self._reset(t_end)
        return rec

    def feed(self, block: Array) -> list[CycleRecord]:
        t, c = block[:, 0], block[:, self.cmd_col]
        f, x = block[:, self.meas_col], block[:, self.disp_col]
        prev = np.concatenate(([self.prev_cmd if self.prev_cmd is not None else c[0]], c[:-1]))
        state = block[:, ch.INDEX["state"]]
        running = state == _RUNNING
        in_program = running | (state == _PAUSED)
        # the program's crossings (the unload's are not cycles; rows without a state: all)
        counted = in_program | (state == _NO_STATE)
        is_crossing = (prev < self.mean) & (c >= self.mean) & counted
        crossings = np.flatnonzero(is_crossing)
        was_in = np.concatenate(([self.prev_in_program], in_program[:-1]))
        ends = np.flatnonzero(was_in & (state == _STOPPING))  # the program's end
        if ends.size:
            crossings = np.union1d(crossings, ends)
        below = c < self.mean - self.hyst
        # the program's running time (a pause holds the program clock): the interval after a
        # RUNNING row, summed; the open cycle's at row j is offset + ran[j]
        was_running = np.concatenate(([self.prev_running], running[:-1]))
        t_before = np.concatenate(([self.prev_t if self.prev_t is not None else t[0]], t[:-1]))
        ran = np.cumsum(np.where(was_running, t - t_before, 0.0))
        offset = self.ran_s
        out: list[CycleRecord] = []
        start = 0
        for k in crossings:
            armed = self.armed or bool(below[start:k].any())
            if not armed:
                continue
            if k in ends and not is_crossing[k] and offset + ran[k] < WHOLE * self.period_s:
                continue  # a stop part-way through a cycle: it stays open
            self._accumulate(t[start:k], c[start:k], f[start:k], x[start:k])
            out.append(self._close(float(t[k])))
            self.armed = False
            start = int(k)
            offset = -float(ran[k])
        self._accumulate(t[start:], c[start:], f[start:], x[start:])
        self.armed = self.armed or bool(below[start:].any())
        self.prev_cmd = float(c[-1])
        self.prev_in_program = bool(in_program[-1])
        self.prev_running, self.prev_t = bool(running[-1]), float(t[-1])
        self.ran_s = offset + float(ran[-1])
        return out


class CycleCounter:
    """Counts the cycles of every periodic channel of a program in the recorded samples."""

    def __init__(self, program: Program) -> None:
        self._channels = [
            _Channel(info.dof_index, info.name, info.mean, info.amplitude, 1.0 / info.frequency_hz)
            for info in program.channel_info()
            if info.frequency_hz is not None and info.amplitude > 0
        ]
        freqs = [
            (info.frequency_hz, info.name)
            for info in program.channel_info()
            if info.frequency_hz is not None and info.amplitude > 0
        ]
        # The progress channel: the slowest periodic channel (it completes the fewest cycles).
        self.primary = min(freqs)[1] if freqs else None
        self.target = round(program.duration_s * min(freqs)[0]) if freqs else 0

    @property
    def done(self) -> int:
        """Cycles completed on the primary channel."""
        return next((c.count for c in self._channels if c.name == self.primary), 0)

    def feed(self, block: Array) -> list[CycleRecord]:
        """The cycles completed in ``block`` (rows in time order, engine.channels layout)."""
        if block.shape[0] == 0:
            return []
        out: list[CycleRecord] = []
        for c in self._channels:
            out.extend(c.feed(block))
        return out
