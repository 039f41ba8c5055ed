"""The plant's substeps for a fatigue specimen in one compiled call (engine.plant).

The same arithmetic as the plant's Python substep with a
:class:`engine.fatigue.FatigueSpecimen` (elastic on five DOFs, the Masing law of
:mod:`engine.fatigue.kernels_masing` on its axis), operation by operation, so the two give the
same numbers bit for bit. What stays in Python is the part of the specimen's ``commit`` that
books damage: rainflow and Miner's sum. The reversal detector runs here
(:func:`gate_update`, :meth:`engine.fatigue.counting.ReversalDetector.update` on its state as
floats, handed back after the call). A reversal changes the damage and with it the stiffness
factor of the substeps after it, so the kernel stops after a substep whose strain the detector
confirms as a reversal, and the plant books it and calls again for the rest of the period.
Conventions as in :mod:`engine.kernels`.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .fatigue import kernels_masing as km
from .fatigue.counting import (
    G_COUNTING,
    G_DIR,
    G_EXT,
    G_EXT_STRESS,
    G_EXT_T,
    G_REV,
    G_REV_STRESS,
    G_REV_T,
    G_START,
    G_START_STRESS,
    G_START_T,
    G_STARTED,
    G_WIDTH,
)
from .kernels_plant import accept_substep, drive_substep, implicit_step_ws, period_views

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# The gate's layout: engine.fatigue.counting (G_*, N_GATE).
# Return codes.
DONE, REVERSAL, SINGULAR, FULL = range(4)


@njit(cache=True)
def gate_update(gate: Array, value: float, stress: float, t: float) -> bool:
    """ReversalDetector.update on the gate's state, rule for rule: True where it confirms a
    reversal, which it writes to G_REV… (value, stress, time)."""
    if gate[G_STARTED] == 0.0:
        gate[G_STARTED] = 1.0
        gate[G_START], gate[G_START_STRESS], gate[G_START_T] = value, stress, t
        return False
    d = gate[G_DIR]
    if d == 0.0:
        if abs(value - gate[G_START]) < gate[G_WIDTH]:
            return False
        gate[G_DIR] = 1.0 if value > gate[G_START] else -1.0
        gate[G_EXT], gate[G_EXT_STRESS], gate[G_EXT_T] = value, stress, t
        gate[G_REV], gate[G_REV_STRESS], gate[G_REV_T] = (
            gate[G_START],
            gate[G_START_STRESS],
            gate[G_START_T],
        )
        return True
    ext = gate[G_EXT]
    if (value - ext) * d > 0:
        gate[G_EXT], gate[G_EXT_STRESS], gate[G_EXT_T] = value, stress, t
        return False
    if abs(ext - value) >= gate[G_WIDTH]:
        gate[G_DIR] = -d
        gate[G_REV], gate[G_REV_STRESS], gate[G_REV_T] = ext, gate[G_EXT_STRESS], gate[G_EXT_T]
        gate[G_EXT], gate[G_EXT_STRESS], gate[G_EXT_T] = value, stress, t
        return True
    return False


@njit(cache=True)
def axial_evaluation(  # noqa: PLR0917 - numba kernels take positional arguments
    kd: Array,
    bk: Array,
    axis: int,
    area: float,
    ea_l: float,
    young: float,
    sigma: float,
    et: float,
    m: float,
    delta: Array,
    rate: Array,
    force: Array,
    tangent: Array,
) -> None:
    """FatigueSpecimen.evaluate at the committed axis state (σ, E_t): F = m (K_d δ with the
    axis A σ, + β K δ̇) and its tangent, m·K0 where E_t = E, else m·diag(K_d, axis (A/L) E_t)."""
    for i in range(6):
        force[i] = kd[i] * delta[i]
    force[axis] = area * sigma
    for i in range(6):
        force[i] += bk[i] * rate[i]
    if m != 1.0:
        for i in range(6):
            force[i] *= m
    for i in range(6):
        for k in range(6):
            tangent[i, k] = 0.0
    for i in range(6):
        tangent[i, i] = m * kd[i]
    if et != young:
        tangent[axis, axis] = (ea_l * et) * m


@njit(cache=True)
def fatigue_substeps(  # noqa: PLR0917 - numba kernels take positional arguments
    j0: int,
    n: int,
    h: float,
    t0: float,
    origin: float,
    enabled: bool,
    q0: Array,
    qd0: Array,
    q1: Array,
    qd1: Array,
    ramp: bool,
    mass: Array,
    bias: Array,
    kd: Array,
    bk: Array,
    beta: float,
    axis: int,
    area: float,
    length: float,
    ea_l: float,
    curve: Array,
    masing: Array,
    gate: Array,
    m_end: Array,
    m_start: float,
    f_start: Array,
    k_start: Array,
    A: Array,
    B: Array,
    p_ref: Array,
    R_ref: Array,
    k_s: float,
    c_s: float,
    q_min: Array,
    q_max: Array,
    const: Array,
    q: Array,
    qd: Array,
    motor_force: Array,
    saturated: BoolArray,
    at_end_stop: BoolArray,
    p: Array,
    R: Array,
    twist: Array,
    lengths: Array,
    units: Array,
    arms: Array,
    jac: Array,
    leg_force: Array,
    delta: Array,
    samples: Array,
    f_end: Array,
    k_end: Array,
    ws: Array,
    flags: BoolArray,
    piv: NDArray[np.int64],
) -> tuple[int, int]:
    """Substeps ``j0`` … ``n − 1`` of a control period (see the module docstring).

    Per substep, as the Python substep: the drives (the set-point on the period's ramp from
    ``q0`` to ``q1``, or held at ``q1``; the brake when disabled), the implicit step with the
    specimen's force and tangent at the substep's start (``f_start``/``k_start`` for the first,
    then each substep's end evaluation) and its damping β m K0 (m = ``m_start``, then the last
    substep's ``m_end``), the Masing commit of the axis strain δ_a/L, the reversal detector
    (``gate``, while it counts) at the substep's end on the test clock (the plant's clock ``t0``
    plus h a substep, less the test's ``origin``: ``Plant.substep_test_times``), and the end
    evaluation with ``m_end[j]``. The leg forces after each substep go to ``samples``.
    ``curve`` is (E, K', n'). ``ws``, ``flags`` and ``piv`` are the scratch of
    :func:`engine.kernels_plant.period_workspace`.

    Returns ``(code, substeps done)``: DONE with ``f_end``/``k_end`` the last end evaluation;
    REVERSAL after a substep the detector confirms (no end evaluation: the caller books the
    reversal, whose damage changes m, and evaluates); SINGULAR (a step matrix) or FULL (the
    Masing memory: grow it) before the substep counted.
    """
    young, k_pa, n_exp = curve[0], curve[1], curve[2]
    (
        q_new, qd_new, f_m, f_spec, k_tan, d_spec, v_new, p_new, R_new, l_new, u_new, a_new,
        j_new, f_new, d_new, _, ramp_ends, mats, vecs, _, _, out,
    ) = period_views(ws)  # fmt: skip
    sat, stop = flags[0], flags[1]
    qa, qda, qb, qdb = ramp_ends[0], ramp_ends[1], ramp_ends[2], ramp_ends[3]
    for i in range(6):  # held: both ends q1; the specimen at the start; D off its diagonal 0
        qa[i], qda[i], qb[i], qdb[i] = q1[i], qd1[i], q1[i], qd1[i]
        f_spec[i] = f_start[i]
        for k in range(6):
            k_tan[i, k], d_spec[i, k] = k_start[i, k], 0.0
    m_prev = m_start
    t_end = t0
    for _ in range(j0):
        t_end += h  # the plant's clock at the end of substep j0 − 1, as Python accumulates it
    for j in range(j0, n):
        t_end += h
        drive_substep(
            j, n, enabled, ramp, q0, qd0, q1, qd1, qa, qda, qb, qdb, leg_force, q_min, q_max,
            const, q, qd, motor_force, saturated, at_end_stop, q_new, qd_new, f_m, sat, stop,
        )  # fmt: skip
        for i in range(6):  # D = β (m K0), K0 = diag(K_d)
            d_spec[i, i] = beta * (m_prev * kd[i])
        if not implicit_step_ws(
            mass, bias, jac, lengths, q, qd, twist, f_spec, k_tan, d_spec, p, R, A, B, p_ref,
            R_ref, h, k_s, c_s, v_new, p_new, R_new, l_new, u_new, a_new, j_new, f_new, d_new,
            mats, vecs, piv,
        ):  # fmt: skip
            return SINGULAR, j
        eps = d_new[axis] / length
        if not km.commit(masing, eps, young, k_pa, n_exp, out):
            return FULL, j  # the caller makes room for n reversals first: not reached
        accept_substep(
            j, v_new, p_new, R_new, l_new, u_new, a_new, j_new, f_new, d_new, twist, p, R,
            lengths, units, arms, jac, leg_force, delta, samples,
        )  # fmt: skip
        sigma, et = out[0], out[1]
        if gate[G_COUNTING] != 0.0 and gate_update(gate, eps, sigma, t_end - origin):
            return REVERSAL, j + 1
        m_prev = m_end[j]
        axial_evaluation(
            kd, bk, axis, area, ea_l, young, sigma, et, m_prev, delta, twist, f_spec, k_tan
        )
    for i in range(6):
        f_end[i] = f_spec[i]
        for k in range(6):
            k_end[i, k] = k_tan[i, k]
    return DONE, n
