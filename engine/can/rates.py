"""Carrying rate-dependent settings from the rate they were tuned at to the CAN rate.

The RLS forgetting factor λ is per sample: the estimator forgets (1 − λ) of its information per
informative sample, a memory of 1/(1 − λ) samples. The paper's λ = 0.98 at 1 kHz is a memory of
~50 ms. Kept per sample at 510 Hz it would be ~98 ms, half as quick to follow a stiffness drop.
Holding the memory *time* constant, λ^(samples per second) is fixed, so

    λ(f) = λ_ref ^ (f_ref / f)        (0.98 at 1 kHz → 0.9604 at 500 Hz, 0.9612 at 510.2 Hz)

K_d is in s. K_i (1/s) and the wrench-error low-pass (Hz) are in time units too, but the loop's
margin is set by their shape per tick against the one-tick delays, so below the tuned rate
:func:`engine.build.settings_for_rate` scales both with the rate (120 /s and 80 Hz at 1 kHz,
61 /s and 41 Hz at 510 Hz).
"""

from __future__ import annotations

TUNED_AT_HZ = (
    1000.0  # the rate the default gains and λ were tuned at (engine/data/machine-default.yaml)
)


def forgetting_for_rate(
    forgetting: float, rate_hz: float, tuned_at_hz: float = TUNED_AT_HZ
) -> float:
    """λ at ``rate_hz`` with the same memory time as ``forgetting`` at ``tuned_at_hz``."""
    if rate_hz <= 0 or tuned_at_hz <= 0:
        raise ValueError("rates must be positive")
    return float(forgetting ** (tuned_at_hz / rate_hz))
