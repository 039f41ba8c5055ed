"""Online stiffness estimation (engine/stiffness/) on synthetic 1 kHz data.

Specimen: the paper's stiffness, 2e8 N/m on x, y, z and 2e4 N·m/rad on rx, ry, rz. Loads: sines
and triangles at 2.5–3 Hz with amplitudes 10 kN (x, y), 20 kN (z) and 200 N·m (moments), so the
elastic deformation amplitudes are 50 µm, 100 µm and 10 mrad.

Noise, Gaussian and white, stated once: wrench σ 3 N / 0.05 N·m (FORCE_NOISE); deformation σ 50 nm
/ 1 µrad (DEFORMATION_NOISE), i.e. 1e-3 and 1e-4 of the deformation amplitudes — ten times the
5 nm a good encoder-based state estimator gives on translation, to leave a margin. Each test fixes
its random seed, so every figure below is deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from engine.errors import ConfigError
from engine.stiffness import CoupledStiffnessEstimator, DiagonalStiffnessEstimator

Array = NDArray[np.float64]
Wave = Callable[[Array], Array]

FS_HZ = 1000.0
K_PAPER = np.array([2e8, 2e8, 2e8, 2e4, 2e4, 2e4])  # N/m, N·m/rad
AMPLITUDE = np.array([10e3, 10e3, 20e3, 200.0, 200.0, 200.0])  # N, N·m
FREQ_HZ = np.array([3.0, 2.5, 3.0, 2.5, 3.0, 2.5])
FORCE_NOISE = np.array([3.0, 3.0, 3.0, 0.05, 0.05, 0.05])  # N, N·m
DEFORMATION_NOISE = np.array([50e-9, 50e-9, 50e-9, 1e-6, 1e-6, 1e-6])  # m, rad


# -- signals and runners ------------------------------------------------------------------------
def time_s(duration_s: float) -> Array:
    return np.arange(round(duration_s * FS_HZ)) / FS_HZ


def sine(t: Array, freq: Array = FREQ_HZ, phase: Array | float = 0.0) -> Array:
    """(n, 6) wrench: sines that start at zero, like a test's load onset."""
    return AMPLITUDE * np.sin(2 * np.pi * freq * t[:, None] + phase)


def triangle(t: Array, freq: Array = FREQ_HZ) -> Array:
    """(n, 6) wrench: triangles that start at zero, rising."""
    return AMPLITUDE * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * freq * t[:, None]))


def measure(
    force: Array,
    compliance: Array,
    rng: np.random.Generator,
    *,
    offset: Array | float = 0.0,
    deformation_noise: Array = DEFORMATION_NOISE,
) -> tuple[Array, Array]:
    """Noisy (wrench, deformation) for δ = θ(t) F + offset; compliance is (6,) or (n, 6)."""
    deformation = compliance * force + offset
    return (
        force + rng.normal(size=force.shape) * FORCE_NOISE,
        deformation + rng.normal(size=force.shape) * deformation_noise,
    )


def run(est: DiagonalStiffnessEstimator, force: Array, deformation: Array) -> Array:
    """The estimated stiffness after every tick, (n, 6)."""
    out = np.empty_like(force)
    for k in range(len(force)):
        est.update(force[k], deformation[k])
        out[k] = est.stiffness
    return out


def paper_rls(force: Array, deformation: Array, theta0: Array, p0: float, lam: float) -> Array:
    """Eqs. (14)–(16) exactly as printed: δ(k) paired with F(k−1), no gate, no bound."""
    theta, p, f_prev = theta0.copy(), np.full(6, p0), np.zeros(6)
    out = np.empty_like(force)
    for k in range(len(force)):
        gain = p * f_prev / (lam + p * f_prev**2)  # eq. (16)
        theta = theta + gain * (deformation[k] - f_prev * theta)  # eq. (14)
        p = (1 - gain * f_prev) * p / lam  # eq. (15)
        f_prev = force[k]
        out[k] = 1 / theta
    return out


def rel_error(estimate: Array, truth: Array) -> Array:
    return np.abs(estimate / truth - 1)


def settle_index(err: Array, tol: float) -> Array:
    """Per DOF, the first sample from which the error stays below ``tol`` (len if never)."""
    bad = err >= tol
    last_bad = np.where(bad.any(axis=0), len(err) - 1 - np.argmax(bad[::-1], axis=0), -1)
    return last_bad + 1


# -- DiagonalStiffnessEstimator ---------------------------------------------------------------
@pytest.mark.parametrize("factor", [5.0, 0.2], ids=["guess-5x-stiff", "guess-5x-soft"])
@pytest.mark.parametrize("wave", [sine, triangle], ids=["sine", "triangle"])
def test_converges_within_50ms_of_load_onset(factor: float, wave: Wave) -> None:
    rng = np.random.default_rng(1)
    t = time_s(1.0)
    f, d = measure(wave(t), 1 / K_PAPER, rng)
    err = rel_error(run(DiagonalStiffnessEstimator(K_PAPER * factor), f, d), K_PAPER)
    settled_ms = settle_index(err, 0.02) / FS_HZ * 1e3
    # Measured: 1–5 ms (a few samples once |F| clears the 50 N / 1 N·m floor), then ≤ 0.03 %.
    # The requirement (and the paper's figure) is 50 ms.
    assert np.all(settled_ms <= 15.0), settled_ms
    assert err[50:].max() < 0.005


@pytest.mark.parametrize("wave", [sine, triangle], ids=["sine", "triangle"])
def test_error_below_2pct_while_loaded_and_paper_rls_fluctuates_more(wave: Wave) -> None:
    rng = np.random.default_rng(2)
    t = time_s(2.0)
    force = wave(t)
    f, d = measure(force, 1 / K_PAPER, rng)
    ours = rel_error(run(DiagonalStiffnessEstimator(K_PAPER * 5), f, d), K_PAPER)
    paper = rel_error(paper_rls(f, d, 1 / (K_PAPER * 5), 1 / 50.0**2, 0.98), K_PAPER)
    steady = t >= 0.2
    loaded = (np.abs(force) > 0.1 * AMPLITUDE) & steady[:, None]
    near_zero = (np.abs(force) <= 0.1 * AMPLITUDE) & steady[:, None]
    # While |F| > 10 % of amplitude: measured ≤ 0.033 %; the requirement is 2 %.
    assert ours[loaded].max() < 0.005
    # Near zero crossings: ours ≤ 0.02 %, the paper's recursion ~1.05 % (its F(k−1)/δ(k)
    # pairing): measured ratios 58–76 on the maximum, 180–195 on the RMS.
    assert ours[near_zero].max() < 0.002
    assert paper[near_zero].max() > 20 * ours[near_zero].max()
    rms = float(np.sqrt(np.mean(ours[near_zero] ** 2)))
    assert float(np.sqrt(np.mean(paper[near_zero] ** 2))) > 60 * rms


def test_gate_keeps_slow_zero_crossings_quiet_where_ungated_rls_wanders() -> None:
    # A 0.1 Hz sine (a low-cycle-fatigue rate) spends ~160 samples below 5 % of amplitude per
    # crossing, three memories of λ = 0.98: an ungated RLS forgets its informative samples there.
    # Deformation noise 1 µm / 10 µrad (2e-2 and 1e-3 of amplitude) makes the effect visible.
    rng = np.random.default_rng(3)
    t = time_s(12.0)
    force = sine(t, freq=np.full(6, 0.1))
    noise = DEFORMATION_NOISE * np.array([20, 20, 20, 10, 10, 10])
    f, d = measure(force, 1 / K_PAPER, rng, deformation_noise=noise)
    gated = rel_error(run(DiagonalStiffnessEstimator(K_PAPER), f, d), K_PAPER)
    ungated_est = DiagonalStiffnessEstimator(
        K_PAPER,
        min_force=1e-9,
        min_force_ratio=0.0,
        weighted_forgetting=False,
        p0=1 / np.array([50.0, 50, 50, 1, 1, 1]) ** 2,
        change_threshold=None,
    )
    ungated = rel_error(run(ungated_est, f, d), K_PAPER)
    window = (t >= 2.0) & (t < 12.0)
    near_zero = (np.abs(force) < 0.2 * AMPLITUDE) & window[:, None]
    # Measured near zero: 0.67 % with the defaults (gate + weighted forgetting), 5.3 % with the
    # gate alone, 8.6 % for the ungated paper-style RLS: a ratio of ~13.
    assert gated[near_zero].max() < 0.015
    assert ungated[near_zero].max() > 6 * gated[near_zero].max()


def test_tracks_stiffness_ramp_to_10pct_within_100ms_of_its_end() -> None:
    # The paper's case 5.2: the stiffness falls linearly to 10 % between 0.7 s and 0.8 s.
    rng = np.random.default_rng(4)
    t = time_s(1.2)
    k = K_PAPER * np.interp(t, [0.0, 0.7, 0.8, 2.0], [1.0, 1.0, 0.1, 0.1])[:, None]
    phase = np.array([0.0, 0.0, 0.5, 0.5, 1.0, 1.5])  # crossings at different ramp phases
    force = sine(t, phase=phase)
    f, d = measure(force, 1 / k, rng)
    est = DiagonalStiffnessEstimator(K_PAPER)
    err = np.empty_like(force)
    alarms = np.zeros(len(t), dtype=int)
    for i in range(len(t)):
        est.update(f[i], d[i])
        err[i] = rel_error(est.stiffness, k[i])
        alarms[i] = est.change_detected.sum()
    # The detector stays quiet at constant stiffness and fires during the ramp.
    assert alarms[round(0.2 * FS_HZ) : round(0.7 * FS_HZ)].sum() == 0
    assert alarms[round(0.7 * FS_HZ) : round(0.9 * FS_HZ)].sum() > 50
    after = t >= 0.9
    # Measured: within 5 % 13–59 ms after the ramp ends, ≤ 0.4 % from 0.9 s on.
    assert np.all(settle_index(err, 0.05) <= round(0.9 * FS_HZ))
    assert err[after].max() < 0.01
    # The paper's constant λ = 0.98 (no detector, no weighting) needs ~150 informative samples
    # to forget a tenfold change: measured 86–162 ms, and still 16.5 % off at 0.9 s on x.
    paper_lambda = DiagonalStiffnessEstimator(
        K_PAPER, change_threshold=None, weighted_forgetting=False
    )
    err_const = rel_error(run(paper_lambda, f, d), k)
    assert err_const[round(0.9 * FS_HZ)].max() > 0.1


def test_frozen_dof_keeps_value_and_covariance_then_recovers() -> None:
    rng = np.random.default_rng(5)
    t = time_s(4.0)
    force = sine(t)
    hold = (t >= 0.5) & (t < 3.0)
    frozen = np.array([2, 5])  # Fz and Mz unloaded for 2.5 s; the other DOFs keep cycling
    force[np.ix_(hold, frozen)] = 0.0
    # The specimen is damaged during the hold: Fz and Mz come back 30 % softer.
    k = np.tile(K_PAPER, (len(t), 1))
    k[np.ix_(t >= 1.0, frozen)] *= 0.7
    f, d = measure(force, 1 / k, rng)
    est = DiagonalStiffnessEstimator(K_PAPER)
    p_max = 1 / np.array([50.0, 50, 50, 1, 1, 1]) ** 2  # the default p0 = p_max = 1/min_force²
    start = round(0.6 * FS_HZ)  # 100 ms into the hold
    stiff = np.empty_like(force)
    covs = np.empty_like(force)
    for i in range(len(t)):
        est.update(f[i], d[i])
        stiff[i], covs[i] = est.stiffness, est.covariance
        if start <= i < round(3.0 * FS_HZ):
            assert not est.updated[frozen].any()
    held = slice(start, round(3.0 * FS_HZ))
    assert np.all(stiff[held, :][:, frozen] == stiff[start, frozen])  # bit-for-bit unchanged
    assert np.all(covs[held, :][:, frozen] == covs[start, frozen])
    assert np.all(covs <= p_max)
    # Frozen at the pre-damage value, which it still holds to 0.5 %.
    assert rel_error(stiff[held, :][:, frozen], K_PAPER[frozen]).max() < 0.005
    err = rel_error(stiff, k)
    # On resumption the change detector sees a 43 % compliance error and shortens the memory.
    # Measured: within 5 % after 48–51 ms, 2 % after 55–58 ms, ≤ 0.16 % from 100 ms on.
    resumed = err[round(3.0 * FS_HZ) :, frozen]
    assert np.all(settle_index(resumed, 0.05) <= 80)
    assert resumed[100:].max() < 0.005
    # The loaded DOFs never noticed.
    assert err[round(0.2 * FS_HZ) :, [0, 1, 3, 4]].max() < 0.005


@pytest.mark.parametrize("at_s", [0.002, 0.3], ids=["at-onset", "mid-run"])
def test_isolated_wrench_spike_neither_blinds_the_gate_nor_sticks(at_s: float) -> None:
    # Three samples of a 20× wrench glitch (a start-up transient of the wrench estimate); the
    # deformation is unaffected. A plain running peak would jump to 21× the amplitude, and the
    # relative gate would then freeze every DOF for seconds at a corrupted value. The
    # slew-limited peak and the change detector recover instead.
    rng = np.random.default_rng(13)
    t = time_s(1.0)
    force = sine(t)
    f, d = measure(force, 1 / K_PAPER, rng)
    i = round(at_s * FS_HZ)
    f[i : i + 3] += 20 * AMPLITUDE
    err = rel_error(run(DiagonalStiffnessEstimator(K_PAPER), f, d), K_PAPER)
    # Measured: back within 2 % 84–85 ms (onset) and 108–145 ms (mid-run) after the glitch.
    assert np.all(settle_index(err[i:], 0.02) <= 200)
    assert err[i + 200 :].max() < 0.005


def test_covariance_bound_holds_without_the_gate() -> None:
    # With the gate disabled, λ = 0.98 on pure-noise samples would inflate P by 1/λ per tick
    # until the noise itself informs it; the bound caps it, and the estimate stays near θ0.
    rng = np.random.default_rng(6)
    t = time_s(3.0)
    force = sine(t)
    force[t < 2.0] = 0.0  # 2 s of nothing, then load
    f, d = measure(force, 1 / K_PAPER, rng)
    p_max = 1e-6
    est = DiagonalStiffnessEstimator(
        K_PAPER, min_force=1e-9, min_force_ratio=0.0, p0=p_max, change_threshold=None
    )
    worst = 0.0
    for i in range(len(t)):
        est.update(f[i], d[i])
        worst = max(worst, float(est.covariance.max()))
        assert np.all(np.isfinite(est.stiffness)) and np.all(est.stiffness > 0)
    assert worst <= p_max
    assert rel_error(est.stiffness, K_PAPER).max() < 0.005


def test_affine_mode_removes_plastic_offset_bias() -> None:
    rng = np.random.default_rng(7)
    t = time_s(2.0)
    force = sine(t)
    # A permanent set of 20 % of the elastic amplitude: 10 µm / 20 µm / 2 mrad.
    offset = 0.2 * AMPLITUDE / K_PAPER
    f, d = measure(force, 1 / K_PAPER, rng, offset=offset)
    steady = (t >= 0.5)[:, None] & (np.abs(force) > 0.1 * AMPLITUDE)
    secant = rel_error(run(DiagonalStiffnessEstimator(K_PAPER), f, d), K_PAPER)
    tangent_est = DiagonalStiffnessEstimator(K_PAPER, affine=True)
    tangent = rel_error(run(tangent_est, f, d), K_PAPER)
    # Measured: the secant model is off by 29–31 % on average and up to 94 %; the affine one
    # by ≤ 0.04 %, with the offset itself within 0.07 %.
    assert secant[steady].mean() > 0.2
    assert tangent[steady].max() < 0.005
    np.testing.assert_allclose(tangent_est.offset, offset, rtol=0.01)


def test_affine_mode_matches_secant_on_a_linear_specimen() -> None:
    rng = np.random.default_rng(8)
    t = time_s(1.0)
    f, d = measure(sine(t), 1 / K_PAPER, rng)
    est = DiagonalStiffnessEstimator(K_PAPER * 5, affine=True)
    err = rel_error(run(est, f, d), K_PAPER)
    assert err[100:].max() < 0.01
    assert np.all(np.abs(est.offset) < 0.01 * AMPLITUDE / K_PAPER)


def test_stiffness_stays_positive_for_nonsense_data() -> None:
    # A sign error upstream (δ = −F/k) drives θ negative: the clamp keeps it at θ0 / 1000.
    rng = np.random.default_rng(9)
    t = time_s(0.5)
    force = sine(t)
    f, d = measure(force, -1 / K_PAPER, rng)
    est = DiagonalStiffnessEstimator(K_PAPER)
    run(est, f, d)
    np.testing.assert_allclose(est.stiffness, K_PAPER * 1e3)
    assert np.all(np.isfinite(est.compliance_matrix()))


def test_non_finite_inputs_freeze_only_those_dofs() -> None:
    est = DiagonalStiffnessEstimator(K_PAPER)
    f = AMPLITUDE * 0.5
    est.update(f, f / K_PAPER / 2)  # the specimen looks twice as soft
    before = est.compliance
    bad_f = f.copy()
    bad_f[0], bad_f[3] = np.nan, np.inf
    bad_d = f / K_PAPER / 2
    bad_d[1] = np.nan
    est.update(bad_f, bad_d)
    assert est.updated.tolist() == [False, False, True, False, True, True]
    after = est.compliance
    assert np.array_equal(after[[0, 1, 3]], before[[0, 1, 3]])
    assert np.all(np.isfinite(after)) and np.all(np.isfinite(est.covariance))


def test_api_shapes_reset_and_validation() -> None:
    est = DiagonalStiffnessEstimator(K_PAPER)
    np.testing.assert_allclose(est.compliance_matrix(), np.diag(1 / K_PAPER))
    est.update(AMPLITUDE, AMPLITUDE / (2 * K_PAPER))
    assert est.updated.all()
    assert not np.allclose(est.stiffness, K_PAPER)
    est.reset()
    np.testing.assert_allclose(est.stiffness, K_PAPER)
    np.testing.assert_allclose(est.covariance, 1 / np.array([50.0, 50, 50, 1, 1, 1]) ** 2)
    with pytest.raises(ValueError, match="shape"):
        est.update(np.zeros(5), np.zeros(6))
    bad_options: list[dict[str, Any]] = [
        {"forgetting": 1.5},
        {"min_force": 0.0},
        {"min_force_ratio": 1.0},
        {"p0": -1.0},
        {"change_threshold": 0.0},
        {"bound_ratio": 1.0},
    ]
    for bad in bad_options:
        with pytest.raises(ConfigError):
            DiagonalStiffnessEstimator(K_PAPER, **bad)
    with pytest.raises(ConfigError):
        DiagonalStiffnessEstimator(-K_PAPER)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.lists(st.floats(-1e7, 1e7), min_size=6, max_size=6),
            st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
        ),
        min_size=1,
        max_size=30,
    ),
    st.booleans(),
)
def test_property_any_finite_data_gives_positive_finite_stiffness(
    samples: list[tuple[list[float], list[float]]], affine: bool
) -> None:
    est = DiagonalStiffnessEstimator(K_PAPER, affine=affine)
    for f, d in samples:
        est.update(np.array(f), np.array(d))
        k = est.stiffness
        assert np.all(np.isfinite(k)) and np.all(k > 0)
        assert np.all(est.covariance <= 1 / np.array([50.0, 50, 50, 1, 1, 1]) ** 2 * (1 + 1e-12))
        assert np.all(np.isfinite(est.covariance)) and np.all(est.covariance >= 0)


# -- CoupledStiffnessEstimator -----------------------------------------------------------------
def coupled_stiffness() -> Array:
    """A symmetric PD 6×6 with the paper's diagonal and correlation coefficients up to 0.3."""
    corr = np.eye(6)
    for (i, j), v in {(0, 4): -0.3, (1, 3): 0.3, (2, 5): 0.15, (0, 1): 0.1, (3, 4): 0.1}.items():
        corr[i, j] = corr[j, i] = v
    s = np.sqrt(K_PAPER)
    return corr * np.outer(s, s)


def scaled_error(estimate: Array, truth: Array, diag: Array) -> float:
    """max |ΔM_ij| / sqrt(M_ii M_jj) with the true diagonal: unit-free, 1 = 100 %."""
    n = 1 / np.sqrt(diag)
    return float(np.max(np.abs((estimate - truth) * np.outer(n, n))))


RICH_FREQ_HZ = np.array([2.5, 2.8, 3.0, 3.3, 3.7, 4.1])
RICH_PHASE = np.arange(6.0)


def test_coupled_recovers_full_symmetric_matrix() -> None:
    rng = np.random.default_rng(10)
    k_true = coupled_stiffness()
    c_true = np.asarray(np.linalg.inv(k_true), dtype=np.float64)
    t = time_s(2.0)
    force = sine(t, freq=RICH_FREQ_HZ, phase=RICH_PHASE)
    f = force + rng.normal(size=force.shape) * FORCE_NOISE
    d = force @ c_true.T + rng.normal(size=force.shape) * DEFORMATION_NOISE
    est = CoupledStiffnessEstimator(K_PAPER)  # the prior knows nothing of the coupling
    # Measured scaled error of C: 12 % at 0.25 s (six 2.5–4.1 Hz sines are not yet separable),
    # 0.10 % at 0.5 s, 0.02 % from 1 s on; K alike. Tolerance 0.5 % from 0.5 s.
    for i in range(len(t)):
        est.update(f[i], d[i])
        if i + 1 in (500, 1000):
            assert scaled_error(est.raw_compliance(), c_true, np.diag(c_true)) < 0.005
    assert scaled_error(est.raw_compliance(), c_true, np.diag(c_true)) < 0.005
    k_est = est.stiffness_matrix()
    assert scaled_error(k_est, k_true, np.diag(k_true)) < 0.005
    np.testing.assert_array_equal(k_est, k_est.T)
    assert np.linalg.eigvalsh(k_est)[0] > 0
    # compliance_matrix() is the inverse of stiffness_matrix().
    np.testing.assert_allclose(
        est.compliance_matrix() @ k_est, np.eye(6), atol=1e-9 * np.linalg.cond(k_est)
    )


def test_coupled_three_excited_dofs_keep_the_prior_elsewhere() -> None:
    rng = np.random.default_rng(11)
    k_true = coupled_stiffness()
    c_true = np.asarray(np.linalg.inv(k_true), dtype=np.float64)
    t = time_s(2.0)
    force = sine(t, freq=RICH_FREQ_HZ, phase=RICH_PHASE)
    unexcited = [2, 3, 4]
    excited = [0, 1, 5]
    force[:, unexcited] = 0.0
    f = force + rng.normal(size=force.shape) * FORCE_NOISE
    d = force @ c_true.T + rng.normal(size=force.shape) * DEFORMATION_NOISE
    est = CoupledStiffnessEstimator(K_PAPER)
    prior = np.diag(1 / K_PAPER)
    for i in range(len(t)):
        est.update(f[i], d[i])
        assert not est.updated[unexcited].any()
    c_est = est.raw_compliance()
    p = est.covariance
    assert np.all(np.isfinite(c_est)) and np.all(np.isfinite(p))
    # Unexcited columns (and their covariance) are untouched, bit for bit.
    np.testing.assert_array_equal(c_est[:, unexcited], prior[:, unexcited])
    np.testing.assert_array_equal(p[np.ix_(unexcited, unexcited)], np.eye(3))
    np.testing.assert_array_equal(p[np.ix_(unexcited, excited)], 0.0)
    # Excited columns are identified (all six rows: the coupling into unloaded axes too).
    n = 1 / np.sqrt(np.diag(c_true))
    col_err = np.abs((c_est - c_true) * np.outer(n, n))[:, excited]
    assert col_err.max() < 0.005  # measured 0.02 %
    k_est = est.stiffness_matrix()
    assert np.all(np.isfinite(k_est))
    assert np.linalg.eigvalsh(k_est / np.outer(np.sqrt(K_PAPER), np.sqrt(K_PAPER)))[0] > 0.3


def test_coupled_stiffness_matrix_is_pd_even_for_nonsense_data() -> None:
    rng = np.random.default_rng(12)
    t = time_s(0.5)
    force = sine(t, freq=RICH_FREQ_HZ, phase=RICH_PHASE)
    f = force + rng.normal(size=force.shape) * FORCE_NOISE
    d = -force / K_PAPER  # negative compliance
    est = CoupledStiffnessEstimator(K_PAPER)
    for i in range(len(t)):
        est.update(f[i], d[i])
    k_est = est.stiffness_matrix()
    vals = np.linalg.eigvalsh(k_est / np.outer(np.sqrt(K_PAPER), np.sqrt(K_PAPER)))
    assert np.all(np.isfinite(k_est)) and vals[0] > 0 and vals[-1] <= 1e3 * (1 + 1e-9)
    assert math.isfinite(float(np.trace(est.compliance_matrix())))


def test_coupled_accepts_a_matrix_prior_and_validates() -> None:
    k = coupled_stiffness()
    est = CoupledStiffnessEstimator(k)
    np.testing.assert_allclose(est.stiffness_matrix(), k, rtol=1e-9, atol=1e-9 * k.max())
    est.update(AMPLITUDE, AMPLITUDE / K_PAPER)
    est.reset()
    np.testing.assert_allclose(est.raw_compliance(), np.linalg.inv(k), rtol=1e-12, atol=1e-20)
    with pytest.raises(ConfigError):
        CoupledStiffnessEstimator(-k)
    with pytest.raises(ConfigError):
        CoupledStiffnessEstimator(np.ones((5, 5)))
    with pytest.raises(ValueError, match="shape"):
        est.update(np.zeros(6), np.zeros(7))
