"""Compiled kernels of the simulated plant: the drives and the implicit step of eq. (4).

Elementwise arithmetic is the numpy (or Python-float) form's, operation by operation; the 6×6
products and the solve agree with numpy's to rounding. Conventions as in :mod:`engine.kernels`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .kernels import displaced_ws, displacement_ws, leg_state, lu_factor, lu_solve
from .kernels_dynamics import platform_terms

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# Entries of the actuator constants.
OMEGA2, TWO_ZETA_OMEGA, MASS, FRICTION, H, LIMIT, V_MAX = range(7)
PHI, GAMMA, RAMP = 7, 11, 15  # Φ00 Φ01 Φ10 Φ11, Γ00 …, Γ₁00 … (the ramp input matrix)
N_ACTUATOR_CONST = 19


@njit(cache=True)
def actuator_step(  # noqa: PLR0917 - numba kernels take positional arguments
    q: Array,
    qd: Array,
    q_a: Array,
    qd_a: Array,
    q_cmd: Array,
    qd_cmd: Array,
    f_leg: Array,
    q_min: Array,
    q_max: Array,
    const: Array,
    q_out: Array,
    qd_out: Array,
    force_out: Array,
    saturated: BoolArray,
    at_end_stop: BoolArray,
) -> None:
    """One step h of the six servo drives under the leg loads (see engine.actuators).

    Below the force limit: the exact discretisation x⁺ = Φ x + Γ u_a + Γ₁ (u_b − u_a) of
    q̈ = ω_s² (q_c − q) + 2 ζ ω_s (q̇_c − q̇) with the set-point ramping from u_a to u_b (held
    when equal). A leg whose motor force F_m = m_r q̈ + f_leg + b q̇ would exceed the limit is
    integrated with the clipped force (semi-implicit Euler). Then the speed limit and end stops.
    """
    omega2, two_zeta_omega = const[OMEGA2], const[TWO_ZETA_OMEGA]
    mass, friction, h = const[MASS], const[FRICTION], const[H]
    limit, vmax = const[LIMIT], const[V_MAX]
    p00, p01, p10, p11 = const[PHI], const[PHI + 1], const[PHI + 2], const[PHI + 3]
    g00, g01, g10, g11 = const[GAMMA], const[GAMMA + 1], const[GAMMA + 2], const[GAMMA + 3]
    r00, r01, r10, r11 = const[RAMP], const[RAMP + 1], const[RAMP + 2], const[RAMP + 3]
    for i in range(6):
        qi, qdi, qa, qda, qc, qdc = q[i], qd[i], q_a[i], qd_a[i], q_cmd[i], qd_cmd[i]
        acc = omega2 * (qc - qi) + two_zeta_omega * (qdc - qdi)
        f_req = mass * acc + f_leg[i] + friction * qdi
        sat = abs(f_req) > limit
        if sat:
            f_m = limit if f_req > limit else -limit
            a_sat = (f_m - f_leg[i] - friction * qdi) / mass
            qd_new = qdi + h * a_sat
            q_new = qi + h * qd_new
        else:
            f_m = f_req  # equal to its clip within the limit (and NaN stays NaN)
            dq_c, dqd_c = qc - qa, qdc - qda  # zero for a held set-point
            q_new = p00 * qi + p01 * qdi + g00 * qa + g01 * qda + r00 * dq_c + r01 * dqd_c
            qd_new = p10 * qi + p11 * qdi + g10 * qa + g11 * qda + r10 * dq_c + r11 * dqd_c
        if qd_new > vmax:
            qd_new = vmax
        elif qd_new < -vmax:
            qd_new = -vmax
        # The drive's speed limit bounds the position too: no faster than v_max over the step.
        if q_new > qi + h * vmax:
            q_new = qi + h * vmax
        elif q_new < qi - h * vmax:
            q_new = qi - h * vmax
        stop = q_new < q_min[i] or q_new > q_max[i]
        if stop:
            q_new = q_min[i] if q_new < q_min[i] else q_max[i]
            qd_new = 0.0
        q_out[i], qd_out[i], force_out[i] = q_new, qd_new, f_m
        saturated[i], at_end_stop[i] = sat, stop


# The flat scratch of the compiled periods (:func:`period_workspace`): its float arrays in order,
# each (name, shape); :func:`period_views` takes them apart as views at the offsets _AT.
PERIOD_SCRATCH = (
    ("q_new", (6,)), ("qd_new", (6,)), ("f_m", (6,)), ("f_spec", (6,)), ("k_tan", (6, 6)),
    ("d_spec", (6, 6)), ("v_new", (6,)), ("p_new", (3,)), ("R_new", (3, 3)), ("l_new", (6,)),
    ("u_new", (6, 3)), ("a_new", (6, 3)), ("j_new", (6, 6)), ("f_new", (6,)), ("d_new", (6,)),
    ("rate", (6,)), ("ramp", (4, 6)), ("mats", (3, 6, 6)), ("vecs", (5, 6)), ("mass", (6, 6)),
    ("bias", (6,)), ("out", (2,)),
)  # fmt: skip
_AT = tuple(itertools.accumulate((math.prod(shape) for _, shape in PERIOD_SCRATCH), initial=0))
N_PERIOD_SCRATCH = _AT[-1]


def period_workspace() -> tuple[Array, BoolArray, NDArray[np.int64]]:
    """Scratch for :func:`linear_substeps` and the fatigue specimen's
    :func:`engine.kernels_plant_fatigue.fatigue_substeps`, made once per plant: the floats of
    :data:`PERIOD_SCRATCH` in one array, the drives' two flags (2, 6), the LU's pivots. Its
    contents carry nothing from one call to the next (the kernels write every value before
    they read it), so one workspace serves every period (allocating the ~25 arrays in each
    call cost ~0.3 µs of a 1.0 µs call with no substeps)."""
    return (
        np.empty(N_PERIOD_SCRATCH),
        np.empty((2, 6), dtype=np.bool_),
        np.empty(6, dtype=np.int64),
    )


@njit(cache=True, inline="always")
def period_views(ws: Array):  # type: ignore[no-untyped-def]  # a tuple of 22 views
    """The views of :data:`PERIOD_SCRATCH` into ``ws`` (no copies), in its order and shapes."""
    a = _AT
    return (
        ws[a[0] : a[1]], ws[a[1] : a[2]], ws[a[2] : a[3]], ws[a[3] : a[4]],
        ws[a[4] : a[5]].reshape((6, 6)), ws[a[5] : a[6]].reshape((6, 6)), ws[a[6] : a[7]],
        ws[a[7] : a[8]], ws[a[8] : a[9]].reshape((3, 3)), ws[a[9] : a[10]],
        ws[a[10] : a[11]].reshape((6, 3)), ws[a[11] : a[12]].reshape((6, 3)),
        ws[a[12] : a[13]].reshape((6, 6)), ws[a[13] : a[14]], ws[a[14] : a[15]],
        ws[a[15] : a[16]], ws[a[16] : a[17]].reshape((4, 6)),
        ws[a[17] : a[18]].reshape((3, 6, 6)), ws[a[18] : a[19]].reshape((5, 6)),
        ws[a[19] : a[20]].reshape((6, 6)), ws[a[20] : a[21]], ws[a[21] : a[22]],
    )  # fmt: skip


@njit(cache=True)
def step_workspace() -> tuple[Array, Array, NDArray[np.int64]]:
    """Scratch for :func:`implicit_step_ws`, made once for a loop of substeps (or a plant's
    Python substeps): (3, 6, 6) matrices (the step matrix, its LU, a rotation), (5, 6) vectors,
    the LU's pivots."""
    return np.empty((3, 6, 6)), np.empty((5, 6)), np.empty(6, dtype=np.int64)


@njit(cache=True)
def implicit_step_ws(  # noqa: PLR0917 - numba kernels take positional arguments
    mass: Array,
    bias: Array,
    jac: Array,
    lengths: Array,
    q: Array,
    qd: Array,
    twist: Array,
    f_spec: Array,
    k_tan: Array,
    d_spec: Array,
    p: Array,
    R: Array,
    A: Array,
    B: Array,
    p_ref: Array,
    R_ref: Array,
    h: float,
    k_s: float,
    c_s: float,
    v_new: Array,
    p_new: Array,
    R_new: Array,
    lengths_new: Array,
    units_new: Array,
    arms_new: Array,
    jac_new: Array,
    leg_force: Array,
    delta: Array,
    mats: Array,
    vecs: Array,
    piv: NDArray[np.int64],
) -> bool:
    """The implicit Euler step of eq. (4) (see engine.plant), then the new pose's IK.

    (M/h + J_lᵀ(h k_s + c_s)J_l + h K_t + D) v⁺ = M θ̇/h + J_lᵀ f_known − F_e − C θ̇ − G + D θ̇,
    f_known = k_s (q − l) + c_s q̇; θ⁺ = θ ⊕ h v⁺; the legs (eq. 1–2), their forces
    f = k_s (q − l⁺) + c_s (q̇ − J_l⁺ v⁺) and the specimen deformation δ⁺ at the new pose.

    The solve linearises the leg lengths, l(θ ⊕ h v) ≈ l + h J_l v. What it leaves out is
    second order in the step (½h² vᵀ∇²l v, ~1e-8 m at 0.5 rad/s), but the legs' 2.6e8 N/m make
    that several newtons per leg, and the load cells read the exact f⁺ while the platform moved
    under the linearised one: eq. (4) evaluated on the sampled state was off by 1.4 N·m on the
    softened case-5.2 specimen. One Newton correction with the same matrix (factored once), for
    the residual J_l⁺ᵀ f⁺ − J_lᵀ f_lin, takes it to ~0.03 N·m. Returns False if the step matrix
    is singular. ``mats``, ``vecs`` and ``piv`` are scratch (:func:`step_workspace`).
    """
    w = h * k_s + c_s
    lhs, lu, rot = mats[0], mats[1], mats[2]
    rhs, f_known, res, dv, step = vecs[0], vecs[1], vecs[2], vecs[3], vecs[4]
    for i in range(6):
        f_known[i] = k_s * (q[i] - lengths[i]) + c_s * qd[i]
    for i in range(6):  # J_lᵀJ_l is symmetric: each sum once (the same products, same order)
        for j in range(i, 6):
            jtj = 0.0
            for k in range(6):
                jtj += jac[k, i] * jac[k, j]
            lu[i, j] = jtj
            lu[j, i] = jtj
    for i in range(6):
        m_v, jf, d_v = 0.0, 0.0, 0.0
        for j in range(6):
            lhs[i, j] = mass[i, j] / h + w * lu[i, j] + h * k_tan[i, j] + d_spec[i, j]
            m_v += mass[i, j] * twist[j]
            jf += jac[j, i] * f_known[j]
            d_v += d_spec[i, j] * twist[j]
        rhs[i] = m_v / h + jf - f_spec[i] + d_v - bias[i]
    # lu_factor + lu_solve repeat solve_into's arithmetic: the same v⁺ as solving twice
    if not lu_factor(lhs, False, lu, piv):
        return False
    lu_solve(lu, piv, rhs, v_new)
    for newton in range(2):
        if newton:
            # Newton correction: the residual of the force balance at the new pose (the rest of
            # the equation is linear in v⁺ and already satisfied).
            for i in range(6):  # f_lin = f_known − w J_l v⁺, per leg (into ``step``)
                jv = 0.0
                for k in range(6):
                    jv += jac[i, k] * v_new[k]
                step[i] = f_known[i] - w * jv
            for j in range(6):
                acc = 0.0
                for i in range(6):
                    acc += jac_new[i, j] * leg_force[i] - jac[i, j] * step[i]
                res[j] = acc
            lu_solve(lu, piv, res, dv)
            for i in range(6):
                v_new[i] += dv[i]
        _advance_pose(
            p, R, h, v_new, A, B, q, qd, k_s, c_s, p_new, R_new, lengths_new, units_new,
            arms_new, jac_new, leg_force, step, rot,
        )  # fmt: skip
    displacement_ws(p_new, R_new, p_ref, R_ref, delta, rot)
    return True


@njit(cache=True, inline="always")
def _advance_pose(  # noqa: PLR0917 - numba kernels take positional arguments
    p: Array,
    R: Array,
    h: float,
    v: Array,
    A: Array,
    B: Array,
    q: Array,
    qd: Array,
    k_s: float,
    c_s: float,
    p_new: Array,
    R_new: Array,
    lengths_new: Array,
    units_new: Array,
    arms_new: Array,
    jac_new: Array,
    leg_force: Array,
    step: Array,
    rot: Array,
) -> None:
    """θ⁺ = θ ⊕ h v, its legs (eq. 1–2) and their forces f = k_s (q − l⁺) + c_s (q̇ − J_l⁺ v)
    (``step`` (6) and ``rot`` (3, 3) are scratch)."""
    for i in range(6):
        step[i] = h * v[i]
    displaced_ws(p, R, step, p_new, R_new, rot)
    leg_state(A, B, p_new, R_new, lengths_new, units_new, arms_new, jac_new)
    for i in range(6):
        jv = 0.0
        for j in range(6):
            jv += jac_new[i, j] * v[j]
        leg_force[i] = k_s * (q[i] - lengths_new[i]) + c_s * (qd[i] - jv)


@njit(cache=True)
def drive_substep(  # noqa: PLR0917 - numba kernels take positional arguments
    j: int,
    n: int,
    enabled: bool,
    ramp: bool,
    q0: Array,
    qd0: Array,
    q1: Array,
    qd1: Array,
    qa: Array,
    qda: Array,
    qb: Array,
    qdb: Array,
    leg_force: Array,
    q_min: Array,
    q_max: Array,
    const: Array,
    q: Array,
    qd: Array,
    motor_force: Array,
    saturated: BoolArray,
    at_end_stop: BoolArray,
    q_new: Array,
    qd_new: Array,
    f_m: Array,
    sat: BoolArray,
    stop: BoolArray,
) -> None:
    """The drives over substep ``j`` of ``n`` (:func:`actuator_step`, or the brake when
    disabled), in place: the set-point from ``q0``/``qd0`` to ``q1``/``qd1`` linearly with
    ``ramp`` (q0 + (q1 − q0)·j/n at the substep boundaries, q1 exactly at the end), else held at
    q1 (``qa``… start as copies of q1 and are the ramp's scratch; ``q_new``… the step's)."""
    if enabled:
        if ramp:  # the substep's ends on the period's ramp, as numpy's q0 + Δq·(j/n)
            sa, sb = j / n, (j + 1) / n
            for i in range(6):
                qa[i] = q0[i] + (q1[i] - q0[i]) * sa
                qda[i] = qd0[i] + (qd1[i] - qd0[i]) * sa
                qb[i] = q1[i] if j + 1 == n else q0[i] + (q1[i] - q0[i]) * sb
                qdb[i] = qd1[i] if j + 1 == n else qd0[i] + (qd1[i] - qd0[i]) * sb
        actuator_step(
            q, qd, qa, qda, qb, qdb, leg_force, q_min, q_max, const, q_new, qd_new, f_m, sat,
            stop,
        )  # fmt: skip
        for i in range(6):
            q[i], qd[i], motor_force[i] = q_new[i], qd_new[i], f_m[i]
            saturated[i], at_end_stop[i] = sat[i], stop[i]
    else:  # the holding brake locks the screw
        for i in range(6):
            qd[i] = 0.0
            motor_force[i] = leg_force[i]


@njit(cache=True)
def accept_substep(  # noqa: PLR0917 - numba kernels take positional arguments
    j: int,
    v_new: Array,
    p_new: Array,
    R_new: Array,
    l_new: Array,
    u_new: Array,
    a_new: Array,
    j_new: Array,
    f_new: Array,
    d_new: Array,
    twist: Array,
    p: Array,
    R: Array,
    lengths: Array,
    units: Array,
    arms: Array,
    jac: Array,
    leg_force: Array,
    delta: Array,
    samples: Array,
) -> None:
    """The state after :func:`implicit_step_ws` becomes the plant's, in place; the legs' forces
    go to row ``j`` of ``samples``."""
    for i in range(6):
        twist[i], lengths[i], leg_force[i], delta[i] = v_new[i], l_new[i], f_new[i], d_new[i]
        samples[j, i] = f_new[i]
        for k in range(3):
            units[i, k], arms[i, k] = u_new[i, k], a_new[i, k]
        for k in range(6):
            jac[i, k] = j_new[i, k]
    for i in range(3):
        p[i] = p_new[i]
        for k in range(3):
            R[i, k] = R_new[i, k]


@njit(cache=True)
def linear_substeps(  # noqa: PLR0917 - numba kernels take positional arguments
    n: int,
    h: float,
    enabled: bool,
    q0: Array,
    qd0: Array,
    q1: Array,
    qd1: Array,
    ramp: bool,
    factors: Array,
    body_mass: float,
    lever: Array,
    inertia: Array,
    gravity: float,
    k0: Array,
    beta: float,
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
    m_end: float,
    f_end: Array,
    ws: Array,
    flags: BoolArray,
    piv: NDArray[np.int64],
) -> bool:
    """One control period of ``n`` substeps for a linear specimen, F_e = m(t) K0 (δ + β δ̇),
    in one call: per substep the drives (:func:`actuator_step`, or the brake when disabled),
    the specimen at the substep's start (m = ``factors[j]``), :func:`implicit_step_ws`.

    The same arithmetic as engine.plant.Plant's Python substep, with M(θ) and C θ̇ + G taken
    once for the period at its start, as that loop does (``PlatformDynamics.terms``: the body's
    ``body_mass``, ``lever``, ``inertia`` and ``gravity``, ``PlatformDynamics.body``). The
    drives' set-point goes from ``q0``/``qd0`` (the last command) to ``q1``/``qd1`` (this one):
    with ``ramp`` linearly, q0 + (q1 − q0)·j/n at the substep boundaries (q1 exactly at the end),
    else held at q1 (q0 is then not used). Every state array is updated in place; the legs'
    forces after each substep go to ``samples`` (n, 6). Returns False if a step matrix is
    singular. ``f_end`` gets the specimen's wrench at the period's end state, m = ``m_end``
    (what ``LinearSpecimen.evaluate`` gives there; the next period starts from it). ``ws``,
    ``flags`` and ``piv`` are the scratch of :func:`period_workspace`.
    """
    (
        q_new, qd_new, f_m, f_spec, k_tan, d_spec, v_new, p_new, R_new, l_new, u_new, a_new,
        j_new, f_new, d_new, rate, ramp_ends, mats, vecs, mass, bias, _,
    ) = period_views(ws)  # fmt: skip
    sat, stop = flags[0], flags[1]
    qa, qda, qb, qdb = ramp_ends[0], ramp_ends[1], ramp_ends[2], ramp_ends[3]
    for i in range(6):  # held: both ends q1
        qa[i], qda[i], qb[i], qdb[i] = q1[i], qd1[i], q1[i], qd1[i]
    platform_terms(R, twist, body_mass, lever, inertia, gravity, mass, bias)
    for j in range(n):
        drive_substep(
            j, n, enabled, ramp, q0, qd0, q1, qd1, qa, qda, qb, qdb, leg_force, q_min, q_max,
            const, q, qd, motor_force, saturated, at_end_stop, q_new, qd_new, f_m, sat, stop,
        )  # fmt: skip
        m = factors[j]
        for i in range(6):
            rate[i] = delta[i] + beta * twist[i]
        for i in range(6):
            acc = 0.0
            for k in range(6):
                kik = m * k0[i, k]
                k_tan[i, k] = kik
                d_spec[i, k] = beta * kik
                acc += kik * rate[k]
            f_spec[i] = acc
        if not implicit_step_ws(
            mass, bias, jac, lengths, q, qd, twist, f_spec, k_tan, d_spec, p, R, A, B, p_ref,
            R_ref, h, k_s, c_s, v_new, p_new, R_new, l_new, u_new, a_new, j_new, f_new, d_new,
            mats, vecs, piv,
        ):  # fmt: skip
            return False
        accept_substep(
            j, v_new, p_new, R_new, l_new, u_new, a_new, j_new, f_new, d_new, twist, p, R,
            lengths, units, arms, jac, leg_force, delta, samples,
        )  # fmt: skip
    for i in range(6):  # F_e at the end: m K0 (δ + β δ̇), as the loop's start computes it
        rate[i] = delta[i] + beta * twist[i]
    for i in range(6):
        acc = 0.0
        for k in range(6):
            acc += (m_end * k0[i, k]) * rate[k]
        f_end[i] = acc
    return True
