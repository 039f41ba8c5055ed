"""Compiled kernels of the hot path: per-tick arithmetic on six legs, 6-vectors, 6×6 matrices.

At this size a numpy call costs ~1 µs whatever it computes, so a tick written as array operations
is dominated by call overhead. These kernels are the same equations written as plain loops over
the six legs (or DOFs) and compiled with numba: one call per step instead of dozens. The classes
that own the physics (:class:`~engine.kinematics.Hexapod`, :class:`~engine.dynamics.
PlatformDynamics`, the stiffness estimators) call them; nothing else should need to.

Conventions: every kernel writes into output arrays the caller allocates (a fresh numpy array
costs less from Python than one boxed by numba), all arrays are float64, vectors (6,) or (3,),
matrices C-contiguous. ``cache=True`` keeps the machine code in ``__pycache__``: the first run on a
machine compiles (a few seconds, see benchmarks/README.md), later runs load it.

The component kernels live beside this module (``kernels_control``, ``kernels_plant``,
``kernels_sensing``) and call the helpers here. numba's cache checks only the calling kernel's
own source file: after editing a helper here, delete ``engine/__pycache__/kernels_*.nb[ic]`` or
the sibling modules keep running their cached copy of the old helper. The small helpers the
plant's substep calls twice or more (rotations, IK, the LU) are ``inline="always"``: numba
inlines them into the caller's IR, where LLVM then optimises across them (with session 19's
other changes to the step, a plant substep 1.72 → 1.48 µs in a compiled loop; a cold compile of
every kernel ~10 s more).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]

# Status codes of forward_kinematics (the caller turns them into exceptions).
FK_CONVERGED = 0
FK_STEP_TOO_LARGE = 1
FK_RESIDUAL_GROWING = 2
FK_NO_CONVERGENCE = 3
FK_SINGULAR = 4

# Below this angle (rad) exp3/log3 use their Taylor series (the closed forms lose digits).
_SMALL_ANGLE = 1e-4


# -- rotations -------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def exp3(w: Array, out: Array) -> None:
    """Rotation matrix exp([w]×) (Rodrigues): R = I + a [w]× + b [w]×², a = sin θ/θ,
    b = (1 − cos θ)/θ², with θ = |w| (series for small θ)."""
    wx, wy, wz = w[0], w[1], w[2]
    t2 = wx * wx + wy * wy + wz * wz
    if t2 < _SMALL_ANGLE * _SMALL_ANGLE:
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
    else:
        t = math.sqrt(t2)
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / t2
    out[0, 0] = 1.0 - b * (wy * wy + wz * wz)
    out[1, 1] = 1.0 - b * (wx * wx + wz * wz)
    out[2, 2] = 1.0 - b * (wx * wx + wy * wy)
    out[0, 1] = b * wx * wy - a * wz
    out[1, 0] = b * wx * wy + a * wz
    out[0, 2] = b * wx * wz + a * wy
    out[2, 0] = b * wx * wz - a * wy
    out[1, 2] = b * wy * wz - a * wx
    out[2, 1] = b * wy * wz + a * wx


@njit(cache=True, inline="always")
def log3(R: Array, out: Array, offset: int) -> None:
    """Rotation vector w with exp([w]×) = R, written to out[offset:offset + 3].

    θ = atan2(|v|, (tr R − 1)/2) with v = vee(R − Rᵀ)/2 = sin θ · n: accurate at small angles,
    where acos((tr R − 1)/2) loses half the digits. Near θ = π (never in this machine's
    workspace) the axis comes from the symmetric part of R.
    """
    vx = 0.5 * (R[2, 1] - R[1, 2])
    vy = 0.5 * (R[0, 2] - R[2, 0])
    vz = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(s, c)
    if theta < _SMALL_ANGLE:
        f = 1.0 + theta * theta / 6.0  # θ / sin θ
    elif theta < math.pi - 1e-6:
        f = theta / s
    else:  # θ ≈ π: R ≈ 2 n nᵀ − I
        d = 1.0 - c
        nx = math.sqrt(max(0.0, (R[0, 0] - c) / d))
        ny = math.sqrt(max(0.0, (R[1, 1] - c) / d))
        nz = math.sqrt(max(0.0, (R[2, 2] - c) / d))
        if nx >= ny and nx >= nz:  # signs relative to the largest component
            ny = math.copysign(ny, R[0, 1] + R[1, 0])
            nz = math.copysign(nz, R[0, 2] + R[2, 0])
            if vx < 0.0:
                nx, ny, nz = -nx, -ny, -nz
        elif ny >= nz:
            nx = math.copysign(nx, R[0, 1] + R[1, 0])
            nz = math.copysign(nz, R[1, 2] + R[2, 1])
            if vy < 0.0:
                nx, ny, nz = -nx, -ny, -nz
        else:
            nx = math.copysign(nx, R[0, 2] + R[2, 0])
            ny = math.copysign(ny, R[1, 2] + R[2, 1])
            if vz < 0.0:
                nx, ny, nz = -nx, -ny, -nz
        out[offset] = theta * nx
        out[offset + 1] = theta * ny
        out[offset + 2] = theta * nz
        return
    out[offset] = f * vx
    out[offset + 1] = f * vy
    out[offset + 2] = f * vz


@njit(cache=True)
def displaced(p: Array, R: Array, step: Array, p_out: Array, R_out: Array) -> None:
    """The pose after a small generalised step [Δp, Δφ]: p + Δp, exp([Δφ]×) R (Δφ in base axes)."""
    displaced_ws(p, R, step, p_out, R_out, np.empty((3, 3)))


@njit(cache=True, inline="always")
def displaced_ws(  # noqa: PLR0917 - numba kernels take positional arguments
    p: Array, R: Array, step: Array, p_out: Array, R_out: Array, e: Array
) -> None:
    """:func:`displaced` with its scratch ``e`` (3, 3) given (a loop's workspace)."""
    exp3(step[3:], e)
    for i in range(3):
        p_out[i] = p[i] + step[i]
        for j in range(3):
            R_out[i, j] = e[i, 0] * R[0, j] + e[i, 1] * R[1, j] + e[i, 2] * R[2, j]


@njit(cache=True)
def displacement(p: Array, R: Array, p_ref: Array, R_ref: Array, out: Array) -> None:
    """[p − p_ref, log(R R_refᵀ)]: the pose's displacement from a reference pose."""
    displacement_ws(p, R, p_ref, R_ref, out, np.empty((3, 3)))


@njit(cache=True, inline="always")
def displacement_ws(  # noqa: PLR0917 - numba kernels take positional arguments
    p: Array, R: Array, p_ref: Array, R_ref: Array, out: Array, d: Array
) -> None:
    """:func:`displacement` with its scratch ``d`` (3, 3) given (a loop's workspace)."""
    for i in range(3):
        out[i] = p[i] - p_ref[i]
        for j in range(3):
            d[i, j] = R[i, 0] * R_ref[j, 0] + R[i, 1] * R_ref[j, 1] + R[i, 2] * R_ref[j, 2]
    log3(d, out, 3)


# -- a 6×6 dense solve -----------------------------------------------------------------------
# Every solve here is 6×6 (a twist, a wrench, six legs): the size as a literal lets LLVM unroll
# the loops, which halves the cost of a factorisation (the plant does one per substep).
DIM = 6


@njit(cache=True, inline="always")
def _check_dim(a: Array) -> None:
    if a.shape[0] != DIM or a.shape[1] != DIM:
        raise ValueError("the dense solves take 6×6 matrices")


@njit(cache=True)
def solve_into(a: Array, b: Array, x: Array, lu: Array) -> bool:
    """x with a x = b by Gaussian elimination with partial pivoting (LAPACK's dgesv in loops).

    ``a`` is 6×6; ``lu`` (6, 6) is scratch; ``a`` and ``b`` are not modified. Returns False if
    a pivot is exactly zero (singular matrix), as dgesv's info > 0.
    """
    _check_dim(a)
    n = DIM
    for i in range(n):
        x[i] = b[i]
        for j in range(n):
            lu[i, j] = a[i, j]
    for k in range(n):
        piv, big = k, abs(lu[k, k])
        for i in range(k + 1, n):
            v = abs(lu[i, k])
            if v > big:
                piv, big = i, v
        if big == 0.0:
            return False
        if piv != k:
            for j in range(n):
                lu[k, j], lu[piv, j] = lu[piv, j], lu[k, j]
            x[k], x[piv] = x[piv], x[k]
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, n):
            f = lu[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    lu[i, j] -= f * lu[k, j]
                x[i] -= f * x[k]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * x[j]
        x[i] = s / lu[i, i]
    return True


# -- kinematics: eq. (1)–(3) -------------------------------------------------------------------
@njit(cache=True, inline="always")
def leg_state(  # noqa: PLR0917 - numba kernels take positional arguments
    A: Array, B: Array, p: Array, R: Array, lengths: Array, units: Array, arms: Array, jac: Array
) -> None:
    """Closed-form IK and Jacobian at pose (p, R), per leg i:

    eq. (1): l_i = p + R A_i − B_i,  length |l_i|,  unit vector e_i = l_i / |l_i|;
    eq. (2): row i of J_l = [e_iᵀ, ((R A_i) × e_i)ᵀ].
    """
    for i in range(6):
        ax, ay, az = A[i, 0], A[i, 1], A[i, 2]
        wx = R[0, 0] * ax + R[0, 1] * ay + R[0, 2] * az  # R A_i
        wy = R[1, 0] * ax + R[1, 1] * ay + R[1, 2] * az
        wz = R[2, 0] * ax + R[2, 1] * ay + R[2, 2] * az
        vx = p[0] + wx - B[i, 0]
        vy = p[1] + wy - B[i, 1]
        vz = p[2] + wz - B[i, 2]
        length = math.sqrt(vx * vx + vy * vy + vz * vz)
        ux, uy, uz = vx / length, vy / length, vz / length
        lengths[i] = length
        arms[i, 0], arms[i, 1], arms[i, 2] = wx, wy, wz
        units[i, 0], units[i, 1], units[i, 2] = ux, uy, uz
        jac[i, 0], jac[i, 1], jac[i, 2] = ux, uy, uz
        jac[i, 3] = wy * uz - wz * uy
        jac[i, 4] = wz * ux - wx * uz
        jac[i, 5] = wx * uy - wy * ux


@njit(cache=True)
def forward_kinematics(  # noqa: PLR0917 - numba kernels take positional arguments
    A: Array,
    B: Array,
    target: Array,
    p: Array,
    R: Array,
    tol: float,
    max_iterations: int,
    max_step: float,
    lengths: Array,
    units: Array,
    arms: Array,
    jac: Array,
    info: Array,
) -> int:
    """Newton–Raphson FK, eq. (3): θ_{j+1} = θ_j + J_l⁻¹ (l_des − l_j), from the guess (p, R).

    (p, R) are updated in place to the last iterate and (lengths, units, arms, jac) hold its IK.
    ``info`` receives [iterations, residual (max |l_des − l|), largest step]. Returns a status
    code: FK_CONVERGED, or the reason to stop (step above ``max_step``: divergence guard; the
    residual grew three times running; the iteration cap; a singular Jacobian).
    """
    residual = np.empty(6)
    step = np.empty(6)
    lu = np.empty((6, 6))
    e = np.empty((3, 3))
    leg_state(A, B, p, R, lengths, units, arms, jac)
    res_norm = 0.0
    for i in range(6):
        residual[i] = target[i] - lengths[i]
        res_norm = max(res_norm, abs(residual[i]))
    growing = 0
    info[2] = 0.0
    for it in range(max_iterations + 1):
        info[0] = it
        info[1] = res_norm
        if res_norm < tol:
            return FK_CONVERGED
        if it == max_iterations:
            break
        if not solve_into(jac, residual, step, lu):
            return FK_SINGULAR
        step_max = 0.0
        for i in range(6):
            step_max = max(step_max, abs(step[i]))
        info[2] = step_max
        if step_max > max_step:
            return FK_STEP_TOO_LARGE
        # θ ← θ + step: p + Δp, R ← exp([Δφ]×) R
        exp3(step[3:], e)
        for i in range(3):
            p[i] += step[i]
        r0 = np.empty((3, 3))
        r0[:, :] = R
        for i in range(3):
            for j in range(3):
                R[i, j] = e[i, 0] * r0[0, j] + e[i, 1] * r0[1, j] + e[i, 2] * r0[2, j]
        leg_state(A, B, p, R, lengths, units, arms, jac)
        new_norm = 0.0
        for i in range(6):
            residual[i] = target[i] - lengths[i]
            new_norm = max(new_norm, abs(residual[i]))
        growing = growing + 1 if new_norm > res_norm else 0
        res_norm = new_norm
        if growing >= 3:
            info[1] = res_norm
            return FK_RESIDUAL_GROWING
    return FK_NO_CONVERGENCE


@njit(cache=True, inline="always")
def lu_factor(a: Array, transpose: bool, lu: Array, piv: NDArray[np.int64]) -> bool:
    """LU with partial pivoting of ``a`` (or of aᵀ), for several solves with one matrix.

    The elimination of :func:`solve_into` with the multipliers kept below the diagonal of
    ``lu`` and the row exchanges in ``piv``; :func:`lu_solve` then repeats its arithmetic on a
    right-hand side. Returns False for an exactly zero pivot (singular matrix). ``a`` is 6×6.
    """
    _check_dim(a)
    n = DIM
    for i in range(n):
        for j in range(n):
            lu[i, j] = a[j, i] if transpose else a[i, j]
    for k in range(n):
        p, big = k, abs(lu[k, k])
        for i in range(k + 1, n):
            v = abs(lu[i, k])
            if v > big:
                p, big = i, v
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:  # the multipliers of earlier columns stay: lu_solve applies them in order
            for j in range(k, n):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, n):
            f = lu[i, k] * inv
            lu[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    lu[i, j] -= f * lu[k, j]
    return True


@njit(cache=True, inline="always")
def lu_solve(lu: Array, piv: NDArray[np.int64], b: Array, x: Array) -> None:
    """x with a x = b from :func:`lu_factor`'s factors (``b`` is not modified)."""
    _check_dim(lu)
    n = DIM
    for i in range(n):
        x[i] = b[i]
    for k in range(n):
        p = piv[k]
        if p != k:
            x[k], x[p] = x[p], x[k]
        for i in range(k + 1, n):
            f = lu[i, k]
            if f != 0.0:
                x[i] -= f * x[k]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * x[j]
        x[i] = s / lu[i, i]


@njit(cache=True)
def biquad(x: Array, coef: Array, z: Array, primed: bool, y: Array) -> None:
    """Second-order IIR section, transposed direct form II, elementwise on a vector.

    ``coef`` = [b0, b1, b2, a1, a2], ``z`` (2, n) the state [z1, z2], updated in place. An
    unprimed filter first takes the steady state for the sample (no start transient).
    """
    b0, b1, b2, a1, a2 = coef[0], coef[1], coef[2], coef[3], coef[4]
    for i in range(x.shape[0]):
        xi = x[i]
        if not primed:
            z[0, i] = xi * (1.0 - b0)
            z[1, i] = xi * (b2 - a2)
        yi = b0 * xi + z[0, i]
        z[0, i] = b1 * xi - a1 * yi + z[1, i]
        z[1, i] = b2 * xi - a2 * yi
        y[i] = yi
