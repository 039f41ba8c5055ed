"""The recorder row's compiled fill (:func:`engine.rows.fill_row`): twelve six-wide groups, the
time and the state code in one call, where ``np.concatenate`` of the twelve took ~5 µs a tick.
Conventions as in :mod:`engine.kernels`."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]


@njit(cache=True)
def fill_groups(  # noqa: PLR0917 - numba kernels take positional arguments
    r: Array,
    t: float,
    code: float,
    state_index: int,
    start: int,
    cmd: Array,
    wrench: Array,
    deformation: Array,
    k_est: Array,
    k_true: Array,
    kp: Array,
    leg_force: Array,
    lengths: Array,
    fd: Array,
    leg_cmd: Array,
    true_wrench: Array,
    true_disp: Array,
) -> None:
    """``r[0] = t``, the groups from ``start`` on in this order, six values each (``k_true`` is
    the (6, 6) true stiffness: its diagonal), ``r[state_index] = code``. Values are copied
    unchanged."""
    r[0] = t
    for i in range(6):
        r[start + i] = cmd[i]
        r[start + 6 + i] = wrench[i]
        r[start + 12 + i] = deformation[i]
        r[start + 18 + i] = k_est[i]
        r[start + 24 + i] = k_true[i, i]
        r[start + 30 + i] = kp[i]
        r[start + 36 + i] = leg_force[i]
        r[start + 42 + i] = lengths[i]
        r[start + 48 + i] = fd[i]
        r[start + 54 + i] = leg_cmd[i]
        r[start + 60 + i] = true_wrench[i]
        r[start + 66 + i] = true_disp[i]
    r[state_index] = code
