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
def free_flyer_terms(R: Array, inertia: Array, tau: Array, mass: Array, bias: Array) -> None:
    """M = Xᵀ Y X (the body's spatial inertia Y, 6 × 6 in its frame, turned by R) and
    bias = Xᵀ τ_pin, with Xᵀ = blockdiag(R, R)."""
    for bi in range(2):
        for bj in range(2):
            # block (bi, bj) of M: R Y_bibj Rᵀ
            for i in range(3):
                for j in range(3):
                    acc = 0.0
                    for k in range(3):
                        yr = 0.0
                        for m in range(3):
                            yr += inertia[3 * bi + k, 3 * bj + m] * R[j, m]
                        acc += R[i, k] * yr
                    mass[3 * bi + i, 3 * bj + j] = acc
    for b in range(2):
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[i, k] * tau[3 * b + k]
            bias[3 * b + i] = acc
