"""The end of a fatigue test, watched tick by tick on the cycled channel of the running program.

Each command cycle of the channel's periodic segments (:mod:`.windows`) gives a peak and valley
of the measured load and of the displacement on the same DOF; from them the load amplitude, the
displacement amplitude and the secant stiffness (load range over displacement range, as
:class:`engine.cycles.CycleRecord`) go to :class:`.endoftest.EndOfTest`, which finds the stable
cycle and reports the first criterion met: a stiffness drop or displacement growth (force
control), the cycles target or runout. The run loop turns that into the end of the program with
the criterion's message as the end reason.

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
from .windows import CycleWindows, Window, periodic_spans

Array = NDArray[np.float64]
_MIN_DISP_RANGE = 1e-12  # m or rad: below this the secant stiffness is undefined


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

    Raises:
        ValueError: the channel has no periodic segment.
    """

    def __init__(
        self, program: Program, channel: str, criteria: EndCriteria, *, history: int = 1000
    ) -> None:
        spans = periodic_spans(program, channel)
        if not spans:
            raise ValueError(f"{channel}: no periodic segment to count cycles on")
        self.channel = channel
        self.criteria = criteria
        self._dof = WRENCH_NAMES.index(channel)
        self._windows = CycleWindows(spans)
        self.end = EndOfTest(criteria)
        self.cycles = 0
        self.history: deque[MonitoredCycle] = deque(maxlen=history)

    @property
    def reason(self) -> EndReason | None:
        return self.end.reason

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
        reason = self.end.update(
            rec.cycle,
            load_amplitude=rec.load_amplitude,
            displacement_amplitude=rec.displacement_amplitude,
            stiffness=k,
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
