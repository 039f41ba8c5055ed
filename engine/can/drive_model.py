"""What the master knows of the drives' position loop, for what the bus does not carry.

The default PDO maps (``engine/data/can-default.yaml``) fit one command frame and one feedback
frame per drive into the 510 Hz budget: target position out, position actual and the load
cell back. Neither the controller's velocity feed-forward nor the drive's velocity actual value
travels. Both matter:

- **Velocity feed-forward.** A CSP drive without a velocity offset derives its feed-forward from
  the set-point difference, (q_c − q_c,prev)/Δt. On a ramp that is the controller's own rate,
  but the controller sends none on a step or a shaped edge (it would drive the nut past the
  target), and the drive's derived one then leaves a tracking error of a/ω_s² that ends as an
  overshoot: 18 % on case 5.1's square, 45 % on the 5× stiffer specimen. The drive's law,
  q̈ = ω_s²(q_c − q) + 2ζω_s(q̇_c − q̇), is the machine file's (``servo_bandwidth_hz``,
  ``servo_damping``), so :meth:`DriveModel.setpoint` sends the set-point that makes the drive's
  forcing ω_s² q_c + 2ζω_s (q_c − q_c,prev)/Δt equal the one the controller asked for,
  ω_s² q + 2ζω_s v: q_c = (ω_s² q + 2ζω_s (v + q_c,prev/Δt)) / (ω_s² + 2ζω_s/Δt). On a ramp
  (v the set-point's rate) that is q itself; on a step it is a first-order approach to it.
- **Velocity actual value.** The estimator's strut law needs the nut's velocity *at the
  sample* (:func:`engine.kernels_sensing.leg_lengths`); the position difference is its mean over
  the period, 5 mm/s off at 10 m/s². :meth:`DriveModel.velocity` runs the drive's law over the
  period from the last estimate and the set-point that was applied (exact for the held
  set-point, Φ and Γ of :func:`engine.actuators.second_order_discretization`), and lets the
  encoder's position correct it.

With the velocity offset or the velocity actual value mapped, the corresponding part is off.
The model is exact for the emulated drives; on a real drive it is as good as the machine file's
servo data, and the encoder correction bounds its drift.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..actuators import second_order_discretization
from ..machine import LegCommand
from ..machine_config import MachineConfig

Array = NDArray[np.float64]

OBSERVER_GAIN = 0.2  # share of the encoder's position residual per period taken into the velocity


class DriveModel:
    """The drives' position loop as the machine file gives it, for one set of six drives."""

    def __init__(self, machine: MachineConfig, *, velocity_sent: bool) -> None:
        act = machine.actuator
        omega = 2 * math.pi * act.servo_bandwidth_hz
        self._w2 = omega * omega
        self._c = 2 * act.servo_damping * omega
        self.dt_s = machine.dt_s
        self._phi, self._gamma = second_order_discretization(omega, act.servo_damping, self.dt_s)
        self.velocity_sent = velocity_sent
        self.reset()

    def reset(self) -> None:
        """Forget the set-point history (the drives were disabled or held)."""
        self._sent: Array | None = None  # the last set-point sent, m
        self._applied: tuple[Array, Array] | None = None  # the drive's [q_c, q̇_c] last period
        self._q: Array | None = None  # the estimate at the last sample: position, velocity
        self._v = np.zeros(6)

    def setpoint(self, command: LegCommand) -> Array:
        """The position to send for ``command`` (its position if the velocity travels)."""
        q = np.asarray(command.position_m, dtype=np.float64)
        prev = self._sent
        if self.velocity_sent or prev is None:
            return q
        v = np.asarray(command.velocity_m_s, dtype=np.float64)
        dt = self.dt_s
        return (self._w2 * q + self._c * (v + prev / dt)) / (self._w2 + self._c / dt)

    def sent(self, q_c: Array, velocity_m_s: Array | None) -> None:
        """Record the set-point that went out (in metres, as rounded to counts) and the
        feed-forward the drive applies with it: the velocity offset if mapped, else the
        set-point difference."""
        q_c = np.asarray(q_c, dtype=np.float64)
        prev = self._sent
        if self.velocity_sent:
            qd_c = np.zeros(6) if velocity_m_s is None else np.asarray(velocity_m_s, dtype=float)
        else:
            qd_c = np.zeros(6) if prev is None else (q_c - prev) / self.dt_s
        self._sent = q_c
        self._applied = (q_c, qd_c)

    def velocity(self, position_m: Array, difference: Array) -> Array:
        """The nuts' velocity at this sample: the drive's law over the period just ended,
        corrected by the encoder; ``difference`` (the position difference) until the model has
        a set-point to run on."""
        pos = np.asarray(position_m, dtype=np.float64)
        q, u = self._q, self._applied
        if q is None or u is None:
            v = np.asarray(difference, dtype=np.float64)
        else:
            phi, gam = self._phi, self._gamma
            q_pred = phi[0, 0] * q + phi[0, 1] * self._v + gam[0, 0] * u[0] + gam[0, 1] * u[1]
            v_pred = phi[1, 0] * q + phi[1, 1] * self._v + gam[1, 0] * u[0] + gam[1, 1] * u[1]
            v = v_pred + OBSERVER_GAIN * (pos - q_pred) / self.dt_s
        self._q, self._v = pos.copy(), v
        return v.copy()
