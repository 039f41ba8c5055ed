"""Case 5.2 on a specimen five times softer than the paper's (``paper-softening-5x-softer``: 2 %
of the paper's stiffness after the drop), the same controller, untuned.

At the paper's load levels the platform would have to turn ~0.5 rad after the drop; the
machine's displacement limit (0.25 rad) stops the run first. A test engineer scales the loads to
the specimen: these tests apply the paper case's *deformations*, every amplitude × 0.2, and hold
the case's figures (after/before ratio, the estimate, the gains) to the issue's thresholds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine import analysis
from engine import channels as ch
from engine.build import ControllerSettings, build_machine, build_run
from engine.machine_config import load_machine
from engine.profile import load_profile
from engine.specimens import load_specimen
from engine.units import WRENCH_NAMES

pytestmark = pytest.mark.slow

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
SPECIMEN = "paper-softening-5x-softer"
SCALE = 0.2  # the specimen is five times softer: the same deformations need a fifth of the loads


def _run(variant: str, scale: float) -> tuple[str, np.ndarray, np.ndarray]:
    """The six-component variant with every amplitude × ``scale`` (end reason, rows, A)."""
    profile = load_profile(PROFILES / "six-component.yaml")
    spec = profile.variants[variant]
    channels = {
        name: [s.model_copy(update={"amplitude": s.amplitude * scale}) for s in segments]
        for name, segments in spec.channels.items()
    }
    variants = {**profile.variants, variant: spec.model_copy(update={"channels": channels})}
    program = profile.model_copy(update={"variants": variants}).program(variant)
    specimen = load_specimen(PROFILES / "specimens" / f"{SPECIMEN}.yaml")
    sim = build_machine("sim", load_machine(None), specimen=specimen, seed=0)
    loop = build_run(sim, program, ControllerSettings(kind="adaptive"))
    loop.submit("start")
    reason = loop.run().end_reason
    amplitudes = np.zeros(6)
    for info in program.channel_info():
        amplitudes[info.dof_index] = info.amplitude
    return reason, np.concatenate(loop.recorder.drain()), amplitudes


def test_at_the_paper_loads_the_softened_specimen_cannot_be_followed() -> None:
    """Why the loads are scaled: at the paper's 100 N·m the softened specimen (400 N·m/rad)
    needs 0.25 rad, the machine's whole rotation range, at ~4 rad/s, beyond the drives. Either
    the displacement limit stops the run or the wrench falls far off its command. Measured: the
    run completes, rotations up to 0.215 rad, the true wrench 1.08-1.47 A off after the drop;
    until session 10 the same run overshot to 0.2508 rad and the limit stopped it."""
    reason, data, amplitudes = _run("sine", 1.0)
    if reason.startswith("limit machine.displacement on r"):
        return
    assert reason == "program completed", reason
    after = data[:, 0] > 0.8
    off = np.abs(data[after][:, ch.span("true")] - data[after][:, ch.span("cmd")]).max(axis=0)
    loaded = amplitudes > 0
    assert np.all(off[loaded] > 0.5 * amplitudes[loaded]), off / np.where(loaded, amplitudes, 1)


@pytest.mark.parametrize("variant", ["sine", "triangle"])
def test_case_5_2_holds_on_a_5x_softer_specimen(variant: str) -> None:
    """Measured (seed 0, Fx..Mz): sine 1.05 / 1.13 / 1.02 / 1.09 / 0.90 / 0.95×, triangle
    1.07 / 1.19 / 1.05 / 1.10 / 0.90 / 0.94×; the estimate ≤ 2.5 % (sine) and ≤ 4.1 % (triangle,
    Mz: the 20 N·m moments sit on the cells' 0.55 N·m noise) from 0.1 s after the drop; gains
    × 9.98. Seeds 1-3: ≤ 1.23×, estimate ≤ 4.8 %."""
    reason, data, amplitudes = _run(variant, SCALE)
    assert reason == "program completed"
    for d in analysis.drop_figures(data, amplitudes, 0.7, 0.8):
        assert d.ratio < 1.5, f"{d.dof}: {d.ratio:.3f}× pre-drop error"
        assert d.stiffness_error_after < 0.05, f"{d.dof}: estimate {d.stiffness_error_after:.2%}"
        assert 8.0 < d.gain_ratio < 12.0, f"{d.dof}: gains × {d.gain_ratio:.2f}"


@pytest.mark.xfail(
    strict=True,
    reason=(
        "engine: rectangular case 5.2 on the 5× softer specimen (loads × 0.2), measured "
        "overshoot before the drop 4.1 / 4.0 / 2.7 / 9.2 / 9.6 / 8.8 % (Fx..Mz; true 4.0 / 3.3 / "
        "2.6 / 3.1 / 3.3 / 3.5 %: the 20 N·m moments' plateaus peak on the cells' noise), after "
        "the drop 1.3 / 0.8 / 0.6 / 8.3 / 5.2 / 8.7 % (true ≤ 2.7 %)"
    ),
)
def test_case_5_2_rectangular_on_a_5x_softer_specimen_does_not_overshoot() -> None:
    reason, data, amplitudes = _run("rectangular", SCALE)
    assert reason == "program completed"
    for window in (analysis.BEFORE_DROP, analysis.AFTER_DROP):
        for i, a in enumerate(amplitudes):
            over = analysis.overshoot(data, i, a, window=window)
            assert over < 0.05, f"{WRENCH_NAMES[i]}: overshoot {over:.2%}"
