"""Command generation: per-channel waveform sequences composed into a six-component wrench program.

A *channel* is one wrench component (``Fx .. Mz``, in N or N·m, see :mod:`engine.units`) and holds
a sequence of segments. Segment times are local: each segment's waveform starts at τ = 0 when the
segment starts, with its own ``phase_deg``. The periodic waveforms share one phase convention,
``θ = 2π f τ + φ``:

* sine:     ``mean + A sin θ``
* triangle: ``mean + A tri θ``, from the mean going up, peak at a quarter period, sharp corners
* square:   ``mean + A sign(sin θ)``, +A on the first half period; optional linear edges of
  ``rise_time_s`` centred on the ideal edge times (so the edge crosses the mean where sin θ = 0)

``ramp`` runs linearly from the previous segment's end value (or ``start``) to ``to``; ``hold``
keeps the previous end value (or ``value``). Everything here is pure: time comes in as an argument.

Time conventions (deterministic, relied on by tests):

* The command is right-continuous. At a segment boundary the new segment applies; at an ideal
  square-wave edge the value of the half period that *starts* there applies (so at τ = 0 with
  φ = 0 the value is mean + A). A time within ``EDGE_TOLERANCE`` half periods of an edge counts as
  on the edge, so ticks accumulated in floating point land on the same side as exact ones.
* "End value" of a segment (what a following ramp or hold starts from) is the left limit: the last
  value the segment actually commanded.
* Before t = 0 the command is its t = 0 value. After a channel's last segment ends (only when it
  has a length) the channel holds the end value; an open-ended last segment keeps running, also
  past ``Program.duration_s`` (the run loop decides when to stop).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import ClassVar, TypeAlias, overload

import numpy as np
from numpy.typing import NDArray

from .units import N_DOF, WRENCH_NAMES, is_rotational

Array = NDArray[np.float64]

EDGE_TOLERANCE = 1e-9  # half periods; a square-wave sample this close to an edge is on the edge
_TWO_PI = 2.0 * math.pi


def timing_tolerance_s(duration_s: float) -> float:
    """Slack when comparing summed segment lengths with a program duration (float round-off)."""
    return 1e-9 * max(1.0, duration_s)


# --- waveform kernels (unit amplitude, argument in cycles) -----------------------------------
# The scalar and vectorised kernels use the same formulas so that sample and sample_many agree.


def _tri(c: float) -> float:
    """Unit triangle of c cycles: 0 at c = 0 rising, +1 at 1/4, 0 at 1/2, -1 at 3/4."""
    return 1.0 - 4.0 * abs((c + 0.25) % 1.0 - 0.5)


def _tri_v(c: Array) -> Array:
    return 1.0 - 4.0 * np.abs(np.mod(c + 0.25, 1.0) - 0.5)


def _square(c: float, f_hz: float, rise_s: float, left: bool) -> float:
    """Unit square of c cycles: +1 on [0, 1/2), -1 on [1/2, 1); linear edges when rise_s > 0."""
    u = 2.0 * c  # half periods; edges at the integers, even edges rise
    k = round(u)
    if rise_s > 0.0:
        d = (u - k) / (2.0 * f_hz)  # seconds from the nearest edge
        half = 0.5 * rise_s
        if abs(d) < half:
            return (d if k % 2 == 0 else -d) / half
    on_edge = abs(u - k) <= EDGE_TOLERANCE
    h = (k - 1 if left else k) if on_edge else math.floor(u)
    return 1.0 if h % 2 == 0 else -1.0


def _square_v(c: Array, f_hz: float, rise_s: float) -> Array:
    u = 2.0 * c
    k = np.rint(u)
    h = np.where(np.abs(u - k) <= EDGE_TOLERANCE, k, np.floor(u))
    out = np.where(np.mod(h, 2.0) == 0.0, 1.0, -1.0)
    if rise_s > 0.0:
        d = (u - k) / (2.0 * f_hz)
        half = 0.5 * rise_s
        edge = np.where(np.mod(k, 2.0) == 0.0, d, -d) / half
        out = np.where(np.abs(d) < half, edge, out)
    return out


# --- segments ------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class Segment(ABC):
    """A piece of one channel's command, evaluated at local time τ (s since the segment start)."""

    kind: ClassVar[str] = ""

    @property
    @abstractmethod
    def length_s(self) -> float | None:
        """Length in seconds; None for an open-ended segment."""

    @abstractmethod
    def at(self, tau: float) -> float:
        """Value at local time τ."""

    @abstractmethod
    def at_many(self, tau: Array) -> Array:
        """Values at the local times τ (same formulas as ``at``)."""

    @abstractmethod
    def end_value(self) -> float:
        """Left limit at the end: what a following ramp or hold starts from."""

    @property
    @abstractmethod
    def peak_abs(self) -> float:
        """Upper bound of |value| over the segment."""


@dataclass(frozen=True, slots=True, kw_only=True)
class _Periodic(Segment):
    """Shared fields of sine, triangle and square segments.

    Length: ``duration_s`` or ``cycles`` (at most one); neither means open-ended, which only the
    last segment of a channel may be.
    """

    amplitude: float
    frequency_hz: float
    mean: float = 0.0
    phase_deg: float = 0.0
    duration_s: float | None = None
    cycles: float | None = None

    def __post_init__(self) -> None:
        if not self.amplitude >= 0.0:
            raise ValueError(f"{self.kind}: amplitude must be >= 0, got {self.amplitude}")
        if not self.frequency_hz > 0.0:
            raise ValueError(f"{self.kind}: frequency_hz must be > 0, got {self.frequency_hz}")
        if self.duration_s is not None and self.cycles is not None:
            raise ValueError(f"{self.kind}: give duration_s or cycles, not both")
        _check_positive(self.kind, "duration_s", self.duration_s)
        _check_positive(self.kind, "cycles", self.cycles)

    @property
    def length_s(self) -> float | None:
        if self.cycles is not None:
            return self.cycles / self.frequency_hz
        return self.duration_s

    def _cycles_at(self, tau: float) -> float:
        return self.frequency_hz * tau + self.phase_deg / 360.0

    def _cycles_at_v(self, tau: Array) -> Array:
        return self.frequency_hz * tau + self.phase_deg / 360.0

    def end_value(self) -> float:
        """Left limit at the end of the segment (it must have a length)."""
        return self.at(_require_length(self))

    @property
    def peak_abs(self) -> float:
        return abs(self.mean) + self.amplitude


@dataclass(frozen=True, slots=True, kw_only=True)
class Sine(_Periodic):
    """``mean + A sin(2π f τ + φ)``."""

    kind: ClassVar[str] = "sine"

    def at(self, tau: float) -> float:
        return self.mean + self.amplitude * math.sin(_TWO_PI * self._cycles_at(tau))

    def at_many(self, tau: Array) -> Array:
        return self.mean + self.amplitude * np.sin(_TWO_PI * self._cycles_at_v(tau))


@dataclass(frozen=True, slots=True, kw_only=True)
class Triangle(_Periodic):
    """Triangle, phase as the sine: at φ = 0 it starts at the mean going up, peaks at T/4."""

    kind: ClassVar[str] = "triangle"

    def at(self, tau: float) -> float:
        return self.mean + self.amplitude * _tri(self._cycles_at(tau))

    def at_many(self, tau: Array) -> Array:
        return self.mean + self.amplitude * _tri_v(self._cycles_at_v(tau))


@dataclass(frozen=True, slots=True, kw_only=True)
class Square(_Periodic):
    """Rectangular wave ``mean + A sign(sin θ)``: +A on the first half period.

    ``rise_time_s`` = 0 gives ideal steps (right-continuous, see the module docstring); > 0 gives
    linear edges of that duration centred on the ideal edge times. It may be at most half a period.
    """

    rise_time_s: float = 0.0

    kind: ClassVar[str] = "square"

    def __post_init__(self) -> None:
        _Periodic.__post_init__(self)
        if not self.rise_time_s >= 0.0:
            raise ValueError(f"square: rise_time_s must be >= 0, got {self.rise_time_s}")
        if self.rise_time_s > 0.5 / self.frequency_hz:
            raise ValueError(
                f"square: rise_time_s={self.rise_time_s} exceeds half a period "
                f"({0.5 / self.frequency_hz} s)"
            )

    def at(self, tau: float) -> float:
        unit = _square(self._cycles_at(tau), self.frequency_hz, self.rise_time_s, left=False)
        return self.mean + self.amplitude * unit

    def at_many(self, tau: Array) -> Array:
        unit = _square_v(self._cycles_at_v(tau), self.frequency_hz, self.rise_time_s)
        return self.mean + self.amplitude * unit

    def end_value(self) -> float:
        c = self._cycles_at(_require_length(self))
        return self.mean + self.amplitude * _square(
            c, self.frequency_hz, self.rise_time_s, left=True
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class Ramp(Segment):
    """Linear from ``start`` (None: the previous segment's end value, 0 if first) to ``to``."""

    to: float
    duration_s: float
    start: float | None = None

    kind: ClassVar[str] = "ramp"

    def __post_init__(self) -> None:
        _check_positive("ramp", "duration_s", self.duration_s)

    @property
    def length_s(self) -> float:
        return self.duration_s

    def _start(self) -> float:
        return 0.0 if self.start is None else self.start

    def at(self, tau: float) -> float:
        s = min(max(tau / self.duration_s, 0.0), 1.0)
        start = self._start()
        return start + (self.to - start) * s

    def at_many(self, tau: Array) -> Array:
        s = np.clip(tau / self.duration_s, 0.0, 1.0)
        start = self._start()
        return start + (self.to - start) * s

    def end_value(self) -> float:
        return self.to

    @property
    def peak_abs(self) -> float:
        return max(abs(self._start()), abs(self.to))


@dataclass(frozen=True, slots=True, kw_only=True)
class Hold(Segment):
    """Constant ``value`` (None: the previous segment's end value, 0 if first)."""

    duration_s: float | None = None
    value: float | None = None

    kind: ClassVar[str] = "hold"

    def __post_init__(self) -> None:
        _check_positive("hold", "duration_s", self.duration_s)

    @property
    def length_s(self) -> float | None:
        return self.duration_s

    def _value(self) -> float:
        return 0.0 if self.value is None else self.value

    def at(self, tau: float) -> float:
        return self._value()

    def at_many(self, tau: Array) -> Array:
        return np.full(tau.shape, self._value())

    def end_value(self) -> float:
        return self._value()

    @property
    def peak_abs(self) -> float:
        return abs(self._value())


ChannelSegments: TypeAlias = Segment | Sequence[Segment]


def _check_positive(kind: str, name: str, v: float | None) -> None:
    if v is not None and not (v > 0.0 and math.isfinite(v)):
        raise ValueError(f"{kind}: {name} must be a finite number > 0, got {v}")


def _require_length(seg: _Periodic) -> float:
    length = seg.length_s
    if length is None:
        raise ValueError(f"{seg.kind}: an open-ended segment has no end value")
    return length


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
                what = "duration_s or cycles" if isinstance(seg, _Periodic) else "duration_s"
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

    def info(self, dof_index: int) -> ChannelInfo:
        periodic = [s for s in self._segments if isinstance(s, _Periodic)]
        kinds = tuple(dict.fromkeys(s.kind for s in self._segments))
        peak = max(s.peak_abs for s in self._segments)
        name = WRENCH_NAMES[dof_index]
        unit = "N·m" if is_rotational(dof_index) else "N"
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
    """Six-component wrench command: one segment sequence per listed channel, zero elsewhere.

    Args:
        channels: wrench name (``"Fz"``) or DOF index → one segment or a sequence of segments.
        duration_s: program length; each channel must cover it exactly (see ``timing_problems``).

    Raises:
        ValueError: a channel name, a segment or the timing is invalid.
    """

    __slots__ = ("_active", "_channels", "duration_s")

    @overload
    def __init__(self, channels: Mapping[str, ChannelSegments], *, duration_s: float) -> None: ...
    @overload
    def __init__(self, channels: Mapping[int, ChannelSegments], *, duration_s: float) -> None: ...
    def __init__(
        self,
        channels: Mapping[str, ChannelSegments] | Mapping[int, ChannelSegments],
        *,
        duration_s: float,
    ) -> None:
        if not (duration_s > 0.0 and math.isfinite(duration_s)):
            raise ValueError(f"duration_s must be a finite number > 0, got {duration_s}")
        self.duration_s = float(duration_s)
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
        return [ch.info(i) for i, ch in self._active]

    def active_mask(self) -> NDArray[np.bool_]:
        """(6,) True where a channel is listed."""
        mask = np.zeros(N_DOF, dtype=bool)
        mask[list(self._channels)] = True
        return mask

    def segments(self, channel: str | int) -> tuple[Segment, ...]:
        """The segments of a channel as given (empty for an unlisted channel)."""
        ch = self._channels.get(_dof_index(channel))
        return () if ch is None else ch.given
