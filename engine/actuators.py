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

from . import kernels_plant as kp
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
        const = np.zeros(kp.N_ACTUATOR_CONST)
        const[kp.OMEGA2], const[kp.TWO_ZETA_OMEGA] = self._omega2, self._two_zeta_omega
        const[kp.MASS], const[kp.FRICTION] = self.mass_kg, config.viscous_friction_n_s_m
        const[kp.H], const[kp.LIMIT] = h_s, config.force_limit_n
        const[kp.V_MAX] = config.velocity_limit_m_s
        const[kp.PHI : kp.PHI + 4] = self._phi_f
        const[kp.GAMMA : kp.GAMMA + 4] = self._gamma_f
        const[kp.RAMP : kp.RAMP + 4] = self._ramp_f
        self._const = const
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

        One compiled call (:func:`engine.kernels_plant.actuator_step`, a loop over the legs);
        every expression is the vectorised one, evaluated in the same order (bit-identical).
        """
        if not self.enabled:
            # Drive off: the holding brake locks the screw (ball screws are not back-driven here).
            self.qd = np.zeros(6)
            self.motor_force_n = leg_force_n.copy()
            return
        q, qd, force = np.empty(6), np.empty(6), np.empty(6)
        saturated, at_end_stop = np.empty(6, dtype=bool), np.empty(6, dtype=bool)
        kp.actuator_step(
            self.q,
            self.qd,
            q_cmd if q_from is None else q_from,
            qd_cmd if qd_from is None else qd_from,
            q_cmd,
            qd_cmd,
            leg_force_n,
            self.q_min,
            self.q_max,
            self._const,
            q,
            qd,
            force,
            saturated,
            at_end_stop,
        )
        self.q, self.qd, self.motor_force_n = q, qd, force
        self.saturated, self.at_end_stop = saturated, at_end_stop
