"""Compiled dynamics of the one-body platform (``PlatformDynamics``, engine.dynamics).

The run loop's M(θ) and C θ̇ + G in closed form (:func:`platform_terms`), and the frame
bookkeeping around Pinocchio's RNEA for the reference path (``PlatformDynamics.terms_rnea``):
vectors moved between the project's base-frame twist coordinates and the free-flyer's local ones
(module docstring of :mod:`engine.dynamics`). Conventions as in :mod:`engine.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]


@njit(cache=True)
def quaternion_xyzw(R: Array, out: Array, offset: int) -> None:
    """Unit quaternion (x, y, z, w) of a rotation matrix into ``out[offset:offset + 4]``, by
    Eigen's algorithm (``Quaternion(const Matrix3&)``, what ``pin.SE3ToXYZQUAT`` uses), operation
    by operation."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        t = math.sqrt(t + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        out[offset] = (R[2, 1] - R[1, 2]) * t
        out[offset + 1] = (R[0, 2] - R[2, 0]) * t
        out[offset + 2] = (R[1, 0] - R[0, 1]) * t
        out[offset + 3] = w
        return
    i = 0
    if R[1, 1] > R[0, 0]:
        i = 1
    if R[2, 2] > R[i, i]:
        i = 2
    j = (i + 1) % 3
    k = (j + 1) % 3
    t = math.sqrt(R[i, i] - R[j, j] - R[k, k] + 1.0)
    out[offset + i] = 0.5 * t
    t = 0.5 / t
    out[offset + 3] = (R[k, j] - R[j, k]) * t
    out[offset + j] = (R[j, i] + R[i, j]) * t
    out[offset + k] = (R[k, i] + R[i, k]) * t


@njit(cache=True)
def free_flyer_input(  # noqa: PLR0917 - numba kernels take positional arguments
    R: Array, p: Array, twist: Array, q: Array, v: Array, a: Array
) -> None:
    """RNEA's arguments for θ̈ = 0: q = [p, quaternion], v_pin = X θ̇ = [Rᵀ v_P; Rᵀ ω] and
    a = Ẋ θ̇ = [v_l × ω_l; 0] (engine.dynamics)."""
    for i in range(3):
        q[i] = p[i]
    quaternion_xyzw(R, q, 3)
    for i in range(3):
        lv, lw = 0.0, 0.0
        for k in range(3):
            lv += R[k, i] * twist[k]
            lw += R[k, i] * twist[3 + k]
        v[i], v[3 + i] = lv, lw
    vx, vy, vz, wx, wy, wz = v[0], v[1], v[2], v[3], v[4], v[5]
    a[0] = vy * wz - vz * wy
    a[1] = vz * wx - vx * wz
    a[2] = vx * wy - vy * wx
    a[3] = a[4] = a[5] = 0.0


@njit(cache=True)
def spatial_inertia(  # noqa: PLR0917 - numba kernels take positional arguments
    R: Array, mass: float, lever: Array, inertia: Array, matrix: Array, c: Array
) -> None:
    """M = Xᵀ Y X into ``matrix`` and the COM offset c = R·lever into ``c``, with
    Xᵀ = blockdiag(R, R).

    Y is the body's spatial inertia (``mass``, COM ``lever`` and rotational ``inertia`` about the
    COM, in its frame). It is turned by R as ``pin.SE3(R, 0).act(Y)`` does, by its parts:
    c = R·lever, I_c = R·inertia·Rᵀ, then M = [[m 1, −m [c]×], [m [c]×, I_c + m (|c|² 1 − c cᵀ)]].
    The translational block is exactly m·1 and every block exactly (anti)symmetric. Rotating the
    assembled 6 × 6 instead left ~1e-16·m of rounding in m·R Rᵀ, which a finite difference of M
    along a motion turns into nanowatts of spurious power (tests/engine/test_dynamics.py).
    """
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += R[i, k] * lever[k]
        c[i] = acc
    cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
    for i in range(6):
        for j in range(6):
            matrix[i, j] = 0.0
    for i in range(3):
        matrix[i, i] = mass
        for j in range(i, 3):
            acc = 0.0
            for k in range(3):
                rk = 0.0
                for m in range(3):
                    rk += inertia[k, m] * R[j, m]
                acc += R[i, k] * rk
            acc += mass * ((cc if i == j else 0.0) - c[i] * c[j])
            matrix[3 + i, 3 + j] = acc
            matrix[3 + j, 3 + i] = acc
    # m [c]× in the lower-left block, −m [c]× (its transpose) in the upper-right one
    cx = ((0.0, -c[2], c[1]), (c[2], 0.0, -c[0]), (-c[1], c[0], 0.0))
    for i in range(3):
        for j in range(3):
            matrix[3 + i, j] = mass * cx[i][j]
            matrix[i, 3 + j] = -mass * cx[i][j]


@njit(cache=True)
def free_flyer_terms(  # noqa: PLR0917 - numba kernels take positional arguments
    R: Array, mass: float, lever: Array, inertia: Array, tau: Array, matrix: Array, bias: Array
) -> None:
    """M = Xᵀ Y X (:func:`spatial_inertia`) and bias = Xᵀ τ_pin, with Xᵀ = blockdiag(R, R)."""
    spatial_inertia(R, mass, lever, inertia, matrix, np.empty(3))
    for b in range(2):
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[i, k] * tau[3 * b + k]
            bias[3 * b + i] = acc


@njit(cache=True)
def platform_terms(  # noqa: PLR0917 - numba kernels take positional arguments
    R: Array,
    twist: Array,
    mass: float,
    lever: Array,
    inertia: Array,
    gravity: float,
    matrix: Array,
    bias: Array,
) -> None:
    """M(θ) (:func:`spatial_inertia`) and the bias C(θ, θ̇) θ̇ + G(θ) of the single rigid body
    in closed form, what RNEA reduces to for one free-flyer (engine.dynamics):

        bias = [m ω×(ω×c) + m g ẑ;  ω×(I_P ω) + c×(m g ẑ)]

    with c = R·lever the COM offset from P and I_P the rotational block of M (the inertia about
    P in base axes). It does not depend on v_P: θ̈ = [v̇_P; ω̇] is the acceleration of the body
    point P. Tests check it against ``pin.rnea`` (tests/engine/test_dynamics.py).
    """
    c = np.empty(3)
    spatial_inertia(R, mass, lever, inertia, matrix, c)
    wx, wy, wz = twist[3], twist[4], twist[5]
    # ω × c, then ω × (ω × c)
    ux = wy * c[2] - wz * c[1]
    uy = wz * c[0] - wx * c[2]
    uz = wx * c[1] - wy * c[0]
    fx = mass * (wy * uz - wz * uy)
    fy = mass * (wz * ux - wx * uz)
    fz = mass * (wx * uy - wy * ux)
    weight = mass * gravity
    # I_P ω
    hx = matrix[3, 3] * wx + matrix[3, 4] * wy + matrix[3, 5] * wz
    hy = matrix[4, 3] * wx + matrix[4, 4] * wy + matrix[4, 5] * wz
    hz = matrix[5, 3] * wx + matrix[5, 4] * wy + matrix[5, 5] * wz
    bias[0] = fx
    bias[1] = fy
    bias[2] = fz + weight
    # ω × (I_P ω) + c × (0, 0, m g)
    bias[3] = (wy * hz - wz * hy) + c[1] * weight
    bias[4] = (wz * hx - wx * hz) - c[0] * weight
    bias[5] = wx * hy - wy * hx
