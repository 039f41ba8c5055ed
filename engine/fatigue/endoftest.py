"""Stable-cycle detection and the end-of-test criteria of a fatigue test (pure, per cycle).

Fatigue templates find a *stable cycle* — N consecutive cycles whose monitored value (load
amplitude under strain control, stiffness and displacement amplitude under force control) stays
within a tolerance — and fail the test at a set drop from it (ASTM E606 leaves the criterion to
the lab: a load drop of 10–50 % from the stable value is usual). Here:

* stable: the last ``window`` values have (max − min) ≤ ``tolerance``·|mean|; the reference is
  their mean, fixed from then on. If ``stable_by_cycle`` is set and no window has been stable
  by then, the mean of the last window is taken as the reference all the same;
* strain control: the load amplitude falls ``load_drop`` (fraction) below the reference;
* force control: the stiffness falls ``stiffness_drop`` below its reference, or the displacement
  amplitude grows ``displacement_growth`` above its reference;
* a cycles target, runout (10^7 cycles by default) and specimen fracture.

Each end comes back as an :class:`EndReason` whose ``message`` is the end reason string.

Block programs (:mod:`.blocks`) change the load level by design, and the displacement amplitude
(and under strain control the load amplitude) changes with it: each cycle may name its
``level``, and the stable cycle and the drop or growth from it are then found per level — a
cycle is only compared with the reference of its own level. Cycles target and runout count all
cycles.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Hashable
from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from ..cycles import CycleRecord

EndKind = Literal[
    "fracture", "load-drop", "stiffness-drop", "displacement-growth", "cycles-target", "runout"
]
DEFAULT_RUNOUT_CYCLES = 10_000_000


class StableCycleDetector:
    """Sliding window of the last N values with O(1) amortized max/min (monotonic deques)."""

    def __init__(self, window: int = 20, tolerance: float = 0.01) -> None:
        if window < 2:
            raise ValueError(f"window={window} must be >= 2")
        if not tolerance > 0:
            raise ValueError(f"tolerance={tolerance} must be > 0")
        self.window, self.tolerance = window, tolerance
        self._values: deque[tuple[int, float]] = deque()
        self._max: deque[tuple[int, float]] = deque()
        self._min: deque[tuple[int, float]] = deque()
        self._sum = 0.0
        self._n = 0
        self.reference: float | None = None
        self.stable_cycle: int | None = None  # the last cycle of the first stable window

    def update(self, cycle: int, value: float) -> float | None:
        """Feed one cycle's value; returns the reference once found (then always)."""
        if self.reference is not None:
            return self.reference
        i = self._n
        self._n += 1
        self._values.append((i, value))
        self._sum += value
        while self._max and self._max[-1][1] <= value:
            self._max.pop()
        self._max.append((i, value))
        while self._min and self._min[-1][1] >= value:
            self._min.pop()
        self._min.append((i, value))
        if len(self._values) > self.window:
            j, old = self._values.popleft()
            self._sum -= old
            if self._max[0][0] == j:
                self._max.popleft()
            if self._min[0][0] == j:
                self._min.popleft()
        if len(self._values) == self.window:
            mean = self._sum / self.window
            if self._max[0][1] - self._min[0][1] <= self.tolerance * abs(mean):
                self.reference, self.stable_cycle = mean, cycle
        return self.reference

    def force_reference(self, cycle: int) -> float | None:
        """Take the current window's mean as the reference (no stable window was found)."""
        if self.reference is None and self._values:
            self.reference = self._sum / len(self._values)
            self.stable_cycle = cycle
        return self.reference


class EndCriteria(BaseModel):
    """When a fatigue test ends (fractions, not %: 0.1 = 10 %)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    control: Literal["strain", "force"]
    load_drop: Annotated[float, Field(gt=0, lt=1)] | None = 0.10
    stiffness_drop: Annotated[float, Field(gt=0, lt=1)] | None = 0.10
    displacement_growth: Annotated[float, Field(gt=0)] | None = 0.10
    cycles_target: Annotated[int, Field(ge=1)] | None = None
    runout_cycles: Annotated[int, Field(ge=1)] = DEFAULT_RUNOUT_CYCLES
    stable_window: Annotated[int, Field(ge=2, le=10_000)] = 20
    stable_tolerance: Annotated[float, Field(gt=0, lt=1)] = 0.01
    stable_by_cycle: Annotated[int, Field(ge=2)] | None = None


@dataclass(frozen=True, slots=True)
class EndReason:
    kind: EndKind
    cycle: int
    message: str


class _References:
    """The stable-cycle detectors of one load level."""

    __slots__ = ("cycles", "disp", "load", "stiffness")

    def __init__(self, c: EndCriteria) -> None:
        self.load = StableCycleDetector(c.stable_window, c.stable_tolerance)
        self.stiffness = StableCycleDetector(c.stable_window, c.stable_tolerance)
        self.disp = StableCycleDetector(c.stable_window, c.stable_tolerance)
        self.cycles = 0  # cycles of this level seen


class EndOfTest:
    """Feed each completed cycle; the first criterion met is the end reason."""

    def __init__(self, criteria: EndCriteria) -> None:
        self.criteria = criteria
        self.levels: dict[Hashable, _References] = {}  # level → its references
        self._refs = _References(criteria)  # of the last cycle's level
        self.reason: EndReason | None = None

    def _level(self, level: Hashable) -> _References:
        refs = self.levels.get(level)
        if refs is None:
            refs = self.levels[level] = _References(self.criteria)
        return refs

    @property
    def _load(self) -> StableCycleDetector:
        return self._refs.load

    @property
    def _stiffness(self) -> StableCycleDetector:
        return self._refs.stiffness

    @property
    def _disp(self) -> StableCycleDetector:
        return self._refs.disp

    @property
    def stable_load_amplitude(self) -> float | None:
        """The reference of the level of the last cycle (the only one without levels)."""
        return self._load.reference

    @property
    def stable_stiffness(self) -> float | None:
        return self._stiffness.reference

    @property
    def stable_displacement_amplitude(self) -> float | None:
        return self._disp.reference

    def update(
        self,
        cycle: int,
        *,
        load_amplitude: float,
        displacement_amplitude: float,
        stiffness: float | None,
        fractured: bool = False,
        level: Hashable = None,
        compare: bool = True,
    ) -> EndReason | None:
        """One completed cycle (1-based) and its amplitudes; the end reason, once met.

        ``level`` names the cycle's load level (block programs; None: one level); ``compare``
        False counts the cycle without feeding or checking the references (a block's lead-in).
        """
        if self.reason is not None:
            return self.reason
        c = self.criteria
        if fractured:
            return self._end("fracture", cycle, f"specimen fracture in cycle {cycle}")
        self._refs = self._level(level)
        reason = None
        if compare:
            self._refs.cycles = cycle if level is None else self._refs.cycles + 1
            reason = self._criteria(cycle, load_amplitude, displacement_amplitude, stiffness)
        if reason is not None:
            return reason
        if c.cycles_target is not None and cycle >= c.cycles_target:
            return self._end("cycles-target", cycle, f"cycles target {c.cycles_target} reached")
        if cycle >= c.runout_cycles:
            return self._end("runout", cycle, f"runout: {cycle} cycles without failure")
        return None

    def _criteria(
        self,
        cycle: int,
        load_amplitude: float,
        displacement_amplitude: float,
        stiffness: float | None,
    ) -> EndReason | None:
        if self.criteria.control == "strain":
            return self._drop(
                self._load,
                cycle=cycle,
                value=abs(load_amplitude),
                limit=self.criteria.load_drop,
                kind="load-drop",
                what="load amplitude",
            )
        reason = None
        if stiffness is not None:
            reason = self._drop(
                self._stiffness,
                cycle=cycle,
                value=stiffness,
                limit=self.criteria.stiffness_drop,
                kind="stiffness-drop",
                what="stiffness",
            )
        return reason or self._growth(cycle, abs(displacement_amplitude))

    def update_record(self, record: CycleRecord, *, fractured: bool = False) -> EndReason | None:
        """:meth:`update` from a :class:`engine.cycles.CycleRecord` of the loaded channel."""
        return self.update(
            record.cycle,
            load_amplitude=0.5 * record.range,
            displacement_amplitude=0.5 * (record.disp_peak - record.disp_valley),
            stiffness=record.stiffness,
            fractured=fractured,
        )

    # -- criteria ------------------------------------------------------------------------------
    def _reference(self, det: StableCycleDetector, cycle: int, value: float) -> float | None:
        ref = det.update(cycle, value)
        by = self.criteria.stable_by_cycle
        # with levels, ``stable_by_cycle`` counts the level's own cycles
        if ref is None and by is not None and self._refs.cycles >= by:
            ref = det.force_reference(cycle)
        return ref

    def _drop(
        self,
        det: StableCycleDetector,
        *,
        cycle: int,
        value: float,
        limit: float | None,
        kind: EndKind,
        what: str,
    ) -> EndReason | None:
        ref = self._reference(det, cycle, value)
        if ref is None or limit is None or ref == 0.0:
            return None
        drop = 1.0 - value / ref
        if drop < limit:
            return None
        return self._end(
            kind,
            cycle,
            f"{what} dropped {drop:.1%} below the stable {ref:.6g} (stable at cycle "
            f"{det.stable_cycle}; criterion {limit:.0%}) in cycle {cycle}",
        )

    def _growth(self, cycle: int, value: float) -> EndReason | None:
        ref = self._reference(self._disp, cycle, value)
        limit = self.criteria.displacement_growth
        if ref is None or limit is None or ref == 0.0:
            return None
        growth = value / ref - 1.0
        if growth < limit:
            return None
        return self._end(
            "displacement-growth",
            cycle,
            f"displacement amplitude grew {growth:.1%} above the stable {ref:.6g} (stable at "
            f"cycle {self._disp.stable_cycle}; criterion {limit:.0%}) in cycle {cycle}",
        )

    def _end(self, kind: EndKind, cycle: int, message: str) -> EndReason:
        self.reason = EndReason(kind, cycle, message)
        return self.reason
