"""Set-point shaping (engine.kernels_shaping.shape_command): a command jump becomes a move of
all nuts in proportion at the capped speed; a command the drives can follow passes unchanged."""

from __future__ import annotations

import numpy as np

from engine import kernels_layout as kl
from engine import kernels_shaping as ksh

V_MAX, DT, RATIO = 0.25, 1e-3, 0.5
CAP = RATIO * V_MAX * DT  # 125 µm per tick


def _state(last_cmd: np.ndarray, last_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    st = np.zeros((kl.N_STATE_ROWS, 6))
    st[kl.CMD_SHAPED], st[kl.Q_SHAPED] = last_cmd, last_q
    par = np.zeros(kl.N_PAR)
    par[kl.V_MAX], par[kl.DT], par[kl.SHAPE_RATIO] = V_MAX, DT, RATIO
    return st, par


def test_a_jump_is_cut_to_the_fraction_that_keeps_the_fastest_nut_at_the_cap() -> None:
    last_cmd = np.array([0.0, 0.0, -20e3, -150.0, 0.0, -150.0])
    target = np.array([0.0, 0.0, 20e3, 150.0, 0.0, 150.0])
    last_q = np.full(6, 0.6)
    q_target = last_q + np.array([1.7e-3, -0.4e-3, 1.0e-3, -1.2e-3, 0.2e-3, 0.9e-3])
    st, par = _state(last_cmd, last_q)
    cmd = target.copy()
    assert ksh.shape_command(cmd, q_target, st, par)
    fraction = CAP / 1.7e-3
    np.testing.assert_allclose(cmd, last_cmd + fraction * (target - last_cmd), rtol=1e-12)
    # the direction in wrench space is kept: every channel moved by the same fraction
    moved = (cmd - last_cmd)[[2, 3, 5]] / (target - last_cmd)[[2, 3, 5]]
    np.testing.assert_allclose(moved, fraction, rtol=1e-12)


def test_a_command_the_drives_can_follow_is_left_alone() -> None:
    last_cmd = np.array([0.0, 0.0, 1000.0, 5.0, 0.0, 5.0])
    st, par = _state(last_cmd, np.full(6, 0.6))
    cmd = last_cmd + 50.0
    before = cmd.copy()
    assert not ksh.shape_command(cmd, np.full(6, 0.6) + 0.9 * CAP, st, par)
    np.testing.assert_array_equal(cmd, before)


def test_a_non_finite_feedforward_is_not_divided_by() -> None:
    st, par = _state(np.zeros(6), np.full(6, 0.6))
    q = np.full(6, 0.6)
    q[3] = np.nan
    cmd = np.full(6, 10.0)
    assert not ksh.shape_command(cmd, q, st, par)  # the NaN is the watchdog's to catch


def test_a_shaped_tick_holds_a_moving_compliance_to_the_step() -> None:
    """Under a constant command the feed-forward moves with K̂_e⁻¹ (a specimen softening fast):
    the shaping's wrench-space interpolation cannot slow that, so the shaped tick's
    feed-forward is pulled back onto its straight line to the move's step."""
    last_q = np.full(6, 0.6)
    st, _ = _state(np.zeros(6), last_q)
    st[kl.SHAPE_MOVE, kl.STEP_LAST] = CAP
    move = np.array([3.0, -1.5, 0.6, 0.0, 2.0, -0.3]) * CAP  # the fastest nut 3 steps away
    q_ff = last_q + move
    ksh.clamp_to_step(q_ff, st)
    np.testing.assert_allclose(q_ff, last_q + move / 3.0, rtol=0, atol=1e-15)
    within = last_q + 0.5 * move / 3.0  # already within the step: left alone
    q_ff = within.copy()
    ksh.clamp_to_step(q_ff, st)
    np.testing.assert_array_equal(q_ff, within)


def test_the_set_point_rate_limit_keeps_the_direction() -> None:
    prev = np.full(6, 0.6)
    move = np.array([1.0, -4.0, 0.5, 2.0, 0.0, -1.0]) * 1e-4  # the fastest 400 µm
    q = prev + move
    assert ksh.rate_limit(q, prev, 250e-6)
    np.testing.assert_allclose(q, prev + move * 250e-6 / 400e-6, rtol=0, atol=1e-15)
    q = prev + 0.5 * move
    assert not ksh.rate_limit(q, prev, 250e-6)
    np.testing.assert_array_equal(q, prev + 0.5 * move)
    q = prev + move
    assert not ksh.rate_limit(q, prev, 0.0)  # 0 = off
    np.testing.assert_array_equal(q, prev + move)
