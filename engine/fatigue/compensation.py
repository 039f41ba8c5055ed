"""Peak/valley compensation: cycle by cycle, the command amplitude and mean of a periodic segment
are corrected so that the *measured* peaks and valleys reach the programmed ones.

At 10–20 Hz the force loop does not deliver the programmed amplitude (on the default machine it
amplifies: +12 % of amplitude at 20 Hz on the paper's specimen, +18 % on the 4340 fatigue
specimen), and a fatigue life goes with the ~10th power of the stress amplitude. Commercial
consoles sell the fix as *peak/valley compensation* (see reference/engineering-notes.md): the
drive, not the target, is adjusted. Here, for a segment with target mean m and amplitude A
(target value c(t) = m + A·u(t)), the controller follows

    drive(t) = m + Δm + g·(c(t) − m)

and after each command cycle (:mod:`.windows`) with measured peak P and valley V, i.e. measured
amplitude a = (P − V)/2 and mean μ = (P + V)/2:

    g  ← g·(A/a)^κ            (clamped to [1/g_max, g_max])
    Δm ← Δm + κ·(m − μ)       (clamped to ±shift_max·A)

a relaxed fixed-point iteration: on a loop whose amplitude gain G and mean gain 1 are constant
over a few cycles, g → 1/G and Δm → 0 geometrically, the error shrinking by (1 − κ) per cycle.
g and Δm/A are kept per level (frequency, mean, amplitude): a block program returning to a
level resumes that level's correction, a level met for the first time starts from the last one
learned (:class:`ChannelCompensator`). The first ``skip_cycles`` windows of each segment (each
block: the transient of the level change) are measured and logged but not used.

Pure: time and the measured wrench come in as arguments; nothing here has a clock or a thread.
The run loop calls :meth:`PeakValleyCompensation.drive` on the program's command and
:meth:`PeakValleyCompensation.observe` on the measured state every running tick. The per-cycle
corrections are kept (:attr:`PeakValleyCompensation.corrections`, the last ``history`` of them)
and summarised as log lines on the 1-2-5 cycle schedule and whenever the channel reaches or leaves
its target or the correction saturates.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..commands import Program
from ..units import WRENCH_NAMES
from .logplan import LogSchedule
from .windows import CycleWindows, PeriodicSpan, SpanIndex, span_index

Array = NDArray[np.float64]
CompensationMode = Literal["none", "peak_valley"]
COMPENSATION_MODES: tuple[CompensationMode, ...] = ("none", "peak_valley")


@dataclass(frozen=True, slots=True)
class CompensationSettings:
    """Tuning of the compensator (defaults suit 10–20 Hz on the default machine).

    Attributes:
        gain: κ in (0, 1], the fraction of the measured error corrected per cycle.
        max_amplitude_factor: g_max ≥ 1; g stays within [1/g_max, g_max].
        max_mean_shift: shift_max ≥ 0; |Δm| ≤ shift_max·A.
        skip_cycles: windows at the start of each segment that are not used.
        tolerance: a cycle is on target when peak and valley are within tolerance·range.
        history: how many per-cycle corrections are kept for the caller.
    """

    gain: float = 0.6
    max_amplitude_factor: float = 1.5
    max_mean_shift: float = 0.25
    skip_cycles: int = 1
    tolerance: float = 0.01
    history: int = 1000

    def __post_init__(self) -> None:
        if not 0.0 < self.gain <= 1.0:
            raise ValueError(f"gain={self.gain} must be in (0, 1]")
        if not self.max_amplitude_factor >= 1.0:
            raise ValueError(f"max_amplitude_factor={self.max_amplitude_factor} must be >= 1")
        if not self.max_mean_shift >= 0.0:
            raise ValueError(f"max_mean_shift={self.max_mean_shift} must be >= 0")
        if self.skip_cycles < 0 or self.history < 1:
            raise ValueError("skip_cycles must be >= 0 and history >= 1")
        if not self.tolerance > 0.0:
            raise ValueError(f"tolerance={self.tolerance} must be > 0")


@dataclass(frozen=True, slots=True)
class CycleCorrection:
    """One compensated cycle: what was measured and the correction applied from the next one."""

    channel: str
    cycle: int  # 1-based, counted over the channel's compensated segments
    segment: int
    t_end: float  # program time, s
    peak: float
    valley: float
    target_peak: float
    target_valley: float
    amplitude_factor: float  # g for the next cycle
    mean_offset: float  # Δm for the next cycle (N or N·m)
    saturated: bool  # g or Δm sits at its clamp

    @property
    def target_range(self) -> float:
        return self.target_peak - self.target_valley

    @property
    def peak_error(self) -> float:
        """(P − P*)/range: + means the peak overshoots."""
        return (self.peak - self.target_peak) / self.target_range

    @property
    def valley_error(self) -> float:
        """(V − V*)/range: − means the valley undershoots (goes beyond the target)."""
        return (self.valley - self.target_valley) / self.target_range

    @property
    def worst_error(self) -> float:
        return max(abs(self.peak_error), abs(self.valley_error))

    def data(self) -> dict[str, Any]:
        return {
            "channel": self.channel,
            "cycle": self.cycle,
            "peak": self.peak,
            "valley": self.valley,
            "peak_error": self.peak_error,
            "valley_error": self.valley_error,
            "amplitude_factor": self.amplitude_factor,
            "mean_offset": self.mean_offset,
            "saturated": self.saturated,
        }

    def message(self) -> str:
        sat = " (saturated)" if self.saturated else ""
        return (
            f"{self.channel} cycle {self.cycle}: peak {self.peak_error:+.2%}, valley "
            f"{self.valley_error:+.2%} of range; amplitude ×{self.amplitude_factor:.4f}, mean "
            f"{self.mean_offset:+.4g}{sat}"
        )


class ChannelCompensator:
    """Peak/valley compensation of one channel over its compensated periodic segments.

    Corrections are kept per *level* (:attr:`.windows.PeriodicSpan.level`: frequency, mean,
    amplitude): when a block program comes back to a level, the drive resumes that level's own
    (g, Δm/A), not the one the previous level left. A level met for the first time starts from
    the correction the channel carries (the last one learned): the loop's amplitude error at a
    frequency is a property of the loop, near the same at any level on a near-linear specimen
    (measured: tests/engine/fatigue/test_blocks.py), and the first cycles of the level then learn
    its own. A block's lead-in (its first quarter period, from the previous block's end to its
    peak, :class:`engine.waveforms.SineBlock`) drives from the previous block's last drive
    value to the new level's compensated peak, so the drive has no step where the levels meet.
    """

    def __init__(
        self,
        channel: str,
        spans: Sequence[PeriodicSpan] | SpanIndex,
        settings: CompensationSettings,
    ) -> None:
        index = spans if isinstance(spans, SpanIndex) else SpanIndex(spans)
        if not index:
            raise ValueError(f"{channel}: no periodic segment to compensate")
        self.channel = channel
        self.index = index
        self.spans = index.spans  # the first pass's
        self.settings = settings
        self._windows = CycleWindows(index)
        self.amplitude_factor = 1.0  # g of the level running (or the last that ran)
        self._offset_rel = 0.0  # Δm/A of that level
        self.levels: dict[tuple[float, float, float], tuple[float, float]] = {}  # → (g, Δm/A)
        self._level: tuple[float, float, float] | None = None
        self.cycles = 0
        self.on_target = False
        self._span: PeriodicSpan | None = None  # the span the drive last applied
        self._lead_from: float | None = None  # the drive at the end of the previous span

    def _activate(self, span: PeriodicSpan) -> None:
        """Make ``span``'s level the one corrected: keep the old level's, load the new one's
        (a new level carries the channel's current correction)."""
        level = span.level
        if level == self._level:
            return
        if self._level is not None:
            self.levels[self._level] = (self.amplitude_factor, self._offset_rel)
        self.amplitude_factor, self._offset_rel = self.levels.get(
            level, (self.amplitude_factor, self._offset_rel)
        )
        self._level = level

    def _span_at(self, t: float) -> PeriodicSpan | None:
        s = self._span
        if s is not None and s.contains(t):
            return s
        new = self.index.at(t)
        self._lead_from = None
        if s is not None and new is not None and new.lead_in is not None and s.end_s == new.start_s:
            # the drive the previous span ended with: its own correction of its end value,
            # which is where the new block's lead-in starts
            g, rel = self.amplitude_factor, self._offset_rel
            self._lead_from = s.mean + rel * s.amplitude + g * (new.lead_in - s.mean)
        if new is not None:
            self._activate(new)
        self._span = new
        return new

    @property
    def mean_offset(self) -> float:
        """Δm of the segment running (or of the last one that ran, or the first)."""
        return self._offset_rel * (self._span or self.spans[0]).amplitude

    def drive(self, t: float, value: float) -> float:
        """The command for the controller at program time t, given the target value."""
        span = self._span_at(t)
        if span is None:
            return value
        offset = self._offset_rel * span.amplitude
        out = span.mean + offset + self.amplitude_factor * (value - span.mean)
        if span.lead_in is not None and (t - span.start_s) * span.frequency_hz < 0.25:
            # lead-in: value = s + (P − s)·u with u from 0 to 1; the drive goes the same way
            # from where the previous span's drive ended (or from s) to the compensated peak
            s, peak = span.lead_in, span.mean + span.amplitude
            u = (value - s) / (peak - s) if peak != s else 1.0
            start = s if self._lead_from is None else self._lead_from
            drive_peak = span.mean + offset + self.amplitude_factor * span.amplitude
            out = start + (drive_peak - start) * u
        return out

    def observe(self, t: float, force: float) -> CycleCorrection | None:
        """One measured sample; the correction of the cycle it closed, if any."""
        w = self._windows.update(t, force)
        if w is None:
            return None
        self.cycles += 1
        s, span = self.settings, w.span
        self._activate(span)  # the level of the window that closed gets its correction
        a, mu = 0.5 * (w.peak - w.valley), 0.5 * (w.peak + w.valley)
        g, rel = self.amplitude_factor, self._offset_rel
        if w.index >= s.skip_cycles and span.amplitude > 0.0:
            # nothing following at all (a broken specimen): the factor runs to its clamp
            g = g * (span.amplitude / a) ** s.gain if a > 0.0 else math.inf
            rel += s.gain * (span.mean - mu) / span.amplitude
        g_max = s.max_amplitude_factor
        g_c = min(max(g, 1.0 / g_max), g_max)
        rel_c = min(max(rel, -s.max_mean_shift), s.max_mean_shift)
        saturated = g_c != g or rel_c != rel
        self.amplitude_factor, self._offset_rel = g_c, rel_c
        self.levels[span.level] = (g_c, rel_c)
        return CycleCorrection(
            self.channel,
            self.cycles,
            span.segment,
            w.t_end,
            w.peak,
            w.valley,
            w.target_peak,
            w.target_valley,
            g_c,
            rel_c * span.amplitude,
            saturated,
        )


class PeakValleyCompensation:
    """Peak/valley compensation of the chosen periodic segments of a program.

    Args:
        program: the command program (the targets).
        segments: channel name → indices of its segments to compensate (periodic ones only).
        settings: the compensator's tuning.

    Raises:
        ValueError: a listed segment is not periodic (or has zero amplitude), or no channel.
    """

    def __init__(
        self,
        program: Program,
        segments: Mapping[str, Sequence[int]],
        settings: CompensationSettings | None = None,
    ) -> None:
        self.settings = settings or CompensationSettings()
        self.enabled = True  # False: the drive is the target and nothing is measured
        self._channels: list[tuple[int, ChannelCompensator]] = []
        for name, wanted in segments.items():
            if not wanted:
                continue
            index = span_index(program, name)
            spans = {p.segment for p in index.spans}
            missing = [i for i in wanted if i not in spans]
            if missing:
                raise ValueError(
                    f"{name}: segment(s) {missing} are not periodic with amplitude > 0; "
                    "peak/valley compensation needs a sine, triangle or square"
                )
            comp = ChannelCompensator(name, index.select(set(wanted)), self.settings)
            self._channels.append((WRENCH_NAMES.index(name), comp))
        if not self._channels:
            raise ValueError("peak/valley compensation needs at least one segment")
        self._channels.sort(key=lambda c: c[0])
        self.corrections: deque[CycleCorrection] = deque(maxlen=self.settings.history)
        self._schedule = LogSchedule()

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(c.channel for _, c in self._channels)

    def __getstate__(self) -> dict[str, object]:
        """Pickled (a run's checkpoint) without :attr:`corrections`, the caller's record of the
        last corrections (up to 90 kB): each channel's compensator carries its own state."""
        state = dict(self.__dict__)
        state["corrections"] = deque(maxlen=self.corrections.maxlen)
        return state

    def compensator(self, channel: str) -> ChannelCompensator:
        return next(c for _, c in self._channels if c.channel == channel)

    def factors(self) -> dict[str, tuple[float, float]]:
        """Per channel, (amplitude factor g, mean offset Δm) now applied (Δm of the segment
        running, or of the last one)."""
        out: dict[str, tuple[float, float]] = {}
        for _, c in self._channels:
            out[c.channel] = (c.amplitude_factor, c.mean_offset)
        return out

    def drive(self, t: float, target: Array) -> Array:
        """The (6,) command for the controller at program time t (a new array)."""
        out = target.copy()
        if self.enabled:
            for dof, comp in self._channels:
                out[dof] = comp.drive(t, float(target[dof]))
        return out

    def observe(
        self, t: float, wrench: Array, deformation: Array | None = None
    ) -> list[tuple[str, dict[str, Any]]]:
        """One tick's measured wrench at program time t; log lines (message, data) worth an
        event: cycles on the 1-2-5 schedule, reaching or leaving the target, saturation."""
        if not self.enabled:
            return []
        lines: list[tuple[str, dict[str, Any]]] = []
        for dof, comp in self._channels:
            c = comp.observe(t, float(wrench[dof]))
            if c is None:
                continue
            self.corrections.append(c)
            on = c.worst_error <= self.settings.tolerance
            changed = on != comp.on_target
            comp.on_target = on
            if changed or c.saturated or self._schedule.is_logged(c.cycle):
                msg = c.message()
                if changed:
                    msg += "; on target" if on else "; off target"
                lines.append((msg, c.data()))
        return lines


def worst_error_after(corrections: Sequence[CycleCorrection], first_cycle: int) -> float:
    """The largest |peak or valley error| (fraction of range) from cycle ``first_cycle`` on."""
    errs = [c.worst_error for c in corrections if c.cycle >= first_cycle]
    return max(errs) if errs else math.nan
