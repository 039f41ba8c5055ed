"""The retune transfer (engine.kernels_target.retune_transfer): under a held command, what a new
compliance estimate adds to the feed-forward's pose δ* is taken out of the integral, per DOF in
task space, where the integral holds it and at most all of it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engine import kernels_layout as kl
from engine import kernels_target as kt
from engine.build import ControllerSettings, build_machine, build_run
from engine.control import PidGains
from engine.machine_config import load_machine
from engine.profile import load_profile
from engine.specimens import load_specimen

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
ALL_FORCE = np.zeros(6, dtype=np.int64)
CMD = np.array([8e3, -5e3, 20e3, 150.0, -120.0, 100.0])
C_PREV = np.diag(1.0 / np.array([2e8, 2e7, 2e8, 2e4, 2e4, 2e4]))


def _jacobian(seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.eye(6) + 0.3 * rng.standard_normal((6, 6))


def _transfer(c_new: np.ndarray, integral_pose: np.ndarray) -> np.ndarray:
    """The integral (as a pose, J_l⁻¹ ∫) after one transfer from C_PREV to ``c_new``."""
    jac = _jacobian()
    st = np.zeros((kl.N_STATE_ROWS, 6))
    st[kl.C_PREV : kl.C_PREV + 6] = C_PREV
    st[kl.INTEGRAL] = jac @ integral_pose
    delta, force = np.empty(6), np.empty(6)
    assert kt.task_target(CMD, ALL_FORCE, np.ones(6), c_new, np.zeros(6), delta, force)
    assert kt.retune_transfer(CMD, ALL_FORCE, np.ones(6), c_new, np.zeros(6), jac, delta, st)
    return np.linalg.solve(jac, st[kl.INTEGRAL])


def test_the_integral_gives_up_what_the_feedforward_takes_over() -> None:
    c_new = C_PREV.copy()
    c_new[3, 3] *= 1.2  # Mx's compliance up 20 %: δ*_rx grows by 0.2 C F
    change = 0.2 * C_PREV[3, 3] * CMD[3]
    held = np.array([1e-5, -2e-5, 3e-6, 3 * change, 1e-4, -1e-4])
    after = _transfer(c_new, held)
    expected = held.copy()
    expected[3] -= change  # the set-point J_l(δ* + δ_∫) does not move
    np.testing.assert_allclose(after, expected, rtol=1e-9, atol=1e-15)


def test_the_transfer_takes_at_most_what_the_integral_holds() -> None:
    c_new = C_PREV * 2.0  # every DOF: δ* doubles
    change = np.diag(C_PREV) * CMD
    held = 0.25 * change  # the integral holds a quarter of it, same signs
    held[4] = -held[4]  # and on My the opposite sign: the integral does not hold that change
    after = _transfer(c_new, held)
    expected = np.zeros(6)
    expected[4] = held[4]
    np.testing.assert_allclose(after, expected, atol=1e-15)


def test_an_unchanged_estimate_leaves_the_integral_alone() -> None:
    held = np.array([1e-5, -2e-5, 3e-6, 4e-3, 1e-4, -1e-4])
    np.testing.assert_allclose(_transfer(C_PREV.copy(), held), held, rtol=1e-12)


def _six_component(variant: str, retune_transfer: bool) -> np.ndarray:
    profile = load_profile(PROFILES / "six-component.yaml")
    specimen = load_specimen(PROFILES / "specimens" / "paper-softening-5x-stiffer.yaml")
    sim = build_machine("sim", load_machine(None), specimen=specimen, seed=0)
    gains = PidGains(retune_transfer=retune_transfer)
    loop = build_run(sim, profile.program(variant), ControllerSettings(gains=gains))
    loop.submit("start")
    assert loop.run().end_reason == "program completed"
    return np.concatenate(loop.recorder.drain())


def test_a_moving_command_is_never_transferred() -> None:
    """The sine's command moves every tick: the run is the same bit for bit without it (an
    integral that lags a moving command does not hold the model's error at this tick's load)."""
    np.testing.assert_array_equal(_six_component("sine", True), _six_component("sine", False))
