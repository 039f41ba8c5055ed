"""Units and axis conventions, stated once.

Everything inside the engine is SI: metres, radians, newtons, newton-metres, seconds, kilograms.
Display units (kN, N·m, mm, mrad, N/mm) exist only at the edges (CLI tables, UI, reports); the
helpers at the end of this module are the only conversions.

Generalised coordinates of the moving platform (the paper's θ): ``[x, y, z, rx, ry, rz]``, the
position of the platform reference point P (centre of the spherical-joint circle) in the base frame
O-xyz and a rotation vector (axis·angle) of the platform frame relative to the base frame.
Generalised velocity: the twist ``[v_P, ω]`` with both parts in base-frame axes. Wrenches are
``[Fx, Fy, Fz, Mx, My, Mz]``, force and moment about P in base-frame axes. Positive Fz pulls the
platform up, which puts the specimen (mounted between platform and base) in tension.
"""

from __future__ import annotations

from typing import Final

DOF_NAMES: Final = ("x", "y", "z", "rx", "ry", "rz")
WRENCH_NAMES: Final = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
N_DOF: Final = 6
N_LEGS: Final = 6
GRAVITY_M_S2: Final = 9.80665

# Display conversions (edge only).
N_PER_KN: Final = 1e3
M_PER_MM: Final = 1e-3
RAD_PER_MRAD: Final = 1e-3
N_PER_M_PER_N_PER_MM: Final = 1e3  # 1 N/mm = 1e3 N/m


def is_rotational(dof_index: int) -> bool:
    """True for the rotational components (rx, ry, rz / Mx, My, Mz)."""
    return dof_index >= 3


def display_wrench(value: float, dof_index: int) -> tuple[float, str]:
    """A wrench component in the unit a test engineer reads: kN or N·m."""
    return (value, "N·m") if is_rotational(dof_index) else (value / N_PER_KN, "kN")


def display_displacement(value: float, dof_index: int) -> tuple[float, str]:
    """A displacement component in mm or mrad."""
    if is_rotational(dof_index):
        return value / RAD_PER_MRAD, "mrad"
    return value / M_PER_MM, "mm"


def display_stiffness(value: float, dof_index: int) -> tuple[float, str]:
    """A stiffness component in N/mm or N·m/rad."""
    if is_rotational(dof_index):
        return value, "N·m/rad"
    return value / N_PER_M_PER_N_PER_MM, "N/mm"
