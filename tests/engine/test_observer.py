"""The stiffness observer's one-call step (engine.kernels_sensing.observe) against its parts."""

from __future__ import annotations

import numpy as np
import pytest

from engine import kernels_sensing as ks
from engine.observer import StiffnessObserver
from engine.stiffness import DiagonalStiffnessEstimator
from engine.stiffness.unloading import UnloadingStiffness

K_PAPER = np.array([2e8, 2e8, 2e8, 2e4, 2e4, 2e4])  # N/m, N·m/rad
AMPLITUDE = np.array([10e3, 10e3, 20e3, 200.0, 200.0, 200.0])


def _parts_update(obs: StiffnessObserver, wrench: np.ndarray, deformation: np.ndarray) -> None:
    """The observer's step as three calls: filter, RLS, smoothing towards the new θ."""
    f = obs._filter
    filtered = np.empty(12)
    ks.observer_filter(wrench, deformation, f.coef, f.z, f.primed, filtered)
    f.primed = True
    obs.estimator.update(filtered[:6], filtered[6:])
    ks.smooth(obs._compliance, obs.estimator.compliance, obs._alpha)


@pytest.mark.parametrize("affine", [False, True])
def test_the_one_call_step_is_the_three_calls_bit_for_bit(affine: bool) -> None:
    """A specimen softening to 30 % under a noisy sine: the estimate, its stiffness, the
    smoothed compliance and every RLS state row agree exactly with the three calls, as does
    the stiffness with 1/θ, through a reset part way."""
    rng = np.random.default_rng(7)
    one = StiffnessObserver(DiagonalStiffnessEstimator(K_PAPER, affine=affine), rate_hz=1000.0)
    three = StiffnessObserver(DiagonalStiffnessEstimator(K_PAPER, affine=affine), rate_hz=1000.0)
    moved = False
    for i in range(600):
        if i == 450:
            one.reset()
            three.reset()
        t = i * 1e-3
        factor = 1.0 if t < 0.2 else max(0.3, 1.0 - 3.5 * (t - 0.2))
        wrench = AMPLITUDE * np.sin(2 * np.pi * 3.0 * t + np.arange(6)) + rng.normal(0, 3.0, 6)
        deformation = wrench / (factor * K_PAPER) + rng.normal(0, 50e-9, 6)
        one.update(wrench, deformation)
        _parts_update(three, wrench, deformation)
        assert np.array_equal(one.stiffness, three.stiffness)
        assert np.array_equal(one.compliance_matrix(), np.diag(three._compliance))
        assert np.array_equal(one.compliance_matrix_now(), np.diag(three._compliance))
        assert np.array_equal(one.estimator._state, three.estimator._state)
        assert np.array_equal(one._filter.z, three._filter.z)
        assert np.array_equal(one.stiffness, 1.0 / one.estimator.compliance)
        assert np.array_equal(one.stiffness_now(), one.stiffness)  # the row's: no copy
        moved = moved or not np.allclose(one.stiffness, K_PAPER, rtol=0.1)
    assert moved  # the estimate followed the softening: the comparison saw a moving state


def test_the_kept_stiffness_is_a_copy_and_follows_a_reset() -> None:
    est = DiagonalStiffnessEstimator(K_PAPER)
    est.update(AMPLITUDE, AMPLITUDE / (2 * K_PAPER))
    k = est.stiffness
    k[:] = 0.0  # the caller's copy
    assert np.array_equal(est.stiffness, 1.0 / est.compliance)
    est.reset()
    np.testing.assert_array_equal(est.stiffness, 1.0 / (1.0 / K_PAPER))
    est._k = None  # a checkpoint from before it was kept
    assert np.array_equal(est.stiffness, 1.0 / est.compliance)
    est.update(AMPLITUDE, AMPLITUDE / (2 * K_PAPER))
    assert np.array_equal(est.stiffness, 1.0 / est.compliance)


def test_the_compliance_matrix_follows_the_smoothed_compliance_with_unloading() -> None:
    """With the unloading stiffness (three calls, not the one) the kept K̂_e⁻¹ follows too; a
    caller's copy does not reach it."""
    est = DiagonalStiffnessEstimator(K_PAPER)
    obs = StiffnessObserver(est, rate_hz=1000.0, unloading=UnloadingStiffness(K_PAPER))
    for i in range(300):
        wrench = AMPLITUDE * np.sin(2 * np.pi * 3.0 * i * 1e-3 + np.arange(6))
        obs.update(wrench, wrench / (0.5 * K_PAPER))
        matrix = obs.compliance_matrix()
        assert np.array_equal(matrix, np.diag(obs._compliance))
        assert np.array_equal(obs.stiffness_now(), obs.stiffness)
        matrix[0, 0] = -1.0
    assert obs.compliance_matrix()[0, 0] == obs._compliance[0] > 1.0 / K_PAPER[0]
