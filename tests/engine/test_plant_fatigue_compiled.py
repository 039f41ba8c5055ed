"""The resolved plant's compiled substeps for a fatigue specimen
(engine.kernels_plant_fatigue.fatigue_substeps) against its Python substeps: the same run bit
for bit, through first loading, reversals booked mid-period, softening, fracture and the
runaway after it."""

from __future__ import annotations

import numpy as np
import pytest

from engine import plant_periods
from engine.build import ControllerSettings, build_machine, build_run
from engine.commands import Program, Sine
from engine.fatigue import FatigueSpecimen
from engine.fatigue.compensation import CompensationSettings, PeakValleyCompensation
from engine.machine import SimMachine
from engine.machine_config import MachineConfig
from engine.plant import Plant
from engine.specimens import load_specimen

from .conftest import PROFILES


def _run(machine_config: MachineConfig) -> tuple[np.ndarray, FatigueSpecimen, int]:
    cfg = load_specimen(PROFILES / "specimens" / "smooth-steel-4340.yaml")
    machine = build_machine("sim", machine_config.resolved_plant(), specimen=cfg, seed=0)
    assert isinstance(machine, SimMachine)
    spec = machine.plant.specimen
    assert isinstance(spec, FatigueSpecimen)
    program = Program({"Fz": Sine(amplitude=62e3, frequency_hz=5.0)}, duration_s=20.0)
    comp = PeakValleyCompensation(
        program, {"Fz": [0]}, CompensationSettings(max_amplitude_factor=2.0)
    )
    loop = build_run(machine, program, ControllerSettings(kind="pid"), compensation=comp)
    loop.submit("start")
    summary = loop.run()
    return np.concatenate(loop.recorder.drain()), spec, summary.ticks


@pytest.mark.slow
def test_compiled_fatigue_substeps_are_the_python_ones(
    machine_config: MachineConfig, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = {"compiled": 0, "python": 0}
    compiled, python = plant_periods.fatigue_period, Plant._substep

    def counted_compiled(plant: Plant, *args: object, **kwargs: object) -> None:
        calls["compiled"] += 1
        compiled(plant, *args, **kwargs)  # type: ignore[arg-type]

    def counted_python(self: Plant, *args: object) -> None:
        calls["python"] += 1
        python(self, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(plant_periods, "fatigue_period", counted_compiled)
    monkeypatch.setattr(Plant, "_substep", counted_python)
    fast, fast_spec, ticks = _run(machine_config)
    assert calls == {"compiled": ticks + 100 - 1, "python": 0}  # every period but the tare's first

    monkeypatch.setattr(Plant, "_compiled_fatigue", lambda self: False)
    slow, slow_spec, _ = _run(machine_config)
    assert calls["python"] == 8 * calls["compiled"]

    assert fast_spec.broken and slow_spec.broken  # fracture after ~75 cycles, then the runaway
    assert fast_spec.fracture_time_s == slow_spec.fracture_time_s
    assert fast_spec.damage == slow_spec.damage
    assert fast_spec.cycles == slow_spec.cycles > 50  # counted until the fracture
    assert fast.shape == slow.shape
    assert np.array_equal(fast, slow, equal_nan=True)
