"""Compiled Masing element on the Ramberg–Osgood curve (:mod:`.masing`, :mod:`.material`).

The element's whole state is one float64 array (the layout below), so that a compiled substep
loop of the plant can take trial states and commit steps without returning to Python, and
:class:`.masing.MasingMaterial` runs the same functions.
The arithmetic is that of the pure-Python element they replaced (session 15) operation by
operation (``math.log``, ``math.exp`` and ``**`` are the C library's in both): the same numbers
bit for bit, checked on random strain histories when they were written.
:meth:`.material.RambergOsgood.stress` calls :func:`ro_stress`.

Reversal memory: the stack of reversal points (ε_k, σ_k), oldest first, sits in
``state[REV:REV + cap]`` (strains) and ``state[REV + cap:REV + 2 cap]`` (stresses), with
``cap = (len(state) − REV) // 2``; ``state[N_REV]`` is its depth. A step that would push past
the capacity is refused (:func:`commit` returns False) and the caller grows the array
(:func:`grown`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]

# The state layout.
E, S, TAN, DIR, MEMO_X, MEMO_S, N_REV = range(7)
REV = 8  # the reversal stack starts here
# Newton on the curve's inverse (RambergOsgood.stress)
NEWTON_RTOL = 1e-13
NEWTON_MAX = 60


def new_state(e_pa: float, capacity: int = 16) -> Array:
    """The virgin element: at the origin, tangent E, no reversals."""
    st = np.zeros(REV + 2 * capacity)
    st[TAN] = e_pa
    return st


def grown(state: Array) -> Array:
    """The same state with twice the reversal capacity."""
    cap = (len(state) - REV) // 2
    out = new_state(0.0, 2 * cap)
    out[:REV] = state[:REV]
    n = int(state[N_REV])
    out[REV : REV + n] = state[REV : REV + n]
    out[REV + 2 * cap : REV + 2 * cap + n] = state[REV + cap : REV + cap + n]
    return out


@njit(cache=True)
def ro_stress(strain: float, guess: float, e: float, k: float, n: float) -> float:
    """σ(ε) of ε = σ/E + (σ/K')^(1/n'), odd in ε; ``guess`` > 0 starts Newton there
    (RambergOsgood.stress, whose docstring gives the method)."""
    eps = abs(strain)
    if eps == 0.0:
        return 0.0
    p = 1.0 / n
    le = math.log(eps)
    start = guess if guess > 0 else min(e * eps, k * eps**n)
    u = math.log(start)
    for _ in range(NEWTON_MAX):
        s = math.exp(u)
        elastic, plastic = s / e, (s / k) ** p
        total = elastic + plastic
        step = (math.log(total) - le) * total / (elastic + p * plastic)
        u -= step
        if abs(step) <= NEWTON_RTOL:
            break
    s = math.exp(u)
    return s if strain >= 0 else -s


@njit(cache=True)
def ro_compliance(stress: float, e: float, k: float, n: float) -> float:
    """dε/dσ at |σ| (RambergOsgood.compliance)."""
    s = abs(stress)
    p = 1.0 / n
    return 1.0 / e + (p / k) * (s / k) ** (p - 1.0)


@njit(cache=True)
def _curve_stress(st: Array, strain: float, e: float, k: float, n: float) -> float:
    """|σ_RO| at |strain|, warm-started from (and remembered for) the previous call."""
    x = abs(strain)
    if x == st[MEMO_X]:
        return st[MEMO_S]
    memo = st[MEMO_S]
    s = ro_stress(x, memo if memo > 0 else 0.0, e, k, n)
    st[MEMO_X], st[MEMO_S] = x, s
    return s


@njit(cache=True)
def _resolve(st: Array, eps: float) -> tuple[int, int, bool]:
    """(depth, direction, pushed) of the reversal stack after a step to ``eps`` ≠ ε: the
    committed stack, plus the committed point if it is a reversal (``pushed``: it sits at index
    ``N_REV`` of the resolved stack, not in the array), minus the loops the step closes."""
    de = eps - st[E]
    d = 1 if de > 0 else -1
    n_committed = int(st[N_REV])
    committed_dir = int(st[DIR])
    pushed = committed_dir not in (0, d)
    m = n_committed + 1 if pushed else n_committed
    while m > 0:
        # the strain at which the current branch closes its loop
        if m >= 2:
            i = m - 2
            closes_at = st[E] if (pushed and i == n_committed) else st[REV + i]
        else:
            closes_at = -(st[E] if (pushed and n_committed == 0) else st[REV])
        if (eps - closes_at) * d < 0:
            break
        m = m - 2 if m >= 2 else 0
    if m <= n_committed:
        pushed = False
    return m, d, pushed


@njit(cache=True)
def _stress(  # noqa: PLR0917 - numba kernels take positional arguments
    st: Array, eps: float, m: int, d: int, pushed: bool, e: float, k: float, n: float
) -> tuple[float, float]:
    if m == 0:  # on the cyclic curve itself
        s = _curve_stress(st, eps, e, k, n)
        return (s if eps >= 0 else -s), 1.0 / ro_compliance(s, e, k, n)
    cap = (len(st) - REV) // 2
    if pushed:  # the top is the committed point
        re, rs = st[E], st[S]
    else:
        re, rs = st[REV + m - 1], st[REV + cap + m - 1]
    ds_half = _curve_stress(st, 0.5 * (eps - re), e, k, n)
    return rs + d * 2.0 * ds_half, 1.0 / ro_compliance(ds_half, e, k, n)


@njit(cache=True)
def trial(st: Array, eps: float, e: float, k: float, n: float) -> tuple[float, float]:
    """(σ, dσ/dε) for a trial strain; only the curve's warm-start memo changes."""
    if eps == st[E]:
        return st[S], st[TAN]
    m, d, pushed = _resolve(st, eps)
    return _stress(st, eps, m, d, pushed, e, k, n)


@njit(cache=True)
def commit(  # noqa: PLR0917 - numba kernels take positional arguments
    st: Array, eps: float, e: float, k: float, n: float, out: Array
) -> bool:
    """Accept the step to ``eps``: (σ, dσ/dε) into ``out[0:2]``. False (nothing changed) if
    the reversal stack is full: grow it (:func:`grown`) and call again."""
    if eps == st[E]:
        out[0], out[1] = st[S], st[TAN]
        return True
    m, d, pushed = _resolve(st, eps)
    cap = (len(st) - REV) // 2
    if m > cap:
        return False
    s, t = _stress(st, eps, m, d, pushed, e, k, n)
    if pushed:  # the committed point is kept as the newest reversal
        i = m - 1
        st[REV + i], st[REV + cap + i] = st[E], st[S]
    st[N_REV] = m
    st[DIR] = d
    st[E], st[S], st[TAN] = eps, s, t
    out[0], out[1] = s, t
    return True
