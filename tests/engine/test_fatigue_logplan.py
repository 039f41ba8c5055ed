"""The logarithmic cycle-logging schedule and the storage it implies."""

from __future__ import annotations

import pytest

from engine.fatigue import CycleLogPlan, LogSchedule


def test_one_two_five_schedule() -> None:
    s = LogSchedule()
    assert s.logged_up_to(1000) == [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000]
    assert s.is_logged(5_000_000) and not s.is_logged(3) and not s.is_logged(250)
    assert s.next_logged(20) == 50 and s.next_logged(999) == 1000


def test_configurable_schedule() -> None:
    s = LogSchedule(tuple(range(1, 10)))
    assert s.logged_up_to(30) == [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 20, 30]
    with pytest.raises(ValueError, match="mantissas"):
        LogSchedule((2, 1))


def test_hcf_ten_million_cycles_stays_under_one_gigabyte() -> None:
    """10^7 cycles at 20 Hz, 74 float64 channels at 1 kHz, 1-2-5 waveforms plus a per-cycle
    summary (10 float64 values of one cycled channel + an 8-byte index): 880.65 MB."""
    plan = CycleLogPlan(frequency_hz=20.0, sample_rate_hz=1000.0, waveform_channels=74)
    assert plan.samples_per_cycle == 50
    assert plan.waveform_bytes_per_cycle == 50 * 74 * 8 == 29_600
    assert plan.waveform_bytes_per_decade == 88_800  # constant per decade: log growth
    assert plan.summary_bytes_per_cycle == 88
    assert plan.logged_cycles(10**7) == 22
    total = plan.total_bytes(10**7)
    assert total == 22 * 29_600 + 10**7 * 88 == 880_651_200
    assert total < 1e9
    assert plan.bytes_in_decade(6) == 88_800 + 9 * 10**6 * 88
