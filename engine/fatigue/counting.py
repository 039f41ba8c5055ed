"""Cycle counting for fatigue damage: a gated reversal detector and rainflow counting (ASTM
E1049-85 §5.4.4) through the maintained ``rainflow`` package.

Offline (a recorded block or spectrum): :func:`count_block` is the package's ``extract_cycles``
with the half cycles of the residue included, as E1049 counts them.

Online (inside the 1 kHz plant): :class:`ReversalDetector` turns samples into reversals with a
hysteresis gate (a reversal is confirmed once the signal has come back by ``gate`` from its
running extreme, so noise and dither below the gate are not cycles), O(1) per sample.
:class:`OnlineRainflow` keeps E1049's stack of unclosed points between reversals. On each new
reversal it runs the package's ``extract_cycles`` on ``stack + [new]``: the stack's ranges
strictly decrease (that is when E1049 stops reading), so the package finds nothing in the
stack itself and does exactly what E1049 does with the new point; its trailing half cycles are
the new stack. That costs O(stack) per reversal, and the stack is short (its ranges decrease),
so counting is O(1) amortized per sample. Fed a whole history and then :meth:`flush`-ed, it
gives the same cycles as :func:`count_block`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import rainflow

from ..records import tick_record

# The detector's state as floats, what the plant's compiled substeps run it on
# (engine.kernels_plant_fatigue.gate_update; FatigueSpecimen packs and unpacks it): whether it
# has started, the start and the running extreme (value, stress, time), the direction, the gate
# width; whether the specimen still counts (no crack); the reversal the last call confirmed.
(
    G_STARTED,
    G_START,
    G_START_STRESS,
    G_START_T,
    G_DIR,
    G_EXT,
    G_EXT_STRESS,
    G_EXT_T,
    G_WIDTH,
    G_COUNTING,
    G_REV,
    G_REV_STRESS,
    G_REV_T,
) = range(13)
N_GATE = 13


@tick_record
class Reversal:
    """A confirmed turning point: the counted value and the stress there (Pa) at that instant.

    Immutable by convention (a :func:`~engine.records.tick_record`: the plant's fatigue periods
    make two a tick, a frozen dataclass's were 1.2 µs each)."""

    value: float
    stress_pa: float
    t: float


@dataclass(frozen=True, slots=True)
class CountedCycle:
    """One rainflow cycle (count 1.0) or half cycle (0.5) between two reversals."""

    count: float
    start: Reversal
    end: Reversal

    @property
    def range(self) -> float:
        return abs(self.end.value - self.start.value)

    @property
    def mean(self) -> float:
        return 0.5 * (self.end.value + self.start.value)

    @property
    def stress_amplitude_pa(self) -> float:
        return 0.5 * abs(self.end.stress_pa - self.start.stress_pa)

    @property
    def mean_stress_pa(self) -> float:
        return 0.5 * (self.end.stress_pa + self.start.stress_pa)


class ReversalDetector:
    """Samples in, confirmed reversals out; the first sample counts as a reversal (E1049)."""

    def __init__(self, gate: float) -> None:
        if not gate > 0:
            raise ValueError(f"gate={gate} must be > 0")
        self.gate = float(gate)
        self.reset()

    def reset(self) -> None:
        self._start: Reversal | None = None
        self._ext: Reversal | None = None  # running extreme of the current excursion
        self._dir = 0

    def update(self, t: float, value: float, stress_pa: float) -> Reversal | None:
        """Feed one sample; returns a reversal when one is confirmed (at most one per sample)."""
        if self._start is None:
            self._start = Reversal(value, stress_pa, t)
            return None
        if self._dir == 0:
            if abs(value - self._start.value) < self.gate:
                return None
            self._dir = 1 if value > self._start.value else -1
            self._ext = Reversal(value, stress_pa, t)
            return self._start
        ext = self._ext
        assert ext is not None
        if (value - ext.value) * self._dir > 0:
            self._ext = Reversal(value, stress_pa, t)
            return None
        if abs(ext.value - value) >= self.gate:
            self._dir = -self._dir
            self._ext = Reversal(value, stress_pa, t)
            return ext
        return None

    def state(self) -> tuple[Reversal | None, Reversal | None, int]:
        """(the start, the running extreme, the direction): what the plant's compiled substeps
        carry on for :meth:`update` (engine.kernels_plant_fatigue.gate_update) and hand back
        to :meth:`restore`."""
        return self._start, self._ext, self._dir

    def restore(self, start: Reversal | None, ext: Reversal | None, direction: int) -> None:
        """The state :meth:`state` gave, as advanced elsewhere by the same rule."""
        self._start, self._ext, self._dir = start, ext, direction

    def pending(self) -> Reversal | None:
        """The running extreme not yet confirmed (the last point, for a final flush)."""
        return self._ext if self._dir != 0 else None


class OnlineRainflow:
    """E1049 rainflow fed one reversal at a time (reversals must alternate in direction)."""

    def __init__(self) -> None:
        self._stack: list[Reversal] = []

    @property
    def residue(self) -> tuple[Reversal, ...]:
        """The unclosed points (each adjacent pair a half cycle if the history ended here)."""
        return tuple(self._stack)

    def reset(self) -> None:
        self._stack = []

    def push(self, reversal: Reversal) -> list[CountedCycle]:
        """Add the next reversal; returns the cycles and half cycles it closes."""
        points = [*self._stack, reversal]
        if len(points) < 3:
            self._stack = points
            return []
        found = [
            (count, i, j)
            for _rng, _mean, count, i, j in rainflow.extract_cycles([p.value for p in points])
        ]
        # The package ends by counting the remaining points as half cycles, a chain
        # (p0,p1), (p1,p2), … ending at the new point, with strictly decreasing ranges. A
        # half cycle just before it that discarded the starting point (E1049: "Y contains the
        # starting point") has a range no larger than the chain's first, which tells them apart.
        n_chain = 1
        while n_chain < len(found):
            prev, nxt = found[-n_chain - 1], found[-n_chain]
            if not (
                prev[0] == 0.5 and prev[2] == nxt[1] and _range(points, prev) > _range(points, nxt)
            ):
                break
            n_chain += 1
        chain = found[-n_chain:]
        self._stack = [points[chain[0][1]]] + [points[j] for _c, _i, j in chain]
        return [CountedCycle(c, points[i], points[j]) for c, i, j in found[:-n_chain]]

    def flush(self) -> list[CountedCycle]:
        """The residue as half cycles (E1049's end of history); the stack is emptied."""
        out = [CountedCycle(0.5, a, b) for a, b in zip(self._stack, self._stack[1:], strict=False)]
        self._stack = []
        return out


def _range(points: Sequence[Reversal], item: tuple[float, int, int]) -> float:
    return abs(points[item[2]].value - points[item[1]].value)


def count_block(series: Iterable[float]) -> list[tuple[float, float, float]]:
    """(range, mean, count) of every cycle and half cycle in a history (E1049 §5.4.4)."""
    return [(rng, mean, count) for rng, mean, count, _i, _j in rainflow.extract_cycles(series)]
