"""The plant's compiled substep loop (engine.kernels_plant.linear_substeps) against its Python one:
the same arithmetic, so a linear specimen's run agrees to rounding whichever path integrates it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from engine import plant_periods
from engine.build import build_machine
from engine.machine import SimMachine
from engine.machine_config import MachineConfig
from engine.plant import Plant, PlantTruth
from engine.specimens import SpecimenConfig, load_specimen
from engine.specimens.config import FractureConfig

from .conftest import PROFILES

Array = NDArray[np.float64]
YAW = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


def _drive(plant: Plant, ticks: int, compiled: bool) -> Array:
    """Yaw sine plus an axial square on the nuts (the modes ring at each edge); per tick the
    truth's wrench, the leg forces, the substep samples, the drives and the pose."""
    if not compiled:
        plant._compiled_specimen = lambda: False  # type: ignore[method-assign]
    plant.start_test_clock()
    q0, rows = plant.actuators.q.copy(), []
    w = 2 * np.pi * 3.0
    for k in range(ticks):
        t = k * plant.machine.dt_s
        plant.advance(
            q0 + 2e-5 * YAW * np.sin(w * t) + 1e-5 * ((k // 50) % 2),
            2e-5 * YAW * w * np.cos(w * t),
        )
        truth, samples = plant.truth(), plant.leg_force_samples_n
        assert samples is not None
        rows.append(
            np.concatenate(
                [
                    truth.wrench,
                    truth.leg_force_n,
                    samples.ravel(),
                    truth.nut_position_m,
                    truth.nut_velocity_m_s,
                    truth.pose.p,
                    truth.twist,
                ]
            )
        )
    return np.array(rows)


@pytest.mark.parametrize("interpolation", ["hold", "linear"])
@pytest.mark.parametrize("specimen", ["paper-softening", "coupled-example"])
def test_compiled_substeps_agree_with_the_python_loop(
    machine_config: MachineConfig, interpolation: str, specimen: str
) -> None:
    actuator = machine_config.actuator.model_copy(update={"setpoint_interpolation": interpolation})
    rates = machine_config.rates.model_copy(update={"plant_substeps": 8})
    config = machine_config.model_copy(update={"actuator": actuator, "rates": rates})
    spec = load_specimen(PROFILES / "specimens" / f"{specimen}.yaml")
    runs = {}
    for compiled in (True, False):
        machine = build_machine("sim", config, specimen=spec, seed=0)
        assert isinstance(machine, SimMachine)
        machine.enable()
        runs[compiled] = _drive(machine.plant, 900, compiled)  # past the 0.7-0.8 s ramp
    bounds = {
        "wrench": 0,
        "leg forces": 6,
        "nuts": 60,
        "nut rates": 66,
        "position": 72,
        "twist": 75,
    }
    ends = [*list(bounds.values())[1:], 81]
    groups = {name: slice(a, b) for (name, a), b in zip(bounds.items(), ends, strict=True)}
    assert np.abs(runs[False][:, :6]).max() > 1e3  # the run loads the specimen
    for name, cols in groups.items():
        a, b = runs[True][:, cols], runs[False][:, cols]
        scale = np.abs(b).max()
        assert np.abs(a - b).max() <= 1e-9 * scale, f"{name}: {np.abs(a - b).max()} of {scale}"


def test_a_force_watching_specimen_takes_the_python_loop(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """A max-force crack criterion must see every substep's force: no compiled period."""
    criterion = FractureConfig(max_force=[1e9] * 6)
    cracking = paper_steel.model_copy(update={"fracture": criterion})
    rates = machine_config.rates.model_copy(update={"plant_substeps": 4})
    config = machine_config.model_copy(update={"rates": rates})
    machine = build_machine("sim", config, specimen=cracking, seed=0)
    assert isinstance(machine, SimMachine)
    assert not machine.plant._compiled_specimen()
    plain = build_machine("sim", config, specimen=paper_steel, seed=0)
    assert isinstance(plain, SimMachine)
    assert plain.plant._compiled_specimen()


def test_the_period_end_is_the_python_substeps_clock(machine_config: MachineConfig) -> None:
    """The compiled periods' clock (period_end, substep_test_times) is the one the Python
    substeps reach, t += h a substep, bit for bit: 0.125 ms is a binary fraction but the plant's
    clock after the tare is not, so t + n h would differ from it in some periods."""
    rates = machine_config.rates.model_copy(update={"plant_substeps": 8})
    config = machine_config.model_copy(update={"rates": rates})
    spec = load_specimen(PROFILES / "specimens" / "paper-softening.yaml")
    machine = build_machine("sim", config, specimen=spec, seed=0)
    assert isinstance(machine, SimMachine)
    plant = machine.plant
    plant._compiled_specimen = lambda: False  # type: ignore[method-assign]
    machine.enable()
    plant.t = 0.1  # not a binary fraction
    plant.start_test_clock()
    plant.t = 0.1 + 1e-3 / 3
    q, differs = plant.actuators.q.copy(), 0
    for _ in range(200):
        end, times = plant.period_end(), plant.substep_test_times()
        differs += end != plant.t + plant.substeps * plant.h_s
        plant.advance(q, np.zeros(6))  # the Python substeps
        assert plant.t == end
        assert times[-1] == plant.test_time_s
        assert len(times) == plant.substeps
    assert differs > 0  # the accumulation matters


def test_the_period_views_tile_their_layout() -> None:
    """kernels_plant.period_views's views tile PERIOD_SCRATCH in order: each view starts where the
    last ended, with the layout's shape, and together they cover the workspace exactly (an
    offset typed wrong there would alias two of the period's arrays)."""
    from engine import kernels_plant as kp

    ws = np.arange(kp.N_PERIOD_SCRATCH, dtype=np.float64)
    views = kp.period_views(ws)
    assert len(views) == len(kp.PERIOD_SCRATCH)
    start = 0
    for view, (name, shape) in zip(views, kp.PERIOD_SCRATCH, strict=True):
        size = int(np.prod(shape))
        assert view.shape == shape, name
        np.testing.assert_array_equal(view.ravel(), ws[start : start + size], err_msg=name)
        start += size
    assert start == kp.N_PERIOD_SCRATCH


def _truth_arrays(truth: PlantTruth) -> list[Array]:
    return [
        truth.pose.p, truth.pose.R, truth.twist, truth.deformation, truth.wrench,
        truth.leg_force_n, truth.nut_position_m, truth.nut_velocity_m_s, truth.stiffness,
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("specimen", "compiled"),
    [("paper-softening", True), ("paper-softening", False), ("smooth-steel-4340", True)],
)
def test_a_truth_keeps_its_instants_values_while_the_plant_runs_on(
    machine_config: MachineConfig, specimen: str, compiled: bool
) -> None:
    """truth() hands out the plant's own arrays, not copies: the plant must never write into
    a state array it has made. Every array of every truth taken over a run (the compiled linear
    period, the Python substeps, the compiled fatigue period) still holds its instant's values
    at the run's end, and the instants differ (the check sees the state move)."""
    cfg = load_specimen(PROFILES / "specimens" / f"{specimen}.yaml")
    machine = build_machine("sim", machine_config.resolved_plant(), specimen=cfg, seed=0)
    assert isinstance(machine, SimMachine)
    machine.enable()
    plant = machine.plant
    if not compiled:
        plant._compiled_specimen = lambda: False  # type: ignore[method-assign]
    plant.start_test_clock()
    q0, kept = plant.actuators.q.copy(), []
    for k in range(300):
        plant.advance(q0 + 2e-5 * YAW * np.sin(0.05 * k), 2e-5 * YAW * 50.0 * np.cos(0.05 * k))
        truth = plant.truth()
        kept.append((truth, [a.copy() for a in _truth_arrays(truth)]))
    for truth, values in kept:
        for now, then in zip(_truth_arrays(truth), values, strict=True):
            assert np.array_equal(now, then)
    first, last = kept[0][1], kept[-1][1]
    assert all(not np.array_equal(a, b) for a, b in zip(first[:8], last[:8], strict=True))


def test_a_failed_period_leaves_the_plant_at_its_start(
    machine_config: MachineConfig, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A compiled period that fails part way (a singular Jacobian) raises, and the plant is
    where the period started: the legs' IK, which the period advances in place, is made again
    from the pose, and the handed-out state is untouched."""
    cfg = load_specimen(PROFILES / "specimens" / "paper-softening.yaml")
    machine = build_machine("sim", machine_config.resolved_plant(), specimen=cfg, seed=0)
    assert isinstance(machine, SimMachine)
    machine.enable()
    plant = machine.plant
    q0 = plant.actuators.q.copy()
    for k in range(20):
        plant.advance(q0 + 1e-5 * YAW * k, np.zeros(6))
    before = plant.truth()
    values = [a.copy() for a in _truth_arrays(before)]
    legs = plant.hexapod.legs(plant.pose)
    real = plant_periods.kp.linear_substeps

    def failing(*args: Any) -> bool:
        for a in plant.period_work()[8:12]:  # the legs' arrays, scribbled on as a failure might
            a[...] = np.nan
        return False

    monkeypatch.setattr(plant_periods.kp, "linear_substeps", failing)
    with pytest.raises(np.linalg.LinAlgError, match="Singular"):
        plant.advance(q0, np.zeros(6))
    monkeypatch.setattr(plant_periods.kp, "linear_substeps", real)
    for now, then in zip(_truth_arrays(plant.truth()), values, strict=True):
        assert np.array_equal(now, then)
    got = plant._legs
    for a, b in zip(
        (got.lengths, got.units, got.arms, got.jacobian),
        (legs.lengths, legs.units, legs.arms, legs.jacobian),
        strict=True,
    ):
        assert np.array_equal(a, b)
    plant.advance(q0, np.zeros(6))  # and it runs on
    assert np.isfinite(plant.truth().wrench).all()


def test_the_periods_kept_arguments_follow_what_they_were_made_from(
    machine_config: MachineConfig,
) -> None:
    """linear_law() and period_constants() are made once, and again when the specimen or the
    dynamics, the unloaded pose or the drives are replaced: never a stale K0 or pose."""
    soft = load_specimen(PROFILES / "specimens" / "paper-softening.yaml")
    machine = build_machine("sim", machine_config, specimen=soft, seed=0)
    assert isinstance(machine, SimMachine)
    plant = machine.plant
    law, constants = plant.linear_law(), plant.period_constants()
    assert plant.linear_law() is law and plant.period_constants() is constants
    assert law[4] is plant.specimen.elastic_stiffness
    stiff = build_machine(
        "sim",
        machine_config,
        specimen=load_specimen(PROFILES / "specimens" / "paper-steel.yaml"),
        seed=0,
    )
    assert isinstance(stiff, SimMachine)
    plant.specimen = stiff.plant.specimen
    assert plant.linear_law()[4] is stiff.plant.specimen.elastic_stiffness
    plant.unloaded_pose = plant.hexapod.home.displaced(np.array([0, 0, 1e-4, 0, 0, 0]))
    assert plant.period_constants()[2] is plant.unloaded_pose.p
    plant.actuators = stiff.plant.actuators
    assert plant.period_constants()[8] is stiff.plant.actuators._const
