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

Block programs (:mod:`.blocks`) repeat their blocks pass after pass: :class:`SpanIndex` finds
the span at a time by bisection, in the first pass or, shifted by whole passes, in a later one,
so a test of 10^7 cycles in blocks of 100 holds one pass of spans, not 10^5. A block starts at a
cycle boundary (its θ ≡ 0), so its n cycles are exactly n windows; its first quarter period is a
lead-in from the previous block's end (``PeriodicSpan.lead_in``, see
:class:`engine.waveforms.SineBlock`). A span's :attr:`~PeriodicSpan.level` (frequency, mean,
amplitude) tells the blocks of one level from those of another.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

from ..commands import PeriodicSegment, Program, RepeatLayout, Segment
from ..waveforms import BLOCK_SEGMENTS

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
    lead_in: float | None = None  # a block's first quarter period rises from this value
    repetition: int = 0  # the pass of a repeated block program (0: the first, or no repeat)

    @property
    def level(self) -> tuple[float, float, float]:
        """(frequency, mean, amplitude): blocks with the same level share corrections and
        end-of-test references."""
        return (self.frequency_hz, self.mean, self.amplitude)

    def contains(self, t: float) -> bool:
        return self.start_s <= t and (self.end_s is None or t < self.end_s)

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


def _spans(segments: Sequence[Segment], starts: Sequence[float], first: int) -> list[PeriodicSpan]:
    out: list[PeriodicSpan] = []
    for i, (seg, start) in enumerate(zip(segments, starts, strict=True)):
        if isinstance(seg, PeriodicSegment) and seg.amplitude > 0.0:
            length = seg.length_s
            lead = seg.start if isinstance(seg, BLOCK_SEGMENTS) else None
            out.append(
                PeriodicSpan(
                    first + i,
                    start,
                    None if length is None else start + length,
                    seg.frequency_hz,
                    seg.phase_deg,
                    seg.mean,
                    seg.amplitude,
                    lead,
                )
            )
    return out


def periodic_spans(program: Program, channel: str) -> list[PeriodicSpan]:
    """The periodic segments of ``channel`` with their absolute start and end times (of the
    first pass when the channel repeats; :func:`span_index` covers all passes)."""
    return _spans(program.resolved(channel), program.segment_starts(channel), 0)


class SpanIndex:
    """The periodic spans of a channel at any program time, over all passes of its repeat.

    Args:
        spans: the spans of the first pass, in time order (:func:`periodic_spans`).
        repeat: the channel's repeat (None: the spans are all there is).
        again: the repeated spans as they run from the second pass on, start times relative to
            the pass start (their lead-ins start from the previous pass's end).
    """

    def __init__(
        self,
        spans: Sequence[PeriodicSpan],
        repeat: RepeatLayout | None = None,
        again: Sequence[PeriodicSpan] = (),
    ) -> None:
        self.spans = tuple(spans)
        self._starts = [p.start_s for p in self.spans]
        self.repeat = repeat
        self._again = tuple(again)
        self._again_starts = [p.start_s for p in self._again]
        self._cache: dict[tuple[int, int], PeriodicSpan] = {}

    def __bool__(self) -> bool:
        return bool(self.spans)

    def select(self, segments: set[int]) -> SpanIndex:
        """The spans of the given segment indices only."""
        keep = [p for p in self.spans if p.segment in segments]
        again = [p for p in self._again if p.segment in segments]
        return SpanIndex(keep, self.repeat if again else None, again)

    def _item(self, rep: int, j: int) -> PeriodicSpan:
        """Repeated span j of pass ``rep`` (pass 0: the first pass's own span)."""
        if rep == 0:
            return self.spans[len(self.spans) - len(self._again) + j]
        key = (rep, j)
        span = self._cache.get(key)
        if span is None:
            r, p = self.repeat, self._again[j]
            assert r is not None
            shift = r.start_s + rep * r.period_s
            end = None if p.end_s is None else p.end_s + shift
            span = replace(p, start_s=p.start_s + shift, end_s=end, repetition=rep)
            if len(self._cache) >= 4:
                self._cache.clear()
            self._cache[key] = span
        return span

    def near(self, t: float) -> Iterator[PeriodicSpan]:
        """The span whose start is the last at or before t, then the next one (a time on a
        boundary, within round-off, may belong to either)."""
        r, n_again = self.repeat, len(self._again)
        if r is None or not n_again or t < r.start_s + r.period_s:
            i = bisect_right(self._starts, t) - 1
            if i >= 0:
                yield self.spans[i]
            if i + 1 < len(self.spans):
                yield self.spans[i + 1]
            elif r is not None and n_again and (r.passes is None or r.passes > 1):
                yield self._item(1, 0)
            return
        rep = max(1, math.floor((t - r.start_s) / r.period_s))
        if r.passes is not None:
            rep = min(rep, r.passes - 1)
        j = bisect_right(self._again_starts, t - r.start_s - rep * r.period_s) - 1
        if j < 0:  # before the pass's first periodic span: the previous pass's last one
            rep, j = rep - 1, n_again - 1
        yield self._item(rep, j)
        if j + 1 < n_again:
            yield self._item(rep, j + 1)
        elif r.passes is None or rep + 1 < r.passes:
            yield self._item(rep + 1, 0)

    def at(self, t: float) -> PeriodicSpan | None:
        """The span containing t (start ≤ t < end), or None."""
        return next((p for p in self.near(t) if p.contains(t)), None)

    def windows_before(self, t_end: float) -> int:
        """How many whole windows (cycles) end at or before ``t_end``, over all passes."""
        n = sum(_whole_windows(p, t_end) for p in self.spans)  # up to the end of the first pass
        r = self.repeat
        if r is None or not self._again:
            return n
        later = math.floor((t_end - r.start_s) / r.period_s) - 1  # whole passes after the first
        if later < 0:
            return n
        if r.passes is not None:
            later = min(later, r.passes - 1)
        n += later * sum(_whole_windows(p, math.inf) for p in self._again)
        if r.passes is None or later + 1 < r.passes:
            for j in range(len(self._again)):
                n += _whole_windows(self._item(later + 1, j), t_end)
        return n


def _whole_windows(p: PeriodicSpan, t_end: float) -> int:
    end = t_end if p.end_s is None else min(p.end_s, t_end)
    return max(0, int((end - p.first_window_s()) * p.frequency_hz + 1e-9))


def span_index(program: Program, channel: str) -> SpanIndex:
    """The :class:`SpanIndex` of a channel of a program."""
    spans = periodic_spans(program, channel)
    r = program.repeat_layout(channel)
    if r is None:
        return SpanIndex(spans)
    again = _spans(r.again, r.offsets_s, r.first)
    return SpanIndex(spans, r, again)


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

    def __init__(self, spans: Sequence[PeriodicSpan] | SpanIndex) -> None:
        self.spans = spans if isinstance(spans, SpanIndex) else SpanIndex(spans)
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
        for span in self.spans.near(t):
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
