"""One recorded sample row per tick, filled in the column order of :mod:`engine.channels`."""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from . import channels as ch
from . import kernels_rows as kr
from .control import ControlOutput
from .estimator import MachineState
from .plant import PlantTruth

Array = NDArray[np.float64]

_CMD, _MEAS, _DISP = ch.span("cmd"), ch.span("meas"), ch.span("disp")
_KEST, _KTRUE, _KP = ch.span("kest"), ch.span("ktrue"), ch.span("kp")
_LF, _LL, _FD, _LC = ch.span("leg_force"), ch.span("leg_length"), ch.span("fd"), ch.span("leg_cmd")
_TRUE, _TDISP = ch.span("true"), ch.span("true_disp")
_STATE = ch.INDEX["state"]
# The six-wide groups of a row in the order fill_row fills them. When they tile the row between
# t and state, as they do, one compiled call writes them all (engine.kernels_rows.fill_groups).
_GROUPS = (_CMD, _MEAS, _DISP, _KEST, _KTRUE, _KP, _LF, _LL, _FD, _LC, _TRUE, _TDISP)
_BODY = slice(_GROUPS[0].start, _GROUPS[-1].stop)
_CONTIGUOUS = all(a.stop == b.start for a, b in itertools.pairwise(_GROUPS))
_NAN6 = np.full(6, np.nan)
_NAN6.setflags(write=False)
_NAN66 = np.full((6, 6), np.nan)
_NAN66.setflags(write=False)


def fill_row(  # noqa: PLR0917 - one call per tick, positional like the kernels
    r: Array,
    t: float,
    code: int,
    cmd: Array,
    state: MachineState,
    k_est: Array,
    out: ControlOutput,
    truth: PlantTruth | None,
) -> None:
    """Fill the recorder's row ``r`` for one tick (truth columns NaN without a simulator)."""
    if truth is not None:
        k_true, true_wrench, true_disp = truth.stiffness, truth.wrench, truth.deformation
    else:
        k_true, true_wrench, true_disp = _NAN66, _NAN6, _NAN6
    if _CONTIGUOUS:  # one compiled call (engine.kernels_rows)
        kr.fill_groups(
            r, t, code, _STATE, _BODY.start, cmd, state.wrench, state.deformation, k_est, k_true,
            out.kp_effective_m_n, state.leg_force_n, state.legs.lengths, out.desired_leg_force_n,
            out.command.position_m, true_wrench, true_disp,
        )  # fmt: skip
        return
    r[0] = t
    values = (
        cmd,
        state.wrench,
        state.deformation,
        k_est,
        k_true.diagonal(),
        out.kp_effective_m_n,
        state.leg_force_n,
        state.legs.lengths,
        out.desired_leg_force_n,
        out.command.position_m,
        true_wrench,
        true_disp,
    )
    for span, value in zip(_GROUPS, values, strict=True):
        r[span] = value
    r[_STATE] = code
