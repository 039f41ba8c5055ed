"""Peak/valley compensation (engine/fatigue/compensation.py) and its command cycles
(engine/fatigue/windows.py), on their own against a synthetic loop, then in the closed loop.

The synthetic loop is a discrete first-order lag behind a gain G on the deviation from the
operating mean m and an offset b, y_k = y_{k-1} + α (m + G·(u_{k-1} − m) + b − y_{k-1}) at 1 kHz
(a force loop with integral action has a DC gain of 1 at its operating point): at 20 Hz it
has an amplitude gain other than 1 and a phase lag, the things the compensator must undo.

Closed loop (the acceptance case of issue #5 part 4): HCF sine at 20 Hz, R = 0.1, force control
on Fz at the hcf profile's level (28.15 kN ± about 34.41 kN), adaptive controller, on the paper's
elastic specimen. Measured here: the plain loop overshoots by +5.8 % of range at the peaks and
−5.8 % at the valleys, every cycle (amplitude gain 1.116 at 20 Hz); with compensation the worst
peak or valley error after the first 20 cycles is below 0.05 % of range (amplitude factor
0.897). The same on the 4340 fatigue preset under PID is in test_fatigue_hcf.py.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from engine import channels as ch
from engine.build import ControllerSettings, build_machine, build_run
from engine.commands import Hold, Program, Ramp, Sine
from engine.errors import ConfigError
from engine.fatigue import EndCriteria
from engine.fatigue.compensation import (
    CompensationSettings,
    PeakValleyCompensation,
    worst_error_after,
)
from engine.fatigue.monitor import FatigueMonitor
from engine.fatigue.windows import CycleWindows, periodic_spans
from engine.machine_config import MachineConfig
from engine.profile import load_profile, profile_from_dict
from engine.recorder import SampleRecorder
from engine.specimens import SpecimenConfig
from engine.states import STATE_CODES, RunState

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
DT = 1e-3
F_HZ = 20.0
AMP, MEAN = 10e3, 12e3
_FZ = 2


class LagLoop:
    """y_k = y_{k-1} + α (m + G·(u_{k-1} − m) + b − y_{k-1}); α = 1 − e^(−2π f_c dt)."""

    def __init__(self, gain: float, offset: float = 0.0, corner_hz: float = 40.0) -> None:
        self.g, self.b = gain, offset
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * corner_hz * DT)
        self.y = 0.0

    def step(self, u: float) -> float:
        self.y += self.alpha * (MEAN + self.g * (u - MEAN) + self.b - self.y)
        return self.y


def run_synthetic(
    program: Program, comp: PeakValleyCompensation, loop: LagLoop, duration_s: float
) -> None:
    wrench = np.zeros(6)
    for k in range(round(duration_s / DT)):
        t = k * DT
        wrench[_FZ] = loop.y  # measured before this tick's command, as in the run loop
        comp.observe(t, wrench)
        loop.step(float(comp.drive(t, program.sample(t))[_FZ]))


def sine_program(cycles: float | None = 60, **kw: Any) -> Program:
    seg = Sine(amplitude=AMP, mean=MEAN, frequency_hz=F_HZ, cycles=cycles, **kw)
    return Program({"Fz": seg}, duration_s=cycles / F_HZ if cycles else 10.0)


# --- command cycles ------------------------------------------------------------------------------


def test_windows_are_whole_command_periods_from_the_phase_zero() -> None:
    # phase 90°: the first θ ≡ 0 is 3/4 period in; 4.5 cycles leave 3 whole windows after it
    prog = Program(
        {
            "Fz": [
                Hold(duration_s=0.5),
                Sine(amplitude=1.0, frequency_hz=2.0, phase_deg=90.0, cycles=4.5),
            ]
        },
        duration_s=2.75,
    )
    (span,) = periodic_spans(prog, "Fz")
    assert (span.segment, span.start_s, span.end_s) == (1, 0.5, 2.75)
    assert span.first_window_s() == pytest.approx(0.5 + 0.375)
    win = CycleWindows([span])
    closed = []
    for k in range(3000):
        t = k * DT
        w = win.update(t, prog.sample(t)[_FZ], 0.0)
        if w is not None:
            closed.append(w)
    assert [w.index for w in closed] == [0, 1, 2]
    assert [w.t_start for w in closed] == pytest.approx([0.875, 1.375, 1.875])
    for w in closed:  # the command itself: its extrema are the targets (1 ms grid at 2 Hz)
        assert w.peak == pytest.approx(1.0, abs=1e-4)
        assert w.valley == pytest.approx(-1.0, abs=1e-4)


def test_partial_and_non_periodic_segments_are_not_windows() -> None:
    prog = Program(
        {"Fz": [Ramp(to=1.0, duration_s=0.3), Sine(amplitude=0.0, frequency_hz=5.0)]},
        duration_s=1.0,
    )
    assert periodic_spans(prog, "Fz") == []  # a ramp, and a sine of zero amplitude
    with pytest.raises(ValueError, match="not periodic"):
        PeakValleyCompensation(prog, {"Fz": [0]})


# --- the compensator on a synthetic loop ---------------------------------------------------------


@pytest.mark.parametrize("gain", [1.15, 0.8])
def test_compensation_brings_peaks_and_valleys_to_target(gain: float) -> None:
    prog = sine_program()
    comp = PeakValleyCompensation(prog, {"Fz": [0]})
    loop = LagLoop(gain)
    run_synthetic(prog, comp, loop, 60 / F_HZ)
    cs = list(comp.corrections)
    assert len(cs) == 59  # the last window closes after the program
    first = cs[0]
    # the plain loop's error: amplitude gain |G/(1 + jω/ω_c)|-ish, far outside 1 %
    assert first.worst_error > 0.03
    assert worst_error_after(cs, 15) < 0.002
    g, dm = comp.factors()["Fz"]
    # the factor inverts the loop's amplitude gain at 20 Hz (found by the iteration, not given)
    assert cs[-1].peak - cs[-1].valley == pytest.approx(2 * AMP, rel=0.004)
    assert g * gain > 1.0  # the lag loses amplitude on top of G: the drive makes up for it
    assert abs(dm) < 0.002 * AMP  # no mean error to correct


def test_compensation_removes_a_mean_offset() -> None:
    prog = sine_program()
    comp = PeakValleyCompensation(prog, {"Fz": [0]})
    run_synthetic(prog, comp, LagLoop(1.0, offset=-600.0), 60 / F_HZ)
    cs = list(comp.corrections)
    assert cs[0].peak_error < -0.03 and cs[0].valley_error < -0.03  # the whole cycle sits low
    assert worst_error_after(cs, 15) < 0.002
    assert comp.factors()["Fz"][1] == pytest.approx(600.0, rel=0.02)  # Δm cancels b


def test_switched_off_it_is_the_plain_loop() -> None:
    prog = sine_program()
    comp = PeakValleyCompensation(prog, {"Fz": [0]})
    comp.enabled = False
    target = prog.sample(0.0123)
    assert comp.drive(0.0123, target).tolist() == target.tolist()
    run_synthetic(prog, comp, LagLoop(1.15), 1.0)
    assert not comp.corrections
    assert comp.factors()["Fz"] == (1.0, 0.0)


def test_the_first_cycle_is_measured_not_used() -> None:
    prog = sine_program()
    comp = PeakValleyCompensation(prog, {"Fz": [0]}, CompensationSettings(skip_cycles=3))
    run_synthetic(prog, comp, LagLoop(1.15, corner_hz=400.0), 5 / F_HZ)
    cs = list(comp.corrections)
    assert [c.amplitude_factor for c in cs[:3]] == [1.0, 1.0, 1.0]
    assert cs[3].amplitude_factor < 0.95  # ≈ (1/1.15)^κ


def test_a_broken_specimen_saturates_the_correction() -> None:
    prog = sine_program()
    comp = PeakValleyCompensation(prog, {"Fz": [0]})
    run_synthetic(prog, comp, LagLoop(0.0, offset=-MEAN), 30 / F_HZ)  # nothing is carried
    last = comp.corrections[-1]
    assert last.saturated
    assert last.amplitude_factor == pytest.approx(comp.settings.max_amplitude_factor)
    assert abs(last.mean_offset) == pytest.approx(comp.settings.max_mean_shift * AMP)
    # the drive never exceeds the clamps: mean + shift + g·A
    s = comp.settings
    bound = MEAN + s.max_mean_shift * AMP + s.max_amplitude_factor * AMP
    t = np.arange(0.0, 1.0, DT)
    drives = [comp.drive(x, prog.sample(x))[_FZ] for x in t]
    assert max(drives) <= bound + 1e-6


def test_the_factor_carries_to_the_next_segment() -> None:
    segs = [
        Sine(amplitude=AMP, mean=MEAN, frequency_hz=F_HZ, cycles=30),
        Sine(amplitude=0.5 * AMP, mean=MEAN, frequency_hz=F_HZ, cycles=30),
    ]
    prog = Program({"Fz": segs}, duration_s=3.0)
    comp = PeakValleyCompensation(prog, {"Fz": [0, 1]})
    run_synthetic(prog, comp, LagLoop(1.15, corner_hz=400.0), 3.0)
    cs = list(comp.corrections)
    assert cs[0].worst_error > 0.05
    first_of_second = next(c for c in cs if c.segment == 1)
    # a fast loop: the first segment's factor (~1/1.15) is right for the second from its start
    assert first_of_second.amplitude_factor == pytest.approx(1 / 1.15, rel=0.02)
    assert first_of_second.worst_error < 0.01
    assert cs[-1].worst_error < 0.002


def test_events_follow_the_log_schedule_and_the_target() -> None:
    prog = sine_program(cycles=None)
    comp = PeakValleyCompensation(prog, {"Fz": [0]})
    loop = LagLoop(1.15)
    wrench = np.zeros(6)
    logged: list[dict[str, Any]] = []
    for k in range(round(120 / F_HZ / DT)):
        t = k * DT
        wrench[_FZ] = loop.y
        logged.extend(data for _, data in comp.observe(t, wrench))
        loop.step(float(comp.drive(t, prog.sample(t))[_FZ]))
    cycles = [d["cycle"] for d in logged]
    # 1, 2, 5, 10, 20, 50, 100 from the schedule plus the cycle where it reached its target
    on = next(c.cycle for c in comp.corrections if c.worst_error <= 0.01)
    assert sorted(set(cycles)) == sorted({1, 2, 5, 10, 20, 50, 100, on})
    assert len(comp.corrections) == 119


def test_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="gain"):
        CompensationSettings(gain=0.0)
    with pytest.raises(ValueError, match="max_amplitude_factor"):
        CompensationSettings(max_amplitude_factor=0.9)


# --- the profile options ---------------------------------------------------------------------


@pytest.fixture
def hcf_doc() -> dict[str, Any]:
    import yaml

    return yaml.safe_load((PROFILES / "hcf.yaml").read_text())


def error_lines(data: dict[str, Any]) -> list[str]:
    with pytest.raises(ConfigError) as info:
        profile_from_dict(data, "test.yaml")
    return [line.strip() for line in str(info.value).splitlines()[1:]]


def test_a_bad_compensation_value_names_the_field(hcf_doc: dict[str, Any]) -> None:
    hcf_doc["variants"]["sine"]["channels"]["Fz"][1]["compensation"] = "peak-valley"
    (line,) = error_lines(hcf_doc)
    assert line.startswith("variants.sine.channels.Fz.1.sine.compensation: Input should be")
    assert "'none'" in line and "'peak_valley'" in line


def test_compensation_needs_an_amplitude(hcf_doc: dict[str, Any]) -> None:
    hcf_doc["variants"]["sine"]["channels"]["Fz"][1]["amplitude"] = 0.0
    (line,) = error_lines(hcf_doc)
    assert line.startswith("variants.sine.channels.Fz.1.sine: Value error, compensation")


def test_strain_criteria_need_the_channel_in_strain_control(hcf_doc: dict[str, Any]) -> None:
    hcf_doc["fatigue"]["control"] = "strain"
    lines = error_lines(hcf_doc)
    assert len(lines) == len(hcf_doc["variants"])  # one per variant, each named
    assert lines[0].startswith("fatigue.control: strain control, but the cycled channel Fz is")
    assert "(variants.sine.control)" in lines[0]


def test_the_program_must_outlast_the_runout(hcf_doc: dict[str, Any]) -> None:
    hcf_doc["duration_s"] = 600_001.0  # enough at 20 Hz, not at 10 Hz
    (line,) = error_lines(hcf_doc)
    assert line.startswith("duration_s: 600001 s holds 6000000 cycles of Fz in variant sine-10hz")
    doc = copy.deepcopy(hcf_doc)
    doc["fatigue"]["channel"] = "Fx"
    lines = error_lines(doc)
    assert lines[0].startswith("variants.sine.channels: fatigue.channel Fx needs a periodic")


def test_the_hcf_profile(hcf_doc: dict[str, Any]) -> None:
    prof = load_profile(PROFILES / "hcf.yaml")
    assert prof.fatigue is not None
    assert prof.fatigue.runout_cycles == 10_000_000  # the default
    assert prof.fatigue.control == "force"
    for name in ("sine", "sine-10hz", "below-endurance"):
        assert prof.compensation(name) is not None
        (info,) = prof.program(name).channel_info()
        r = (info.mean - info.amplitude) / (info.mean + info.amplitude)
        assert r == pytest.approx(0.1, abs=2e-5)
        assert 10.0 <= (info.frequency_hz or 0.0) <= 20.0
    assert prof.compensation("uncompensated") is None
    monitor = prof.end_of_test()
    assert monitor is not None and monitor.criteria.stiffness_drop == 0.10
    # the defaults stay out of the dump: older documents keep their content hash
    six = load_profile(PROFILES / "six-component.yaml").model_dump(mode="json")
    assert "fatigue" not in six
    assert all("compensation" not in s for s in six["variants"]["sine"]["channels"]["Fz"])


# --- closed loop ---------------------------------------------------------------------------------

HCF_AMP, HCF_MEAN = 28150.0, 34405.6  # the hcf profile's level (R = 0.1)
HCF_CYCLES = 60


def hcf_program(cycles: int = HCF_CYCLES) -> Program:
    return Program(
        {
            "Fz": [
                Ramp(to=HCF_MEAN, duration_s=0.5),
                Sine(amplitude=HCF_AMP, mean=HCF_MEAN, frequency_hz=F_HZ, cycles=cycles),
            ]
        },
        duration_s=0.5 + cycles / F_HZ,
    )


def run_closed_loop(
    machine_config: MachineConfig, specimen: SpecimenConfig, *, compensated: bool
) -> tuple[FatigueMonitor, PeakValleyCompensation, np.ndarray]:
    prog = hcf_program()
    machine = build_machine("sim", machine_config, specimen=specimen, seed=0)
    comp = PeakValleyCompensation(prog, {"Fz": [1]})
    comp.enabled = compensated
    # the monitor measures the same windows either way (its runout is out of reach)
    monitor = FatigueMonitor(prog, "Fz", EndCriteria(control="force", runout_cycles=10**6))
    loop = build_run(
        machine,
        prog,
        ControllerSettings(kind="adaptive"),
        recorder=SampleRecorder(),
        compensation=comp,
        end_of_test=monitor,
    )
    loop.submit("start")
    summary = loop.run()
    assert summary.end_state is RunState.FINISHED, summary.end_reason
    assert summary.end_reason == "program completed"
    return monitor, comp, np.concatenate(loop.recorder.drain())


def errors_after(monitor: FatigueMonitor, first: int) -> tuple[float, float]:
    rng = 2 * HCF_AMP
    rows = [c for c in monitor.history if c.cycle > first]
    peak = max((c.window.peak - (HCF_MEAN + HCF_AMP)) / rng for c in rows)
    valley = min((c.window.valley - (HCF_MEAN - HCF_AMP)) / rng for c in rows)
    return peak, valley


def test_hcf_20hz_peaks_and_valleys_within_1_percent_of_range(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    plain, _, _ = run_closed_loop(machine_config, paper_steel, compensated=False)
    monitor, comp, rows = run_closed_loop(machine_config, paper_steel, compensated=True)
    assert monitor.cycles == plain.cycles == HCF_CYCLES - 1  # the last window closes late

    # without: the plain loop overshoots both ends by several % of range, every cycle
    peak, valley = errors_after(plain, 20)
    assert 0.03 < peak < 0.10 and -0.10 < valley < -0.03
    plain_min = min(c.window.peak for c in plain.history if c.cycle > 20)
    assert plain_min > HCF_MEAN + HCF_AMP + 0.03 * 2 * HCF_AMP

    # with: within 1 % of range after the first 20 cycles (the monitor's own measurement)
    peak, valley = errors_after(monitor, 20)
    assert abs(peak) < 0.01 and abs(valley) < 0.01
    assert worst_error_after(list(comp.corrections), 21) < 0.01
    g, _ = comp.factors()["Fz"]
    assert 0.8 < g < 0.95  # the drive's amplitude is cut to make up for the overshoot

    # the record keeps the target as the command; the controller got the drive
    running = rows[:, ch.INDEX["state"]] == STATE_CODES[RunState.RUNNING]
    fz_cmd = rows[running & (rows[:, 0] > 0.5 + 1 / F_HZ), ch.span("cmd").start + _FZ]
    # (a 1 ms grid at 20 Hz misses a sine's crest by up to 1 − cos 3.6° = 0.2 % of amplitude;
    # the compensated drive's crest is ~10 % of amplitude lower)
    assert fz_cmd.max() == pytest.approx(HCF_MEAN + HCF_AMP, abs=0.002 * HCF_AMP)
    assert fz_cmd.min() == pytest.approx(HCF_MEAN - HCF_AMP, abs=0.002 * HCF_AMP)
