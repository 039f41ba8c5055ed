"""What a run on the shipped machine file records: the rows its ticks give."""

from __future__ import annotations

from engine.machine_config import load_machine

TICKS_2_1_S = 2101  # a 2-s program and its 0.1-s unload ramp at 1 kHz, its first instant too


def record_lag_ticks() -> int:
    """The ticks a run on the shipped machine file records no row for: 1 where its estimator
    takes the previous timing (oversampled cells, plant substeps > 1: a row is written with the
    state of its own instant, which comes a tick later, so the run's last instant has none),
    else 0 (engine.build.state_timing, engine.runloop)."""
    return 1 if load_machine(None).rates.plant_substeps > 1 else 0


def rows_of(ticks: int) -> int:
    """The rows a run of ``ticks`` ticks on the shipped machine file stores."""
    return ticks - record_lag_ticks()
