"""HCF acceptance (issue #5): the hcf profile on the AISI 4340 preset, force control on Fz,
sine at 20 Hz, R = 0.1, peak/valley compensated, fixed-gain PID (see profiles/hcf.yaml for why
not the adaptive controller), run through the run loop with the profile's end-of-test monitor.

- ``sine`` (σa = 560 MPa, σm = 684 MPa): the preset's Basquin life with its own mean-stress
  correction (σar = σa/(1 − σm/σ'f), modified Morrow) is 3380 cycles. Measured: the 10 %
  stiffness-drop criterion (stable cycle at 34) ends the test at cycle 3145, 0.93 of the
  prediction (Miner damage 0.944 then, stiffness factor 0.90: the end-of-life softening is what
  the criterion sees, before the section cracks at D = 1). Peaks and valleys: the first cycle
  is off by −24 % of range at the peak (the first loading is plastic), within 1 % from cycle 8,
  worst 0.06 % from cycle 21 on; the drive's amplitude factor settles at 0.92.
- ``uncompensated``, same level: after the first 20 cycles the peaks are −1.3 % … +3.4 % and the
  valleys −3.3 % … −4.1 % of range off their targets; the amplitude overshoots by +2.7 % rising
  to +6.7 % (σa 598 MPa instead of 560 by cycle 300), and the Miner damage after 300 cycles is
  0.166 instead of the nominal 0.089 — the compensation is what makes the Basquin comparison
  possible.
- ``below-endurance`` (σa = 380 MPa: σar = 513 MPa < 540 MPa): no damage at all; with the runout
  set to 2000 cycles for the test the end reason is the runout.

Wall time: 158 s and 101 s of simulated time, 15-18 s and ~10 s of wall time on the development
machine (~10× real time with this specimen and the PID; see benchmarks/bench_fatigue.py).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from engine.build import ControllerSettings, build_machine, build_run
from engine.fatigue import FatigueSpecimen, LifeModel
from engine.fatigue.compensation import PeakValleyCompensation, worst_error_after
from engine.fatigue.monitor import FatigueMonitor
from engine.machine import SimMachine
from engine.machine_config import MachineConfig
from engine.profile import profile_from_dict
from engine.recorder import SampleRecorder
from engine.runloop import RunLoop, RunSummary
from engine.specimens import load_specimen
from engine.states import RunState

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
MAX_TICKS = 400_000  # 400 s simulated: a hang guard, far beyond either test


def hcf_document(**fatigue: Any) -> dict[str, Any]:
    doc = yaml.safe_load((PROFILES / "hcf.yaml").read_text())
    doc["fatigue"].update(fatigue)
    return doc


def run_hcf(
    machine_config: MachineConfig, variant: str, **fatigue: Any
) -> tuple[RunSummary, RunLoop, FatigueMonitor, PeakValleyCompensation | None, FatigueSpecimen]:
    profile = profile_from_dict(hcf_document(**fatigue))
    spec_cfg = load_specimen(PROFILES / "specimens" / f"{profile.specimen_for(variant)}.yaml")
    machine = build_machine("sim", machine_config, specimen=spec_cfg, seed=0)
    assert isinstance(machine, SimMachine)
    specimen = machine.plant.specimen
    assert isinstance(specimen, FatigueSpecimen)
    program = profile.program(variant)
    # nothing is kept of the samples: blocks past the first few are dropped (and counted)
    comp, monitor = profile.compensation(variant), profile.end_of_test(variant)
    assert monitor is not None
    loop = build_run(
        machine,
        program,
        ControllerSettings(kind="pid"),
        recorder=SampleRecorder(max_blocks=2),
        compensation=comp,
        end_of_test=monitor,
    )

    def guard(tick: int, state: RunState) -> None:
        if tick > MAX_TICKS or state is RunState.HELD:
            loop.submit("abort")

    loop.on_tick = guard
    loop.submit("start")
    summary = loop.run()
    return summary, loop, monitor, comp, specimen


def basquin_prediction(specimen: FatigueSpecimen, amplitude_n: float, mean_n: float) -> float:
    """N_f by Basquin with the preset's own mean-stress correction, at the nominal stress."""
    sa, _ = specimen.stress_strain(amplitude_n, 0.0)
    sm, _ = specimen.stress_strain(mean_n, 0.0)
    life = LifeModel(specimen.material, "stress-life", specimen.life.mean_stress)
    return life.basquin_cycles(sa, sm)


def test_hcf_fails_within_20_percent_of_basquin(machine_config: MachineConfig) -> None:
    summary, loop, monitor, comp, specimen = run_hcf(machine_config, "sine")
    assert summary.end_state is RunState.FINISHED, summary.end_reason
    reason = monitor.reason
    assert reason is not None
    assert reason.kind in ("stiffness-drop", "displacement-growth")
    assert summary.end_reason == reason.message

    (info,) = loop.program.channel_info()
    n_basquin = basquin_prediction(specimen, info.amplitude, info.mean)
    sa, _ = specimen.stress_strain(info.amplitude, 0.0)
    assert sa == pytest.approx(560e6, rel=1e-3)
    assert 3000 < n_basquin < 4000  # the profile's level, by the life module
    assert abs(reason.cycle / n_basquin - 1.0) < 0.20
    # the specimen's own damage agrees: near the end of its life, softening under way
    assert 0.9 < specimen.damage < 1.0 + 1e-9
    assert specimen.damage_factor < 1.0

    # the stable cycle came after compensation settled, and the end from the softening
    assert monitor.end.stable_stiffness is not None
    stable = monitor.end.stable_displacement_amplitude
    assert stable is not None
    assert comp is not None
    cs = list(comp.corrections)  # the last 1000 cycles: all at the end of the life
    assert cs[-1].cycle == reason.cycle or cs[-1].cycle == reason.cycle - 1
    # peaks and valleys within 1 % of range until the softening sets in (D = 0.9)
    pre_softening = [c for c in cs if c.cycle < 0.85 * reason.cycle]
    assert pre_softening
    assert worst_error_after(pre_softening, 0) < 0.01


def test_hcf_compensation_settles_in_20_cycles(machine_config: MachineConfig) -> None:
    # the first 300 cycles of the same test (cycles target), for the early peaks and valleys
    summary, _, monitor, comp, _ = run_hcf(machine_config, "sine", cycles_target=300)
    assert summary.end_state is RunState.FINISHED, summary.end_reason
    assert monitor.reason is not None and monitor.reason.kind == "cycles-target"
    assert comp is not None
    cs = list(comp.corrections)
    assert worst_error_after(cs, 21) < 0.01
    assert worst_error_after(cs, 1) > 0.03  # the first cycles are off: there is work to do
    g = np.array([c.amplitude_factor for c in cs[20:]])
    assert 0.85 < g.min() <= g.max() < 0.97  # a steady factor: the loop overshoots ~8 %


def test_hcf_without_compensation_is_off_target(machine_config: MachineConfig) -> None:
    summary, loop, monitor, comp, specimen = run_hcf(
        machine_config, "uncompensated", cycles_target=300
    )
    assert summary.end_state is RunState.FINISHED, summary.end_reason
    assert comp is None  # compensation: none
    (info,) = loop.program.channel_info()
    later = [c for c in monitor.history if c.cycle > 20]
    rng = 2 * info.amplitude
    valley_err = [(c.window.valley - (info.mean - info.amplitude)) / rng for c in later]
    # Measured from cycle 21 on (one plant substep; the resolved plant, 8 substeps): valleys
    # -4.1 … -3.3 % (-3.4 … -2.6 %) of range off target; the amplitude 1.026 → 1.067 A
    # (1.000 → 1.051 A), growing as the loops settle; damage 1.86× (1.59×) the prediction.
    assert max(valley_err) < -0.02  # every valley beyond its target by more than 2 % of range
    amplitude = np.array([c.load_amplitude for c in later])
    assert amplitude.min() > 0.99 * info.amplitude  # never short of it,
    assert amplitude[-1] > 1.04 * info.amplitude  # and over it as the loops settle
    assert specimen.damage > 1.5 * 300 / basquin_prediction(specimen, info.amplitude, info.mean)


def test_below_the_endurance_limit_it_runs_out(machine_config: MachineConfig) -> None:
    summary, loop, monitor, comp, specimen = run_hcf(
        machine_config, "below-endurance", runout_cycles=2000
    )
    assert summary.end_state is RunState.FINISHED, summary.end_reason
    reason = monitor.reason
    assert reason is not None and reason.kind == "runout"
    assert summary.end_reason == "runout: 2000 cycles without failure"
    assert reason.cycle == 2000
    (info,) = loop.program.channel_info()
    assert basquin_prediction(specimen, info.amplitude, info.mean) == float("inf")
    assert specimen.damage == 0.0
    assert not specimen.broken
    assert comp is not None and worst_error_after(list(comp.corrections), 21) < 0.01
    # the stable cycle was found and nothing drifted from it
    assert monitor.end.stable_stiffness is not None
    last = monitor.history[-1]
    assert last.stiffness is not None
    assert abs(last.stiffness / monitor.end.stable_stiffness - 1.0) < 0.02
