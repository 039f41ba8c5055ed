"""Command programs: per-channel waveform sequences composed into a six-component wrench.

A *channel* is one wrench component (``Fx .. Mz``, in N or N·m, see :mod:`engine.units`) and holds
a sequence of segments (:mod:`engine.waveforms`). Everything here is pure: time comes in as an
argument.

Time conventions (deterministic, relied on by tests): at a segment boundary the new segment
applies; before t = 0 the command is its t = 0 value; after a channel's last segment ends (only
when it has a length) the channel holds the end value; an open-ended last segment keeps running,
also past ``Program.duration_s`` (the run loop decides when to stop).

A channel may repeat its trailing segments (:class:`Repeat`, for block and spectrum programs,
:mod:`engine.fatigue.blocks`): they are stored once and played pass after pass, so a block
program repeated until failure costs one pass of segments, however long the test.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import overload

import numpy as np
from numpy.typing import NDArray

from .modes import ALL_FORCE, ControlMode, command_unit, normalise_modes
from .units import N_DOF, WRENCH_NAMES
from .waveforms import (
    BLOCK_SEGMENTS,
    EDGE_TOLERANCE,
    ChannelSegments,
    Hold,
    PeriodicSegment,
    Ramp,
    Segment,
    Sine,
    SineBlock,
    Square,
    Triangle,
    TriangleBlock,
    timing_tolerance_s,
)

Array = NDArray[np.float64]

__all__ = [
    "EDGE_TOLERANCE",
    "ChannelInfo",
    "ChannelSegments",
    "Hold",
    "PeriodicSegment",
    "Program",
    "Ramp",
    "Repeat",
    "RepeatLayout",
    "Segment",
    "Sine",
    "SineBlock",
    "Square",
    "Triangle",
    "TriangleBlock",
    "timing_problems",
    "timing_tolerance_s",
]


@dataclass(frozen=True, slots=True)
class Repeat:
    """A channel's trailing segments from index ``first`` on, played ``passes`` times in all
    (None: until the run ends: failure, runout or the program clock). The segments repeated
    need lengths (block programs: whole cycles); a pass after the first starts from the end
    value of the pass before (a ramp's or block's ``start`` left None)."""

    first: int
    passes: int | None = None

    def __post_init__(self) -> None:
        if self.first < 0:
            raise ValueError(f"repeat: first={self.first} must be >= 0")
        if self.passes is not None and self.passes < 1:
            raise ValueError(f"repeat: passes={self.passes} must be >= 1")


def timing_problems(
    segments: Sequence[Segment], duration_s: float, repeat: Repeat | None = None
) -> list[tuple[int, str]]:
    """Why a channel's segment sequence does not cover ``[0, duration_s]`` exactly once.

    Rules: every segment but the last needs a length; the lengths may not add up to more than the
    duration; the last segment either is open-ended (and starts before the end) or ends exactly at
    the duration (no gap). With a ``repeat``, the repeated segments all need lengths and count
    ``passes`` times; repeated until the end (``passes`` None) they are open-ended. Returns
    ``(segment index, message)`` pairs; empty when fine.
    """
    if not segments:
        return [(0, "a channel needs at least one segment")]
    if repeat is not None:
        return _repeat_problems(segments, duration_s, repeat)
    tol = timing_tolerance_s(duration_s)
    end = f"the end of the program ({duration_s:g} s)"
    t = 0.0
    last = len(segments) - 1
    for i, seg in enumerate(segments):
        length = seg.length_s
        if length is None:
            if i != last:
                what = "duration_s or cycles" if isinstance(seg, PeriodicSegment) else "duration_s"
                return [(i, f"{seg.kind} needs {what}: only the last segment is open-ended")]
            if t >= duration_s - tol:
                return [(i, f"open-ended {seg.kind} starts at {t:g} s, at or after {end}")]
            return []
        t += length
        if t > duration_s + tol:
            return [(i, f"{seg.kind} ends at {t:g} s, after {end}")]
    if t < duration_s - tol:
        msg = f"the last segment ends at {t:g} s, leaving a gap before {end}"
        return [(last, f"{msg}; leave it open-ended or add a hold")]
    return []


def _repeat_problems(
    segments: Sequence[Segment], duration_s: float, repeat: Repeat
) -> list[tuple[int, str]]:
    first = repeat.first
    if first >= len(segments):
        return [(first, f"repeat starts at segment {first}, but the channel has {len(segments)}")]
    for i, seg in enumerate(segments):
        if seg.length_s is None:
            return [(i, f"{seg.kind} needs a length: a repeated channel has no open-ended segment")]
    tol = timing_tolerance_s(duration_s)
    end = f"the end of the program ({duration_s:g} s)"
    start = sum(s.length_s or 0.0 for s in segments[:first])
    period = sum(s.length_s or 0.0 for s in segments[first:])
    if start >= duration_s - tol:
        return [(first, f"the repeated segments start at {start:g} s, at or after {end}")]
    if repeat.passes is None:
        return []
    total = start + repeat.passes * period
    if total > duration_s + tol:
        return [(first, f"{repeat.passes} passes end at {total:g} s, after {end}")]
    if total < duration_s - tol:
        return [(first, f"{repeat.passes} passes end at {total:g} s, leaving a gap before {end}")]
    return []


# --- channels and the program --------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ChannelInfo:
    """Summary of one active channel.

    ``amplitude``, ``mean``, ``frequency_hz`` and ``phase_deg`` are those of the nominal segment,
    the periodic segment with the largest amplitude (first one on ties); a channel without periodic
    segments has amplitude 0, frequency and phase None and as mean its end value. ``kinds`` lists
    the waveform kinds in order of first use; ``peak_abs`` bounds |command| over the channel.
    """

    dof_index: int
    name: str
    unit: str
    kinds: tuple[str, ...]
    amplitude: float
    mean: float
    frequency_hz: float | None
    phase_deg: float | None
    peak_abs: float


@dataclass(frozen=True, slots=True)
class RepeatLayout:
    """Where a channel's repeated segments run: pass p (0-based) of segment ``first + j``
    starts at ``start_s + p·period_s + offsets_s[j]``. ``again`` are the repeated segments as
    resolved for the passes after the first (their starts from the previous pass's end)."""

    first: int
    passes: int | None
    start_s: float
    period_s: float
    offsets_s: tuple[float, ...]
    again: tuple[Segment, ...]

    def locate(self, t: float) -> tuple[int, int, float]:
        """(pass, index j in the repeated segments, local time) at program time t ≥ start_s."""
        u = t - self.start_s
        p = max(0, math.floor(u / self.period_s))
        if self.passes is not None:
            p = min(p, self.passes - 1)
        tau = u - p * self.period_s
        if tau < 0.0 and p > 0:  # round-off just below a pass boundary
            p -= 1
            tau += self.period_s
        j = max(0, bisect_right(self.offsets_s, tau) - 1)
        return p, j, tau - self.offsets_s[j]


def _resolve(segments: Sequence[Segment], prev_end: float) -> tuple[list[Segment], float]:
    """Segments with their ramps', holds' and blocks' start values filled in, and the end."""
    out: list[Segment] = []
    for given in segments:
        seg = given
        if isinstance(seg, Ramp) and seg.start is None:
            seg = replace(seg, start=prev_end)
        elif isinstance(seg, Hold) and seg.value is None:
            seg = replace(seg, value=prev_end)
        elif isinstance(seg, BLOCK_SEGMENTS) and seg.start is None:
            seg = replace(seg, start=prev_end)
        out.append(seg)
        if seg.length_s is None:
            break
        prev_end = seg.end_value()
    return out, prev_end


class _Channel:
    """A resolved segment sequence: absolute start times and the ramps'/holds' start values,
    and the layout of its repeated segments, if any."""

    __slots__ = ("_end_s", "_end_value", "_segments", "_starts", "given", "repeat")

    def __init__(self, segments: Sequence[Segment], repeat: Repeat | None = None) -> None:
        self.given = tuple(segments)
        resolved, end_value = _resolve(self.given, 0.0)
        starts: list[float] = []
        t = 0.0
        end_s: float | None = 0.0
        for seg in resolved:
            starts.append(t)
            length = seg.length_s
            if length is None:
                end_s = None
                break
            t += length
            end_s = t
        self._segments = tuple(resolved)
        self._starts = tuple(starts)
        self.repeat: RepeatLayout | None = None
        if repeat is not None:
            first = repeat.first
            again, end_value = _resolve(self.given[first:], end_value)
            offsets = tuple(s - starts[first] for s in starts[first:])
            period = t - starts[first]
            self.repeat = RepeatLayout(
                first, repeat.passes, starts[first], period, offsets, tuple(again)
            )
            end_s = None if repeat.passes is None else starts[first] + repeat.passes * period
        self._end_s = end_s
        self._end_value = end_value

    @property
    def starts(self) -> tuple[float, ...]:
        return self._starts

    def value(self, t: float) -> float:
        if self._end_s is not None and t >= self._end_s:
            return self._end_value
        r = self.repeat
        if r is not None and t >= r.start_s + r.period_s:
            p, j, tau = r.locate(t)
            return (self._segments[r.first + j] if p == 0 else r.again[j]).at(tau)
        i = bisect_right(self._starts, t) - 1
        return self._segments[i].at(t - self._starts[i])

    def values(self, t: Array) -> Array:
        out = np.empty(t.shape)
        r = self.repeat
        later = np.zeros(t.shape, dtype=bool)
        if r is not None:
            later = t >= r.start_s + r.period_s
        idx = np.searchsorted(np.asarray(self._starts), t, side="right") - 1
        for i, (seg, start) in enumerate(zip(self._segments, self._starts, strict=True)):
            m = (idx == i) & ~later
            if m.any():
                out[m] = seg.at_many(t[m] - start)
        if r is not None and later.any():
            u = t[later] - r.start_s
            p = np.floor(u / r.period_s)
            if r.passes is not None:
                p = np.minimum(p, r.passes - 1)
            tau = u - p * r.period_s
            j = np.maximum(np.searchsorted(np.asarray(r.offsets_s), tau, side="right") - 1, 0)
            vals = np.empty(tau.shape)
            for k, (seg, off) in enumerate(zip(r.again, r.offsets_s, strict=True)):
                m = j == k
                if m.any():
                    vals[m] = seg.at_many(tau[m] - off)
            out[later] = vals
        if self._end_s is not None:
            out[t >= self._end_s] = self._end_value
        return out

    def info(self, dof_index: int, mode: ControlMode = "force") -> ChannelInfo:
        periodic = [s for s in self._segments if isinstance(s, PeriodicSegment)]
        kinds = tuple(dict.fromkeys(s.kind for s in self._segments))
        again = () if self.repeat is None else self.repeat.again
        peak = max(s.peak_abs for s in (*self._segments, *again))
        name = WRENCH_NAMES[dof_index]
        unit = command_unit(mode, dof_index)
        if not periodic:
            return ChannelInfo(dof_index, name, unit, kinds, 0.0, self._end_value, None, None, peak)
        nominal = max(periodic, key=lambda s: s.amplitude)
        return ChannelInfo(
            dof_index,
            name,
            unit,
            kinds,
            nominal.amplitude,
            nominal.mean,
            nominal.frequency_hz,
            nominal.phase_deg,
            peak,
        )


def _dof_index(key: str | int) -> int:
    if isinstance(key, str):
        if key not in WRENCH_NAMES:
            raise ValueError(f"unknown channel {key!r}; expected one of {', '.join(WRENCH_NAMES)}")
        return WRENCH_NAMES.index(key)
    if not 0 <= key < N_DOF:
        raise ValueError(f"channel index {key} outside 0..{N_DOF - 1}")
    return key


class Program:
    """Six-component command: one segment sequence per listed channel, zero elsewhere.

    Args:
        channels: wrench name (``"Fz"``) or DOF index → one segment or a sequence of segments.
        duration_s: program length; each channel must cover it exactly (see ``timing_problems``).
        control: channel → control mode (:mod:`engine.modes`; default ``force`` on every DOF).
            A channel's values are in its mode's unit: N or N·m (force), m or rad from the
            unloaded pose (displacement), m/m (strain); an unlisted displacement DOF holds 0.
        repeat: channel → its repeated trailing segments (:class:`Repeat`; block programs).

    Raises:
        ValueError: a channel name, a segment or the timing is invalid.
    """

    __slots__ = ("_active", "_channels", "control", "duration_s")

    @overload
    def __init__(
        self,
        channels: Mapping[str, ChannelSegments],
        *,
        duration_s: float,
        control: Mapping[str, ControlMode] | None = None,
        repeat: Mapping[str, Repeat] | None = None,
    ) -> None: ...
    @overload
    def __init__(
        self,
        channels: Mapping[int, ChannelSegments],
        *,
        duration_s: float,
        control: Mapping[int, ControlMode] | None = None,
        repeat: Mapping[int, Repeat] | None = None,
    ) -> None: ...
    def __init__(
        self,
        channels: Mapping[str, ChannelSegments] | Mapping[int, ChannelSegments],
        *,
        duration_s: float,
        control: Mapping[str, ControlMode] | Mapping[int, ControlMode] | None = None,
        repeat: Mapping[str, Repeat] | Mapping[int, Repeat] | None = None,
    ) -> None:
        if not (duration_s > 0.0 and math.isfinite(duration_s)):
            raise ValueError(f"duration_s must be a finite number > 0, got {duration_s}")
        self.duration_s = float(duration_s)
        self.control: tuple[ControlMode, ...] = normalise_modes(control) if control else ALL_FORCE
        built: dict[int, _Channel] = {}
        repeats: dict[int, Repeat] = {_dof_index(k): r for k, r in (repeat or {}).items()}
        for key, segs in channels.items():
            i = _dof_index(key)
            if i in built:
                raise ValueError(f"channel {WRENCH_NAMES[i]} listed twice")
            seq = (segs,) if not isinstance(segs, Sequence) else tuple(segs)
            problems = timing_problems(seq, self.duration_s, repeats.get(i))
            if problems:
                j, msg = problems[0]
                raise ValueError(f"{WRENCH_NAMES[i]}[{j}]: {msg}")
            built[i] = _Channel(seq, repeats.pop(i, None))
        if repeats:
            names = ", ".join(WRENCH_NAMES[i] for i in repeats)
            raise ValueError(f"repeat of a channel that is not listed: {names}")
        self._channels = dict(sorted(built.items()))
        self._active = tuple(self._channels.items())

    def sample(self, t: float) -> Array:
        """The (6,) wrench command ``[Fx, Fy, Fz, Mx, My, Mz]`` at time t (s)."""
        t = max(t, 0.0)
        out = [0.0] * N_DOF
        for i, ch in self._active:
            out[i] = ch.value(t)
        return np.array(out)

    def sample_many(self, t: NDArray[np.floating] | Sequence[float]) -> Array:
        """The (n, 6) commands at the times t (vectorised ``sample``)."""
        tt = np.maximum(np.asarray(t, dtype=float).reshape(-1), 0.0)
        out = np.zeros((tt.size, N_DOF))
        for i, ch in self._active:
            out[:, i] = ch.values(tt)
        return out

    def channel_info(self) -> list[ChannelInfo]:
        """One :class:`ChannelInfo` per active channel, in DOF order."""
        return [ch.info(i, self.control[i]) for i, ch in self._active]

    def active_mask(self) -> NDArray[np.bool_]:
        """(6,) True where a channel is listed."""
        mask = np.zeros(N_DOF, dtype=bool)
        mask[list(self._channels)] = True
        return mask

    def segments(self, channel: str | int) -> tuple[Segment, ...]:
        """The segments of a channel as given (empty for an unlisted channel)."""
        ch = self._channels.get(_dof_index(channel))
        return () if ch is None else ch.given

    def segment_starts(self, channel: str | int) -> tuple[float, ...]:
        """The program time (s) at which each segment of a channel starts (as ``segments``)."""
        ch = self._channels.get(_dof_index(channel))
        return () if ch is None else ch.starts

    def resolved(self, channel: str | int) -> tuple[Segment, ...]:
        """The segments of a channel with their start values filled in (the first pass)."""
        ch = self._channels.get(_dof_index(channel))
        return () if ch is None else ch._segments

    def repeat_layout(self, channel: str | int) -> RepeatLayout | None:
        """Where a channel's repeated segments run (None: nothing repeats)."""
        ch = self._channels.get(_dof_index(channel))
        return None if ch is None else ch.repeat
