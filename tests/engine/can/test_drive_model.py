"""engine.can.drive_model: the master's model of the drives' position loop, against the same
servo law the emulated drives run (engine.actuators.ActuatorBank), at the CAN rate."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from engine.actuators import ActuatorBank
from engine.can.drive_model import DriveModel
from engine.machine import LegCommand
from engine.machine_config import MachineConfig

Array = NDArray[np.float64]
RATE_HZ = 510.2
HOME = np.full(6, 0.5)


@pytest.fixture
def machine(machine_config: MachineConfig) -> MachineConfig:
    rates = machine_config.rates.model_copy(update={"control_rate_hz": RATE_HZ})
    return machine_config.model_copy(update={"rates": rates})


def commands(n: int, dt: float) -> list[LegCommand]:
    """From rest: a ramp (with its rate), a 0.3 mm step held with no feed-forward (as the
    controller sends one), a shaped edge of four ticks (no feed-forward either), a ramp back."""
    out, q = [], HOME.copy()
    legs = np.array([1.0, -1.0, 0.5, -0.5, 0.8, -0.8])
    for k in range(n):
        if k == 0:  # the drives start from rest, as after an enable
            v = np.zeros(6)
        elif k < 40:
            v = 0.01 * legs
            q = q + v * dt
        elif k == 40:
            q, v = q + 0.3e-3 * legs, np.zeros(6)
        elif 80 <= k < 84:
            q, v = q + (k - 79) * 20e-6 * legs, np.zeros(6)
        elif k >= 120:
            v = -0.02 * legs
            q = q + v * dt
        else:
            v = np.zeros(6)
        out.append(LegCommand(q.copy(), v.copy()))
    return out


def test_setpoints_make_a_difference_feedforward_drive_follow_as_commanded(
    machine: MachineConfig,
) -> None:
    """A drive fed (q_c, (q_c − q_c,prev)/Δt) moves as one fed the controller's (q, v).

    Without the compensation the derived feed-forward on the step and the shaped edge leaves
    the nuts up to 0.2 mm off where the controller's drive model has them; with it, 4e-16 m
    (the set-points are not rounded to counts here)."""
    dt = machine.dt_s
    intended, derived, raw = (ActuatorBank(machine.actuator, HOME, dt) for _ in range(3))
    for bank in (intended, derived, raw):
        bank.enabled = True
    model = DriveModel(machine, velocity_sent=False)
    prev_c, prev_raw = None, None
    worst, worst_raw = 0.0, 0.0
    for cmd in commands(160, dt):
        intended.step(cmd.position_m, cmd.velocity_m_s, np.zeros(6))
        q_c = model.setpoint(cmd)
        model.sent(q_c, cmd.velocity_m_s)
        derived.step(q_c, np.zeros(6) if prev_c is None else (q_c - prev_c) / dt, np.zeros(6))
        q_raw = cmd.position_m
        raw.step(q_raw, np.zeros(6) if prev_raw is None else (q_raw - prev_raw) / dt, np.zeros(6))
        prev_c, prev_raw = q_c, q_raw
        worst = max(worst, float(np.max(np.abs(derived.q - intended.q))))
        worst_raw = max(worst_raw, float(np.max(np.abs(raw.q - intended.q))))
    assert worst_raw > 50e-6, f"the derived feed-forward should matter here: {worst_raw}"
    assert worst < 1e-9, f"compensated drive {worst * 1e6:.3f} µm from the intended one"


def test_velocity_is_the_nuts_at_the_sample_not_the_periods_mean(machine: MachineConfig) -> None:
    """From encoder positions (to a count) and the set-points sent, the model's velocity is the
    drive's at the sample; the position difference is the period's mean.

    Measured over this sequence: ≤ 0.0015 mm/s from the drive's velocity with the model, up to
    13 mm/s with the difference."""
    dt = machine.dt_s
    quantum = machine.actuator.screw_lead_m / machine.sensors.encoder_counts_per_rev
    bank = ActuatorBank(machine.actuator, HOME, dt)
    bank.enabled = True
    model = DriveModel(machine, velocity_sent=False)
    last = None
    err_model, err_diff = [], []
    for k, cmd in enumerate(commands(160, dt)):
        q_c = np.rint(model.setpoint(cmd) / quantum) * quantum
        model.sent(q_c, cmd.velocity_m_s)
        prev = bank.q.copy()
        bank.step(q_c, np.zeros(6) if k == 0 else (q_c - last) / dt, np.zeros(6))
        last = q_c
        pos = np.rint(bank.q / quantum) * quantum
        diff = (pos - np.rint(prev / quantum) * quantum) / dt
        v = model.velocity(pos, diff)
        if k > 2:
            err_model.append(np.max(np.abs(v - bank.qd)))
            err_diff.append(np.max(np.abs(diff - bank.qd)))
    assert max(err_diff) > 5e-3
    assert max(err_model) < 2e-5, f"model velocity off by {max(err_model) * 1e3:.3f} mm/s"


def test_mapped_velocity_switches_the_model_off(machine: MachineConfig) -> None:
    model = DriveModel(machine, velocity_sent=True)
    cmd = LegCommand(HOME + 1e-4, np.full(6, 0.01))
    model.sent(cmd.position_m, cmd.velocity_m_s)
    np.testing.assert_array_equal(model.setpoint(cmd), cmd.position_m)
