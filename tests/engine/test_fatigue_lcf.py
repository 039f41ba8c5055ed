"""LCF acceptance (issue #5): the lcf profile on the AISI 4340 preset, axial strain control on Fz
(ε = δz/L, L = 50 mm), triangle at 1 Hz, strain ratio −1, the other DOFs in force control at zero
load, run through the run loop with the profile's end-of-test monitor (10 % load drop from the
stable cycle).

- ``triangle`` (ε_a = 1.5 %): the preset's Coffin–Manson life (fully reversed, no mean stress) is
  355 cycles. The load-drop criterion ends the test near D ≈ 0.945 (the softening s(D) of the
  preset reaches 0.9 there), so at ~0.94 of the prediction.
- Hysteresis (Masing): every cycle encloses a loop, ∮F dδ > 0, and the stable stress amplitude
  is the preset's cyclic curve at ε_a (Ramberg–Osgood, within 3 %: the strain amplitude is held
  within ~1.5 % and the loop's tips are sampled at 1 ms).
- Strain tracking: the measured axial displacement follows ε·L within 3 % of its amplitude
  at every tick of the stable cycles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from engine.build import ControllerSettings, build_machine, build_run
from engine.fatigue import FatigueSpecimen, LifeModel
from engine.fatigue.monitor import FatigueMonitor
from engine.machine import SimMachine
from engine.machine_config import MachineConfig
from engine.profile import profile_from_dict
from engine.recorder import SampleRecorder
from engine.runloop import RunLoop, RunSummary
from engine.specimens import load_specimen
from engine.states import RunState

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
MAX_TICKS = 600_000  # 600 s simulated: a hang guard
AXIS = 2  # z


@dataclass
class LoopWatcher:
    """Wraps the profile's end-of-test monitor; integrates ∮F dδ and the tracking error per
    command cycle (1 Hz: cycle k spans program time [k − 1, k) s)."""

    monitor: FatigueMonitor
    length_m: float
    amplitude: float
    period_s: float
    energy: dict[int, float] = field(default_factory=dict)
    tracking: dict[int, float] = field(default_factory=dict)
    _last: tuple[float, float] | None = None

    def observe(
        self, t: float, wrench: np.ndarray, deformation: np.ndarray
    ) -> tuple[str, dict[str, Any]] | None:
        f, d = float(wrench[AXIS]), float(deformation[AXIS])
        k = int(t / self.period_s) + 1
        if self._last is not None:
            f0, d0 = self._last
            self.energy[k] = self.energy.get(k, 0.0) + 0.5 * (f + f0) * (d - d0)
        self._last = (f, d)
        phase = (t / self.period_s) % 1.0  # triangle with the sine's phase
        tri = 4 * phase if phase < 0.25 else (2 - 4 * phase if phase < 0.75 else 4 * phase - 4)
        err = abs(d - self.amplitude * self.length_m * tri) / (self.amplitude * self.length_m)
        self.tracking[k] = max(self.tracking.get(k, 0.0), err)
        return self.monitor.observe(t, wrench, deformation)


def run_lcf(
    machine_config: MachineConfig, variant: str = "triangle", **fatigue: Any
) -> tuple[RunSummary, RunLoop, FatigueMonitor, LoopWatcher, FatigueSpecimen]:
    doc = yaml.safe_load((PROFILES / "lcf.yaml").read_text())
    doc["fatigue"].update(fatigue)
    profile = profile_from_dict(doc)
    spec_cfg = load_specimen(PROFILES / "specimens" / f"{profile.specimen_for(variant)}.yaml")
    machine = build_machine("sim", machine_config, specimen=spec_cfg, seed=0)
    assert isinstance(machine, SimMachine)
    specimen = machine.plant.specimen
    assert isinstance(specimen, FatigueSpecimen)
    program = profile.program(variant)
    monitor = profile.end_of_test(variant)
    assert monitor is not None
    (info,) = program.channel_info()
    assert info.frequency_hz is not None
    length = spec_cfg.geometry.gauge_length_m
    assert length is not None
    watcher = LoopWatcher(monitor, length, info.amplitude, 1.0 / info.frequency_hz)
    loop = build_run(
        machine,
        program,
        ControllerSettings(),  # the adaptive controller: strain control does not use its gains
        recorder=SampleRecorder(max_blocks=2),
        end_of_test=watcher,
        gauge_length_m=length,
    )

    def guard(tick: int, state: RunState) -> None:
        if tick > MAX_TICKS or state is RunState.HELD:
            loop.submit("abort")

    loop.on_tick = guard
    loop.submit("start")
    summary = loop.run()
    return summary, loop, monitor, watcher, specimen


@pytest.fixture(scope="module")
def lcf_run(
    machine_config: MachineConfig,
) -> tuple[RunSummary, RunLoop, FatigueMonitor, LoopWatcher, FatigueSpecimen]:
    return run_lcf(machine_config)


def test_lcf_fails_by_load_drop_within_20_percent_of_coffin_manson(
    lcf_run: tuple[RunSummary, RunLoop, FatigueMonitor, LoopWatcher, FatigueSpecimen],
) -> None:
    summary, loop, monitor, _, specimen = lcf_run
    assert summary.end_state is RunState.FINISHED, summary.end_reason
    reason = monitor.reason
    assert reason is not None
    assert reason.kind == "load-drop"
    assert summary.end_reason == reason.message
    (info,) = loop.program.channel_info()
    assert info.unit == "1" and info.amplitude == pytest.approx(0.02)
    life = LifeModel(specimen.material, "strain-life", specimen.life.mean_stress)
    n_cm = life.coffin_manson_cycles(info.amplitude)
    assert 150 < n_cm < 250  # the profile's level, by the life module
    assert abs(reason.cycle / n_cm - 1.0) < 0.20
    # the specimen's own damage agrees: near the end of life, softening under way
    assert 0.9 < specimen.damage <= 1.0 + 1e-9
    assert specimen.damage_factor < 0.95
    assert monitor.end.stable_load_amplitude is not None


def test_lcf_hysteresis_loops_on_the_cyclic_curve(
    lcf_run: tuple[RunSummary, RunLoop, FatigueMonitor, LoopWatcher, FatigueSpecimen],
) -> None:
    _, loop, monitor, watcher, specimen = lcf_run
    (info,) = loop.program.channel_info()
    ea = info.amplitude
    reason = monitor.reason
    assert reason is not None
    stable = [c for c in monitor.history if 2 <= c.cycle < 0.8 * reason.cycle]
    assert len(stable) > 0.7 * reason.cycle - 10
    # every cycle encloses a loop: ∮F dδ > 0, and far from the elastic 0 (plastic strain
    # range ~2·1 %: the loop energy is of the order of 4 σ_a Δε_p/2 · A·L)
    energies = np.array([watcher.energy[c.cycle] for c in stable])
    assert energies.min() > 0.0
    sa_cyclic = specimen.material.curve().stress(ea)
    ep = ea - sa_cyclic / specimen.material.youngs_modulus_pa  # plastic strain amplitude
    area_l = specimen.stress_strain(1.0, 1.0)  # (1/A, 1/L)
    volume = 1.0 / (area_l[0] * area_l[1])  # A·L, m³
    rough = 4 * sa_cyclic * ep * volume  # a square loop's area: an upper bound
    assert 0.3 * rough < energies.min() <= energies.max() < rough
    # stable stress amplitude on the cyclic Ramberg–Osgood curve at ε_a
    sa = np.array([specimen.stress_strain(c.load_amplitude, 0.0)[0] for c in stable])
    assert np.all(np.abs(sa / sa_cyclic - 1.0) < 0.03)
    # strain tracking in the stable cycles
    worst = max(watcher.tracking[c.cycle] for c in stable)
    assert worst < 0.03
