"""The CAN machine against the drive emulator on a virtual bus: bring-up, equivalence, tare."""

from __future__ import annotations

import uuid

import numpy as np
import pytest

from engine.build import build_machine
from engine.can import CanConfig, can_machine_config
from engine.can.factory import EmulatedCanMachine, emulated_plant_config
from engine.machine import CellAmplifier, LegCommand, Machine, SimMachine, TruthSource
from engine.machine_config import MachineConfig
from engine.specimens import SpecimenConfig


def _quiet(machine: MachineConfig) -> MachineConfig:
    """No load-cell noise or offset: both machines become deterministic."""
    sensors = machine.sensors.model_copy(
        update={"load_cell_noise_n": 0.0, "load_cell_offset_max_n": 0.0}
    )
    return machine.model_copy(update={"sensors": sensors})


def test_factory_builds_an_enabled_machine_at_the_can_rate(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    m = build_machine("can-emulated", machine_config, specimen=paper_steel)
    try:
        assert isinstance(m, Machine)
        assert isinstance(m, TruthSource)
        assert m.config.rates.control_rate_hz == pytest.approx(510.204, abs=1e-3)
        m.enable()
        r = m.read()
        assert r.enabled
        # homed: position actual is the leg length at the nut (gravity sag ~0.5 µm below truth)
        truth = m.truth().nut_position_m
        np.testing.assert_allclose(r.nut_position_m, truth, atol=1e-6)
        assert np.all(np.abs(r.leg_force_n) < 200.0)  # platform weight + offset, 1.5 N counts
    finally:
        m.close()


def test_readings_match_the_simulator_under_the_same_commands(
    can_exact: CanConfig, machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """Open loop, same set-points: the CAN path changes nothing but quantisation.

    The feedback wait is generous (400 ms, as the fault tests'): this compares the data, and
    the shared test VM at times holds the emulator's thread past the 10 ms default (a late
    cycle in a fresh clone while pip installed beside it). Timing is bench-can's."""
    can_exact = can_exact.model_copy(update={"feedback_timeout_ms": 400.0})
    cfg = can_machine_config(_quiet(machine_config), can_exact)
    sim = build_machine("sim", cfg, specimen=paper_steel)
    assert isinstance(sim, SimMachine)
    can_m = EmulatedCanMachine(can_exact, cfg, paper_steel, channel=uuid.uuid4().hex)
    try:
        sim.enable()
        can_m.enable()
        # the emulated machine spent its bring-up cycles braked: same state, later in time
        s0, c0 = sim.read(), can_m.read()
        # one held set-point first: with linear CSP interpolation both drives then ramp from a
        # set-point of their own (the emulator's last came from bring-up, the simulator has none)
        sim.write(LegCommand(s0.nut_position_m, np.zeros(6)))
        can_m.write(LegCommand(c0.nut_position_m, np.zeros(6)))
        sim.read(), can_m.read()
        worst_q = worst_f = 0.0
        amp = 20e-6
        for k in range(200):
            t = k * cfg.dt_s
            phase = 2 * np.pi * 5 * t + np.arange(6)
            dq, v = amp * np.sin(phase), amp * 2 * np.pi * 5 * np.cos(phase)
            sim.write(LegCommand(s0.nut_position_m + dq, v))
            can_m.write(LegCommand(c0.nut_position_m + dq, v))
            s, c = sim.read(), can_m.read()
            moved_s, moved_c = (
                s.nut_position_m - s0.nut_position_m,
                c.nut_position_m - c0.nut_position_m,
            )
            worst_q = max(worst_q, float(np.max(np.abs(moved_c - moved_s))))
            worst_f = max(worst_f, float(np.max(np.abs(c.leg_force_n - s.leg_force_n))))
        assert can_m.late_cycles == 0
        assert worst_q < 3 * cfg.actuator.screw_lead_m / 2**20  # ≤ 3 encoder counts (29 nm)
        assert worst_f < 1.0  # N, against leg forces of ~1 kN
    finally:
        sim.close()
        can_m.close()


def _filtered_against_the_simulator(
    can_cfg: CanConfig, machine_config: MachineConfig, specimen: SpecimenConfig, cycles: int
) -> tuple[float, EmulatedCanMachine, list[int]]:
    """The filtered forces over the bus against the same amplifier (engine.machine.CellAmplifier)
    on the simulator's oversampled cells, under the same commands (a 20 µm, 5 Hz sine per
    leg), the emulator's plant (resolved) on both sides: the largest difference (N), the closed
    machine, and the COB-IDs the emulator sent during the sine. The commands need the velocity
    offset (the exact file's RPDOs), so that both plants move alike."""
    cfg = can_machine_config(_quiet(machine_config), can_cfg)
    plant_cfg = emulated_plant_config(cfg, can_cfg)
    assert plant_cfg.rates.plant_substeps == 8
    sim = build_machine("sim", plant_cfg, specimen=specimen)
    assert isinstance(sim, SimMachine)
    can_m = EmulatedCanMachine(can_cfg, cfg, specimen, channel=uuid.uuid4().hex)
    sent: list[int] = []
    send = can_m.emulator.network.send_message
    can_m.emulator.network.send_message = lambda cob, data: (sent.append(cob), send(cob, data))  # type: ignore[method-assign]
    try:
        sim.enable()
        can_m.enable()
        st = cfg.stiffness
        tau = st.leg_damping_n_s_m / st.series_stiffness_n_m
        amplifier = can_m.emulator.amplifier
        assert amplifier is not None  # the master wrote τ to every amplifier at bring-up
        np.testing.assert_allclose(amplifier.tau_s, tau, rtol=0, atol=1e-9)
        sim_amp = CellAmplifier(8, cfg.dt_s, np.full(6, tau))
        s0, c0 = sim.read(), can_m.read()
        # one held set-point first: both drives then interpolate from a set-point of their own
        sim.write(LegCommand(s0.nut_position_m, np.zeros(6)))
        can_m.write(LegCommand(c0.nut_position_m, np.zeros(6)))
        sim_amp.filter(sim.read().leg_force_oversampled_n)  # type: ignore[arg-type]
        can_m.read()
        sent.clear()
        worst = 0.0
        for k in range(cycles):
            phase = 2 * np.pi * 5 * k * cfg.dt_s + np.arange(6)
            dq, v = 20e-6 * np.sin(phase), 20e-6 * 2 * np.pi * 5 * np.cos(phase)
            sim.write(LegCommand(s0.nut_position_m + dq, v))
            can_m.write(LegCommand(c0.nut_position_m + dq, v))
            s, c = sim.read(), can_m.read()
            assert s.leg_force_oversampled_n is not None
            lowpass, sinc2 = sim_amp.filter(s.leg_force_oversampled_n)
            assert c.leg_force_lowpass_n is not None and c.leg_force_sinc2_n is not None
            if k >= 2:  # the simulator's amplifier has seen two periods
                worst = max(worst, float(np.max(np.abs(c.leg_force_lowpass_n - lowpass))))
                worst = max(worst, float(np.max(np.abs(c.leg_force_sinc2_n - sinc2))))
        return worst, can_m, list(sent)  # what the sine took, not the close's cycle
    finally:
        sim.close()
        can_m.close()


def test_filtered_cells_match_the_simulators_amplifier_under_the_same_commands(
    can_default: CanConfig,
    can_exact: CanConfig,
    machine_config: MachineConfig,
    paper_steel: SpecimenConfig,
) -> None:
    """The default feedback map: the drives' filtered forces, 16-bit counts (1.53 N; 0.99 N at
    most, measured: half a count and the encoder counts). The statusword travels on change, not
    every cycle."""
    drives = can_exact.drives.model_copy(update={"tpdo": can_default.drives.tpdo})
    can_cfg = can_exact.model_copy(update={"drives": drives, "feedback_timeout_ms": 400.0})
    cycles = 200
    worst, can_m, sent = _filtered_against_the_simulator(
        can_cfg, machine_config, paper_steel, cycles
    )
    assert can_m.late_cycles == 0
    assert worst < 1.53  # N, a count
    statuswords = [cob for cob in sent if 0x281 <= cob <= 0x286]
    assert sum(0x181 <= cob <= 0x186 for cob in sent) == 6 * cycles
    assert len(statuswords) < 6 * 10  # on change and every 500 ms, not every cycle


def test_load_cell_nodes_send_their_amplifiers_filtered_forces(
    can_exact: CanConfig, machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """can-loadcell-nodes.yaml's nodes: the same two filtered values as the drives' analog
    inputs, in 32-bit counts of 0.01 N (measured ≤ 0.33 N from the simulator's amplifier: the
    encoder counts), the low-pass τ written to the nodes at bring-up."""
    from engine.can import load_can_config

    nodes = load_can_config("engine/data/can-loadcell-nodes.yaml")
    assert nodes.filtered_cells
    drive_tpdo = [p for p in can_exact.drives.tpdo if p.number == 1]  # no force on the drives
    drives = can_exact.drives.model_copy(update={"tpdo": drive_tpdo})
    can_cfg = can_exact.model_copy(
        update={"drives": drives, "load_cells": nodes.load_cells, "feedback_timeout_ms": 400.0}
    )
    cycles = 100
    worst, can_m, sent = _filtered_against_the_simulator(
        can_cfg, machine_config, paper_steel, cycles
    )
    assert can_m.late_cycles == 0
    assert all(c.lowpass_tau_s > 0 for c in can_m.emulator.cells)
    assert all(d.lowpass_tau_s == 0 for d in can_m.emulator.drives)  # nothing filters there
    assert sum(0x18B <= cob <= 0x190 for cob in sent) == 6 * cycles  # nodes 11-16, every SYNC
    assert worst < 1.0  # N


def test_zero_load_cells_on_the_analog_inputs(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    before = emulated.read().leg_force_n
    assert np.max(np.abs(before)) > 50.0  # the platform's weight is on the cells
    emulated.zero_load_cells()
    emulated.write(LegCommand(emulated.read().nut_position_m, np.zeros(6)))
    after = emulated.read().leg_force_n
    assert np.max(np.abs(after)) < 15.0  # noise (3 N σ) and 1.5 N counts


def test_load_cell_nodes_and_their_tare(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    from engine.can import load_can_config

    can = load_can_config("engine/data/can-loadcell-nodes.yaml")
    cfg = can_machine_config(machine_config, can)
    m = EmulatedCanMachine(can, cfg, paper_steel, channel=uuid.uuid4().hex)
    try:
        m.enable()
        r = m.read()
        assert np.max(np.abs(r.leg_force_n)) > 50.0
        m.zero_load_cells()  # SDO tare command to each load-cell node
        hold = LegCommand(r.nut_position_m, np.zeros(6))
        m.write(hold)
        m.read()
        m.write(hold)
        assert np.max(np.abs(m.read().leg_force_n)) < 15.0
    finally:
        m.close()


def test_disable_brakes_the_drives(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    assert emulated.emulator.plant.actuators.enabled
    emulated.disable()
    assert not emulated.emulator.plant.actuators.enabled
    assert all(d.state == 0x40 for d in emulated.emulator.drives)  # SWITCH ON DISABLED
