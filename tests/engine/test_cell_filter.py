"""The oversampled load cells (Reading.leg_force_oversampled_n: N samples per period from a plant
with N substeps) and the estimator's use of them with ``timing='previous'``: the strut
deflection integrated over the samples, and eq. (4)'s forces as the triangle mean of the last
2N − 1 samples, whose weights are those of the central second difference, so eq. (4) balances
at the platform's leg modes (engine.estimator, docs/step-halving.md)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from engine import kernels_sensing as ks
from engine.build import build_hexapod, build_machine
from engine.estimator import StateEstimator
from engine.machine import CellAmplifier, LegCommand, Reading, SimMachine, mean_reading
from engine.machine_config import MachineConfig
from engine.specimens import SpecimenConfig

Array = NDArray[np.float64]
YAW = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # alternating legs: the platform yaws


def _sim(machine: MachineConfig, specimen: SpecimenConfig, substeps: int) -> SimMachine:
    sim = build_machine("sim", machine.resolved_plant(substeps), specimen=specimen, seed=0)
    assert isinstance(sim, SimMachine)
    return sim


def _recording(machine: SimMachine) -> list[Array]:
    """Every substep's true leg forces, in order (wraps the plant's Python step, which the
    compiled one agrees with to rounding: tests/engine/test_plant_compiled.py)."""
    plant, samples = machine.plant, []
    plant._compiled_specimen = lambda: False  # type: ignore[method-assign]
    step = plant._substep

    def recorded(*args: object) -> None:
        step(*args)  # type: ignore[arg-type]
        samples.append(plant.leg_force_n.copy())

    plant._substep = recorded  # type: ignore[method-assign,assignment]
    return samples


@pytest.mark.parametrize("substeps", [1, 3, 8])
def test_the_block_is_the_periods_substep_samples(
    machine_config: MachineConfig, paper_steel: SpecimenConfig, substeps: int
) -> None:
    machine = _sim(machine_config, paper_steel, substeps)
    machine.enable()
    samples = _recording(machine)
    q = machine.plant.actuators.q.copy()
    cells = machine.load_cells
    for k in range(6):
        machine.write(LegCommand(q + 2e-5 * YAW * (k % 3), np.zeros(6)))  # steps: modes ring
        reading = machine.read()
        noise = cells._noise[cells._i - 1]  # the row this read drew
        block = reading.leg_force_oversampled_n
        assert block is not None and block.shape == (substeps, 6)
        truth = np.array(samples[-substeps:])
        # each sample: the true force plus the cell's offset and this period's noise, to a count
        step = machine.config.sensors.load_cell_quantum_n
        expected = truth + cells.offset_n + noise
        np.testing.assert_allclose(block, expected, rtol=0, atol=0.5 * step + 1e-9)
        np.testing.assert_array_equal(block[-1], reading.leg_force_n)
        act = machine.plant.actuators  # the encoders, read in the same call as the block
        pos, vel = machine.encoders.measure(act.q, act.qd)
        np.testing.assert_array_equal(reading.nut_position_m, pos)
        np.testing.assert_array_equal(reading.nut_velocity_m_s, vel)
    spread = np.ptp(np.array(samples), axis=0)
    assert spread.max() > 100.0  # the steps moved the leg forces by more than the cells' noise


def test_one_substep_reads_as_before(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """One sample per period: the block is the sample, and the noise stream is the one a
    plain :meth:`LoadCells.measure` per tick draws (the default runs are unchanged)."""
    a, b = _sim(machine_config, paper_steel, 1), _sim(machine_config, paper_steel, 1)
    for _ in range(5):
        r = a.read()
        assert r.leg_force_oversampled_n is not None
        np.testing.assert_array_equal(r.leg_force_oversampled_n[0], r.leg_force_n)
        np.testing.assert_array_equal(r.leg_force_n, b.load_cells.measure(b.plant.leg_force_n))


def test_mean_reading_keeps_the_blocks_only_when_all_have_one(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    machine = _sim(machine_config, paper_steel, 4)
    readings = [machine.read() for _ in range(3)]
    assert np.ptp([r.leg_force_n for r in readings], axis=0).max() > 0  # noise, drawn per tick
    tared = mean_reading(readings)
    assert tared.leg_force_oversampled_n is not None
    np.testing.assert_allclose(tared.leg_force_oversampled_n[-1], tared.leg_force_n, atol=1e-9)
    bare = Reading(0.0, np.zeros(6), np.zeros(6), np.zeros(6), True)
    assert mean_reading([bare, readings[0]]).leg_force_oversampled_n is None


def test_the_triangle_mean_spans_two_periods() -> None:
    """The kernel's mean, against an independent construction: two boxcars of N convolved."""
    n = 3
    weights = np.convolve(np.ones(n), np.ones(n)) / n**2  # symmetric: newest-first order alike
    rng = np.random.default_rng(1)
    blocks = [rng.normal(1e3, 50.0, (n, 6)) for _ in range(3)]
    offset, nut = rng.normal(0, 5, 6), np.full(6, 0.7)
    tail, lowpass = np.zeros((n - 1, 6)), np.zeros(6)
    force, mean, lengths = np.empty(6), np.empty(6), np.empty(6)
    a = 0.6
    for k, block in enumerate(blocks):
        assert ks.oversampled_cells(
            block, offset, nut, np.zeros(6), tail, lowpass, weights, 2.6e8, np.full(6, a), k > 0,
            force, mean, lengths,
        )  # fmt: skip
    stream = np.concatenate(blocks) - offset  # oldest first
    window = stream[-(2 * n - 1) :][::-1]  # newest first
    np.testing.assert_allclose(mean, weights @ window, rtol=1e-12)
    np.testing.assert_array_equal(force, stream[-1])
    s = stream[n - 1] / 2.6e8  # the static deflection at the first tick's last sample …
    for f in stream[n:]:  # … then the strut's lag, f = k s + c ṡ, by implicit Euler
        s = (f / 2.6e8 + a * s) / (1 + a)
    np.testing.assert_allclose(lengths, nut - s, rtol=0, atol=1e-15)


def _residual(machine: SimMachine, estimator: StateEstimator, ticks: int) -> Array:
    """|F̂_e − F_e| per tick, F̂_e of the previous timing against the truth of its instant, with
    the nuts stepped every 20 ms (a square wave of 10 µm: the edges ring the leg modes)."""
    machine.enable()
    estimator.tare(machine.read())
    q0 = machine.plant.actuators.q.copy()
    truths, estimates = [], []
    for k in range(ticks):
        machine.write(LegCommand(q0 + 1e-5 * YAW * ((k // 20) % 2), np.zeros(6)))
        truths.append(machine.truth().wrench)
        estimates.append(estimator.update(machine.read()).wrench)
    # the previous timing's state at tick k is the instant of tick k − 1
    return np.abs(np.array(estimates[2:]) - np.array(truths[1:-1]))


def test_eq_4_balances_at_the_leg_modes_with_oversampled_cells(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """16 substeps (the yaw mode resolved), the paper's specimen at 10 % in torsion and bending
    so the legs carry mostly the platform's inertia: from the tick's sample the Mz residual is
    the mode's inertia force that the 1 kHz difference misses; from the 16 samples the two sides
    of eq. (4) carry the same weights (measured: Mz RMS 1.87 → 0.33 N·m; Mx, My 0.57/0.93 →
    0.51/0.88 N·m, the cells' noise). The stiff axes are left out: there the specimen's own
    wrench rings at the axial modes and the estimate is its triangle mean, not the
    instantaneous value the truth gives."""
    axial_shear = list(paper_steel.stiffness)[:3]
    soft = paper_steel.model_copy(update={"stiffness": [*axial_shear, 2e3, 2e3, 2e3]})
    rms = {}
    for oversampled in (False, True):
        machine = _sim(machine_config, soft, 16)
        hexapod, dynamics = build_hexapod(machine.config)
        estimator = StateEstimator(
            machine.config, hexapod, dynamics, timing="previous", oversampled_cells=oversampled
        )
        rms[oversampled] = np.sqrt(np.mean(_residual(machine, estimator, 200) ** 2, axis=0))
    assert rms[True][5] < 0.25 * rms[False][5], rms
    assert rms[True][5] < 0.5, rms
    assert np.all(rms[True][3:5] < rms[False][3:5]), rms


def test_the_triangle_mean_makes_eq_4_exact_on_the_substep_plant(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """The identity behind the estimator, on the plant's own truth (no sensors): with N
    substeps, M (θ_k − 2θ_(k−1) + θ_(k−2))/T² equals the triangle mean of J_lᵀ f − F_e − C θ̇ − G
    over the substep ends, at the leg modes too. The tick's own sample in its place (what one
    sample per period gives) leaves the modes' inertia force: measured Mz RMS 1.44 N·m from the
    sample, 7e-10 N·m (rounding) from the mean, every channel below 2e-8."""
    axial_shear = list(paper_steel.stiffness)[:3]
    soft = paper_steel.model_copy(update={"stiffness": [*axial_shear, 2e3, 2e3, 2e3]})
    n = 8
    machine = _sim(machine_config, soft, n)
    plant = machine.plant
    _, dynamics = build_hexapod(machine.config)
    balance: list[Array] = []  # J_lᵀ f − F_e − C θ̇ − G at every substep end
    step = plant._substep

    def recorded(*args: object) -> None:
        step(*args)  # type: ignore[arg-type]
        _, bias = dynamics.terms(plant.pose, plant.twist)
        jac = plant._legs.jacobian
        balance.append(jac.T @ plant.leg_force_n - plant._wrench - bias)

    plant._substep = recorded  # type: ignore[method-assign,assignment]
    plant._compiled_specimen = lambda: False  # type: ignore[method-assign]
    machine.enable()
    q0 = plant.actuators.q.copy()
    poses = []
    for k in range(120):
        machine.write(LegCommand(q0 + 1e-5 * YAW * ((k // 20) % 2), np.zeros(6)))
        poses.append(plant.pose)
    weights = np.convolve(np.ones(n), np.ones(n)) / n**2
    dt = machine.config.dt_s
    hat, sample = [], []
    for k in range(2, len(poses)):
        d2 = poses[k].displacement_from(poses[k - 1]) - poses[k - 1].displacement_from(poses[k - 2])
        mass, _ = dynamics.terms(poses[k - 1], np.zeros(6))
        inertia = mass @ d2 / dt**2
        window = np.array(balance[(k + 1) * n - (2 * n - 1) : (k + 1) * n][::-1])  # newest first
        hat.append(weights @ window - inertia)
        sample.append(balance[k * n - 1] - inertia)  # the tick k − 1 sample
    rms_hat = np.sqrt(np.mean(np.square(hat[10:]), axis=0))
    rms_sample = np.sqrt(np.mean(np.square(sample[10:]), axis=0))
    assert rms_sample[5] > 1.0, rms_sample  # the steps rang the yaw mode
    assert np.all(rms_hat < 1e-6), rms_hat  # N and N·m: exact to rounding


def test_the_amplifiers_filters_give_the_estimator_the_same_state(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """The CAN drives' amplifier (engine.machine.CellAmplifier, raw units, running since power
    on) and the estimator's own filters over the oversampled block (tared, restarted at the
    tare) give the estimator the same state once the low-pass has forgotten its start: the
    lag's memory falls by (a/(1 + a))^N = 4e-4 a tick at 8 substeps."""
    machine = _sim(machine_config, paper_steel, 8)
    st = machine.config.stiffness
    tau = st.leg_damping_n_s_m / st.series_stiffness_n_m
    amplifier = CellAmplifier(8, machine.config.dt_s, np.full(6, tau))
    hexapod, dynamics = build_hexapod(machine.config)
    on_block, on_filters = (
        StateEstimator(machine.config, hexapod, dynamics, timing="previous") for _ in range(2)
    )
    machine.enable()
    q0 = machine.plant.actuators.q.copy()
    wrenches: list[tuple[Array, Array]] = []
    for k in range(40):
        reading = machine.read()
        assert reading.leg_force_oversampled_n is not None
        lowpass, sinc2 = amplifier.filter(reading.leg_force_oversampled_n)
        filtered = Reading(
            t=reading.t,
            leg_force_n=lowpass,
            nut_position_m=reading.nut_position_m,
            nut_velocity_m_s=reading.nut_velocity_m_s,
            enabled=True,
            leg_force_lowpass_n=lowpass,
            leg_force_sinc2_n=sinc2,
        )
        if k == 0:
            on_block.tare(reading)
            on_filters.tare(filtered)
            continue
        a, b = on_block.update(reading), on_filters.update(filtered)
        assert on_block.lag_ticks == on_filters.lag_ticks == 1
        wrenches.append((a.wrench, b.wrench))
        step = 2e-5 * (YAW + 1.0) * ((k // 10) % 2)  # every other leg: Fz and Mz, the modes ring
        machine.write(LegCommand(q0 + step, np.zeros(6)))
    for a, b in wrenches[5:]:
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-6 * np.max(np.abs(a)) + 1e-6)
    assert max(float(np.max(np.abs(a))) for a, _ in wrenches) > 1e3  # N: the steps load it
