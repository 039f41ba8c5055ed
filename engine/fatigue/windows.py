"""Command cycles of a periodic channel, tick by tick: the windows peak/valley compensation and the
end-of-test monitor measure over.

A periodic segment (sine, triangle, square) with frequency f and phase φ starts a cycle wherever
its phase θ = 2π f τ + φ is a multiple of 2π (for a sine, the upward crossing of the mean; the
same rule as :class:`engine.cycles.CycleCounter`). Window k of a segment is one whole command
period from such a start; a partial period at either end of the segment is no window. The
response lags the command, but in steady state any one-period window holds exactly one peak and
one valley of it, so the extrema over the window are the cycle's peak and valley.

Pure and O(1) per sample: :meth:`CycleWindows.update` takes the program time and the measured
force (and displacement) of one tick and returns the window it closed, if any.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..commands import PeriodicSegment, Program

_EPS_CYCLES = 1e-9  # a sample this close (in cycles) to a window boundary is on it


@dataclass(frozen=True, slots=True)
class PeriodicSpan:
    """Where one periodic segment of a channel runs (program time, s) and what it commands."""

    segment: int  # index in the channel's segment list
    start_s: float  # the segment's start
    end_s: float | None  # its end (None: open-ended)
    frequency_hz: float
    phase_deg: float
    mean: float
    amplitude: float

    def first_window_s(self) -> float:
        """The start of the first whole command cycle (the first θ ≡ 0 at or after the start)."""
        frac = (-self.phase_deg / 360.0) % 1.0
        if frac > 1.0 - _EPS_CYCLES:
            frac = 0.0
        return self.start_s + frac / self.frequency_hz

    def window_at(self, t: float) -> int | None:
        """Index k of the whole window containing t, or None (before the first, or in a
        trailing partial period, or outside the segment)."""
        t0 = self.first_window_s()
        u = (t - t0) * self.frequency_hz
        if u < -_EPS_CYCLES:
            return None
        k = max(0, math.floor(u + _EPS_CYCLES))
        if self.end_s is not None:
            end_cycles = (self.end_s - t0) * self.frequency_hz
            if k + 1 > end_cycles + _EPS_CYCLES:
                return None
        return k

    def window_bounds(self, k: int) -> tuple[float, float]:
        t0 = self.first_window_s()
        return t0 + k / self.frequency_hz, t0 + (k + 1) / self.frequency_hz


def periodic_spans(program: Program, channel: str) -> list[PeriodicSpan]:
    """The periodic segments of ``channel`` with their absolute start and end times."""
    out: list[PeriodicSpan] = []
    segs = program.segments(channel)
    for i, (seg, start) in enumerate(zip(segs, program.segment_starts(channel), strict=True)):
        if isinstance(seg, PeriodicSegment) and seg.amplitude > 0.0:
            length = seg.length_s
            out.append(
                PeriodicSpan(
                    i,
                    start,
                    None if length is None else start + length,
                    seg.frequency_hz,
                    seg.phase_deg,
                    seg.mean,
                    seg.amplitude,
                )
            )
    return out


@dataclass(frozen=True, slots=True)
class Window:
    """The extrema of one closed command cycle."""

    span: PeriodicSpan
    index: int  # k within the span, 0-based
    t_start: float
    t_end: float
    peak: float
    valley: float
    disp_peak: float
    disp_valley: float

    @property
    def target_peak(self) -> float:
        return self.span.mean + self.span.amplitude

    @property
    def target_valley(self) -> float:
        return self.span.mean - self.span.amplitude


class CycleWindows:
    """Tracks the extrema of force and displacement over the command cycles of given spans."""

    def __init__(self, spans: list[PeriodicSpan]) -> None:
        self.spans = spans
        self._reset_window(None, -1)
        self.closed = 0  # windows closed so far

    def _reset_window(self, span: PeriodicSpan | None, k: int) -> None:
        self._span, self._k = span, k
        self._start, self._end, self._eps_s = -math.inf, math.inf, 0.0
        if span is not None:
            self._start, self._end = span.window_bounds(k)
            self._eps_s = _EPS_CYCLES / span.frequency_hz
        self._fmax = self._xmax = -math.inf
        self._fmin = self._xmin = math.inf

    def _locate(self, t: float) -> None:
        for span in self.spans:
            k = span.window_at(t)
            if k is not None:
                self._reset_window(span, k)
                return
        self._reset_window(None, -1)

    def update(self, t: float, force: float, disp: float = 0.0) -> Window | None:
        """One sample at program time t; the window it closed (t at or past its end), or None."""
        closed: Window | None = None
        span = self._span
        if span is None:
            self._locate(t)
        elif t >= self._end - self._eps_s:
            if self._fmax > -math.inf:
                closed = Window(
                    span,
                    self._k,
                    self._start,
                    self._end,
                    self._fmax,
                    self._fmin,
                    self._xmax,
                    self._xmin,
                )
                self.closed += 1
            self._locate(t)
        if self._span is not None:
            self._fmax = max(self._fmax, force)
            self._fmin = min(self._fmin, force)
            self._xmax = max(self._xmax, disp)
            self._xmin = min(self._xmin, disp)
        return closed
