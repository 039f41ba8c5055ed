"""Compiled frame bookkeeping around Pinocchio's RNEA (``PlatformDynamics.terms``).

Pinocchio computes the dynamics; these kernels only move vectors between the project's
base-frame twist coordinates and the free-flyer's local ones (module docstring of
:mod:`engine.dynamics`): ~10 binding calls per ``terms`` became two compiled ones. Conventions
as in :mod:`engine.kernels`.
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
def free_flyer_terms(  # noqa: PLR0917 - numba kernels take positional arguments
    R: Array, mass: float, lever: Array, inertia: Array, tau: Array, matrix: Array, bias: Array
) -> None:
    """M = Xᵀ Y X and bias = Xᵀ τ_pin, with Xᵀ = blockdiag(R, R).

    Y is the body's spatial inertia (``mass``, COM ``lever`` and rotational ``inertia`` about the
    COM, in its frame). It is turned by R as ``pin.SE3(R, 0).act(Y)`` does, by its parts:
    c = R·lever, I_c = R·inertia·Rᵀ, then M = [[m 1, −m [c]×], [m [c]×, I_c + m (|c|² 1 − c cᵀ)]].
    The translational block is exactly m·1 and every block exactly (anti)symmetric. Rotating the
    assembled 6 × 6 instead left ~1e-16·m of rounding in m·R Rᵀ, which a finite difference of M
    along a motion turns into nanowatts of spurious power (tests/engine/test_dynamics.py).
    """
    c = np.empty(3)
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
    for b in range(2):
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[i, k] * tau[3 * b + k]
            bias[3 * b + i] = acc
