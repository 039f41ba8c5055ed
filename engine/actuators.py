"""Ball-screw actuators and their servo drives.

Each drive closes a position loop with velocity feed-forward around its motor (the CiA 402
cyclic-synchronous-position picture): the commanded nut position q_c and velocity q̇_c come from
the force controller every tick. Below the force limit the drive's velocity and current loops
(tens of kHz, far faster than the 1 kHz force loop) reject the leg load, so the nut follows a
linear second-order response

    q̈ = ω_s² (q_c − q) + 2 ζ ω_s (q̇_c − q̇)

which is integrated exactly (zero-order hold on the command, matrix exponential precomputed).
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


def second_order_discretization(omega: float, zeta: float, h: float) -> tuple[Array, Array]:
    """Φ = e^{A h} and Γ = ∫_0^h e^{A s} ds · B for ẋ = A x + B u, x = [q, q̇], u = [q_c, q̇_c]."""
    a = np.array([[0.0, 1.0], [-(omega**2), -2 * zeta * omega]])
    b = np.array([[0.0, 0.0], [omega**2, 2 * zeta * omega]])
    # Augmented-matrix exponential (Van Loan): exp([[A, B], [0, 0]] h) = [[Φ, Γ], [0, I]].
    aug = np.zeros((4, 4))
    aug[:2, :2] = a * h
    aug[:2, 2:] = b * h
    phi_aug = expm(aug)
    return phi_aug[:2, :2], phi_aug[:2, 2:]


class ActuatorBank:
    """Six identical ball-screw legs with servo drives; nut positions q are leg lengths (m)."""

    def __init__(self, config: ActuatorConfig, home_lengths: Array, h_s: float) -> None:
        self.config = config
        self.h_s = h_s
        self.mass_kg = config.reflected_mass_kg
        omega = 2 * math.pi * config.servo_bandwidth_hz
        self._phi, self._gamma = second_order_discretization(omega, config.servo_damping, h_s)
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

    def step(self, q_cmd: Array, qd_cmd: Array, leg_force_n: Array) -> None:
        """Advance one integration step of length h under the leg load ``leg_force_n``."""
        cfg = self.config
        if not self.enabled:
            # Drive off: the holding brake locks the screw (ball screws are not back-driven here).
            self.qd = np.zeros(6)
            self.motor_force_n = leg_force_n.copy()
            return
        q, qd = self.q, self.qd
        acc = self._omega2 * (q_cmd - q) + self._two_zeta_omega * (qd_cmd - qd)
        f_req = self.mass_kg * acc + leg_force_n + cfg.viscous_friction_n_s_m * qd
        limit = cfg.force_limit_n
        sat = np.abs(f_req) > limit
        phi, gam = self._phi, self._gamma
        q_new = phi[0, 0] * q + phi[0, 1] * qd + gam[0, 0] * q_cmd + gam[0, 1] * qd_cmd
        qd_new = phi[1, 0] * q + phi[1, 1] * qd + gam[1, 0] * q_cmd + gam[1, 1] * qd_cmd
        if sat.any():
            f_m = np.clip(f_req, -limit, limit)
            a_sat = (f_m - leg_force_n - cfg.viscous_friction_n_s_m * qd) / self.mass_kg
            qd_s = qd + self.h_s * a_sat  # semi-implicit Euler for the saturated legs
            q_new = np.where(sat, q + self.h_s * qd_s, q_new)
            qd_new = np.where(sat, qd_s, qd_new)
            self.motor_force_n = f_m
        else:
            self.motor_force_n = f_req
        self.saturated = sat
        vmax = cfg.velocity_limit_m_s
        qd_new = np.clip(qd_new, -vmax, vmax)
        stop = (q_new < self.q_min) | (q_new > self.q_max)
        if stop.any():
            q_new = np.clip(q_new, self.q_min, self.q_max)
            qd_new = np.where(stop, 0.0, qd_new)
        self.at_end_stop = stop
        self.q, self.qd = q_new, qd_new
