"""Pure geometry of the 3-D view: platform pose, legs, grips, specimen, wrench arrows, colours.

No viser, no threads: every function maps sample values (SI) to scene coordinates (metres, base
frame, z up) so it can be tested on its own. Deformations of a stiff specimen are micrometres;
the view magnifies them by ``scale`` (a viewer setting, never applied to recorded data).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from engine.kinematics import Hexapod, Pose

Array = NDArray[np.float64]

GRIP_LENGTH_M = 0.09  # lower grip on the base, upper grip under the platform (display only)
FORCE_ARROW_M_PER_N = 0.25 / 20_000.0  # a 20 kN force draws 0.25 m
MOMENT_ARROW_M_PER_NM = 0.25 / 150.0  # a 150 N·m moment draws 0.25 m
_MIN_ARROW_M = 1e-4


def rotation_vector_matrix(rv: Array) -> Array:
    """Rodrigues' formula: rotation matrix of a rotation vector (axis·angle, rad)."""
    angle = float(np.linalg.norm(rv))
    if angle < 1e-12:
        return np.eye(3)
    k = np.asarray(rv, dtype=float) / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)


def wxyz(R: Array) -> Array:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = float(np.trace(R))
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k]) * 2
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    out = np.array(q)
    return out / np.linalg.norm(out)


def platform_pose(hexapod: Hexapod, disp: Array, scale: float = 1.0) -> Pose:
    """The platform pose drawn for a displacement ``disp`` = [x, y, z, rx, ry, rz] (m, rad).

    ``disp`` is measured from the unloaded pose, which the view takes as the home pose.
    """
    d = np.nan_to_num(np.asarray(disp, dtype=float)) * scale
    home = hexapod.home
    return Pose(home.p + d[:3], rotation_vector_matrix(d[3:]) @ home.R)


def leg_ends(hexapod: Hexapod, pose: Pose) -> Array:
    """(6, 2, 3) base joint B_i and platform joint p + R A_i of every leg (eq. 1)."""
    top = pose.p + hexapod.A @ pose.R.T
    return np.stack([np.asarray(hexapod.B, dtype=float), top], axis=1)


def segment(a: Array, b: Array) -> tuple[Array, Array, float]:
    """Midpoint, orientation (wxyz taking +z onto a→b) and length of a segment."""
    v = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    length = float(np.linalg.norm(v))
    if length < 1e-12:
        return (a + b) / 2, np.array([1.0, 0.0, 0.0, 0.0]), 0.0
    z = v / length
    axis = np.cross([0.0, 0.0, 1.0], z)
    s, c = float(np.linalg.norm(axis)), float(z[2])
    if s < 1e-12:
        q = np.array([1.0, 0.0, 0.0, 0.0]) if c > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    else:
        half = math.atan2(s, c) / 2
        q = np.concatenate([[math.cos(half)], axis / s * math.sin(half)])
    return (a + b) / 2, q, length


def specimen_ends(pose: Pose) -> tuple[Array, Array]:
    """Lower end (top of the base grip) and upper end (bottom of the platform grip)."""
    lower = np.array([0.0, 0.0, GRIP_LENGTH_M])
    upper = pose.p + pose.R @ np.array([0.0, 0.0, -GRIP_LENGTH_M])
    return lower, upper


def wrench_arrows(pose: Pose, wrench: Array, command: Array | None = None) -> Array:
    """(3, 2, 3) arrows at P: measured force, measured moment, commanded force.

    Force and moment are drawn on the wrench's own scales (FORCE_ARROW_M_PER_N,
    MOMENT_ARROW_M_PER_NM); a zero arrow keeps a tiny length so the client never normalises 0.
    """
    w = np.nan_to_num(np.asarray(wrench, dtype=float))
    c = w if command is None else np.nan_to_num(np.asarray(command, dtype=float))
    vectors = [
        w[:3] * FORCE_ARROW_M_PER_N,
        w[3:] * MOMENT_ARROW_M_PER_NM,
        c[:3] * FORCE_ARROW_M_PER_N,
    ]
    out = np.empty((3, 2, 3))
    for i, v in enumerate(vectors):
        drawn = v if np.linalg.norm(v) >= _MIN_ARROW_M else np.array([0.0, 0.0, _MIN_ARROW_M])
        out[i, 0] = pose.p
        out[i, 1] = pose.p + drawn
    return out


def force_colours(forces_n: Array, limit_n: float) -> NDArray[np.uint8]:
    """(6, 3) RGB per leg: grey at 0, blue in compression, red in tension, full at the limit.

    Leg forces are positive in compression (docs/timeseries.md).
    """
    f = np.clip(np.nan_to_num(np.asarray(forces_n, dtype=float)) / max(limit_n, 1e-9), -1, 1)
    grey = np.array([170.0, 170.0, 170.0])
    blue = np.array([30.0, 90.0, 230.0])
    red = np.array([225.0, 30.0, 30.0])
    a = np.abs(f)[:, None]
    target = np.where(f[:, None] >= 0, blue, red)
    return np.round(grey + (target - grey) * a).astype(np.uint8)
