"""Block loading in the closed loop (issue #5 part 3): profiles/hcf-blocks.yaml on the AISI 4340
preset, force control on Fz at 20 Hz, R = 0.1, fixed-gain PID, peak/valley compensated per
level, through the run loop with the profile's end-of-test monitor; the blocks shortened so
that a run takes a few seconds (the levels are the profile's).

Measured on the development machine (19 s and 34 s of simulated time, ~2 s and ~4 s wall):

- two-level, 60 cycles at σa = 500 MPa + 30 at 560 MPa a pass, 4 passes: from the second
  window of every block of the second pass on, peaks and valleys within 0.05 % of range of the
  level's target; the first window after a level change −0.8 % (low) and +0.5 % (high) at the
  peak. The specimen's Miner damage over passes 2-4 is 1.008 of
  :func:`engine.fatigue.blocks.predict_block_life` a pass (0.971, 1.053, 1.001; the first pass
  is lower, 0.78: the first loading's half cycle stays in the rainflow residue). A single pass's
  share moves by several % with where the cycles that close near a pass boundary are booked:
  with the tare from one reading instead of 0.1 s the same run gave 1.104, 0.974, 0.974. The
  amplitude factor settles at 0.907 (low) and 0.923 (high): a correction per level is worth
  having.
- spectrum, the profile's 7 levels with 10 … 60 cycles, low-high-low, 3 passes: damage per pass
  1.030 and 1.003 of the prediction in passes 2 and 3; peaks and valleys within 0.2 % of range
  from the second cycle of every block of the third pass (in the second, the top level, 10
  cycles a pass, overshoots by up to 2.8 %: its first visit was the first, plastic, loading to
  its peak).

In neither run does a level change end the test: the end reason is the cycles target.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from engine.build import ControllerSettings, build_machine, build_run
from engine.fatigue import FatigueSpecimen
from engine.fatigue.blocks import BlockLevel, predict_block_life, program_levels
from engine.fatigue.compensation import PeakValleyCompensation
from engine.fatigue.monitor import FatigueMonitor
from engine.machine import SimMachine
from engine.machine_config import MachineConfig
from engine.profile import profile_from_dict
from engine.recorder import SampleRecorder
from engine.specimens import load_specimen
from engine.states import RunState

PROFILES = Path(__file__).resolve().parents[3] / "profiles"
MAX_TICKS = 100_000  # 100 s simulated: a hang guard


def run_blocks(
    machine_config: MachineConfig, variant: str, cycles: list[int], target: int
) -> tuple[FatigueMonitor, PeakValleyCompensation, FatigueSpecimen, list[float], Any]:
    doc = yaml.safe_load((PROFILES / "hcf-blocks.yaml").read_text())
    item = doc["variants"][variant]["channels"]["Fz"][1]
    rows = item["blocks"] if variant == "two-level" else item["levels"]
    for row, n in zip(rows, cycles, strict=True):
        row["cycles"] = n
    doc["fatigue"]["cycles_target"] = target
    profile = profile_from_dict(doc)
    spec_cfg = load_specimen(PROFILES / "specimens" / f"{profile.specimen_for(variant)}.yaml")
    machine = build_machine("sim", machine_config, specimen=spec_cfg, seed=0)
    assert isinstance(machine, SimMachine)
    specimen = machine.plant.specimen
    assert isinstance(specimen, FatigueSpecimen)
    program = profile.program(variant)
    comp, monitor = profile.compensation(variant), profile.end_of_test(variant)
    assert comp is not None and monitor is not None
    loop = build_run(
        machine,
        program,
        ControllerSettings(kind="pid"),
        recorder=SampleRecorder(max_blocks=2),
        compensation=comp,
        end_of_test=monitor,
    )
    layout = program.repeat_layout("Fz")
    assert layout is not None
    damage_at_pass: list[float] = []  # the specimen's D at the start of each pass

    def hook(tick: int, state: RunState) -> None:
        if loop.program_time_s >= layout.start_s + len(damage_at_pass) * layout.period_s:
            damage_at_pass.append(specimen.damage)
        if tick > MAX_TICKS or state is RunState.HELD:
            loop.submit("abort")

    loop.on_tick = hook
    loop.submit("start")
    summary = loop.run()
    assert summary.end_state is RunState.FINISHED, summary.end_reason
    assert monitor.reason is not None and monitor.reason.kind == "cycles-target"
    area = 1.0 / specimen.stress_strain(1.0, 0.0)[0]
    prediction = predict_block_life(program_levels(program, "Fz"), specimen.life, area_m2=area)
    return monitor, comp, specimen, damage_at_pass, prediction


def level_errors(monitor: FatigueMonitor, first_cycle: int, window: int) -> np.ndarray:
    """|peak or valley error| (fraction of range) of the windows with index ≥ ``window``
    (index == ``window`` when window is 0) from ``first_cycle`` on."""
    out = []
    for c in monitor.history:
        w, span = c.window, c.window.span
        if c.cycle < first_cycle or (w.index < window if window else w.index != 0):
            continue
        rng = 2 * span.amplitude
        out.append(
            max(
                abs(w.peak - (span.mean + span.amplitude)) / rng,
                abs(w.valley - (span.mean - span.amplitude)) / rng,
            )
        )
    return np.array(out)


def applied_damage_per_pass(
    monitor: FatigueMonitor, specimen: FatigueSpecimen, first_cycle: int, last_cycle: int
) -> float:
    """The Miner damage of one pass predicted from the levels the loop applied (each block's
    mean measured amplitude and mean over its cycles ``first_cycle`` … ``last_cycle``), as a lab
    predicts from its cycle log rather than from the method's targets."""
    blocks: list[list[Any]] = []
    key = None
    for c in monitor.history:
        if not first_cycle <= c.cycle <= last_cycle:
            continue
        w = c.window
        k = (w.span.segment, w.span.amplitude, w.span.mean)
        if blocks and k == key:
            blocks[-1].append(w)
        else:
            blocks.append([w])
            key = k
    levels = [
        BlockLevel(
            amplitude=float(np.mean([(w.peak - w.valley) / 2 for w in b])),
            mean=float(np.mean([(w.peak + w.valley) / 2 for w in b])),
            cycles=len(b),
            frequency_hz=b[0].span.frequency_hz,
        )
        for b in blocks
    ]
    area = 1.0 / specimen.stress_strain(1.0, 0.0)[0]
    return predict_block_life(levels, specimen.life, area_m2=area).damage_per_pass


@pytest.fixture(scope="module")
def two_level(machine_config: MachineConfig) -> Any:
    return run_blocks(machine_config, "two-level", [60, 30], 360)


def test_peaks_and_valleys_follow_each_level(two_level: Any) -> None:
    monitor, comp, _, _, _ = two_level
    per_pass = 90
    settled = level_errors(monitor, per_pass + 1, 1)
    assert settled.size == 3 * 88
    assert settled.max() < 0.001  # measured 0.05 % of range
    first = level_errors(monitor, per_pass + 1, 0)  # the first cycle after a level change
    assert first.size == 6
    assert first.max() < 0.015  # measured 0.8 %: the lead-in and the loop's transient
    g = {level[2]: f[0] for level, f in comp.compensator("Fz").levels.items()}
    assert set(g) == {25132.9, 28150.0}
    assert 0.89 < g[25132.9] < g[28150.0] < 0.94  # measured 0.907 and 0.923
    assert g[28150.0] / g[25132.9] > 1.01  # the levels need their own corrections


def test_no_level_change_ends_the_test(two_level: Any) -> None:
    monitor, _, _, _, _ = two_level
    refs = monitor.end.levels
    assert len(refs) == 2  # a reference per level, both found
    disp = sorted(r.disp.reference for r in refs.values())
    assert None not in disp
    assert disp[1] / disp[0] > 1.10  # one shared reference would have seen a 10 % growth


def test_miner_damage_matches_the_offline_prediction(two_level: Any) -> None:
    _, _, specimen, damage_at_pass, prediction = two_level
    assert prediction.damage_per_pass == pytest.approx(0.01127, abs=1e-5)
    assert len(damage_at_pass) == 5  # the starts of passes 1-4 and the end of pass 4
    per_pass = np.diff(damage_at_pass) / prediction.damage_per_pass
    assert per_pass[1:].mean() == pytest.approx(1.0, abs=0.04)  # measured 1.008
    assert per_pass[1:] == pytest.approx([1.0, 1.0, 1.0], abs=0.12)  # 0.971, 1.053, 1.001
    # over the whole run (with the first pass's residue) within 15 %
    assert specimen.damage / prediction.damage_after(4) == pytest.approx(1.0, abs=0.15)


def test_a_spectrum_run_matches_its_prediction(machine_config: MachineConfig) -> None:
    monitor, comp, specimen, damage_at_pass, prediction = run_blocks(
        machine_config, "spectrum", [10, 20, 20, 30, 40, 40, 60], 660
    )
    assert prediction.cycles_per_pass == 220
    assert len(damage_at_pass) == 4
    taken = np.diff(damage_at_pass)
    per_pass = taken / prediction.damage_per_pass
    # Against the method's levels: pass 3, every level settled (≤ 0.2 % of range), within 6 %
    # (measured 0.947 with one plant substep, 1.019 on the resolved plant). Pass 2 carries the
    # top level's overshoot (below), and with the preset's Basquin exponent damage goes as
    # σ¹¹: +2 % of range on the level that does most of a pass's damage is +20 % (measured
    # 1.028 and 1.185), so pass 2 is judged against what was applied.
    assert per_pass[2] == pytest.approx(1.0, abs=0.06)
    assert 0.9 < per_pass[1] < 1.3
    # Against the levels the loop applied (its cycle log): Miner's sum, booked by the
    # specimen's rainflow, is what the loads explain (measured 0.914 and 0.941 with one
    # substep, 1.004 and 1.015 resolved)
    applied = [
        taken[p] / applied_damage_per_pass(monitor, specimen, 220 * p + 1, 220 * (p + 1))
        for p in (1, 2)
    ]
    assert applied == pytest.approx([1.0, 1.0], abs=0.1)
    assert len(comp.compensator("Fz").levels) == 7
    # the top level's 10 cycles a pass: its first visit is the material's first loading to that
    # peak (plastic), and what the compensator learned there overshoots in the second pass
    # (measured up to +2.8 % of range, back to 0.4 % by its 9th cycle); from the third pass on
    # every level is within 0.2 % from its second cycle
    assert 0.01 < level_errors(monitor, 221, 1).max() < 0.04
    assert level_errors(monitor, 441, 1).max() < 0.003
