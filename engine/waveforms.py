"""Waveform segments of one command channel: sine, triangle, square, ramp, hold.

A segment's time is local: its waveform starts at τ = 0 when the segment starts, with its own
``phase_deg``. The periodic waveforms share one phase convention, ``θ = 2π f τ + φ``:

* sine:     ``mean + A sin θ``
* triangle: ``mean + A tri θ``, from the mean going up, peak at a quarter period, sharp corners
* square:   ``mean + A sign(sin θ)``, +A on the first half period; optional linear edges of
  ``rise_time_s`` centred on the ideal edge times (so the edge crosses the mean where sin θ = 0)

``ramp`` runs linearly from the previous segment's end value (or ``start``) to ``to``; ``hold``
keeps the previous end value (or ``value``). Values are right-continuous: at an ideal square-wave
edge the value of the half period that *starts* there applies, and a time within
``EDGE_TOLERANCE`` half periods of an edge counts as on it. A segment's "end value" (what a
following ramp or hold starts from) is its left limit, the last value it commanded.
Composition into a six-component program is :mod:`engine.commands`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, TypeAlias

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

MAX_FREQUENCY_HZ = 100.0  # well above what a ball-screw hexapod follows at full load; typo guard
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
class PeriodicSegment(Segment):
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
class Sine(PeriodicSegment):
    """``mean + A sin(2π f τ + φ)``."""

    kind: ClassVar[str] = "sine"

    def at(self, tau: float) -> float:
        return self.mean + self.amplitude * math.sin(_TWO_PI * self._cycles_at(tau))

    def at_many(self, tau: Array) -> Array:
        return self.mean + self.amplitude * np.sin(_TWO_PI * self._cycles_at_v(tau))


@dataclass(frozen=True, slots=True, kw_only=True)
class Triangle(PeriodicSegment):
    """Triangle, phase as the sine: at φ = 0 it starts at the mean going up, peaks at T/4."""

    kind: ClassVar[str] = "triangle"

    def at(self, tau: float) -> float:
        return self.mean + self.amplitude * _tri(self._cycles_at(tau))

    def at_many(self, tau: Array) -> Array:
        return self.mean + self.amplitude * _tri_v(self._cycles_at_v(tau))


@dataclass(frozen=True, slots=True, kw_only=True)
class Square(PeriodicSegment):
    """Rectangular wave ``mean + A sign(sin θ)``: +A on the first half period.

    ``rise_time_s`` = 0 gives ideal steps (right-continuous, see the module docstring); > 0 gives
    linear edges of that duration centred on the ideal edge times. It may be at most half a period.
    """

    rise_time_s: float = 0.0

    kind: ClassVar[str] = "square"

    def __post_init__(self) -> None:
        PeriodicSegment.__post_init__(self)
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


# --- blocks: constant-amplitude levels of a block or spectrum program ---------------------------


def _lead_in_v(seg: SineBlock | TriangleBlock, tau: Array, unit: Array, plain: Array) -> Array:
    c = seg.frequency_hz * tau
    start = seg.mean if seg.start is None else seg.start
    lead = start + (seg.mean + seg.amplitude - start) * unit
    return np.where(c < 0.25, lead, plain)


@dataclass(frozen=True, slots=True, kw_only=True)
class SineBlock(Sine):
    """One block of a block program: a sine from the mean going up (phase 0), whole cycles,
    whose first quarter period rises from ``start`` instead of the mean.

    A block changes level at a cycle boundary (θ ≡ 0, the upward mean crossing every cycle of
    the engine starts at), where the previous block ended at *its* mean. So that the command
    has no step when the means differ, the first quarter period is ``start + (P − start)·sin θ``
    (P = mean + amplitude, the new peak): from the previous end value to the new peak, where the
    plain sine takes over. ``start`` None is the previous segment's end value (resolved by
    the channel, as a ramp's start); equal to the mean, the block is the plain sine.
    """

    start: float | None = None

    def __post_init__(self) -> None:
        Sine.__post_init__(self)
        _check_block(self)

    def at(self, tau: float) -> float:
        c = self.frequency_hz * tau
        if c < 0.25 and self.start is not None:
            peak = self.mean + self.amplitude
            return self.start + (peak - self.start) * math.sin(_TWO_PI * c)
        return Sine.at(self, tau)

    def at_many(self, tau: Array) -> Array:
        unit = np.sin(_TWO_PI * self.frequency_hz * tau)
        return _lead_in_v(self, tau, unit, Sine.at_many(self, tau))

    @property
    def peak_abs(self) -> float:
        return max(abs(self.mean) + self.amplitude, abs(self.start or 0.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class TriangleBlock(Triangle):
    """One block of triangle cycles (as :class:`SineBlock`): the first quarter period runs
    linearly from ``start`` to the new peak."""

    start: float | None = None

    def __post_init__(self) -> None:
        Triangle.__post_init__(self)
        _check_block(self)

    def at(self, tau: float) -> float:
        c = self.frequency_hz * tau
        if c < 0.25 and self.start is not None:
            peak = self.mean + self.amplitude
            return self.start + (peak - self.start) * _tri(c)
        return Triangle.at(self, tau)

    def at_many(self, tau: Array) -> Array:
        unit = _tri_v(self.frequency_hz * tau)
        return _lead_in_v(self, tau, unit, Triangle.at_many(self, tau))

    @property
    def peak_abs(self) -> float:
        return max(abs(self.mean) + self.amplitude, abs(self.start or 0.0))


BLOCK_SEGMENTS = (SineBlock, TriangleBlock)


def _check_block(seg: PeriodicSegment) -> None:
    if seg.phase_deg != 0.0:
        raise ValueError(f"{seg.kind} block: a block starts at the mean going up (phase_deg 0)")
    if seg.cycles is None or seg.cycles != int(seg.cycles):
        raise ValueError(f"{seg.kind} block: needs a whole number of cycles, got {seg.cycles}")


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


def _require_length(seg: PeriodicSegment) -> float:
    length = seg.length_s
    if length is None:
        raise ValueError(f"{seg.kind}: an open-ended segment has no end value")
    return length
