"""Stiffness schedule: piecewise-linear ramps of the whole stiffness in time (paper case 5.2).

Each ramp ``(start_s, end_s, factor)`` takes the stiffness linearly from its value at ``start_s``
to ``factor`` times that value at ``end_s``; ramps compose in time order, so the multiplier after
several ramps is the product of their factors. Paper §5.2: "the stiffness of the specimen alters
online to 10% of the original value between 0.7 s and 0.8 s" is the single ramp (0.7, 0.8, 0.1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class StiffnessSchedule:
    """A multiplier s(t) on the specimen's stiffness; s = 1 before the first ramp."""

    __slots__ = ("_before", "_ends", "_factors", "_first_start_s", "_ramps", "_starts", "_total")

    def __init__(self, ramps: Sequence[tuple[float, float, float]] = ()) -> None:
        """Build the schedule from its ramps.

        Args:
            ramps: ``(start_s, end_s, factor)`` triples in time order, not overlapping.

        Raises:
            ValueError: a ramp has start ≥ end, a factor ≤ 0, or two ramps overlap.
        """
        prev_end = -float("inf")
        for i, (start, end, factor) in enumerate(ramps):
            if not start < end:
                raise ValueError(f"ramp {i}: start_s={start} must be before end_s={end}")
            if not factor > 0:
                raise ValueError(f"ramp {i}: factor={factor} must be > 0")
            if start < prev_end:
                raise ValueError(f"ramp {i} starts at {start} s before ramp {i - 1} ends")
            prev_end = end
        self._ramps = tuple((float(a), float(b), float(f)) for a, b, f in ramps)
        self._starts = tuple(r[0] for r in self._ramps)
        self._ends = tuple(r[1] for r in self._ramps)
        self._factors = tuple(r[2] for r in self._ramps)
        before = [1.0]
        for f in self._factors:
            before.append(before[-1] * f)
        self._before = tuple(before)  # multiplier at the start of ramp i; [-1] after the last
        self._total = before[-1]
        self._first_start_s = self._starts[0] if self._ramps else float("inf")

    @property
    def ramps(self) -> tuple[tuple[float, float, float], ...]:
        return self._ramps

    def __bool__(self) -> bool:
        return bool(self._ramps)

    def linear_on(self, a: float, b: float) -> bool:
        """s(t) is linear on [a, b]: no ramp starts or ends strictly inside it."""
        for x in self._starts:  # plain loops, no generator: called every tick
            if a < x < b:
                return False
        for x in self._ends:  # noqa: SIM110
            if a < x < b:
                return False
        return True

    def flat_span(self, t: float) -> tuple[float, float, float] | None:
        """(a, b, s) with s(t') = s exactly for every a ≤ t' < b: the flat stretch ``t`` is in
        (before the first ramp, between two, after the last), as :meth:`factor` evaluates it
        there; None if ``t`` is inside a ramp."""
        lo = -math.inf
        for i, start in enumerate(self._starts):
            if t < start:
                return lo, start, self._before[i]
            end = self._ends[i]
            if t < end:
                return None
            lo = end
        return lo, math.inf, self._total

    def factor(self, t: float) -> float:
        """s(t): the stiffness multiplier at time ``t`` (s)."""
        if t < self._first_start_s:
            return 1.0
        for i, start in enumerate(self._starts):
            if t < start:
                return self._before[i]
            end = self._ends[i]
            if t < end:
                u = (t - start) / (end - start)
                return self._before[i] * (1.0 + (self._factors[i] - 1.0) * u)
        return self._total
