"""The estimator's experimental ``timing='previous'``: eq. (4) and the whole state evaluated at the
previous tick (central difference), see engine.estimator and docs/step-halving.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine import channels as ch
from engine.analysis import dof_figures
from engine.build import (
    ControllerSettings,
    EstimatorSettings,
    build_hexapod,
    build_machine,
    build_run,
)
from engine.estimator import StateEstimator
from engine.machine import LegCommand, SimMachine
from engine.machine_config import MachineConfig
from engine.profile import load_profile
from engine.specimens import SpecimenConfig, load_specimen

PROFILES = Path(__file__).resolve().parents[2] / "profiles"


def _estimators(machine: SimMachine) -> tuple[StateEstimator, StateEstimator]:
    hexapod, dynamics = build_hexapod(machine.config)
    present = StateEstimator(machine.config, hexapod, dynamics)
    hexapod, dynamics = build_hexapod(machine.config)
    return present, StateEstimator(
        machine.config, hexapod, dynamics, timing="previous", oversampled_cells=False
    )


def test_previous_timing_returns_the_previous_ticks_state(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    machine = build_machine("sim", machine_config, specimen=paper_steel, seed=0)
    assert isinstance(machine, SimMachine)
    machine.enable()
    present, previous = _estimators(machine)
    rest = machine.read()
    present.tare(rest)
    previous.tare(rest)
    q = machine.plant.actuators.q.copy()
    pattern = np.array([1.0, -1.0, 0.5, -0.5, 1.0, -1.0])
    now, late = [], []
    for k in range(60):
        q = q + 2e-7 * pattern * np.sin(0.2 * k)  # the nuts move, so the instants differ
        machine.write(LegCommand(q, np.zeros(6)))
        reading = machine.read()
        now.append(present.update(reading))
        late.append(previous.update(reading))
    assert late[0].t == now[0].t  # nothing earlier after the tare: the present state
    for k in range(1, len(now)):
        a, b = late[k], now[k - 1]
        assert a.t == b.t
        np.testing.assert_array_equal(a.nut_position_m, b.nut_position_m)
        np.testing.assert_array_equal(a.leg_force_n, b.leg_force_n)
        np.testing.assert_allclose(a.pose.p, b.pose.p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.twist, 0.5 * (now[k - 1].twist + now[k].twist), atol=1e-12)
        np.testing.assert_array_equal(a.accel, now[k].accel)  # the difference centred at k − 1
    moving = np.array([np.abs(s.twist).max() for s in now[1:]])
    assert moving.max() > 1e-4  # the test moved the platform


def test_timing_is_checked(machine_config: MachineConfig) -> None:
    hexapod, dynamics = build_hexapod(machine_config)
    with pytest.raises(ValueError, match="timing must be"):
        StateEstimator(machine_config, hexapod, dynamics, timing="later")
    with pytest.raises(ValueError, match="needs accel_source 'difference'"):
        StateEstimator(
            machine_config, hexapod, dynamics, timing="previous", accel_source="drive-model"
        )


def _six_component(machine: MachineConfig, timing: str) -> tuple[str, np.ndarray, np.ndarray]:
    """The six-component sine on the paper's specimen: end reason, record, amplitudes."""
    profile = load_profile(PROFILES / "six-component.yaml")
    specimen = load_specimen(PROFILES / "specimens" / "paper-steel.yaml")
    program = profile.program("sine")
    sim = build_machine("sim", machine, specimen=specimen, seed=0)
    settings = ControllerSettings(estimator=EstimatorSettings(state_timing=timing))
    loop = build_run(sim, program, settings)
    loop.submit("start")
    reason = loop.run().end_reason
    amplitudes = np.zeros(6)
    for info in program.channel_info():
        amplitudes[info.dof_index] = info.amplitude
    return reason, np.concatenate(loop.recorder.drain()), amplitudes


def _six_component_p95(machine: MachineConfig, timing: str) -> tuple[str, np.ndarray]:
    """The end reason and the p95 following error per loaded channel, /A."""
    reason, data, amplitudes = _six_component(machine, timing)
    return reason, np.array([f.error_p95 for f in dof_figures(data, amplitudes)])


@pytest.mark.slow
def test_previous_timing_keeps_a_resolved_plant_stable(machine_config: MachineConfig) -> None:
    """Six-component sine on the paper's (constant) specimen, 16 substeps, drives interpolating:
    with the present timing Mz goes unstable (the machine's 4 kN·m Mz limit stops it at
    5.7 kN·m; with the set-point rate-unlimited it ran on at a p95 of 1,412 % of A), with the
    previous one every channel follows (measured 1.6-2.1 %; 3.2-3.6 % before the record carried
    the command of the state's instant)."""
    resolved = machine_config.resolved_plant(16)
    reason, present = _six_component_p95(resolved, "present")
    assert reason.startswith("limit machine.wrench on Mz") or present[5] > 1.0, (reason, present)
    reason, late = _six_component_p95(resolved, "previous")
    assert reason == "program completed", reason
    assert np.all(late < 0.05), late


def _six_component_record(machine: MachineConfig, timing: str) -> np.ndarray:
    reason, data, _ = _six_component(machine, timing)
    assert reason == "program completed", reason
    return data


def _matches(record: np.ndarray) -> dict[int, np.ndarray]:
    """RMS of meas[r] − true[r + s] per channel, for s = −1, 0, 1."""
    meas, true = record[:, ch.span("meas")], record[:, ch.span("true")]
    n = len(record)
    return {
        s: np.sqrt(
            np.mean(
                (meas[max(0, -s) : n - max(0, s)] - true[max(0, s) : n + min(0, s)]) ** 2, axis=0
            )
        )
        for s in (-1, 0, 1)
    }


@pytest.mark.parametrize("substeps", [1, 8])
def test_previous_timing_records_the_command_and_truth_of_its_instant(
    machine_config: MachineConfig, substeps: int
) -> None:
    """The previous timing's wrench is of the previous tick (of the present one with a single
    substep, where the cells' triangle mean is the present sample): its row carries the
    command and the simulator's truth of that instant, so the record's following error is not
    a tick's slope."""
    machine = machine_config.resolved_plant(substeps)
    present = _six_component_record(machine, "present") if substeps == 1 else None
    late = _six_component_record(machine, "previous")
    match = _matches(late)
    assert np.all(match[0] < match[1]) and np.all(match[0] < match[-1]), match
    if present is not None:  # one substep: no lag, the command rows are the present run's
        cmd = ch.span("cmd")
        np.testing.assert_array_equal(late[:, cmd], present[:, cmd])


def test_auto_timing_follows_the_machines_cells(machine_config: MachineConfig) -> None:
    """``state_timing: auto`` (the default): 'previous' on the simulator with plant substeps
    (its cells oversampled: the resolved plant's estimator), 'present' at one substep and where
    the cells are not to be used; an explicit setting always wins."""
    specimen = load_specimen(PROFILES / "specimens" / "paper-steel.yaml")
    resolved = machine_config.resolved_plant(8)
    rates = machine_config.rates.model_copy(update={"plant_substeps": 1})
    machine_config = machine_config.model_copy(update={"rates": rates})  # whatever the default
    program = load_profile(PROFILES / "six-component.yaml").program("sine")

    def timing(machine: MachineConfig, **est: object) -> str:
        sim = build_machine("sim", machine, specimen=specimen, seed=0)
        settings = ControllerSettings(estimator=EstimatorSettings(**est))
        return build_run(sim, program, settings).estimator.timing

    assert EstimatorSettings().state_timing == "auto"
    assert timing(machine_config) == "present"
    assert timing(resolved) == "previous"
    assert timing(resolved, oversampled_cells=False) == "present"
    assert timing(resolved, state_timing="present") == "present"
    assert timing(machine_config, state_timing="previous") == "previous"
