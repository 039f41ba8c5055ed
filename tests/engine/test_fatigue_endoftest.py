"""Stable-cycle detection and end-of-test criteria (engine/fatigue/endoftest.py)."""

from __future__ import annotations

import pytest

from engine.fatigue import EndCriteria, EndOfTest, StableCycleDetector


def test_stable_after_window_within_tolerance() -> None:
    det = StableCycleDetector(window=5, tolerance=0.01)
    values = [100.0, 95.0, 99.0, 100.0, 100.4, 100.2, 99.8, 100.1]  # settles from cycle 3
    refs = [det.update(i + 1, v) for i, v in enumerate(values)]
    assert refs[:6] == [None] * 6
    assert det.stable_cycle == 8  # 99 … 100.4 (cycles 3–7) spreads 1.4 %; cycles 4–8 0.6 %
    assert refs[7] == pytest.approx(sum(values[3:8]) / 5)


def test_strain_control_load_drop() -> None:
    end = EndOfTest(EndCriteria(control="strain", load_drop=0.10, stable_window=10))
    reason = None
    cycle = 0
    for cycle in range(1, 1000):
        load = 50e3 if cycle < 500 else 50e3 * (1 - 0.0005 * (cycle - 500))
        reason = end.update(cycle, load_amplitude=load, displacement_amplitude=1e-4, stiffness=1e8)
        if reason:
            break
    assert reason is not None and reason.kind == "load-drop"
    assert 700 <= reason.cycle <= 701  # 10 % below the stable 50 kN (701 by rounding)
    assert reason.message.startswith("load amplitude dropped 10.1% below the stable 50000 (stable")
    assert end.stable_load_amplitude == pytest.approx(50e3)


def test_force_control_stiffness_drop_and_displacement_growth() -> None:
    crit = EndCriteria(control="force", stiffness_drop=0.05, displacement_growth=0.5)
    end = EndOfTest(crit)
    for cycle in range(1, 200):
        k = 2e8 if cycle < 100 else 2e8 * 0.94
        reason = end.update(cycle, load_amplitude=1e4, displacement_amplitude=5e-5, stiffness=k)
        if reason:
            break
    assert reason is not None and reason.kind == "stiffness-drop" and reason.cycle == 100
    growth = EndOfTest(EndCriteria(control="force", stiffness_drop=None))
    for cycle in range(1, 200):
        d = 5e-5 if cycle < 150 else 6e-5
        reason = growth.update(cycle, load_amplitude=1e4, displacement_amplitude=d, stiffness=2e8)
        if reason:
            break
    assert reason is not None and reason.kind == "displacement-growth" and reason.cycle == 150


def test_target_runout_and_fracture() -> None:
    target = EndOfTest(EndCriteria(control="force", cycles_target=30))
    kinds = [
        r.kind
        for c in range(1, 40)
        if (r := target.update(c, load_amplitude=1.0, displacement_amplitude=1.0, stiffness=1.0))
    ]
    assert kinds[0] == "cycles-target"
    runout = EndOfTest(EndCriteria(control="force"))
    assert runout.criteria.runout_cycles == 10_000_000
    assert runout.update(9_999_999, load_amplitude=1, displacement_amplitude=1, stiffness=1) is None
    r = runout.update(10_000_000, load_amplitude=1, displacement_amplitude=1, stiffness=1)
    assert r is not None and r.kind == "runout" and "10000000 cycles" in r.message
    broke = EndOfTest(EndCriteria(control="strain"))
    r = broke.update(7, load_amplitude=1, displacement_amplitude=1, stiffness=1, fractured=True)
    assert r is not None and r.kind == "fracture" and r.message == "specimen fracture in cycle 7"


def test_no_stable_cycle_fallback() -> None:
    end = EndOfTest(EndCriteria(control="strain", stable_window=5, stable_by_cycle=20))
    for c in range(1, 20):  # never stable: alternating ±5 %
        end.update(
            c, load_amplitude=100 * (1.05 if c % 2 else 0.95), displacement_amplitude=1, stiffness=1
        )
    assert end.stable_load_amplitude is None
    end.update(20, load_amplitude=95.0, displacement_amplitude=1, stiffness=1)
    assert end.stable_load_amplitude == pytest.approx(99.0)
