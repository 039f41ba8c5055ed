"""The state estimator (engine/estimator.py) against the simulator's ground truth.

Machine: the default machine file (load cells with up to ±20 N offset, 3 N white noise, 20-bit
quantisation; 20-bit encoders). Specimen: the paper's, 2e8 N/m and 2e4 N·m/rad (paper-steel).
Per-tick noise of the estimated wrench with these cells: σ ≈ 4.5 N on Fx, Fy, 6 N on Fz and
0.55 N·m on the moments.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.typing import NDArray

from engine import kernels_sensing as ks
from engine.build import EstimatorSettings, build_hexapod, build_machine, state_timing
from engine.errors import KinematicsError, MachineFault
from engine.estimator import StateEstimator
from engine.machine import LegCommand, Reading, SimMachine, mean_reading
from engine.machine_config import MachineConfig
from engine.runloop import TARE_S
from engine.specimens import SpecimenConfig

Array = NDArray[np.float64]

REST_TICKS = 500
# All six components loaded; 300 N·m is ~15 mrad on the paper's torsion stiffness, so the
# geometry is far from linear (see tests/engine/test_plant.py): the estimator must be exact anyway.
STATIC_WRENCH = np.array([4.0e3, -3.0e3, 15.0e3, 300.0, -250.0, 200.0])  # N, N·m


# -- fixtures -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def quiet_machine_config(machine_config: MachineConfig) -> MachineConfig:
    """The default machine with noise-free load cells (offsets and quantisation kept)."""
    sensors = machine_config.sensors.model_copy(update={"load_cell_noise_n": 0.0})
    return machine_config.model_copy(update={"sensors": sensors})


@pytest.fixture
def sim_machine(machine_config: MachineConfig, paper_steel: SpecimenConfig) -> SimMachine:
    machine = build_machine("sim", machine_config, specimen=paper_steel, seed=0)
    assert isinstance(machine, SimMachine)
    machine.enable()
    return machine


@pytest.fixture
def quiet_sim_machine(
    quiet_machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> SimMachine:
    machine = build_machine("sim", quiet_machine_config, specimen=paper_steel, seed=0)
    assert isinstance(machine, SimMachine)
    machine.enable()
    return machine


def estimator_for(machine: SimMachine) -> StateEstimator:
    """The estimator a run builds for this machine (its ``auto`` timing, engine.build)."""
    hexapod, dynamics = build_hexapod(machine.config)
    timing = state_timing(machine, EstimatorSettings())
    return StateEstimator(machine.config, hexapod, dynamics, timing=timing)


def rest_wrenches(machine: SimMachine, estimator: StateEstimator, ticks: int) -> Array:
    """(ticks, 6) estimated wrench with the drives holding their rest position."""
    out = np.empty((ticks, 6))
    for k in range(ticks):
        machine.hold()
        out[k] = estimator.update(machine.read()).wrench
    return out


# -- tare -----------------------------------------------------------------------------------------
def test_untared_estimate_is_off_by_the_offsets(sim_machine: SimMachine) -> None:
    """Without tare the ±20 N cell offsets show up in the wrench: the tare tests have teeth."""
    est = estimator_for(sim_machine)
    w = rest_wrenches(sim_machine, est, 200).mean(axis=0)
    assert np.max(np.abs(w[:3])) > 20.0  # N (seed 0: 39.8 N on Fy)
    assert np.max(np.abs(w[3:])) > 2.0  # N·m (seed 0: 5.2 N·m on Mx)


def test_tare_zeroes_offsets_and_weight(quiet_sim_machine: SimMachine) -> None:
    """Noise-free cells: after tare the platform's weight and the offsets vanish from F̂_e."""
    est = estimator_for(quiet_sim_machine)
    est.tare(quiet_sim_machine.read())
    w = rest_wrenches(quiet_sim_machine, est, REST_TICKS)
    # what is left is the 0.1 N quantum of the 20-bit cells
    assert np.max(np.abs(w[:, :3])) < 0.5  # N
    assert np.max(np.abs(w[:, 3:])) < 0.05  # N·m
    np.testing.assert_allclose(est.offset_n, quiet_sim_machine.load_cells.offset_n, atol=0.1)


def test_tare_residual_is_the_tare_readings_noise(sim_machine: SimMachine) -> None:
    """Noisy cells: tare is exact up to the noise of the one reading it takes."""
    reading = sim_machine.read()
    true_force = sim_machine.plant.leg_force_n + sim_machine.load_cells.offset_n
    noise_n = reading.leg_force_n - true_force  # that reading's noise (and quantisation)
    est = estimator_for(sim_machine)
    est.tare(reading)
    w = rest_wrenches(sim_machine, est, REST_TICKS)
    jac = sim_machine.plant.hexapod.legs(sim_machine.plant.pose).jacobian
    predicted_bias = -jac.T @ noise_n
    # per-tick noise σ/√n plus a margin: 4 standard errors of the mean
    tol = 4 * w.std(axis=0) / np.sqrt(REST_TICKS)
    assert np.all(np.abs(w.mean(axis=0) - predicted_bias) < tol)
    # and the per-tick noise is what the load cells put in (σ = 3 N per cell)
    assert np.all(w[:, :3].std(axis=0) < 8.0)
    assert np.all(w[:, 3:].std(axis=0) < 0.8)


def test_tare_over_the_run_loops_readings_makes_the_rest_wrench_zero(
    sim_machine: SimMachine,
) -> None:
    """Tared from one reading, seed 0 leaves [6.7, -2.4, 0.2] N, [0.38, 0.88, 0.04] N·m at rest
    (the test above: that reading's noise). The run loop's 0.1 s of readings leave σ/√100, about
    0.45 N and 0.055 N·m per component; the bounds are ~4.5 of those."""
    est = estimator_for(sim_machine)
    n = round(TARE_S / sim_machine.config.dt_s)
    readings = []
    for _ in range(n):
        sim_machine.hold()
        readings.append(sim_machine.read())
    est.tare(readings)
    w = rest_wrenches(sim_machine, est, REST_TICKS).mean(axis=0)
    assert np.max(np.abs(w[:3])) < 2.0, f"mean force after tare {w[:3]} N"
    assert np.max(np.abs(w[3:])) < 0.25, f"mean moment after tare {w[3:]} N·m"


def test_mean_reading_averages_forces_and_keeps_the_last_time() -> None:
    a = Reading(0.0, np.full(6, 1.0), np.full(6, 0.5), np.zeros(6), True)
    b = Reading(0.001, np.full(6, 3.0), np.full(6, 0.7), np.ones(6), True)
    m = mean_reading([a, b])
    assert m.t == 0.001
    np.testing.assert_allclose(m.leg_force_n, 2.0)
    np.testing.assert_allclose(m.nut_position_m, 0.6)
    assert mean_reading([a]) is a
    with pytest.raises(ValueError, match="at least one"):
        mean_reading([])


# -- static load ----------------------------------------------------------------------------------
def load_statically(
    machine: SimMachine, estimator: StateEstimator, specimen: SpecimenConfig
) -> tuple[Array, Array, Array, Array]:
    """Tare at rest, move the nuts to load ~STATIC_WRENCH, settle, then average 200 ticks.

    Returns the mean estimated wrench and deformation and the mean true ones.
    """
    estimator.tare(machine.read())
    hexapod = machine.plant.hexapod
    jac = hexapod.legs(hexapod.home).jacobian
    compliance = jac @ np.linalg.inv(specimen.stiffness_matrix) @ jac.T + np.eye(6) / (
        machine.config.stiffness.series_stiffness_n_m
    )
    q = machine.plant.actuators.q + compliance @ np.linalg.solve(jac.T, STATIC_WRENCH)
    command = LegCommand(q, np.zeros(6))
    for _ in range(300):  # settle: servo and platform modes die out in ~30 ms
        machine.write(command)
        estimator.update(machine.read())
    est_w, est_d, true_w, true_d = [], [], [], []
    for _ in range(200):
        machine.write(command)
        state = estimator.update(machine.read())
        truth = machine.truth()
        est_w.append(state.wrench)
        est_d.append(state.deformation)
        true_w.append(truth.wrench)
        true_d.append(truth.deformation)
    return tuple(np.mean(x, axis=0) for x in (est_w, est_d, true_w, true_d))  # type: ignore[return-value]


def test_static_load_wrench_matches_truth(
    sim_machine: SimMachine, paper_steel: SpecimenConfig
) -> None:
    est = estimator_for(sim_machine)
    est_w, _, true_w, _ = load_statically(sim_machine, est, paper_steel)
    # the load is what was asked for (within the geometric non-linearity of 300 N·m)
    assert np.all(np.abs(true_w) > 0.5 * np.abs(STATIC_WRENCH))
    rel = np.abs(est_w - true_w) / np.abs(true_w)
    assert np.all(rel < 0.005), f"relative wrench error {rel}"  # seed 0: ≤ 0.36 % (My)


def test_static_load_deformation_matches_truth(
    sim_machine: SimMachine, paper_steel: SpecimenConfig
) -> None:
    est = estimator_for(sim_machine)
    _, est_d, _, true_d = load_statically(sim_machine, est, paper_steel)
    assert np.all(np.abs(true_d[:3]) > 10e-6)  # m: tens of µm, far above the 9.5 nm encoder
    rel = np.abs(est_d - true_d) / np.abs(true_d)
    assert np.all(rel < 0.01), f"relative deformation error {rel}"  # seed 0: ≤ 0.13 %


def test_deformation_without_compression_correction_is_wrong(
    sim_machine: SimMachine, paper_steel: SpecimenConfig
) -> None:
    """The legs' own compression (f/k_s) is comparable to the specimen's: leaving out the
    correction l = q − f/k_s misses the translations by tens of per cent."""
    est = estimator_for(sim_machine)
    _, _, _, true_d = load_statically(sim_machine, est, paper_steel)
    est.k_s = 1e30  # l = q: correction off (the strut law then gives the nut position)
    for _ in range(est.lag_ticks + 1):  # the state of an instant read after the change
        state = est.update(sim_machine.read())
    rel = np.abs(state.deformation - true_d) / np.abs(true_d)
    assert rel[2] > 0.1  # z (seed 0: 22 %)
    assert np.max(rel[:3]) > 0.5  # x, y (seed 0: 219 %, 107 %)


# -- in motion -------------------------------------------------------------------------------------
@pytest.mark.parametrize("plant", ["one-substep", "default"])
def test_leg_lengths_in_motion_follow_the_damped_strut(
    quiet_machine_config: MachineConfig, paper_steel: SpecimenConfig, plant: str
) -> None:
    """Where the nuts accelerate, the legs' damper carries part of the load-cell force, and the
    static correction l = q − f/k_s is off by c_s/k_s × the compression rate plus the gap
    between the drive's velocity at the sample and the tick's mean (5 mm/s at 10 m/s²).

    Nut set-points jump 20 µm every 25 ms (held, so the drives accelerate hard after each
    jump): measured max 10.7 nm, rms 2.5 nm from the true lengths (the encoder's count is
    9.5 nm), where the static law misses by up to 97 nm, rms 21 nm (the one-substep plant). On
    the default (resolved) plant the strut law runs over the oversampled cells with the
    previous timing, against the truth of the state's own instant: max 9.6 nm, rms 3.3 nm
    (against the present truth, or with the one-sample law there, 78.9 nm: session 12's
    census).
    """
    config = (
        quiet_machine_config if plant == "default" else quiet_machine_config.one_substep_plant()
    )
    machine = build_machine("sim", config, specimen=paper_steel, seed=0)
    assert isinstance(machine, SimMachine)
    machine.enable()
    est = estimator_for(machine)
    est.tare(machine.read())
    hexapod = machine.plant.hexapod
    k_s = machine.config.stiffness.series_stiffness_n_m
    q = machine.plant.actuators.q.copy()
    pattern = np.array([1.0, -1.0, 0.5, -0.5, 1.0, -1.0])
    err_damped, err_static, truth = [], [], []
    lag = est.lag_ticks  # the state is of the reading's instant, or of the one before
    for k in range(400):
        if k % 25 == 0:
            q = q + 20e-6 * pattern * (1 if (k // 25) % 2 == 0 else -1)
        machine.write(LegCommand(q, np.zeros(6)))
        reading = machine.read()
        state = est.update(reading)
        truth.append(hexapod.leg_lengths(machine.truth().pose))
        if k > lag:
            true_lengths = truth[k - lag]
            err_damped.append(state.legs.lengths - true_lengths)
            err_static.append(state.nut_position_m - state.leg_force_n / k_s - true_lengths)
    damped = np.max(np.abs(err_damped))
    static = np.max(np.abs(err_static))
    rms_damped = float(np.sqrt(np.mean(np.square(err_damped))))
    rms_static = float(np.sqrt(np.mean(np.square(err_static))))
    assert static > 50e-9 and rms_static > 10e-9, "the motion loads the dampers too little"
    assert damped < 15e-9, f"damped strut law misses by {damped * 1e9:.1f} nm"
    assert rms_damped < 4e-9, f"damped strut law: rms {rms_damped * 1e9:.1f} nm"


# -- sensor faults --------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("field", ["leg_force_n", "nut_position_m"])
def test_non_finite_reading_raises_machine_fault(
    sim_machine: SimMachine, field: str, value: float
) -> None:
    est = estimator_for(sim_machine)
    good = sim_machine.read()
    est.tare(good)
    est.update(good)
    bad_values = getattr(good, field).copy()
    bad_values[3] = value
    bad = dataclasses.replace(good, **{field: bad_values})
    block = good.leg_force_oversampled_n
    if field == "leg_force_n" and block is not None:
        # an oversampling converter's fault is in its block too (the sample is its last row)
        bad_block = block.copy()
        bad_block[-1, 3] = value
        bad = dataclasses.replace(bad, leg_force_oversampled_n=bad_block)
    with pytest.raises(MachineFault, match="non-finite"):
        est.update(bad)
    # the estimator is not poisoned: the next good reading estimates ~0 again
    w = est.update(good).wrench
    assert np.all(np.isfinite(w))
    assert np.max(np.abs(w[:3])) < 50.0


# -- the compiled kinematics ----------------------------------------------------------------------
def test_the_one_call_kinematics_are_the_fk_and_the_motion_calls(sim_machine: SimMachine) -> None:
    """FK and θ̇ in one compiled call (kernels_sensing.forward_motion) against Hexapod.forward
    and estimate_motion from the same start, on a platform driven about: the same pose and
    twist bit for bit (the Jacobian with them); a reading no pose explains raises FK's error."""
    est = estimator_for(sim_machine)
    first = sim_machine.read()
    est.tare(first)
    est.update(first)
    hexapod, moved = est.hexapod, 0.0
    for k in range(60):
        nuts = first.nut_position_m + 2e-5 * np.sin(0.2 * k + np.arange(6))
        sim_machine.write(LegCommand(nuts, np.zeros(6)))
        guess, twist0, accel0, prev = est.pose, est._twist, est._accel, est._prev_lengths
        est.update(sim_machine.read())
        lengths = est._prev_lengths
        fk = hexapod.forward(lengths, guess)
        twist, accel, mid = np.empty(6), np.empty(6), np.empty(6)
        difference = est.accel_source == "difference"
        assert ks.estimate_motion(
            lengths, prev, True, fk.state.jacobian, twist0, accel0, est.dt_s, est._a_v,
            est._a_a, difference, twist, accel, mid,
        )  # fmt: skip
        assert np.array_equal(est.pose.p, fk.pose.p)
        assert np.array_equal(est.pose.R, fk.pose.R)
        assert np.array_equal(est._last_fk.state.jacobian, fk.state.jacobian)
        assert np.array_equal(est._twist, twist)
        moved = max(moved, float(np.abs(twist).max()))
    assert moved > 1e-4  # the platform moved: θ̇ was not trivially zero
    far = dataclasses.replace(first, nut_position_m=first.nut_position_m + 0.5)
    with pytest.raises(KinematicsError, match="forward kinematics"):
        est.update(far)
