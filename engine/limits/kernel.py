"""The compiled limit check: every enabled limit of both layers in one call per tick.

The limits are compiled (:mod:`engine.limits.monitor`) into a table of rows, one per limited
channel: integer columns ``KIND, SIG_A, SIG_B, DOF, PERSIST, MASK`` and float columns ``P0…P3``.
The signals are the six-wide groups below. The check never changes a signal; it only counts,
per row, the consecutive ticks the row's condition held, and reports the rows whose count has
just reached their persistence (a trip fires once per crossing, not every tick it lasts).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

# signals
S_WRENCH, S_DISP, S_NUT, S_LEG_FORCE, S_CMD = 0, 1, 2, 3, 4
N_SIGNALS = 5
# kinds: value and condition
BAND = 0  # v = s[a] − P2; outside [P0, P1]
ABS = 1  # v = |s[a] − P2|; above P1
DIFF = 2  # v = |s[a] − s[b]|; above P1 (following error)
BREAK = 3  # a = command, b = measured: P0 min command, P1 gate, P2 follow, P3 collapse
# integer columns
KIND, SIG_A, SIG_B, DOF, PERSIST, MASK = 0, 1, 2, 3, 4, 5
N_ICOLS = 6
N_FCOLS = 4
# per-row state columns (float): consecutive count, peak |command|, following flag
COUNT, PEAK, FOLLOW, QUIET = 0, 1, 2, 3
N_STATE = 4
# After a reset, a limit still exceeded (a standing condition) is quiet: it does not trip again
# until its signal has stayed inside for this many ticks (noise at the threshold is no crossing).
REARM_TICKS = 50


@njit(cache=True)
def check(  # noqa: PLR0917 - numba kernels take positional arguments
    wrench: Array,
    disp: Array,
    nut: Array,
    leg_force: Array,
    cmd: Array,
    state_bit: int,
    irows: IntArray,
    frows: Array,
    st: Array,
    values: Array,
    hits: IntArray,
) -> int:
    """One tick of every limit row. Returns the number of rows that just tripped (their indexes
    in ``hits[:n]``, their values in ``values``), or −1 if a signal is not finite."""
    sig = np.empty((N_SIGNALS, 6))
    sig[S_WRENCH], sig[S_DISP], sig[S_NUT] = wrench, disp, nut
    sig[S_LEG_FORCE], sig[S_CMD] = leg_force, cmd
    for i in range(N_SIGNALS):
        for j in range(6):
            if not math.isfinite(sig[i, j]):
                return -1
    n = 0
    for r in range(irows.shape[0]):
        kind, d = irows[r, KIND], irows[r, DOF]
        a = sig[irows[r, SIG_A], d]
        if (irows[r, MASK] & state_bit) == 0:
            st[r, COUNT] = 0.0
            st[r, FOLLOW] = 0.0
            continue
        p0, p1, p2, p3 = frows[r, 0], frows[r, 1], frows[r, 2], frows[r, 3]
        if kind == BAND:
            v = a - p2
            bad = v < p0 or v > p1
        elif kind == ABS:
            v = abs(a - p2)
            bad = v > p1
        elif kind == DIFF:
            v = abs(a - sig[irows[r, SIG_B], d])
            bad = v > p1
        else:  # BREAK: see engine.limits.config.BreakDetect
            c = abs(a)
            f = sig[irows[r, SIG_B], d] * (1.0 if a >= 0.0 else -1.0)
            st[r, PEAK] = max(st[r, PEAK], c)
            loaded = c >= p0 and c >= p1 * st[r, PEAK]
            following = st[r, FOLLOW] > 0.0 and loaded and f >= -p3 * c
            following = following or (loaded and f >= p2 * c)
            st[r, FOLLOW] = 1.0 if following else 0.0
            v = f / c if c > 0.0 else 0.0
            bad = following and f < p3 * c
        values[r] = v
        if st[r, QUIET] > 0.0:  # standing since the last reset: re-arm only once back inside
            if bad:
                st[r, QUIET] = REARM_TICKS
            else:
                st[r, QUIET] -= 1.0
                st[r, COUNT] = 0.0
            continue
        if bad:
            st[r, COUNT] += 1.0
            if st[r, COUNT] == irows[r, PERSIST]:
                hits[n] = r
                n += 1
        else:
            st[r, COUNT] = 0.0
    return n


@njit(cache=True)
def finite(a: Array) -> bool:
    """True if every element of ``a`` is finite."""
    for i in range(a.shape[0]):  # noqa: SIM110 - a plain loop compiles without a generator
        if not math.isfinite(a[i]):
            return False
    return True


@njit(cache=True)
def all_finite(a: Array, b: Array, c: Array) -> bool:
    """True if every element of the three arrays is finite (the guard before the estimator)."""
    return finite(a) and finite(b) and finite(c)
