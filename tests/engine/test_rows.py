"""The recorder row (engine.rows.fill_row): every group lands in its channels' columns, the same
from the compiled fill as from the slice-by-slice one."""

from __future__ import annotations

import numpy as np
import pytest

from engine import channels as ch
from engine import rows
from engine.control import ControlOutput
from engine.estimator import MachineState
from engine.kinematics import LegState, Pose
from engine.machine import LegCommand
from engine.plant import PlantTruth


def _vectors(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    return [rng.standard_normal(6) for _ in range(n)]


def _inputs(with_truth: bool) -> tuple[tuple, dict[str, np.ndarray]]:
    rng = np.random.default_rng(7)
    (cmd, wrench, deformation, k_est, leg_force, lengths, fd, leg_cmd, kp, t_wrench, t_disp) = (
        _vectors(rng, 11)
    )
    k_true = rng.standard_normal((6, 6))
    pose = Pose(np.zeros(3), np.eye(3))
    legs = LegState(lengths, np.zeros((6, 3)), np.zeros((6, 3)), np.eye(6))
    z = np.zeros(6)
    state = MachineState(
        0.1, pose, legs, z, z, leg_force, z, wrench, deformation, z, z, np.eye(6), z, z, z
    )
    out = ControlOutput(LegCommand(leg_cmd, z), fd, z, kp)
    truth = PlantTruth(0.1, pose, z, t_disp, t_wrench, z, z, z, k_true) if with_truth else None
    nan = np.full(6, np.nan)
    expected = {
        "cmd": cmd,
        "meas": wrench,
        "disp": deformation,
        "kest": k_est,
        "ktrue": np.diag(k_true) if with_truth else nan,
        "kp": kp,
        "leg_force": leg_force,
        "leg_length": lengths,
        "fd": fd,
        "leg_cmd": leg_cmd,
        "true": t_wrench if with_truth else nan,
        "true_disp": t_disp if with_truth else nan,
    }
    return (0.125, 3, cmd, state, k_est, out, truth), expected


@pytest.mark.parametrize("with_truth", [True, False])
@pytest.mark.parametrize("compiled", [True, False])
def test_every_group_lands_in_its_columns(
    with_truth: bool, compiled: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(rows, "_CONTIGUOUS", compiled)
    args, expected = _inputs(with_truth)
    r = np.full(ch.N_CHANNELS, -1.0)
    rows.fill_row(r, *args)
    assert r[0] == 0.125
    assert r[ch.INDEX["state"]] == 3
    for group, values in expected.items():
        np.testing.assert_array_equal(r[ch.span(group)], values, err_msg=group)
    assert not np.any(r == -1.0)  # every column written
