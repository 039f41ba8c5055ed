"""engine.build.settings_for_rate: the 1 kHz controller settings carried to another rate."""

from __future__ import annotations

import pytest

from engine.build import ControllerSettings, settings_for_rate


def test_unchanged_at_the_tuned_rate() -> None:
    s = ControllerSettings()
    assert settings_for_rate(s, 1000.0) == s


def test_at_the_can_rate_lambda_keeps_its_memory_time_and_ki_its_step_per_tick() -> None:
    s = ControllerSettings()
    at = settings_for_rate(s, 510.2)
    # λ^(samples per second) is the same: (1 − λ) per sample, twice the share per sample
    assert at.estimator.forgetting**510.2 == pytest.approx(s.estimator.forgetting**1000.0)
    # and so do the RLS's other per-sample constants
    for name in ("change_forgetting", "detector_decay", "peak_decay"):
        here, tuned = getattr(at.estimator, name), getattr(s.estimator, name)
        assert here < tuned, name
        assert here**510.2 == pytest.approx(tuned**1000.0), name
    assert at.gains.ki / 510.2 == pytest.approx(s.gains.ki / 1000.0)
    assert at.gains.feedback_filter_hz / 510.2 == pytest.approx(s.gains.feedback_filter_hz / 1e3)
    # the shaping's acceleration keeps a·Δt², the change of the position step per tick
    dt_can, dt_tuned = 1.0 / 510.2, 1e-3
    assert at.gains.setpoint_accel_m_s2 * dt_can**2 == pytest.approx(
        s.gains.setpoint_accel_m_s2 * dt_tuned**2
    )
    # everything else in the gains stays
    same = {
        "ki": s.gains.ki,
        "feedback_filter_hz": s.gains.feedback_filter_hz,
        "setpoint_accel_m_s2": s.gains.setpoint_accel_m_s2,
    }
    assert at.gains.model_copy(update=same) == s.gains


def test_above_the_tuned_rate_ki_is_not_raised() -> None:
    s = ControllerSettings()
    at = settings_for_rate(s, 2000.0)
    assert at.gains.ki == s.gains.ki
    assert at.estimator.forgetting > s.estimator.forgetting
