"""The watchdog: checks on the reading itself, before anything is computed from it.

- **non-finite**: a NaN or inf in the load cells or encoders. The tick computes nothing (no
  estimate, no command): the loop writes the frozen set-point instead. Always on.
- **stale**: the reading's timestamp (:attr:`engine.machine.Reading.t`) has not advanced for
  ``count`` ticks: the sensors are not answering, the values are old.
- **deadlines**: the pacer reported the tick late (by more than ``late_after_periods`` control
  periods) ``count`` ticks in a row: the loop cannot keep time.

Each trips once per occurrence (the counts restart when the condition clears or on reset).
"""

from __future__ import annotations

import math

from ..machine import Reading
from .config import WatchdogConfig
from .kernel import all_finite
from .monitor import Trip


class Watchdog:
    """Args:
    config: the machine layer's ``watchdog`` section.
    dt_s: the control period.
    """

    def __init__(self, config: WatchdogConfig, dt_s: float) -> None:
        self.config = config
        d, s = config.deadlines, config.stale
        self._late_s = d.late_after_periods * dt_s if d.enabled else math.inf
        self._late_n = d.count
        self._stale_n = s.count if s.enabled else 0
        self._late = 0
        self._stale = 0
        self._bad = False
        self._last_t = -math.inf
        self.finite = True

    def check(self, reading: Reading, late_s: float) -> list[Trip] | None:
        """The trips of this tick (None if none); sets :attr:`finite` for the guard."""
        trips: list[Trip] | None = None
        self.finite = all_finite(
            reading.leg_force_n, reading.nut_position_m, reading.nut_velocity_m_s
        ) and math.isfinite(reading.t)
        if not self.finite:
            if not self._bad:
                self._bad = True
                act = self.config.non_finite.action
                trips = [Trip("watchdog.non_finite", "reading", math.nan, math.nan, act)]
        else:
            self._bad = False
            if self._stale_n:
                self._stale = self._stale + 1 if reading.t <= self._last_t else 0
                self._last_t = max(self._last_t, reading.t)
                if self._stale == self._stale_n:
                    act = self.config.stale.action
                    trip = Trip("watchdog.stale", "reading", self._stale, self._stale_n, act)
                    trips = [trip]
        if late_s > self._late_s:
            self._late += 1
            if self._late == self._late_n:
                act = self.config.deadlines.action
                trip = Trip("watchdog.deadlines", "pacer", self._late, self._late_n, act)
                trips = [trip] if trips is None else [*trips, trip]
        else:
            self._late = 0
        return trips

    def rearm(self) -> None:
        """The operator's reset: the counts restart (a standing condition trips again)."""
        self._late = self._stale = 0
        self._bad = False
