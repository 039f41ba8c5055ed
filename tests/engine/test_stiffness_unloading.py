"""The unloading-stiffness estimator (engine.stiffness.unloading) on elastic-plastic loops."""

from __future__ import annotations

import numpy as np
import pytest

from engine.errors import ConfigError
from engine.stiffness import DiagonalStiffnessEstimator
from engine.stiffness.unloading import UnloadingStiffness

K_E = 2.0e8  # N/m, elastic
K_T = K_E / 20  # N/m, plastic tangent (the 4340 bar's first loading is ~20× softer)
F_Y = 20e3  # N, half the elastic range of the kinematic-hardening loop
NOMINAL = np.array([2e8, 2e8, 2e8, 2e4, 2e4, 2e4])
RATE_HZ = 1000.0


def bilinear_loops(force: np.ndarray, k_e: np.ndarray | float = K_E) -> np.ndarray:
    """δ of a bar with linear kinematic hardening under the force history ``force``:
    F = k_e (δ − δ_p), |F − X| ≤ F_y with back force X = H δ_p; on yield the plastic strain
    follows, so the tangent is K_T. ``k_e`` may change along the history (a crack)."""
    k_e = np.broadcast_to(np.asarray(k_e, dtype=float), force.shape)
    h = 1.0 / (1.0 / K_T - 1.0 / K_E)  # the plastic modulus that gives the tangent K_T
    delta, d_p = np.empty_like(force), 0.0
    for j, f in enumerate(force):
        x = h * d_p
        if f - x > F_Y:
            d_p = (f - F_Y) / h
        elif f - x < -F_Y:
            d_p = (f + F_Y) / h
        delta[j] = f / k_e[j] + d_p
    return delta


def sine(amplitude: float, frequency_hz: float, duration_s: float) -> tuple[np.ndarray, ...]:
    t = np.arange(0.0, duration_s, 1.0 / RATE_HZ)
    return t, amplitude * np.sin(2 * np.pi * frequency_hz * t)


def feed(
    est: UnloadingStiffness | DiagonalStiffnessEstimator, fz: np.ndarray, dz: np.ndarray
) -> np.ndarray:
    """Fz, δz on DOF z (the other DOFs unloaded); the z estimate after each tick."""
    out = np.empty(len(fz))
    f, d = np.zeros(6), np.zeros(6)
    for j in range(len(fz)):
        f[2], d[2] = fz[j], dz[j]
        est.update(f, d)
        out[j] = est.stiffness[2]
    return out


def test_the_elastic_stiffness_of_plastic_loops_where_the_rls_tangent_swings() -> None:
    t, fz = sine(60e3, 5.0, 2.0)  # ±60 kN on a ±20 kN elastic range: plastic every cycle
    dz = bilinear_loops(fz)
    est = UnloadingStiffness(NOMINAL)
    k = feed(est, fz, dz)
    assert est.measured.tolist() == [False, False, True, False, False, False]
    after = t >= 0.2  # from the first unloading on
    # the chord over the first quarter of the range: elastic (the branch yields after 2 F_y)
    np.testing.assert_allclose(k[after], K_E, rtol=1e-9)
    np.testing.assert_array_equal(est.stiffness[[0, 1, 3, 4, 5]], NOMINAL[[0, 1, 3, 4, 5]])
    # the RLS on the same loops: its compliance swings over the cycle by far more than 2×
    kr_late = feed(DiagonalStiffnessEstimator(NOMINAL), fz, dz)[after]
    assert kr_late.max() / kr_late.min() > 2.0, (kr_late.min(), kr_late.max())


def test_a_crack_shows_within_a_cycle_and_a_break_is_not_taken_for_a_stiffening() -> None:
    t, fz = sine(60e3, 5.0, 3.0)
    k_e = np.where(t < 1.5, K_E, 0.7 * K_E)  # a crack: −30 % at 1.5 s
    dz = bilinear_loops(fz, k_e)
    fz[t >= 2.5] *= 1e-3  # the break: the force goes, δ stays where it was
    dz[t >= 2.5] = dz[np.searchsorted(t, 2.5) - 1]
    est = UnloadingStiffness(NOMINAL)
    k = feed(est, fz, dz)
    # the weight ½ halves what is left per unloading branch (two a cycle): 0.43 of the drop is
    # left after the first branch, within 5 % of the new stiffness after four (two cycles),
    # within 1 % after eight; and it falls from the first branch on
    first = (t > 1.55 + 0.05) & (t < 1.65)
    assert np.all(k[first] < 0.9 * K_E)
    later = (t >= 1.5 + 0.45) & (t < 2.5)
    assert np.all(abs(k[later] / (0.7 * K_E) - 1) < 0.05), k[later].max() / (0.7 * K_E)
    assert abs(k[(t > 2.35) & (t < 2.5)] / (0.7 * K_E) - 1).max() < 0.01
    # after the break the estimate does not jump up (a chord of ΔF over no Δδ)
    assert k[t >= 2.5].max() <= k[np.searchsorted(t, 2.5) - 1] * 1.0000001


def test_noise_and_a_small_cycle_on_another_dof() -> None:
    rng = np.random.default_rng(3)
    t, fz = sine(60e3, 10.0, 2.0)
    dz = bilinear_loops(fz) + rng.normal(0.0, 0.1e-6, len(t))  # 0.1 µm on a ~75 µm chord
    est = UnloadingStiffness(NOMINAL)
    f, d = np.zeros(6), np.zeros(6)
    for j in range(len(t)):
        f[2], d[2] = fz[j], dz[j]
        f[5] = 3.0 * rng.standard_normal()  # Mz: noise of a few N·m around zero, no cycle
        d[5] = f[5] / 2e4
        est.update(f, d)
    assert abs(est.stiffness[2] / K_E - 1) < 0.01
    assert not est.measured[5] and est.stiffness[5] == NOMINAL[5]


@pytest.mark.parametrize(
    "kwargs",
    [{"fraction": 0.0}, {"fraction": 1.0}, {"hysteresis": 0.0}, {"bound_ratio": 1.0}],
)
def test_bad_settings_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ConfigError):
        UnloadingStiffness(NOMINAL, **kwargs)
