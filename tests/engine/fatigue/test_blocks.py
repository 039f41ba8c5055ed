"""Block loading and load spectra (issue #5 part 3) without the machine: the profile schema
(engine/blockspec.py), the repeated block program (engine/commands.py, engine/waveforms.py),
its cycles (engine/fatigue/windows.py), peak/valley compensation per level, the end-of-test
monitor per level, and the offline Miner prediction (engine/fatigue/blocks.py).

The synthetic loop is the first-order lag of test_fatigue_compensation.py with a gain that
depends on the level (as the closed loop on the 4340 preset: amplitude factor 0.893 at the
lowest spectrum level, 0.923 at the highest, test_blocks_run.py), so a correction learned at
one level is measurably wrong at another.
"""

from __future__ import annotations

import copy
import math
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from engine.commands import Program, Ramp, Repeat, SineBlock
from engine.errors import ConfigError
from engine.fatigue import EndCriteria, EndOfTest, LifeModel
from engine.fatigue.blocks import BlockLevel, order_levels, predict_block_life, program_levels
from engine.fatigue.compensation import PeakValleyCompensation
from engine.fatigue.monitor import FatigueMonitor
from engine.fatigue.windows import CycleWindows, span_index
from engine.profile import load_profile, profile_from_dict
from engine.specimens import load_specimen

PROFILES = Path(__file__).resolve().parents[3] / "profiles"
DT = 1e-3
F_HZ = 20.0
_FZ = 2
LOW = BlockLevel(10e3, 12e3, 20, F_HZ)
HIGH = BlockLevel(14e3, 16e3, 10, F_HZ)


def block_program(levels: list[BlockLevel], passes: int | None = None) -> Program:
    segs = [
        Ramp(to=levels[0].mean, duration_s=0.5),
        *(
            SineBlock(
                amplitude=b.amplitude, mean=b.mean, frequency_hz=b.frequency_hz, cycles=b.cycles
            )
            for b in levels
        ),
    ]
    period = sum(b.duration_s for b in levels)
    duration = 0.5 + (passes or 100) * period
    return Program({"Fz": segs}, duration_s=duration, repeat={"Fz": Repeat(1, passes)})


class LevelLoop:
    """y_k = y_{k-1} + α (m + G(u)·(u_{k-1} − m) − y_{k-1}), G rising with the load."""

    def __init__(self, g_low: float, g_high: float, corner_hz: float = 400.0) -> None:
        self.g_low, self.g_high = g_low, g_high
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * corner_hz * DT)
        self.y = 0.0

    def step(self, u: float, mean: float) -> float:
        g = self.g_low if mean < 14e3 else self.g_high
        self.y += self.alpha * (mean + g * (u - mean) - self.y)
        return self.y


def run_synthetic(
    prog: Program, comp: PeakValleyCompensation | None, loop: LevelLoop, t_end: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, target, drive) of a run; the loop's operating mean is the level's."""
    index = span_index(prog, "Fz")
    wrench = np.zeros(6)
    t = np.arange(0.0, t_end, DT)
    target, drive = np.empty(t.size), np.empty(t.size)
    for k, x in enumerate(t):
        wrench[_FZ] = loop.y
        if comp is not None:
            comp.observe(x, wrench)
        cmd = prog.sample(x)
        target[k] = cmd[_FZ]
        drive[k] = cmd[_FZ] if comp is None else comp.drive(x, cmd)[_FZ]
        span = index.at(x)
        loop.step(drive[k], span.mean if span is not None else target[k])
    return t, target, drive


# --- the schema --------------------------------------------------------------------------------


@pytest.fixture
def blocks_doc() -> dict[str, Any]:
    return yaml.safe_load((PROFILES / "hcf-blocks.yaml").read_text())


def error_lines(doc: dict[str, Any]) -> list[str]:
    with pytest.raises(ConfigError) as err:
        profile_from_dict(doc)
    return [line.strip() for line in str(err.value).splitlines()[1:]]


def two_level(doc: dict[str, Any]) -> dict[str, Any]:
    item: dict[str, Any] = doc["variants"]["two-level"]["channels"]["Fz"][1]
    return item


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (
            lambda item: item["blocks"][0].update(max=1.0, min=0.1),
            "variants.two-level.channels.Fz.1.blocks.blocks.0: Value error, give amplitude "
            "(and mean) or max and min, not both",
        ),
        (
            lambda item: item["blocks"][1].update(cycles=0),
            "variants.two-level.channels.Fz.1.blocks.blocks.1.cycles: Input should be greater "
            "than or equal to 1",
        ),
        (
            lambda item: item["blocks"][1].update(cycles=2.5),
            "variants.two-level.channels.Fz.1.blocks.blocks.1.cycles: Input should be a valid "
            "integer",
        ),
        (
            lambda item: item.update(frequency_hz=500.0),
            "variants.two-level.channels.Fz.1.blocks.frequency_hz: Input should be less than "
            "or equal to 100",
        ),
        (
            lambda item: item.update(repeat=0),
            "variants.two-level.channels.Fz.1.blocks.repeat: Input should be greater than or "
            "equal to 1",
        ),
        (
            lambda item: item["blocks"][0].update(amplitdue=1.0),
            "variants.two-level.channels.Fz.1.blocks.blocks.0.amplitdue: Extra inputs are not "
            "permitted",
        ),
        (
            lambda item: item.update(blocks=[]),
            "variants.two-level.channels.Fz.1.blocks.blocks: List should have at least 1 item",
        ),
    ],
)
def test_block_errors_name_the_field(
    blocks_doc: dict[str, Any], change: Any, expected: str
) -> None:
    change(two_level(blocks_doc))
    assert any(line.startswith(expected) for line in error_lines(blocks_doc))


def test_spectrum_errors_name_the_field(blocks_doc: dict[str, Any]) -> None:
    doc = copy.deepcopy(blocks_doc)
    doc["variants"]["spectrum"]["channels"]["Fz"][1]["order"] = "random"
    (line,) = error_lines(doc)
    assert line.startswith("variants.spectrum.channels.Fz.1.spectrum: Value error, order: random")
    doc = copy.deepcopy(blocks_doc)
    doc["variants"]["spectrum"]["channels"]["Fz"][1]["levels"][2].update(max=0.05)
    (line,) = error_lines(doc)
    assert line == (
        "variants.spectrum.channels.Fz.1.spectrum.levels.2: Value error, max=0.05 must be "
        "above min=0.09"
    )


def test_blocks_must_be_last_and_a_finite_repeat_must_fit(blocks_doc: dict[str, Any]) -> None:
    doc = copy.deepcopy(blocks_doc)
    doc["variants"]["two-level"]["channels"]["Fz"].append({"waveform": "hold"})
    lines = error_lines(doc)
    assert lines[0].startswith(
        "variants.two-level: Value error, channels.Fz.1: blocks must be the channel's last segment"
    )
    doc = copy.deepcopy(blocks_doc)
    two_level(doc)["repeat"] = 2  # 1 s ramp + 2 passes of 55 s: 111 s, not 1000001 s
    assert (
        "variants.two-level.channels.Fz.1: 2 passes end at 111 s, leaving a gap before the end "
        "of the program (1e+06 s)"
    ) in error_lines(doc)
    doc["duration_s"] = 111.0
    doc["fatigue"]["runout_cycles"] = 2200  # the 2 passes hold 2 × 1100 cycles: fits
    prof = profile_from_dict(doc)
    assert span_index(prof.program("two-level"), "Fz").windows_before(111.0) == 2200
    doc["fatigue"]["runout_cycles"] = 2201
    assert any("holds 2200 cycles of Fz in variant two-level" in x for x in error_lines(doc))


def test_the_shipped_profile_and_its_dump_round_trip() -> None:
    prof = load_profile(PROFILES / "hcf-blocks.yaml")
    again = profile_from_dict(prof.model_dump())
    assert again == prof
    item = prof.model_dump()["variants"]["spectrum"]["channels"]["Fz"][1]
    assert item["levels"][0] == {"max": 1.0, "min": 0.1, "cycles": 4}  # unused forms left out
    prog = prof.program("two-level")
    layout = prog.repeat_layout("Fz")
    assert layout is not None and layout.passes is None
    assert layout.period_s == pytest.approx(1100 / 20.0)
    assert prof.variant("two-level").compensated_segments() == {"Fz": [1, 2]}
    # the existing profile format is unchanged: no repeat, same program
    assert load_profile(PROFILES / "hcf.yaml").program().repeat_layout("Fz") is None


# --- the program ---------------------------------------------------------------------------------


def test_the_program_follows_the_blocks_with_no_step() -> None:
    prog = block_program([LOW, HIGH])
    pass_s = LOW.duration_s + HIGH.duration_s
    dt = DT / 8  # every peak and valley on a sample
    t = np.arange(0.0, 0.5 + 3 * pass_s, dt)
    cmd = prog.sample_many(t)[:, _FZ]
    assert np.array_equal(cmd, np.array([prog.sample(x)[_FZ] for x in t]))
    # per block, the extremes are the level's, every pass
    for p in range(3):
        for b, t0 in ((LOW, 0.5), (HIGH, 0.5 + LOW.duration_s)):
            start = t0 + p * pass_s
            m = (t >= start + 0.25 / F_HZ) & (t < start + b.duration_s)
            assert cmd[m].max() == pytest.approx(b.peak, abs=1e-6)
            assert cmd[m].min() == pytest.approx(b.valley, abs=1e-6)
    # continuous: no sample moves more than the steepest rise (the lead-in from 12 kN to 30 kN
    # in a quarter period: 18 kN · 2π · 20 Hz · 0.125 ms = 283 N), far below a step of 4 kN
    steep = (HIGH.peak - LOW.mean) * 2 * math.pi * F_HZ * dt
    assert np.abs(np.diff(cmd)).max() <= steep * 1.0001
    for p in range(1, 3):  # at each level change the new block starts at the old mean
        for t_b, prev_mean in ((0.5 + p * pass_s, HIGH.mean), (0.5 + LOW.duration_s, LOW.mean)):
            assert prog.sample(t_b)[_FZ] == pytest.approx(prev_mean, abs=1e-6)


def test_windows_count_every_cycle_of_every_block() -> None:
    prog = block_program([LOW, HIGH], passes=3)
    windows = CycleWindows(span_index(prog, "Fz"))
    closed = []
    for x in np.arange(0.0, prog.duration_s + 0.01, DT):
        w = windows.update(x, prog.sample(x)[_FZ])
        if w is not None:
            closed.append(w)
    assert len(closed) == 3 * (LOW.cycles + HIGH.cycles)
    assert [w.span.repetition for w in closed[:: LOW.cycles + HIGH.cycles]] == [0, 1, 2]
    for w in closed:
        b = LOW if w.span.amplitude == LOW.amplitude else HIGH
        # sampled at 1 kHz: within 1 - cos(2π·20 Hz·0.5 ms) = 0.2 % of the amplitude
        assert w.peak == pytest.approx(b.peak, abs=0.002 * b.amplitude)
        assert w.valley == pytest.approx(b.valley, abs=0.002 * b.amplitude)
    assert span_index(prog, "Fz").windows_before(prog.duration_s) == 90


def test_spectrum_orders() -> None:
    table = [BlockLevel(a, a + 1, n, F_HZ) for a, n in ((3.0, 4), (1.0, 10), (2.0, 5))]
    lhl = order_levels(table, "low-high-low")
    assert [(b.amplitude, b.cycles) for b in lhl] == [
        (1.0, 5),
        (2.0, 2),
        (3.0, 4),
        (2.0, 3),
        (1.0, 5),
    ]
    assert sum(b.cycles for b in lhl) == 19  # every cycle of the table, once a pass
    shuffled = order_levels(table, "random", seed=7)
    assert shuffled == order_levels(table, "random", seed=7)
    assert sorted(shuffled, key=lambda b: b.amplitude) == sorted(table, key=lambda b: b.amplitude)
    assert [b.amplitude for b in order_levels(table, "high-low")] == [3.0, 2.0, 1.0]


# --- compensation per level ----------------------------------------------------------------------


def test_compensation_keeps_a_correction_per_level() -> None:
    prog = block_program([LOW, HIGH])
    comp = PeakValleyCompensation(prog, {"Fz": [1, 2]})
    pass_s = LOW.duration_s + HIGH.duration_s
    t, _, drive = run_synthetic(prog, comp, LevelLoop(1.10, 1.20), 0.5 + 3 * pass_s)
    c = comp.compensator("Fz")
    g_low = c.levels[(F_HZ, LOW.mean, LOW.amplitude)][0]
    g_high = c.levels[(F_HZ, HIGH.mean, HIGH.amplitude)][0]
    assert g_low == pytest.approx(1 / 1.10, rel=0.003)
    assert g_high == pytest.approx(1 / 1.20, rel=0.003)
    cs = list(comp.corrections)
    per_block = LOW.cycles + HIGH.cycles
    first_high = [cs[p * per_block + LOW.cycles + 1] for p in range(3)]  # its 2nd window
    # pass 1: the high level starts from the low level's factor, 9 % too much gain → off
    assert first_high[0].worst_error > 0.02
    # later passes: it resumes its own correction, on target from its first used window
    assert first_high[1].worst_error < 0.002 and first_high[2].worst_error < 0.002
    first_low = cs[per_block + 1]
    assert first_low.worst_error < 0.002
    # where the levels meet, the drive starts from where the previous level's ended: the
    # old mean (no mean offset here); the plain formula with the new level's factor would
    # step to m2 + g2·(m1 − m2): +667 N (low → high), −364 N (high → low)
    index = span_index(prog, "Fz")
    boundaries = [k for k in range(1, t.size) if index.at(t[k]) != index.at(t[k - 1])][1:]
    assert len(boundaries) == 5
    for k in boundaries:
        prev = index.at(t[k - 1])
        assert prev is not None
        assert drive[k] == pytest.approx(prev.mean, abs=30.0)
    assert pickle.loads(pickle.dumps(comp)).factors() == comp.factors()


# --- the end-of-test monitor -------------------------------------------------------------------


def monitor_run(prog: Program, stiffness: Any, t_end: float) -> FatigueMonitor:
    """A perfect force loop on a specimen of stiffness k(t): δ = F/k."""
    criteria = EndCriteria(control="force", runout_cycles=10**6)
    monitor = FatigueMonitor(prog, "Fz", criteria)
    wrench, deform = np.zeros(6), np.zeros(6)
    for x in np.arange(0.0, t_end, DT):
        f = prog.sample(x)[_FZ]
        wrench[_FZ], deform[_FZ] = f, f / stiffness(x)
        if monitor.observe(x, wrench, deform) is not None:
            break
    return monitor


def test_a_level_change_is_not_a_failure() -> None:
    levels = [BlockLevel(10e3, 12e3, 30, F_HZ), BlockLevel(14e3, 16e3, 30, F_HZ)]
    prog = block_program(levels)
    pass_s = 3.0
    monitor = monitor_run(prog, lambda t: 2e8, 0.5 + 4 * pass_s)
    assert monitor.reason is None
    assert monitor.cycles == 4 * 60 - 1
    # the displacement amplitude grows 40 % at each high block: one shared reference would
    # call that a failure at the first one
    single = EndOfTest(EndCriteria(control="force", runout_cycles=10**6))
    reason = None
    for c in monitor.history:
        reason = reason or single.update(
            c.cycle,
            load_amplitude=c.load_amplitude,
            displacement_amplitude=c.displacement_amplitude,
            stiffness=c.stiffness,
        )
    assert reason is not None and reason.kind == "displacement-growth" and reason.cycle == 31
    # the monitor's state survives a checkpoint (pickle), per-level references and all
    copy_of = pickle.loads(pickle.dumps(monitor))
    assert copy_of.end.levels.keys() == monitor.end.levels.keys()


def test_a_real_drop_within_a_level_still_ends_the_test() -> None:
    levels = [BlockLevel(10e3, 12e3, 30, F_HZ), BlockLevel(14e3, 16e3, 30, F_HZ)]
    prog = block_program(levels)
    t_crack = 0.5 + 2 * 3.0 + 0.3  # in the low block of the third pass
    monitor = monitor_run(prog, lambda t: 2e8 if t < t_crack else 1.7e8, 0.5 + 4 * 3.0)
    reason = monitor.reason
    assert reason is not None and reason.kind == "stiffness-drop"
    assert reason.cycle == 2 * 60 + 7  # the first whole cycle after the drop (window 6 + 1)
    assert "dropped 15.0%" in reason.message


# --- the offline Miner prediction ----------------------------------------------------------------


def test_miner_prediction_of_the_two_level_profile() -> None:
    prof = load_profile(PROFILES / "hcf-blocks.yaml")
    cfg = load_specimen(PROFILES / "specimens" / "smooth-steel-4340.yaml")
    assert cfg.fatigue is not None
    material = cfg.fatigue.material.build()
    life = LifeModel(material, cfg.fatigue.life_model, cfg.fatigue.mean_stress)
    area = 2.081e8 * 0.050 / material.youngs_modulus_pa  # A = k·L/E, as the specimen
    levels = program_levels(prof.program("two-level"), "Fz")
    assert [(b.cycles, b.amplitude) for b in levels] == [(1000, 25132.9), (100, 28150.0)]
    pred = predict_block_life(levels, life, area_m2=area)
    # each level alone, by the life model: N_f 2.53e4 and 3.38e3 (profiles/hcf-blocks.yaml)
    n_low = pred.counted[2].cycles_to_failure
    n_high = next(c for c in pred.counted if c.count == 99).cycles_to_failure
    assert n_low == pytest.approx(2.53e4, rel=0.005) and n_high == pytest.approx(3.38e3, rel=0.005)
    assert sum(c.count for c in pred.counted) == pred.cycles_per_pass == 1100
    big = pred.counted[0]  # once a pass, from the high peak to the low valley
    assert big.count == 1 and big.range == pytest.approx(levels[1].peak - levels[0].valley)
    assert pred.damage_per_pass == pytest.approx(1000 / n_low + 100 / n_high, rel=0.002)
    assert pred.damage_per_pass > pred.block_damage_per_pass  # the cross-block cycle
    assert pred.damage_per_pass == pytest.approx(0.0691, abs=5e-5)
    assert pred.passes_to_failure == pytest.approx(14.48, abs=0.01)
    assert pred.cycles_to_failure == pytest.approx(1.59e4, rel=0.002)
