"""Compiled kernels of the controller's task-space target and model feed-forward.

:func:`task_target` splits a mixed force/displacement command into the target pose δ* and
wrench F* (force DOFs deflect by the model, K̂_e⁻¹ F; displacement DOFs go where commanded);
:func:`feedforward` turns them into nut positions (exact IK of δ*, eq. 1, plus the legs'
compression under F*, eq. 17); :func:`retune_transfer` keeps the set-point continuous where a
new estimate K̂_e⁻¹ moves δ* under a held command. Used by
:func:`engine.kernels_control.control_step` every tick and by
:class:`engine.control.ForceController` at start. Conventions as in
:mod:`engine.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .kernels import displaced, leg_state, lu_factor, lu_solve
from .kernels_layout import C_PREV, INTEGRAL

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Per-DOF mode codes (engine.modes.KERNEL_CODE): strain is displacement with the command × L.
FORCE, DISPLACEMENT = 0, 1


@njit(cache=True)
def task_target(  # noqa: PLR0917 - numba kernels take positional arguments
    cmd: Array,
    mode: IntArray,
    scale: Array,
    c_e: Array,
    wrench: Array,
    delta: Array,
    force: Array,
) -> bool:
    """The task-space target of a command: the pose δ* and the wrench F* the legs will carry.

    Force DOFs command F_f, displacement DOFs the pose x_d = scale·cmd. From the specimen model
    δ = K̂_e⁻¹ F (eq. 6 inverted), partitioned: the wrench the held DOFs need is
    F_h = C_hh⁻¹ (x_d − C_hf F_f), and δ* = K̂_e⁻¹ [F_f, F_h] — δ*_h = x_d exactly, δ*_f the
    force DOFs' deflection with the held DOFs where they are commanded (for a diagonal K̂_e,
    simply K̂_e⁻¹ F_f). F* is F_f on the force DOFs and the *measured* wrench on the
    displacement DOFs: the legs' compression C_legs f of a held DOF is then what the load cells
    see, whatever the specimen does (plastic flow, cracking), not what the model expects.
    All force (the paper's case): δ* = K̂_e⁻¹ F_d, F* = F_d. Returns False if C_hh is singular.
    """
    held = 0
    for i in range(6):
        if mode[i] != FORCE:
            held += 1
    if held == 0:
        for i in range(6):
            s = 0.0
            for j in range(6):
                s += c_e[i, j] * cmd[j]
            delta[i] = s
            force[i] = cmd[i]
        return True
    f_model = np.zeros(6)
    for i in range(6):
        if mode[i] == FORCE:
            f_model[i] = cmd[i]
    m, rhs = np.zeros((6, 6)), np.zeros(6)
    for i in range(6):
        if mode[i] == FORCE:
            m[i, i] = 1.0  # F_h has no force-DOF entries
            continue
        s = scale[i] * cmd[i]
        for j in range(6):
            s -= c_e[i, j] * f_model[j]
            if mode[j] != FORCE:
                m[i, j] = c_e[i, j]
        rhs[i] = s
    lu, piv, f_h = np.empty((6, 6)), np.empty(6, dtype=np.int64), np.empty(6)
    if not lu_factor(m, False, lu, piv):
        return False
    lu_solve(lu, piv, rhs, f_h)
    for i in range(6):
        if mode[i] != FORCE:
            f_model[i] = f_h[i]
    for i in range(6):
        if mode[i] == FORCE:
            s = 0.0
            for j in range(6):
                s += c_e[i, j] * f_model[j]
            delta[i] = s
            force[i] = cmd[i]
        else:
            delta[i] = scale[i] * cmd[i]
            force[i] = wrench[i]
    return True


@njit(cache=True)
def feedforward(  # noqa: PLR0917 - numba kernels take positional arguments
    delta: Array,
    force: Array,
    bias: Array,
    A: Array,
    B: Array,
    p0: Array,
    R0: Array,
    c_legs: float,
    offset: Array,
    q_ff: Array,
) -> bool:
    """Nut positions that put the platform at the pose δ* (``delta``) under the wrench F*
    (``force``), from :func:`task_target`.

    Exact IK at the pose δ* from the unloaded pose (p0, R0) (eq. 1), plus the legs' compression
    C_legs f with f = J_l⁻ᵀ (F* + Ĉθ̇ + Ĝ) at that pose (eq. 17). Returns False if that J_l is
    singular.
    """
    rhs = np.empty(6)
    for i in range(6):
        rhs[i] = force[i] + bias[i]
    p, R = np.empty(3), np.empty((3, 3))
    displaced(p0, R0, delta, p, R)
    lengths, units, arms, jac = np.empty(6), np.empty((6, 3)), np.empty((6, 3)), np.empty((6, 6))
    leg_state(A, B, p, R, lengths, units, arms, jac)
    lu, piv, f_d = np.empty((6, 6)), np.empty(6, dtype=np.int64), np.empty(6)
    if not lu_factor(jac, True, lu, piv):
        return False
    lu_solve(lu, piv, rhs, f_d)
    for i in range(6):
        q_ff[i] = lengths[i] + c_legs * f_d[i] + offset[i]
    return True


@njit(cache=True)
def command_feedforward(  # noqa: PLR0917 - numba kernels take positional arguments
    cmd: Array,
    mode: IntArray,
    scale: Array,
    c_e: Array,
    wrench: Array,
    bias: Array,
    A: Array,
    B: Array,
    p0: Array,
    R0: Array,
    c_legs: float,
    offset: Array,
    delta: Array,
    force: Array,
    q_ff: Array,
) -> bool:
    """:func:`task_target` then :func:`feedforward`; False if either matrix is singular."""
    if not task_target(cmd, mode, scale, c_e, wrench, delta, force):
        return False
    return feedforward(delta, force, bias, A, B, p0, R0, c_legs, offset, q_ff)


@njit(cache=True)
def retune_transfer(  # noqa: PLR0917 - numba kernels take positional arguments
    cmd: Array,
    mode: IntArray,
    scale: Array,
    c_e: Array,
    wrench: Array,
    jac: Array,
    delta: Array,
    st: Array,
) -> bool:
    """Take out of the integral what a new compliance estimate adds to the feed-forward.

    Under a held command the integral ∫ (in nut lengths) is what the model got wrong: with an
    estimate that lags a softening specimen, the part of the deflection K̂_e⁻¹ F* is missing
    from δ*. When the estimate then catches up, δ* grows by (K̂_e⁻¹ − K̂_e,prev⁻¹) F* and,
    left alone, the integral would add the same deflection a second time: case 5.2's
    rectangular plateaus overshot 6.1 % where the softening ends (15.0 % on the 5× stiffer
    specimen), 2.6–3.7 % with this transfer. Per DOF, in task space (δ_∫ = J_l⁻¹ ∫, eq. 2: a
    leg's integral carries several DOFs), the change Δδ is taken from δ_∫ where both have the
    same sign, at most all of it: what the integral does not hold goes to the set-point, as
    before. ``delta`` is δ* for ``c_e``; the last tick's compliance is ``st[C_PREV …]``.
    Returns False if C_hh or J_l is singular.
    """
    c_prev = st[C_PREV : C_PREV + 6]
    d_prev, f_prev = np.empty(6), np.empty(6)
    if not task_target(cmd, mode, scale, c_prev, wrench, d_prev, f_prev):
        return False
    lu, piv, d_int = np.empty((6, 6)), np.empty(6, dtype=np.int64), np.empty(6)
    if not lu_factor(jac, False, lu, piv):
        return False
    lu_solve(lu, piv, st[INTEGRAL].copy(), d_int)  # δ_∫ = J_l⁻¹ ∫
    changed = False
    for i in range(6):
        change = delta[i] - d_prev[i]
        if change * d_int[i] > 0.0:
            d_int[i] -= math.copysign(min(abs(change), abs(d_int[i])), d_int[i])
            changed = True
    if changed:
        for i in range(6):
            s = 0.0
            for k in range(6):
                s += jac[i, k] * d_int[k]
            st[INTEGRAL, i] = s
    return True
