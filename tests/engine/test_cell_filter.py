"""The load cells' decimation-filtered channel (engine.plant.Plant.leg_force_filtered_n) and the
estimator's use of it with ``timing='previous'``: a triangle over the substep samples of the
last two periods, whose weights are those of the central second difference, so eq. (4) balances
at the platform's leg modes (docs/step-halving.md)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from engine.build import build_hexapod, build_machine
from engine.estimator import StateEstimator
from engine.machine import LegCommand, Reading, SimMachine, mean_reading
from engine.machine_config import MachineConfig
from engine.specimens import SpecimenConfig

Array = NDArray[np.float64]


def _resolved(machine: MachineConfig, substeps: int) -> MachineConfig:
    actuator = machine.actuator.model_copy(update={"setpoint_interpolation": "linear"})
    rates = machine.rates.model_copy(update={"plant_substeps": substeps})
    return machine.model_copy(update={"actuator": actuator, "rates": rates})


def _recording(machine: SimMachine) -> list[Array]:
    """Every substep's true leg forces, in order (wraps the plant's step)."""
    plant, samples = machine.plant, []
    step = plant._substep

    def recorded(*args: object) -> None:
        step(*args)  # type: ignore[arg-type]
        samples.append(plant.leg_force_n.copy())

    plant._substep = recorded  # type: ignore[method-assign,assignment]
    return samples


@pytest.mark.parametrize("substeps", [1, 3, 8])
def test_filtered_channel_is_the_triangle_over_two_periods(
    machine_config: MachineConfig, paper_steel: SpecimenConfig, substeps: int
) -> None:
    machine = build_machine(
        "sim", _resolved(machine_config, substeps), specimen=paper_steel, seed=0
    )
    assert isinstance(machine, SimMachine)
    machine.enable()
    samples = _recording(machine)
    q = machine.plant.actuators.q.copy()
    # An independent construction of the weights: two boxcars of N samples convolved.
    weights = np.convolve(np.ones(substeps), np.ones(substeps)) / substeps**2
    pattern = np.array([1.0, -1.0, 0.5, -0.5, 1.0, -1.0])
    for k in range(12):
        machine.write(LegCommand(q + 1e-5 * pattern * (k % 3), np.zeros(6)))  # steps: modes ring
        if len(samples) < len(weights):
            continue
        window = np.array(samples[-len(weights) :][::-1])  # newest first
        filtered = machine.plant.leg_force_filtered_n
        assert filtered is not None
        np.testing.assert_allclose(filtered, weights @ window, rtol=0, atol=1e-9)
        if substeps == 1:
            np.testing.assert_array_equal(filtered, machine.plant.leg_force_n)
    spread = np.ptp(np.array(samples), axis=0)
    assert spread.max() > 100.0  # the steps moved the leg forces by more than the cells' noise


def test_filtered_channel_carries_the_cells_offset_and_noise(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    machine = build_machine("sim", _resolved(machine_config, 4), specimen=paper_steel, seed=0)
    assert isinstance(machine, SimMachine)
    readings = [machine.read() for _ in range(3)]
    for r in readings:  # at rest the triangle of a constant force is the force: same reading
        assert r.leg_force_filtered_n is not None
        np.testing.assert_array_equal(r.leg_force_filtered_n, r.leg_force_n)
    assert np.ptp([r.leg_force_n for r in readings], axis=0).max() > 0  # noise, drawn per tick
    tared = mean_reading(readings)
    assert tared.leg_force_filtered_n is not None
    np.testing.assert_allclose(tared.leg_force_filtered_n, tared.leg_force_n, atol=1e-12)
    bare = Reading(0.0, np.zeros(6), np.zeros(6), np.zeros(6), True)
    assert mean_reading([bare, readings[0]]).leg_force_filtered_n is None  # not all have it


def _residual(machine: SimMachine, estimator: StateEstimator, ticks: int) -> Array:
    """|F̂_e − F_e| per tick, F̂_e of the previous timing against the truth of its instant, with
    the nuts stepped every 20 ms (a square wave of 10 µm: the edges ring the leg modes)."""
    machine.enable()
    estimator.tare(machine.read())
    q0 = machine.plant.actuators.q.copy()
    pattern = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # alternating legs: yaw
    truths, estimates = [], []
    for k in range(ticks):
        q = q0 + 1e-5 * pattern * ((k // 20) % 2)
        machine.write(LegCommand(q, np.zeros(6)))
        truths.append(machine.truth().wrench)
        estimates.append(estimator.update(machine.read()).wrench)
    # the previous timing's state at tick k is the instant of tick k − 1
    return np.abs(np.array(estimates[2:]) - np.array(truths[1:-1]))


def test_eq_4_balances_at_the_leg_modes_with_the_filtered_cells(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """16 substeps (the yaw mode resolved), the paper's specimen softened to 10 % in torsion
    and bending so the legs carry mostly the platform's inertia: with the cells' samples the
    Mz residual is the mode's inertia force that the 1 kHz difference misses; with the filtered
    channel the two sides of eq. (4) carry the same weights (measured: Mz RMS 1.87 → 0.62
    N·m, the rest the cells' noise). The stiff axes are left out: there the specimen's own
    wrench rings at the axial modes and the filtered estimate is its triangle mean, not the
    instantaneous value the truth gives."""
    cfg = _resolved(machine_config, 16)
    axial_shear = list(paper_steel.stiffness)[:3]
    soft = paper_steel.model_copy(update={"stiffness": [*axial_shear, 2e3, 2e3, 2e3]})
    rms = {}
    for filtered in (False, True):
        machine = build_machine("sim", cfg, specimen=soft, seed=0)
        assert isinstance(machine, SimMachine)
        hexapod, dynamics = build_hexapod(cfg)
        estimator = StateEstimator(
            cfg, hexapod, dynamics, timing="previous", filtered_cells=filtered
        )
        rms[filtered] = np.sqrt(np.mean(_residual(machine, estimator, 200) ** 2, axis=0))
    assert rms[True][5] < 0.4 * rms[False][5], rms
    assert rms[True][5] < 1.0, rms
    assert np.all(rms[True][3:5] < 1.25 * rms[False][3:5]), rms  # the bending axes: noise
