"""Ball-screw actuators and their servo drives.

Each drive closes a position loop with velocity feed-forward around its motor (the CiA 402
cyclic-synchronous-position picture): the commanded nut position q_c and velocity q̇_c come from
the force controller every tick. Below the force limit the drive's velocity and current loops
(tens of kHz, far faster than the 1 kHz force loop) reject the leg load, so the nut follows a
linear second-order response

    q̈ = ω_s² (q_c − q) + 2 ζ ω_s (q̇_c − q̇)

which is integrated exactly (matrix exponentials precomputed). ``setpoint_interpolation: hold``
(the default) keeps each command constant over the control period (zero-order hold);
``linear`` makes the drive interpolate between consecutive set-points as a CiA 402 drive in
cyclic synchronous position mode does: over one period the set-point ramps from the previous
command to the new one, so the nut's acceleration has no saw-tooth at the control rate to ring
the platform's 240–700 Hz leg modes (sampled at the control rate, that ringing aliases onto the
load cells). A linear ramp of the input is integrated exactly too (first-order hold).
The motor force this needs, F_m = m_r q̈ + f_leg + b q̇ with the reflected mass
m_r = J_m (2π/lead)², is checked against the force limit; a saturated leg is integrated with the
clipped force instead. Velocity is clipped at the drive's limit, position at the end stops.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from .machine_config import ActuatorConfig

Array = NDArray[np.float64]


def _servo_matrices(omega: float, zeta: float) -> tuple[Array, Array]:
    a = np.array([[0.0, 1.0], [-(omega**2), -2 * zeta * omega]])
    b = np.array([[0.0, 0.0], [omega**2, 2 * zeta * omega]])
    return a, b


def second_order_discretization(omega: float, zeta: float, h: float) -> tuple[Array, Array]:
    """Φ = e^{A h} and Γ = ∫_0^h e^{A s} ds · B for ẋ = A x + B u, x = [q, q̇], u = [q_c, q̇_c]."""
    a, b = _servo_matrices(omega, zeta)
    # Augmented-matrix exponential (Van Loan): exp([[A, B], [0, 0]] h) = [[Φ, Γ], [0, I]].
    aug = np.zeros((4, 4))
    aug[:2, :2] = a * h
    aug[:2, 2:] = b * h
    phi_aug = expm(aug)
    return phi_aug[:2, :2], phi_aug[:2, 2:]


def ramp_input_matrix(omega: float, zeta: float, h: float) -> Array:
    """Γ₁ = ∫_0^h e^{A (h − s)} B (s/h) ds: the response to an input ramping by Δu over h.

    With the input going linearly from u_a to u_b over the step, x(h) = Φ x + Γ u_a +
    Γ₁ (u_b − u_a) exactly (first-order hold; Van Loan's block exponential once more).
    """
    a, b = _servo_matrices(omega, zeta)
    aug = np.zeros((6, 6))
    aug[:2, :2] = a * h
    aug[:2, 2:4] = b * h
    aug[2:4, 4:6] = np.eye(2)
    return expm(aug)[:2, 4:6]


class ActuatorBank:
    """Six identical ball-screw legs with servo drives; nut positions q are leg lengths (m)."""

    def __init__(self, config: ActuatorConfig, home_lengths: Array, h_s: float) -> None:
        self.config = config
        self.h_s = h_s
        self.mass_kg = config.reflected_mass_kg
        omega = 2 * math.pi * config.servo_bandwidth_hz
        self._phi, self._gamma = second_order_discretization(omega, config.servo_damping, h_s)
        self._phi_f: tuple[float, ...] = tuple(self._phi.ravel().tolist())  # Φ00, Φ01, Φ10, Φ11
        self._gamma_f: tuple[float, ...] = tuple(self._gamma.ravel().tolist())
        ramp = ramp_input_matrix(omega, config.servo_damping, h_s)
        self._ramp_f: tuple[float, ...] = tuple(ramp.ravel().tolist())
        self._omega2 = omega**2
        self._two_zeta_omega = 2 * config.servo_damping * omega
        self.q_min = home_lengths - config.stroke_m / 2
        self.q_max = home_lengths + config.stroke_m / 2
        self.q = home_lengths.copy()
        self.qd = np.zeros(6)
        self.motor_force_n = np.zeros(6)
        self.saturated = np.zeros(6, dtype=bool)
        self.at_end_stop = np.zeros(6, dtype=bool)
        self.enabled = False

    def reset(self, q: Array) -> None:
        self.q = np.clip(q, self.q_min, self.q_max)
        self.qd = np.zeros(6)
        self.motor_force_n = np.zeros(6)

    def step(
        self,
        q_cmd: Array,
        qd_cmd: Array,
        leg_force_n: Array,
        q_from: Array | None = None,
        qd_from: Array | None = None,
    ) -> None:
        """Advance one integration step of length h under the leg load ``leg_force_n``.

        The set-point is ``q_cmd``, ``qd_cmd`` held over the step, or, given ``q_from`` and
        ``qd_from``, ramping linearly from those to ``q_cmd``, ``qd_cmd`` (the drive's
        interpolation between cyclic set-points).

        Per leg in plain Python floats: numpy's per-call overhead on 6-vectors made the
        vectorised form (~30 array operations) three times slower. Every expression is the
        vectorised one, evaluated in the same order, so the results are bit-identical.
        """
        cfg = self.config
        if not self.enabled:
            # Drive off: the holding brake locks the screw (ball screws are not back-driven here).
            self.qd = np.zeros(6)
            self.motor_force_n = leg_force_n.copy()
            return
        omega2, two_zeta_omega = self._omega2, self._two_zeta_omega
        p00, p01, p10, p11 = self._phi_f
        g00, g01, g10, g11 = self._gamma_f
        r00, r01, r10, r11 = self._ramp_f
        mass, friction, h = self.mass_kg, cfg.viscous_friction_n_s_m, self.h_s
        q_a = q_cmd if q_from is None else q_from
        qd_a = qd_cmd if qd_from is None else qd_from
        limit, vmax = cfg.force_limit_n, cfg.velocity_limit_m_s
        q_out: list[float] = []
        qd_out: list[float] = []
        force_out: list[float] = []
        sat_out: list[bool] = []
        stop_out: list[bool] = []
        for q, qd, qa, qda, qc, qdc, f_leg, lo, hi in zip(
            self.q.tolist(),
            self.qd.tolist(),
            q_a.tolist(),
            qd_a.tolist(),
            q_cmd.tolist(),
            qd_cmd.tolist(),
            leg_force_n.tolist(),
            self.q_min.tolist(),
            self.q_max.tolist(),
            strict=True,
        ):
            acc = omega2 * (qc - q) + two_zeta_omega * (qdc - qd)
            f_req = mass * acc + f_leg + friction * qd
            sat = abs(f_req) > limit
            if sat:
                f_m = limit if f_req > limit else -limit
                a_sat = (f_m - f_leg - friction * qd) / mass
                qd_new = qd + h * a_sat  # semi-implicit Euler for the saturated legs
                q_new = q + h * qd_new
            else:
                f_m = f_req  # equal to its clip within the limit (and NaN stays NaN)
                dq_c, dqd_c = qc - qa, qdc - qda  # zero for a held set-point
                q_new = p00 * q + p01 * qd + g00 * qa + g01 * qda + r00 * dq_c + r01 * dqd_c
                qd_new = p10 * q + p11 * qd + g10 * qa + g11 * qda + r10 * dq_c + r11 * dqd_c
            if qd_new > vmax:
                qd_new = vmax
            elif qd_new < -vmax:
                qd_new = -vmax
            # The drive's speed limit bounds the position too: no faster than v_max over the step.
            if q_new > q + h * vmax:
                q_new = q + h * vmax
            elif q_new < q - h * vmax:
                q_new = q - h * vmax
            stop = q_new < lo or q_new > hi
            if stop:
                q_new = lo if q_new < lo else hi
                qd_new = 0.0
            q_out.append(q_new)
            qd_out.append(qd_new)
            force_out.append(f_m)
            sat_out.append(sat)
            stop_out.append(stop)
        self.motor_force_n = np.array(force_out)
        self.saturated = np.array(sat_out)
        self.at_end_stop = np.array(stop_out)
        self.q, self.qd = np.array(q_out), np.array(qd_out)
