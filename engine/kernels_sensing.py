"""Compiled kernels of the sensing side of a tick: sensor models, state estimator, observer.

The arithmetic of each is the numpy form's, operation by operation (elementwise parts are
bit-identical; the 6×6 solve and products agree to rounding). Conventions as in
:mod:`engine.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .kernels import FK_CONVERGED, biquad, displacement, forward_kinematics, solve_into
from .kernels_dynamics import platform_terms
from .stiffness.diagonal import THETA, rls_step

Array = NDArray[np.float64]


# -- sensor models (engine.machine) --------------------------------------------------------------
@njit(cache=True)
def load_cells(  # noqa: PLR0917 - numba kernels take positional arguments
    force: Array, offset: Array, noise: Array, quantum: float, limit: float, out: Array
) -> None:
    """Load-cell reading: (f + offset + noise) quantised to the ADC step, clipped to the range
    (round half to even as np.rint; NaN passes the clip as in np.clip)."""
    for i in range(force.shape[0]):
        v = np.rint((force[i] + offset[i] + noise[i]) / quantum) * quantum
        if v < -limit:  # noqa: PLR1730 - a NaN passes, as through np.clip
            v = -limit
        if v > limit:  # noqa: PLR1730 - a NaN passes, as through np.clip
            v = limit
        out[i] = v


@njit(cache=True)
def load_cell_block(  # noqa: PLR0917 - numba kernels take positional arguments
    forces: Array, offset: Array, noise: Array, quantum: float, limit: float, out: Array
) -> None:
    """:func:`load_cells` for each row of an oversampled block (N × 6), the same noise on every
    row (engine.machine.LoadCells.measure_oversampled)."""
    for j in range(forces.shape[0]):
        load_cells(forces[j], offset, noise, quantum, limit, out[j])


@njit(cache=True)
def encoders(nut: Array, nut_velocity: Array, quantum: float, pos: Array, vel: Array) -> None:
    """Encoder position to a count; the drive's velocity actual value to a count per second."""
    for i in range(nut.shape[0]):
        pos[i] = np.rint(nut[i] / quantum) * quantum
        vel[i] = np.rint(nut_velocity[i] / quantum) * quantum


@njit(cache=True)
def sensor_block(  # noqa: PLR0917 - numba kernels take positional arguments
    nut: Array,
    nut_velocity: Array,
    encoder_quantum: float,
    forces: Array,
    offset: Array,
    noise: Array,
    cell_quantum: float,
    limit: float,
    pos: Array,
    vel: Array,
    out: Array,
) -> None:
    """A simulated machine's reading in one call: :func:`encoders`, then :func:`load_cell_block`
    (engine.machine.SimMachine.read, the cells oversampled)."""
    encoders(nut, nut_velocity, encoder_quantum, pos, vel)
    load_cell_block(forces, offset, noise, cell_quantum, limit, out)


# -- state estimator (engine.estimator) ----------------------------------------------------------
@njit(cache=True)
def leg_lengths(  # noqa: PLR0917 - numba kernels take positional arguments
    raw: Array,
    nut: Array,
    nut_velocity: Array,
    offset: Array,
    prev_lengths: Array,
    has_prev: bool,
    k_s: float,
    c_s: float,
    dt: float,
    force: Array,
    lengths: Array,
) -> bool:
    """Tared force f = f_raw − f_offset and the leg length l from the strut's law.

    The leg between nut and platform joint is a spring and a damper, f = k_s (q − l) +
    c_s (q̇ − l̇). With l̇ the backward difference (l − l_prev)/Δt and q̇ the drive's velocity at
    the sample:

        l = (k_s q + c_s q̇ + (c_s/Δt) l_prev − f) / (k_s + c_s/Δt);

    without a previous length (the first sample, a tare) the static l = q − f/k_s. The damper's
    share matters where the nut accelerates: at 10 m/s² the drive's velocity at the sample and
    its mean over the tick differ by 5 mm/s, which is 100 N in a 2e4 N·s/m leg, 0.4 µm of leg
    length in l = q − f/k_s, and (twice differenced) tens of N·m in eq. (4) at a shaped edge.
    Returns False if a sensor value is not finite.
    """
    c_h = c_s / dt if has_prev else 0.0
    for i in range(raw.shape[0]):
        if not (math.isfinite(raw[i]) and math.isfinite(nut[i]) and math.isfinite(nut_velocity[i])):
            return False
        force[i] = raw[i] - offset[i]
        if has_prev:
            lengths[i] = (
                k_s * nut[i] + c_s * nut_velocity[i] + c_h * prev_lengths[i] - force[i]
            ) / (k_s + c_h)
        else:
            lengths[i] = nut[i] - force[i] / k_s
    return True


@njit(cache=True)
def cell_filters(  # noqa: PLR0917 - numba kernels take positional arguments
    block: Array,
    offset: Array,
    tail: Array,
    lowpass: Array,
    weights: Array,
    a: Array,
    started: bool,
    mean: Array,
) -> bool:
    """A load-cell amplifier's two filters over the N samples of the period just ended
    (``block``, oldest first, less ``offset``):

    - a first-order low-pass of time constant τ, integrated over the samples by implicit Euler,
      F ← (f + a F)/(1 + a), a = τ/h per column (h the sample interval), from the previous period's
      ``lowpass`` (updated); without one (``started`` False) the period's last sample;
    - the triangle (sinc², two moving averages of one period cascaded) mean of the last
      2N − 1 samples, ``weights`` newest first, in ``mean``: from this block and the N − 1
      samples before it (``tail``, oldest first, updated; without them the period's first
      sample).

    Returns False if a sample is not finite.
    """
    n = block.shape[0]
    for i in range(block.shape[1]):
        lp = lowpass[i]
        for j in range(n):
            f = block[j, i] - offset[i]
            if not math.isfinite(f):
                return False
            if not started:
                lp = f
                if j == 0:
                    for m in range(n - 1):
                        tail[m, i] = f  # nothing earlier: the period's first sample
            else:
                lp = (f + a[i] * lp) / (1.0 + a[i])
        lowpass[i] = lp
        acc = 0.0
        for m in range(n):  # m = 0 the newest sample
            acc += weights[m] * (block[n - 1 - m, i] - offset[i])
        for m in range(n, 2 * n - 1):  # the previous period's, newest first
            acc += weights[m] * tail[2 * n - 2 - m, i]
        mean[i] = acc
        for m in range(n - 1):  # the last N − 1 samples of this block, for the next period
            tail[m, i] = block[m + 1, i] - offset[i]
    return True


@njit(cache=True)
def oversampled_cells(  # noqa: PLR0917 - numba kernels take positional arguments
    block: Array,
    offset: Array,
    nut: Array,
    nut_velocity: Array,
    tail: Array,
    lowpass: Array,
    weights: Array,
    k_s: float,
    a: Array,
    started: bool,
    force: Array,
    force_mean: Array,
    lengths: Array,
) -> bool:
    """From the N samples of the period just ended (``block``, oldest first, raw), through
    :func:`cell_filters` with τ = c_s/k_s:

    - the tared forces of the tick (the last row) in ``force``;
    - the strut deflection s at the tick: the leg is a spring and a damper, f = k_s s + c_s ṡ,
      so s is f/k_s through a first-order lag of τ = c_s/k_s: s = F/k_s with F the low-pass
      (``lowpass``, tared, updated). Then l = q − s in ``lengths``;
    - the triangle (sinc²) mean of the last 2N − 1 samples in ``force_mean``: the central second
      difference's own weights (engine.estimator).

    Returns False if a sensor value (``nut_velocity`` included) is not finite.
    """
    for i in range(6):
        if not (math.isfinite(nut[i]) and math.isfinite(nut_velocity[i])):
            return False
    if not cell_filters(block, offset, tail, lowpass, weights, a, started, force_mean):
        return False
    n = block.shape[0]
    for i in range(6):
        force[i] = block[n - 1, i] - offset[i]
        lengths[i] = nut[i] - lowpass[i] / k_s
    return True


@njit(cache=True)
def filtered_cells(  # noqa: PLR0917 - numba kernels take positional arguments
    lowpass: Array,
    sinc2: Array,
    raw: Array,
    offset: Array,
    nut: Array,
    nut_velocity: Array,
    k_s: float,
    force: Array,
    force_mean: Array,
    lengths: Array,
) -> bool:
    """:func:`oversampled_cells` where the amplifier filtered the cells itself (the CAN drives'
    analog inputs, engine.can): its low-pass ``lowpass`` (τ = c_s/k_s) and triangle mean
    ``sinc2``, raw; the tick's value ``raw``. Tared by ``offset``; l = q − F/k_s.

    Returns False if a sensor value (``nut_velocity`` included) is not finite.
    """
    for i in range(6):
        if not (
            math.isfinite(lowpass[i])
            and math.isfinite(sinc2[i])
            and math.isfinite(raw[i])
            and math.isfinite(nut[i])
            and math.isfinite(nut_velocity[i])
        ):
            return False
        force[i] = raw[i] - offset[i]
        force_mean[i] = sinc2[i] - offset[i]
        lengths[i] = nut[i] - (lowpass[i] - offset[i]) / k_s
    return True


@njit(cache=True)
def estimate_motion(  # noqa: PLR0917 - numba kernels take positional arguments
    lengths: Array,
    prev_lengths: Array,
    has_prev: bool,
    jac: Array,
    twist_prev: Array,
    accel_prev: Array,
    dt: float,
    a_v: float,
    a_a: float,
    difference: bool,
    twist: Array,
    accel: Array,
    twist_mid: Array,
) -> bool:
    """θ̇ = lowpass(J_l⁻¹ l̇) (eq. 2 inverted) and, if ``difference``, θ̈ = lowpass(Δθ̇/Δt);
    ``twist_mid`` the mean of the previous and this θ̇ (the twist at the previous instant).

    Returns False if J_l is singular.
    """
    rate = np.zeros(6)
    if has_prev:
        for i in range(6):
            rate[i] = (lengths[i] - prev_lengths[i]) / dt
    raw = np.empty(6)
    if not solve_into(jac, rate, raw, np.empty((6, 6))):
        return False
    for i in range(6):
        twist[i] = twist_prev[i] + a_v * (raw[i] - twist_prev[i])
        twist_mid[i] = 0.5 * (twist_prev[i] + twist[i])
        if difference:
            accel_raw = (twist[i] - twist_prev[i]) / dt
            accel[i] = accel_prev[i] + a_a * (accel_raw - accel_prev[i])
    return True


MOTION_SINGULAR = 5  # forward_motion: FK converged, J_l singular for θ̇ (after the FK_* codes)


@njit(cache=True)
def forward_motion(  # noqa: PLR0917 - numba kernels take positional arguments
    A: Array,
    B: Array,
    lengths: Array,
    guess_p: Array,
    guess_R: Array,
    tol: float,
    max_iterations: int,
    max_step: float,
    p: Array,
    R: Array,
    fk_lengths: Array,
    units: Array,
    arms: Array,
    jac: Array,
    info: Array,
    prev_lengths: Array,
    has_prev: bool,
    twist_prev: Array,
    accel_prev: Array,
    dt: float,
    a_v: float,
    a_a: float,
    difference: bool,
    twist: Array,
    accel: Array,
    twist_mid: Array,
) -> int:
    """The estimator's kinematics in one call: FK of the measured ``lengths`` from the guess
    (:func:`engine.kernels.forward_kinematics`, eq. 3, iterating on (p, R), copies of the
    guess), then, if it converged, θ̇ and θ̈ at its Jacobian (:func:`estimate_motion`, eq. 2
    inverted). Returns the FK's status code, or MOTION_SINGULAR."""
    for i in range(3):
        p[i] = guess_p[i]
        for j in range(3):
            R[i, j] = guess_R[i, j]
    status = forward_kinematics(
        A, B, lengths, p, R, tol, max_iterations, max_step, fk_lengths, units, arms, jac, info
    )
    if status != FK_CONVERGED:
        return status
    moved = estimate_motion(
        lengths, prev_lengths, has_prev, jac, twist_prev, accel_prev, dt, a_v, a_a, difference,
        twist, accel, twist_mid,
    )  # fmt: skip
    return FK_CONVERGED if moved else MOTION_SINGULAR


@njit(cache=True)
def estimate_wrench(  # noqa: PLR0917 - numba kernels take positional arguments
    twist: Array,
    body_mass: float,
    lever: Array,
    inertia: Array,
    gravity: float,
    accel: Array,
    jac: Array,
    force: Array,
    p: Array,
    R: Array,
    p_ref: Array,
    R_ref: Array,
    mass: Array,
    bias: Array,
    platform: Array,
    wrench: Array,
    deformation: Array,
) -> None:
    """M(θ) and C θ̇ + G at the pose into ``mass`` and ``bias`` (``PlatformDynamics.terms``: the
    body's ``body_mass``, ``lever``, ``inertia`` and ``gravity``,
    :attr:`engine.dynamics.PlatformDynamics.body`), then eq. (4): F_e = J_lᵀ f − (M θ̈ + C θ̇ +
    G), and δ, the pose's displacement from the unloaded pose."""
    platform_terms(R, twist, body_mass, lever, inertia, gravity, mass, bias)
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += mass[i, j] * accel[j]
        platform[i] = s + bias[i]
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += jac[j, i] * force[j]
        wrench[i] = s - platform[i]
    displacement(p, R, p_ref, R_ref, deformation)


# -- stiffness observer (engine.observer) ---------------------------------------------------------
@njit(cache=True)
def observer_filter(  # noqa: PLR0917 - numba kernels take positional arguments
    wrench: Array, deformation: Array, coef: Array, z: Array, primed: bool, out: Array
) -> None:
    """The same low-pass on [F_e, δ] (12 values): δ = C F_e stays exact for a linear specimen."""
    x = np.empty(12)
    for i in range(6):
        x[i] = wrench[i]
        x[6 + i] = deformation[i]
    biquad(x, coef, z, primed, out)


@njit(cache=True)
def smooth(value: Array, target: Array, alpha: float) -> None:
    """First-order smoothing in place: value += α (target − value)."""
    for i in range(value.shape[0]):
        value[i] += alpha * (target[i] - value[i])


@njit(cache=True)
def observe(  # noqa: PLR0917 - numba kernels take positional arguments
    wrench: Array,
    deformation: Array,
    coef: Array,
    z: Array,
    primed: bool,
    gate: Array,
    mask: NDArray[np.bool_],
    state: Array,
    const: Array,
    changed: NDArray[np.bool_],
    weighted: bool,
    detect: bool,
    affine: bool,
    stiffness: Array,
    smoothed: Array,
    alpha: float,
    matrix: Array,
) -> None:
    """One observer step without the unloading stiffness, in one call: the low-pass on
    [F_e, δ] (:func:`observer_filter`), the RLS step on the filtered pair
    (:func:`engine.stiffness.diagonal.rls_step`, arguments as
    ``DiagonalStiffnessEstimator.step_arguments``) and the smoothing of the adaptive law's
    compliance towards the new θ (:func:`smooth`) — the three calls' arithmetic, in their
    order — with the smoothed compliance also onto the diagonal of ``matrix`` (K̂_e⁻¹, eq. 20;
    its other entries are left as they are, zero)."""
    filtered = np.empty(12)
    observer_filter(wrench, deformation, coef, z, primed, filtered)
    rls_step(
        filtered[:6], filtered[6:], gate, mask, state, const, changed, weighted, detect, affine,
        stiffness,
    )  # fmt: skip
    smooth(smoothed, state[THETA], alpha)
    for i in range(smoothed.shape[0]):
        matrix[i, i] = smoothed[i]
