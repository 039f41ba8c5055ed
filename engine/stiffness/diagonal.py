"""The paper's per-DOF forgetting-factor RLS on compliance (eqs. 13–16), improved."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from ..units import N_DOF
from .common import (
    DEFAULT_BOUND_RATIO,
    DEFAULT_CHANGE_FORGETTING,
    DEFAULT_CHANGE_THRESHOLD,
    DEFAULT_MIN_FORCE,
    DEFAULT_MIN_FORCE_RATIO,
    DEFAULT_PEAK_DECAY,
    DETECTOR_DECAY,
    GATE_F2,
    GATE_PEAK2,
    GATE_WEIGHT,
    SHAPE,
    InformationGate,
    check_forgetting,
    gate_step,
    positive6,
)

Array = NDArray[np.float64]

# The compiled step's arguments after the force and deformation: gate buffer and mask, state,
# constants, change flags, the weighted / detect / affine switches, the stiffness 1/θ (out).
StepArguments = tuple[
    Array, NDArray[np.bool_], Array, Array, NDArray[np.bool_], bool, bool, bool, Array
]

# Rows of the estimator's state array and of its constants (one argument each for the kernel).
THETA, OFFSET, P11, P12, P22, DET_FE, DET_F2 = range(7)
RATE, BOOST, THRESHOLD, DETECTOR, THETA_LO, THETA_HI, P_MAX, OFFSET_SCALE = range(8)


@njit(cache=True)
def rls_step(  # noqa: PLR0917 - numba kernels take positional arguments
    force: Array,
    deformation: Array,
    gate: Array,
    mask: NDArray[np.bool_],
    state: Array,
    const: Array,
    changed: NDArray[np.bool_],
    weighted: bool,
    detect: bool,
    affine: bool,
    stiffness: Array,
) -> None:
    """One step of the six scalar estimators (see the class notes), DOF by DOF, and the
    stiffness 1/θ after it into ``stiffness`` (what the row records: one division per DOF here
    instead of a numpy call each time it is read).

    The arithmetic is the vectorised form's, operation by operation, so the results match it.
    """
    for i in range(force.shape[0]):
        f, d = force[i], deformation[i]
        if not (math.isfinite(f) and math.isfinite(d)):
            f, d = 0.0, 0.0  # a non-finite DOF is zeroed, so the gate freezes it
        theta = state[THETA, i]
        err = d - theta * f  # e = δ(k) − θ(k−1) F(k), eq. (14) with same-tick F
        m = gate_step(i, f, gate, mask)
        mf = gate[GATE_WEIGHT, i]
        # A frozen DOF gets a zero regressor and λ = 1: the step is then the identity.
        w = f * mf
        w2 = gate[GATE_F2, i] * mf
        if affine:
            err -= state[OFFSET, i] * const[OFFSET_SCALE, i]  # e = δ − θF − c
        pk2 = gate[GATE_PEAK2, i]  # ≥ min_force² > 0
        # The share of a full forgetting step: F²/F_peak² (≤ 1, the peak may lag) or 1.
        share = min(w2 / pk2, 1.0) if weighted else mf
        rate = share * const[RATE, i]  # 1 − λ
        if detect:
            # Change detector: |Σ μ^j F e| > threshold · θ (F_peak² + Σ μ^j F²).
            det_fe = state[DET_FE, i] * const[DETECTOR, i] + w * err
            det_f2 = state[DET_F2, i] * const[DETECTOR, i] + w2
            state[DET_FE, i], state[DET_F2, i] = det_fe, det_f2
            change = m and abs(det_fe) > (pk2 + det_f2) * theta * const[THRESHOLD, i]
            changed[i] = change
            rate += const[BOOST, i] if change else 0.0  # unweighted: tracks a change fast
        lam = 1.0 - rate  # λ, 1 where frozen
        if affine:
            # Regressor φ = [F, s], parameters [θ, b], covariance [[p11, p12], [p12, p22]].
            p11, p12, p22 = state[P11, i], state[P12, i], state[P22, i]
            u = const[OFFSET_SCALE, i] * mf
            g1 = p11 * w + p12 * u  # (P φ)_1
            g2 = p12 * w + p22 * u  # (P φ)_2
            den = w * g1 + u * g2 + lam  # λ + φᵀ P φ
            # P ← (P − P φ φᵀ P / den) / λ
            p11 = (p11 - g1 * g1 / den) / lam
            p12 = (p12 - g1 * g2 / den) / lam
            p22 = (p22 - g2 * g2 / den) / lam
            e = err / den
            theta += g1 * e
            state[OFFSET, i] += g2 * e
            # Bound the largest eigenvalue of P by p_max (scaling keeps P positive definite).
            half_diff = (p11 - p22) * 0.5
            top = math.sqrt(half_diff * half_diff + p12 * p12) + (p11 + p22) * 0.5
            scale = min(const[P_MAX, i] / top, 1.0)
            state[P11, i], state[P12, i], state[P22, i] = p11 * scale, p12 * scale, p22 * scale
        else:
            # Secant model, eqs. (14)–(16) with same-tick F.
            p = state[P11, i]
            den = p * w2 + lam  # λ + P F²
            theta += p * w / den * err  # eq. (16) K = P F / (λ + P F²), eq. (14) θ += K e
            state[P11, i] = min(p / den, const[P_MAX, i])  # eq. (15): P / (λ + P F²), bounded
        theta = min(max(theta, const[THETA_LO, i]), const[THETA_HI, i])
        state[THETA, i] = theta
        stiffness[i] = 1.0 / theta


class DiagonalStiffnessEstimator:
    """Six scalar forgetting-factor RLS estimators of compliance, one per DOF (eqs. 13–16).

    Model (eq. 13) per DOF i, secant through the origin: δ_i(k) = θ_i F_i(k) + e_i(k), or with
    ``affine=True`` the tangent model δ_i = θ_i F_i + c_i, whose offset c_i absorbs a plastic
    (permanent) deformation that would otherwise bias the secant compliance.

    Improvements over the paper, which reports estimates that fluctuate as the force nears zero:

    * Same-tick samples. Eq. (14) forms the prediction error as δ(k) − F(k−1) θ(k−1), pairing the
      deformation of tick k with the force of tick k−1: its equation error θ ΔF biases the estimate
      by ~(1 − λ)/2 · (F²(k) / mean F² − 1), about −1 % at a zero crossing. Here the error is
      δ(k) − F(k) θ(k−1), and eqs. (15)–(16) use F(k).
    * Information gate: a DOF whose |F_i| is below max(min_force_i, min_force_ratio · running peak)
      is frozen — no forgetting, θ_i and P_i unchanged — so P cannot wind up through a zero
      crossing or a long unloaded hold.
    * Information-weighted forgetting (``weighted_forgetting=True``, the default): a sample at
      force F forgets the fraction (1 − λ) F²/F_peak² of the information instead of (1 − λ), so
      the information held tends to F_peak²/(1 − λ) — 50 samples at the peak force for λ = 0.98 —
      however long the force stays low. It is the scalar form of the constant-trace idea
      (forget as much information as arrives; Goodwin & Sin, "Adaptive Filtering, Prediction and
      Control", 1984) with the running peak as the reference, and the gate made continuous: a
      slow (0.1 Hz) zero crossing no longer forgets its informative samples. On a 2.5–3 Hz sine
      the memory is ~100 samples, so tracking a change relies on the detector below.
      ``False`` gives the paper's λ per informative sample.
    * Change detection: a short (~5 informative samples) F²-weighted mean of the a-priori error,
      relative to the predicted deformation, estimates the relative compliance error. While it
      exceeds ``change_threshold`` the DOF forgets with ``change_forgetting`` in addition (a
      variable forgetting factor, in the spirit of Fortescue, Kershenbaum & Ydstie, Automatica
      17(6), 1981, but driven by a relative error so that it needs no noise level). A specimen
      softening to 10 % is tracked within ~30 samples instead of ~150; a false alarm costs one
      sample at the shorter memory.
    * Covariance bound P_i ≤ p_max_i (with the gate this is automatic, since an update with
      |F| ≥ floor gives P < 1/F² ≤ 1/floor²; the bound protects a gate set to zero).
    * Compliance clamped to [θ0 / bound_ratio, θ0 · bound_ratio], so the stiffness 1/θ is always
      finite and positive.

    The default prior covariance p0 = 1/min_force² is worth one sample at the information floor,
    against ~F² per loaded sample: a 5× wrong initial guess is forgotten within a few samples of
    load onset.
    """

    _k: Array | None = None  # 1/θ; checkpoints from before it was kept: made when first read

    def __init__(
        self,
        initial_stiffness: ArrayLike,
        *,
        forgetting: float = 0.98,
        min_force: ArrayLike = DEFAULT_MIN_FORCE,
        min_force_ratio: float = DEFAULT_MIN_FORCE_RATIO,
        peak_decay: float = DEFAULT_PEAK_DECAY,
        weighted_forgetting: bool = True,
        affine: bool = False,
        p0: ArrayLike | None = None,
        p_max: ArrayLike | None = None,
        change_threshold: float | None = DEFAULT_CHANGE_THRESHOLD,
        change_forgetting: float = DEFAULT_CHANGE_FORGETTING,
        detector_decay: float = DETECTOR_DECAY,
        bound_ratio: float = DEFAULT_BOUND_RATIO,
    ) -> None:
        """Create the estimator.

        Args:
            initial_stiffness: nominal stiffness (6,) in N/m and N·m/rad; θ0 = 1 / stiffness.
            forgetting: λ of eqs. (15)–(16): ~1/(1 − λ) = 50 samples of memory for 0.98 (samples
                at the peak force if ``weighted_forgetting``, else informative samples).
            min_force: absolute floor of the information gate (6,) or scalar, in N and N·m.
            min_force_ratio: relative part of the gate, a fraction of the running peak |F_i|.
            peak_decay: per-sample decay of the running peak |F_i| (1 holds the peak forever).
            weighted_forgetting: forget in proportion to F²/F_peak² (see the class notes).
            affine: estimate an offset c_i as well as θ_i (tangent instead of secant compliance).
            p0: initial covariance of θ_i (6,) or scalar, in N^-2; default 1 / min_force².
            p_max: covariance bound (6,) or scalar; default p0.
            change_threshold: relative compliance error taken as a change of the specimen;
                ``None`` disables the detector.
            change_forgetting: forgetting factor used while a change is detected.
            detector_decay: per-sample decay of the change detector's sums (its window).
            bound_ratio: θ is clamped to [θ0 / bound_ratio, θ0 · bound_ratio].

        Raises:
            ConfigError: a parameter is non-finite, non-positive or out of range.
        """
        k0 = positive6(initial_stiffness, "initial_stiffness")
        self._lambda = check_forgetting(forgetting)
        floor = positive6(min_force, "min_force")
        self._gate = InformationGate(floor, min_force_ratio, peak_decay)
        self._weighted = bool(weighted_forgetting)
        self._affine = bool(affine)
        self._theta0 = 1.0 / k0
        self._p0 = positive6(1.0 / floor**2 if p0 is None else p0, "p0")
        self._p_max = self._p0.copy() if p_max is None else positive6(p_max, "p_max")
        if bound_ratio <= 1.0:
            raise ConfigError(f"bound_ratio must exceed 1, got {bound_ratio}")
        self._theta_lo = self._theta0 / bound_ratio
        self._theta_hi = self._theta0 * bound_ratio
        if change_threshold is not None and not change_threshold > 0:
            raise ConfigError(f"change_threshold must be positive or None, got {change_threshold}")
        self._detect = change_threshold is not None
        lam_c = check_forgetting(change_forgetting)
        # Constants, one (6,) row each: the per-sample forgetting "rate" 1 − λ and its increase
        # while a change is detected, the detector's threshold and decay, the clamp and bounds.
        self._const = np.empty((8, N_DOF))
        c = self._const
        c[RATE] = 1.0 - self._lambda
        c[BOOST] = max(0.0, self._lambda - lam_c)
        c[THRESHOLD] = float(change_threshold or 0.0)
        if not 0.0 < detector_decay < 1.0:
            raise ConfigError(f"detector_decay must be in (0, 1), got {detector_decay}")
        c[DETECTOR] = detector_decay
        c[THETA_LO], c[THETA_HI], c[P_MAX] = self._theta_lo, self._theta_hi, self._p_max
        # The affine offset is estimated as c = b · s with the regressor s = min_force, so that both
        # parameters see regressors in newtons and one covariance bound p_max makes sense for both.
        c[OFFSET_SCALE] = floor
        self._offset_scale = c[OFFSET_SCALE]
        # State, one (6,) row each; the named attributes are views.
        self._state = np.zeros((7, N_DOF))
        self._theta = self._state[THETA]
        self._b = self._state[OFFSET]
        self._p11 = self._state[P11]  # Var(θ) (relative to the noise variance)
        self._p12 = self._state[P12]  # Cov(θ, b), affine only
        self._p22 = self._state[P22]  # Var(b), affine only
        self._det = self._state[DET_FE : DET_F2 + 1]  # detector sums [Σ μ^j F e, Σ μ^j F²]
        self._changed = np.zeros(N_DOF, dtype=bool)
        self.reset()

    def reset(self) -> None:
        """Back to the initial compliance θ0 and covariance p0, with the gate's peak cleared."""
        self._theta[:] = self._theta0
        self._b[:] = 0.0
        self._p11[:] = self._p0
        self._p12[:] = 0.0
        self._p22[:] = self._p0
        self._det[:] = 0.0
        self._changed[:] = False
        self._gate.reset()
        self._k = 1.0 / self._theta  # kept by each step from here on

    def update(self, force: ArrayLike, deformation: ArrayLike) -> None:
        """One RLS step with the same-tick wrench F_e(k) (6,) and deformation δ(k) (6,).

        DOFs that fail the information gate, or whose inputs are not finite, are left unchanged.

        Raises:
            ValueError: an input does not have shape (6,).
        """
        f = np.asarray(force, dtype=np.float64)
        d = np.asarray(deformation, dtype=np.float64)
        if f.shape != SHAPE or d.shape != SHAPE:
            raise ValueError(
                f"force and deformation must have shape (6,), got {f.shape}, {d.shape}"
            )
        # One compiled call, DOF by DOF (rls_step); ~1 µs against ~25 µs as numpy calls.
        rls_step(f, d, *self.step_arguments())

    def step_arguments(self) -> StepArguments:
        """The arguments of the compiled step after the force and deformation: for a caller
        that runs it inside its own kernel (:meth:`engine.observer.StiffnessObserver.update`)."""
        gate = self._gate
        return (
            gate.buffer,
            gate.mask,
            self._state,
            self._const,
            self._changed,
            self._weighted,
            self._detect,
            self._affine,
            self.stiffness_now(),
        )

    @property
    def compliance(self) -> Array:
        """Estimated compliance θ (6,), m/N and rad/(N·m); always within the clamp, positive."""
        return self._theta.copy()

    @property
    def stiffness(self) -> Array:
        """Estimated stiffness 1/θ (6,), N/m and N·m/rad; always finite and positive."""
        return self.stiffness_now().copy()

    def stiffness_now(self) -> Array:
        """:attr:`stiffness` without the copy: the estimator's own array, which its next step
        overwrites, for a reader that uses it at once (the recorder's row)."""
        if self._k is None:  # a checkpoint from before it was kept
            self._k = 1.0 / self._theta
        return self._k

    @property
    def offset(self) -> Array:
        """Estimated offset c (6,) of the affine model, m and rad (zeros in secant mode)."""
        return self._b * self._offset_scale

    @property
    def covariance(self) -> Array:
        """The covariance P of θ per DOF (6,), (N)^-2 (relative to the noise variance)."""
        return self._p11.copy()

    @property
    def updated(self) -> NDArray[np.bool_]:
        """Which DOFs passed the information gate (and so were updated) on the last call."""
        return self._gate.mask.copy()

    @property
    def change_detected(self) -> NDArray[np.bool_]:
        """Which DOFs used the short change memory on the last call."""
        return self._changed.copy()

    def compliance_matrix(self) -> Array:
        """diag(θ) (6, 6), the estimated K̂_e^-1 for the adaptive law (eq. 19)."""
        return np.diag(self._theta)
