"""The end of a fatigue test, watched tick by tick on the cycled channel of the running program.

Each command cycle of the channel's periodic segments (:mod:`.windows`) gives a peak and valley
of the measured load and of the displacement on the same DOF; from them the load amplitude, the
displacement amplitude and the secant stiffness (load range over displacement range, as
:class:`engine.cycles.CycleRecord`) go to :class:`.endoftest.EndOfTest`, which finds the stable
cycle and reports the first criterion met: a stiffness drop or displacement growth (force
control), the cycles target or runout. The run loop turns that into the end of the program with
the criterion's message as the end reason.

Block programs (:mod:`.blocks`): every cycle goes to the criteria with its level (frequency,
mean, amplitude of its block), so the stable cycle and the drop or growth are found per level
and a level change is never read as a failure; the first ``settle_cycles`` cycles after a level
change (the lead-in and the loop's transient) count towards the cycles target and the runout
but are not compared.

Pure: program time and the measured wrench and deformation come in as arguments.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..commands import Program
from ..units import WRENCH_NAMES
from .endoftest import EndCriteria, EndOfTest, EndReason
from .windows import CycleWindows, Window, span_index

Array = NDArray[np.float64]
_MIN_DISP_RANGE = 1e-12  # m or rad: below this the secant stiffness is undefined
# Cycles after a level change not compared with the level's reference. Measured on the 4340
# preset under PID at 20 Hz with peak/valley compensation (tests/engine/fatigue/
# test_blocks_run.py): the first cycle of a block is off by up to ~3 % in displacement
# amplitude, the second within 1 %.
SETTLE_CYCLES = 2


@dataclass(frozen=True, slots=True)
class MonitoredCycle:
    """One cycle as the end-of-test criteria saw it."""

    cycle: int  # 1-based over the channel's periodic segments
    window: Window
    stiffness: float | None

    @property
    def load_amplitude(self) -> float:
        return 0.5 * (self.window.peak - self.window.valley)

    @property
    def displacement_amplitude(self) -> float:
        return 0.5 * (self.window.disp_peak - self.window.disp_valley)


class FatigueMonitor:
    """Cycles, stable cycle and end of test of one channel of a program.

    Args:
        program: the command program.
        channel: the cycled channel (``"Fz"``); its DOF's displacement is the one watched.
        criteria: when the test ends.
        history: how many :class:`MonitoredCycle` are kept for the caller.
        settle_cycles: cycles after a level change that are counted but not compared.

    Raises:
        ValueError: the channel has no periodic segment.
    """

    def __init__(
        self,
        program: Program,
        channel: str,
        criteria: EndCriteria,
        *,
        history: int = 1000,
        settle_cycles: int = SETTLE_CYCLES,
    ) -> None:
        spans = span_index(program, channel)
        if not spans:
            raise ValueError(f"{channel}: no periodic segment to count cycles on")
        self.channel = channel
        self.criteria = criteria
        self.settle_cycles = settle_cycles
        self._dof = WRENCH_NAMES.index(channel)
        self._windows = CycleWindows(spans)
        self._level: tuple[float, float, float] | None = None  # of the last cycle
        self._settling = 0  # cycles left not to compare after a level change
        self.end = EndOfTest(criteria)
        self.cycles = 0
        self.history: deque[MonitoredCycle] = deque(maxlen=history)

    @property
    def reason(self) -> EndReason | None:
        return self.end.reason

    def __getstate__(self) -> dict[str, object]:
        """Pickled (a run's checkpoint) without :attr:`history`, the caller's record of the last
        cycles (up to 90 kB): nothing the monitor decides depends on it."""
        state = dict(self.__dict__)
        state["history"] = deque(maxlen=self.history.maxlen)
        return state

    def observe(
        self, t: float, wrench: Array, deformation: Array
    ) -> tuple[str, dict[str, Any]] | None:
        """One tick at program time t; the end reason (message, data) once a criterion is met
        (returned once; :attr:`reason` keeps it)."""
        if self.end.reason is not None:
            return None
        d = self._dof
        w = self._windows.update(t, float(wrench[d]), float(deformation[d]))
        if w is None:
            return None
        self.cycles += 1
        dx = w.disp_peak - w.disp_valley
        k = (w.peak - w.valley) / dx if dx > _MIN_DISP_RANGE else None
        rec = MonitoredCycle(self.cycles, w, k)
        self.history.append(rec)
        level = w.span.level
        if self._level is not None and level != self._level:
            self._settling = self.settle_cycles
        self._level = level
        compare = self._settling == 0
        self._settling = max(0, self._settling - 1)
        reason = self.end.update(
            rec.cycle,
            load_amplitude=rec.load_amplitude,
            displacement_amplitude=rec.displacement_amplitude,
            stiffness=k,
            level=level,
            compare=compare,
        )
        if reason is None:
            return None
        data = {
            "kind": reason.kind,
            "cycle": reason.cycle,
            "channel": self.channel,
            "stable_stiffness": self.end.stable_stiffness,
            "stable_displacement_amplitude": self.end.stable_displacement_amplitude,
        }
        return reason.message, data
