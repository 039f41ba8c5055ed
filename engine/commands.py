"""Command programs: per-channel waveform sequences composed into a six-component wrench.

A *channel* is one wrench component (``Fx .. Mz``, in N or N·m, see :mod:`engine.units`) and holds
a sequence of segments (:mod:`engine.waveforms`). Everything here is pure: time comes in as an
argument.

Time conventions (deterministic, relied on by tests): at a segment boundary the new segment
applies; before t = 0 the command is its t = 0 value; after a channel's last segment ends (only
when it has a length) the channel holds the end value; an open-ended last segment keeps running,
also past ``Program.duration_s`` (the run loop decides when to stop).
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
    EDGE_TOLERANCE,
    ChannelSegments,
    Hold,
    PeriodicSegment,
    Ramp,
    Segment,
    Sine,
    Square,
    Triangle,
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
    "Segment",
    "Sine",
    "Square",
    "Triangle",
    "timing_problems",
    "timing_tolerance_s",
]


def timing_problems(segments: Sequence[Segment], duration_s: float) -> list[tuple[int, str]]:
    """Why a channel's segment sequence does not cover ``[0, duration_s]`` exactly once.

    Rules: every segment but the last needs a length; the lengths may not add up to more than the
    duration; the last segment either is open-ended (and starts before the end) or ends exactly at
    the duration (no gap). Returns ``(segment index, message)`` pairs; empty when fine.
    """
    if not segments:
        return [(0, "a channel needs at least one segment")]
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


class _Channel:
    """A resolved segment sequence: absolute start times and the ramps'/holds' start values."""

    __slots__ = ("_end_s", "_end_value", "_segments", "_starts", "given")

    def __init__(self, segments: Sequence[Segment]) -> None:
        self.given = tuple(segments)
        resolved: list[Segment] = []
        starts: list[float] = []
        t, prev_end = 0.0, 0.0
        end_s: float | None = 0.0
        for given in self.given:
            seg = given
            if isinstance(seg, Ramp) and seg.start is None:
                seg = replace(seg, start=prev_end)
            elif isinstance(seg, Hold) and seg.value is None:
                seg = replace(seg, value=prev_end)
            resolved.append(seg)
            starts.append(t)
            length = seg.length_s
            if length is None:
                end_s = None
                break
            t += length
            end_s = t
            prev_end = seg.end_value()
        self._segments = tuple(resolved)
        self._starts = tuple(starts)
        self._end_s = end_s
        self._end_value = prev_end

    @property
    def starts(self) -> tuple[float, ...]:
        return self._starts

    def value(self, t: float) -> float:
        if self._end_s is not None and t >= self._end_s:
            return self._end_value
        i = bisect_right(self._starts, t) - 1
        return self._segments[i].at(t - self._starts[i])

    def values(self, t: Array) -> Array:
        out = np.empty(t.shape)
        idx = np.searchsorted(np.asarray(self._starts), t, side="right") - 1
        for i, (seg, start) in enumerate(zip(self._segments, self._starts, strict=True)):
            m = idx == i
            if m.any():
                out[m] = seg.at_many(t[m] - start)
        if self._end_s is not None:
            out[t >= self._end_s] = self._end_value
        return out

    def info(self, dof_index: int, mode: ControlMode = "force") -> ChannelInfo:
        periodic = [s for s in self._segments if isinstance(s, PeriodicSegment)]
        kinds = tuple(dict.fromkeys(s.kind for s in self._segments))
        peak = max(s.peak_abs for s in self._segments)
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
    ) -> None: ...
    @overload
    def __init__(
        self,
        channels: Mapping[int, ChannelSegments],
        *,
        duration_s: float,
        control: Mapping[int, ControlMode] | None = None,
    ) -> None: ...
    def __init__(
        self,
        channels: Mapping[str, ChannelSegments] | Mapping[int, ChannelSegments],
        *,
        duration_s: float,
        control: Mapping[str, ControlMode] | Mapping[int, ControlMode] | None = None,
    ) -> None:
        if not (duration_s > 0.0 and math.isfinite(duration_s)):
            raise ValueError(f"duration_s must be a finite number > 0, got {duration_s}")
        self.duration_s = float(duration_s)
        self.control: tuple[ControlMode, ...] = normalise_modes(control) if control else ALL_FORCE
        built: dict[int, _Channel] = {}
        for key, segs in channels.items():
            i = _dof_index(key)
            if i in built:
                raise ValueError(f"channel {WRENCH_NAMES[i]} listed twice")
            seq = (segs,) if not isinstance(segs, Sequence) else tuple(segs)
            problems = timing_problems(seq, self.duration_s)
            if problems:
                j, msg = problems[0]
                raise ValueError(f"{WRENCH_NAMES[i]}[{j}]: {msg}")
            built[i] = _Channel(seq)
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
