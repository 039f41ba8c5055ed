"""Compiled kernel of the controller's tick (:class:`engine.control.ForceController`).

One call: the task-space target of the (mixed force/displacement) command, the model
feed-forward (exact IK of the target pose, eq. 1) and the set-point shaping of command jumps,
eq. (17), the reference response (from the measured nuts, or a model of the drives), the
filtered wrench error of the force DOFs, the compliance matrix of eq. (19)–(20), the PID with
anti-windup, the outer correction of the displacement DOFs on the measured deformation, the
set-point's coherent rate limit (:func:`engine.kernels_shaping.rate_limit`) and the stroke
clip. The 6×6 products and solves are plain loops. Conventions as in :mod:`engine.kernels`."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .kernels import biquad, lu_factor, lu_solve
from .kernels_layout import (
    A_D,
    BANDWIDTH,
    BW_RATIO,
    C_LEGS,
    C_PREV,
    CMD_PREV,
    CMD_RAW_PREV,
    CMD_SHAPED,
    DMEAS,
    DT,
    F_PREV,
    FEEDFORWARD,
    FF_OFFSET,
    GAMMA,
    GAMMA1,
    HAS_PREV,
    INERTIA,
    INERTIA_FF,
    INTEGRAL,
    KD,
    KI,
    KP,
    KX,
    LINEAR_SETPOINT,
    OUT_E,
    OUT_FD,
    OUT_KP,
    OUT_Q,
    OUT_QD,
    PEAK,
    PHI,
    PRIMED,
    Q0,
    Q_OUT_PREV,
    Q_SHAPED,
    RATE_LIMITED,
    RATE_RATIO,
    REF_NUTS,
    REF_X,
    REF_XD,
    REFERENCE_MODEL,
    RETUNE_TRANSFER,
    SHAPED,
    SHAPING,
    SINGULAR,
    SLEWING,
    SMOOTH_PREV,
    STEP,
    V_MAX,
    VELOCITY_FF,
    W_PREV,
)
from .kernels_shaping import clamp_to_step, rate_limit, shape_command
from .kernels_target import FORCE, command_feedforward, feedforward, retune_transfer, task_target

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


@njit(cache=True)
def control_step(  # noqa: PLR0917 - numba kernels take positional arguments
    cmd: Array,
    jac: Array,
    bias: Array,
    wrench: Array,
    f_a: Array,
    nut: Array,
    nut_velocity: Array,
    latest_nut: Array,
    latest_nut_velocity: Array,
    mass: Array,
    deformation: Array,
    c_e: Array,
    mode: IntArray,
    scale: Array,
    q_min: Array,
    q_max: Array,
    A: Array,
    B: Array,
    p0: Array,
    R0: Array,
    filter_coef: Array,
    filter_z: Array,
    st: Array,
    par: Array,
    flags: IntArray,
    out: Array,
) -> int:
    """One step of the controller, eq. (17) then eq. (18)–(20); see engine.control.

    Force DOFs (``mode`` FORCE) follow the force law on their wrench error; displacement DOFs
    are held at their commanded pose (``scale``·cmd from the unloaded pose) by the feed-forward
    (:func:`task_target`) and an integral correction (gain KX) on their measured
    ``deformation``. Reads and updates the controller state ``st`` and the error filter's
    ``filter_z``; writes the set-point, its rate, f_d, e and diag(K̂_av⁻¹) K_p into the rows of
    ``out``. Returns the
    status bits SLEWING, STEP and SINGULAR (J_l singular: nothing else is valid then).
    """
    dt, c_legs, v_max = par[DT], par[C_LEGS], par[V_MAX]
    kp, ki, kd = par[KP], par[KI], par[KD]
    lu, piv = np.empty((6, 6)), np.empty(6, dtype=np.int64)
    if not lu_factor(jac, True, lu, piv):  # J_lᵀ, for f_d and e
        return SINGULAR
    tmp = np.empty(6)
    q_ff = np.empty(6)  # the model feed-forward of the command (or the start position)
    delta, force = np.empty(6), np.empty(6)  # the task-space target δ*, F* (task_target)
    offset = st[FF_OFFSET]
    shaped = False
    if not task_target(cmd, mode, scale, c_e, wrench, delta, force):
        return SINGULAR
    held_cmd = flags[HAS_PREV] != 0
    for i in range(6):
        if cmd[i] != st[CMD_RAW_PREV, i]:
            held_cmd = False
        st[CMD_RAW_PREV, i] = cmd[i]
    if (
        held_cmd
        and flags[RETUNE_TRANSFER] != 0
        and not retune_transfer(cmd, mode, scale, c_e, wrench, jac, delta, st)
    ):
        return SINGULAR
    for i in range(6):
        for j in range(6):
            st[C_PREV + i, j] = c_e[i, j]
    if flags[FEEDFORWARD] != 0:
        if not feedforward(delta, force, bias, A, B, p0, R0, c_legs, offset, q_ff):
            return SINGULAR
        if flags[SHAPING] != 0:
            cmd = cmd.copy()
            shaped = shape_command(cmd, q_ff, st, par)
            if shaped and not command_feedforward(
                cmd,
                mode,
                scale,
                c_e,
                wrench,
                bias,
                A,
                B,
                p0,
                R0,
                c_legs,
                offset,
                delta,
                force,
                q_ff,
            ):
                return SINGULAR
            if shaped:
                clamp_to_step(q_ff, st)
            for i in range(6):
                st[CMD_SHAPED, i] = cmd[i]
                st[Q_SHAPED, i] = q_ff[i]
    else:
        for i in range(6):
            q_ff[i] = st[Q0, i]
    held = 0
    for i in range(6):
        if mode[i] != FORCE:
            held += 1
    # eq. (17): f_d = J_l⁻ᵀ (F* + Ĉθ̇ + Ĝ) (F* = F_d on the force DOFs)
    for i in range(6):
        tmp[i] = force[i] + bias[i]
    lu_solve(lu, piv, tmp, out[OUT_FD])

    # A discontinuity of the command (a square-wave edge: a jump above 20 % of the channel's
    # running peak) is a step, not a ramp: it gets no velocity feed-forward (which would kick
    # the drives past the target), here and in the reference model alike.
    has_prev = flags[HAS_PREV] != 0
    cmd_rate = np.empty(6)
    step = False
    for i in range(6):
        prev = st[CMD_PREV, i] if has_prev else cmd[i]
        cmd_rate[i] = (cmd[i] - prev) / dt
        peak = max(st[PEAK, i], abs(cmd[i]))
        st[PEAK, i] = peak
        if abs(cmd[i] - prev) > 0.2 * peak + 1e-9 or shaped:
            step = True
        st[CMD_PREV, i] = cmd[i]
    flags[HAS_PREV] = 1
    velocity = flags[VELOCITY_FF] != 0 and not step
    inertia = flags[INERTIA_FF] != 0 and flags[FEEDFORWARD] != 0 and has_prev
    if inertia and not inertia_compression(
        q_ff,
        st,
        latest_nut,
        latest_nut_velocity,
        mass,
        jac,
        lu,
        piv,
        velocity,
        flags[LINEAR_SETPOINT] != 0,
        c_legs,
        par,
    ):
        return SINGULAR

    # eq. (20): K̂_av⁻¹ = J_l K̂_e⁻¹ J_lᵀ + C_legs
    jc = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(6):
                s += jac[i, k] * c_e[k, j]
            jc[i, j] = s
    comp = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(6):
                s += jc[i, k] * jac[j, k]
            comp[i, j] = s
        comp[i, i] += c_legs

    # Reference F_ref(k), the response the feed-forward should produce by now.
    ref = np.empty(6)
    if flags[REF_NUTS] != 0:
        # From the measured nuts: F_ref = F_d − J_lᵀ K̂_av (q_ff + ∫ − q), the wrench the model
        # expects where the nuts are (K̂_av = (K̂_av⁻¹)⁻¹, eq. 20): whatever the drives do on the
        # way (lag, velocity saturation), the feedback sees only what the model gets wrong.
        lu_c, piv_c, x = np.empty((6, 6)), np.empty(6, dtype=np.int64), np.empty(6)
        if not lu_factor(comp, False, lu_c, piv_c):
            return SINGULAR
        for i in range(6):
            tmp[i] = q_ff[i] + st[INTEGRAL, i] - nut[i]
        lu_solve(lu_c, piv_c, tmp, x)
        for i in range(6):
            s = 0.0
            for k in range(6):
                s += jac[k, i] * x[k]
            ref[i] = cmd[i] - s
    elif flags[REFERENCE_MODEL] != 0:
        # The drive response x⁺ = Φ x + Γ [F_d, Ḟ_d] in wrench space.

        use_rate = flags[VELOCITY_FF] != 0 and not step
        p00, p01, p10, p11 = par[PHI], par[PHI + 1], par[PHI + 2], par[PHI + 3]
        g00, g01, g10, g11 = par[GAMMA], par[GAMMA + 1], par[GAMMA + 2], par[GAMMA + 3]
        for i in range(6):
            x, xd = st[REF_X, i], st[REF_XD, i]
            r = cmd_rate[i] if use_rate else 0.0
            ref[i] = x
            st[REF_X, i] = p00 * x + p01 * xd + g00 * cmd[i] + g01 * r
            st[REF_XD, i] = p10 * x + p11 * xd + g10 * cmd[i] + g11 * r
    else:
        for i in range(6):
            ref[i] = cmd[i]

    # e = J_l⁻ᵀ (lowpass(F_ref − F̂_e) · bandwidth scale): the leg-force error, inertia removed;
    # the force DOFs' only (a held DOF's wrench is whatever its pose needs).
    for i in range(6):
        tmp[i] = ref[i] - wrench[i] if mode[i] == FORCE else 0.0
    err = np.empty(6)
    biquad(tmp, filter_coef, filter_z, flags[PRIMED] != 0, err)
    flags[PRIMED] = 1
    if flags[BANDWIDTH] != 0:
        for i in range(6):
            k_hat = 1.0 / c_e[i, i]
            bw = par[BW_RATIO] * math.sqrt(k_hat / st[INERTIA, i]) / ki
            if bw > 1.0:  # noqa: PLR1730 - a NaN passes, as through np.clip
                bw = 1.0
            err[i] = err[i] * bw
    e = out[OUT_E]
    lu_solve(lu, piv, err, e)

    # With held DOFs the force loop acts through the compliance of the force DOFs alone,
    # J_l S_f K̂_e⁻¹ S_f J_lᵀ + C_legs: its correction moves no held DOF through the model.
    fb = comp
    if held > 0:
        jcf, fb = np.zeros((6, 6)), np.empty((6, 6))
        for i in range(6):
            for j in range(6):
                if mode[j] == FORCE:
                    s = 0.0
                    for k in range(6):
                        if mode[k] == FORCE:
                            s += jac[i, k] * c_e[k, j]
                    jcf[i, j] = s
        for i in range(6):
            for j in range(6):
                s = 0.0
                for k in range(6):
                    s += jcf[i, k] * jac[j, k]
                fb[i, j] = s
            fb[i, i] += c_legs

    # PID terms: derivative on the filtered measurement, −d f_a/dt.
    action = np.empty(6)
    ki_e = np.empty(6)
    for i in range(6):
        rate = (f_a[i] - st[F_PREV, i]) / dt
        st[F_PREV, i] = f_a[i]
        st[DMEAS, i] += par[A_D] * (rate - st[DMEAS, i])
        action[i] = kp * e[i] - kd * st[DMEAS, i]
        ki_e[i] = ki * e[i] * dt

    integral_step = np.empty(6)
    slewing = False
    for i in range(6):
        s = 0.0
        for k in range(6):
            s += fb[i, k] * ki_e[k]
        integral_step[i] = s
        # Slewing: a set-point more than two ticks of full drive speed from the nuts (an
        # unshaped square edge) cannot be followed at the modelled response; the drives run at
        # their limit. A shaped move never slews: its fastest nut runs at SHAPE_RATIO × V_MAX,
        # which the drives follow, and its lag (no velocity feed-forward on a shaped tick:
        # ~470 µm at 0.125 m/s) sits near the threshold. Resting there switched the whole P
        # action on and off from tick to tick (±5–7 mrad on the three rotations) and froze
        # every other DOF's feedback for the move: on the softened case 5.2 square, a 13.8 kN
        # Fx spike (176 % of A) and My 27 % over target.
        if abs(q_ff[i] + st[INTEGRAL, i] - nut[i]) > 2.0 * v_max * dt and not shaped:
            slewing = True
    if held > 0 and par[KX] > 0.0:
        held_correction(
            jac, deformation, delta, q_ff, st[INTEGRAL], nut, mode, par, flags, integral_step
        )
    if slewing:  # feedback would only wind up: it rests, the model restarts from the measurement
        for i in range(6):
            integral_step[i] = 0.0
            action[i] = 0.0
            st[REF_X, i] = wrench[i]
            st[REF_XD, i] = (wrench[i] - st[W_PREV, i]) / dt

    for i in range(6):
        st[W_PREV, i] = wrench[i]
    smooth = np.empty(6)
    for i in range(6):
        smooth[i] = q_ff[i] + st[INTEGRAL, i] + integral_step[i]
    q_out = np.empty(6)
    for i in range(6):
        s = 0.0
        for k in range(6):
            s += fb[i, k] * action[k]
        q_out[i] = smooth[i] + s
    q_last = st[Q_OUT_PREV].copy()
    limited = rate_limit(q_out, q_last, par[RATE_RATIO] * v_max * dt)
    for i in range(6):
        q_cmd = q_out[i]
        clipped = q_cmd
        if clipped < q_min[i]:  # noqa: PLR1730 - a NaN passes, as through np.clip
            clipped = q_min[i]
        if clipped > q_max[i]:  # noqa: PLR1730 - a NaN passes, as through np.clip
            clipped = q_max[i]
        out[OUT_Q, i] = clipped
        st[Q_OUT_PREV, i] = clipped
        # Conditional integration: not for a leg whose set-point is held at the stroke, nor
        # while the set-point's rate is limited.
        if clipped == q_cmd and not limited:
            st[INTEGRAL, i] += integral_step[i]
        if velocity:
            # the set-point's own rate where it is limited, else the smooth part's
            v = (q_cmd - q_last[i]) / dt if limited else (smooth[i] - st[SMOOTH_PREV, i]) / dt
            if v < -v_max:  # noqa: PLR1730 - a NaN passes, as through np.clip
                v = -v_max
            if v > v_max:  # noqa: PLR1730 - a NaN passes, as through np.clip
                v = v_max
            out[OUT_QD, i] = v
        else:
            out[OUT_QD, i] = 0.0
        st[SMOOTH_PREV, i] = smooth[i]
        out[OUT_KP, i] = kp * comp[i, i]
    return (
        (SLEWING if slewing else 0)
        | (STEP if step else 0)
        | (SHAPED if shaped else 0)
        | (RATE_LIMITED if limited else 0)
    )


@njit(cache=True)
def inertia_compression(  # noqa: PLR0917 - numba kernels take positional arguments
    q_ff: Array,
    st: Array,
    nut: Array,
    nut_velocity: Array,
    mass: Array,
    jac: Array,
    lu_t: Array,
    piv_t: IntArray,
    velocity: bool,
    linear: bool,
    c_legs: float,
    par: Array,
) -> bool:
    """Add to ``q_ff`` the legs' compression under the platform's own inertia, C_legs J_l⁻ᵀ M̂ θ̈.

    The feed-forward's C_legs f_d is the compression under the specimen's load (eq. 17); the
    legs also carry M̂θ̈, and where the platform accelerates hard (a triangle's corner on a
    softened specimen: ~300 rad/s², ~180 N·m on the torsion axis) that compression is µm per
    leg. The legs' task-space compliance J_l⁻¹ C_legs J_l⁻ᵀ is not diagonal, so uncompensated it
    moved the platform off its path on other axes: Mx corners put 1.7× the pre-drop error on Fy.
    θ̈ is the *expected* acceleration, not a measured one (which here would be positive
    feedback): the drive model x⁺ = Φx + Γ[q_c, q̇_c] from the nuts' position and velocity at the
    reading just taken (``nut``, ``nut_velocity``: the present ones also when the state is of the
    previous tick) towards this tick's set-point gives the nuts' mean acceleration over the coming
    tick, and θ̈ = J_l⁻¹ q̈ (the legs are stiff below their modes). With ``linear`` the drives
    ramp their set-point from the last one over the tick (CSP interpolation), and the model is
    the first-order hold's, x⁺ = Φx + Γ[q_c,prev, q̇_c] + Γ₁[q_c − q_c,prev, 0] (the rate taken
    as constant over the tick). ``lu_t``/``piv_t`` factor J_lᵀ. Returns False if J_l is singular.
    """
    dt = par[DT]
    p10, p11 = par[PHI + 2], par[PHI + 3]
    g10, g11 = par[GAMMA + 2], par[GAMMA + 3]
    r10 = par[GAMMA1 + 2]
    acc = np.empty(6)
    for i in range(6):
        q_c = q_ff[i] + st[INTEGRAL, i]
        q_prev = st[SMOOTH_PREV, i]
        qd_c = (q_c - q_prev) / dt if velocity else 0.0
        # linear: the set-point ramps from the last one, Γ[q_prev, q̇_c] + Γ₁ Δq
        u_q = g10 * q_prev + r10 * (q_c - q_prev) if linear else g10 * q_c
        qd_next = p10 * nut[i] + p11 * nut_velocity[i] + u_q + g11 * qd_c
        acc[i] = (qd_next - nut_velocity[i]) / dt
    lu, piv, theta = np.empty((6, 6)), np.empty(6, dtype=np.int64), np.empty(6)
    if not lu_factor(jac, False, lu, piv):
        return False
    lu_solve(lu, piv, acc, theta)  # θ̈ = J_l⁻¹ q̈
    inertia = np.empty(6)
    for i in range(6):
        s = 0.0
        for k in range(6):
            s += mass[i, k] * theta[k]
        inertia[i] = s
    f_in = np.empty(6)
    lu_solve(lu_t, piv_t, inertia, f_in)  # f = J_l⁻ᵀ M̂ θ̈
    for i in range(6):
        q_ff[i] += c_legs * f_in[i]
    return True


@njit(cache=True)
def held_correction(  # noqa: PLR0917 - numba kernels take positional arguments
    jac: Array,
    deformation: Array,
    delta: Array,
    q_ff: Array,
    integral: Array,
    nut: Array,
    mode: IntArray,
    par: Array,
    flags: IntArray,
    integral_step: Array,
) -> None:
    """The outer correction of the displacement DOFs: ∫ K_x (x_ref − x̂) dt, mapped to the nuts
    by J_l (leg length change of a small pose change, eq. 2), added to ``integral_step``.

    x̂ is the measured deformation (the estimator's platform displacement). With
    ``reference_from_nuts`` the reference is the pose the model expects where the nuts are,
    x_ref = δ* − J_l⁻¹ (q_ff + ∫ − q): the drives' lag then is not an error to integrate, only
    what the model gets wrong (leg compliance, a pose offset) is.
    """
    err = np.zeros(6)
    for i in range(6):
        if mode[i] != FORCE:
            err[i] = delta[i] - deformation[i]
    if flags[REF_NUTS] != 0:
        lu, piv, lag, dx = np.empty((6, 6)), np.empty(6, dtype=np.int64), np.empty(6), np.empty(6)
        if lu_factor(jac, False, lu, piv):
            for i in range(6):
                lag[i] = q_ff[i] + integral[i] - nut[i]
            lu_solve(lu, piv, lag, dx)
            for i in range(6):
                if mode[i] != FORCE:
                    err[i] -= dx[i]
    g = par[KX] * par[DT]
    for i in range(6):
        s = 0.0
        for k in range(6):
            s += jac[i, k] * err[k]
        integral_step[i] += g * s
