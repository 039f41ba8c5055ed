"""The sample channels recorded every control tick, with their SI units.

One row per tick; the column order here is the order of ``timeseries.csv`` and of the binary
sample blocks. docs/timeseries.md documents every column.

The ``cmd_*`` columns hold what is commanded, in the unit of the DOF's control mode
(:mod:`engine.modes`, ``Program.control``; the units below are those of force control):
N or N·m (force), m or rad of the platform pose from its unloaded pose (displacement), m/m
(strain, ε = δ/L). The mode is a property of the run, not of a row (no column: the recorded
layout is the same in every mode); :func:`command_units` gives the columns' units for a run.
The measured counterpart of a displacement/strain command is ``disp_*`` (over L for strain).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

from .modes import ControlMode, command_unit
from .units import DOF_NAMES, WRENCH_NAMES

_LEGS = range(1, 7)
_DOF_UNITS = ("m", "m", "m", "rad", "rad", "rad")
_WRENCH_UNITS = ("N", "N", "N", "N·m", "N·m", "N·m")
_STIFF_UNITS = ("N/m", "N/m", "N/m", "N·m/rad", "N·m/rad", "N·m/rad")


def _group(prefix: str, names: tuple[str, ...], units: tuple[str, ...]) -> list[tuple[str, str]]:
    return [(f"{prefix}_{n}", u) for n, u in zip(names, units, strict=True)]


def _legs(prefix: str, unit: str) -> list[tuple[str, str]]:
    return [(f"{prefix}_{i}", unit) for i in _LEGS]


CHANNELS: Final[list[tuple[str, str]]] = [
    ("t", "s"),
    *_group("cmd", WRENCH_NAMES, _WRENCH_UNITS),  # the command (force control: the wrench)
    *_group("meas", WRENCH_NAMES, _WRENCH_UNITS),  # wrench estimated from the load cells, eq. (4)
    *_group("disp", DOF_NAMES, _DOF_UNITS),  # platform displacement from its unloaded pose
    *_group("kest", DOF_NAMES, _STIFF_UNITS),  # estimated specimen stiffness
    *_group("ktrue", DOF_NAMES, _STIFF_UNITS),  # simulated true stiffness (NaN on real machines)
    *_legs("kp", "m/N"),  # effective proportional gain per leg, diag(K̂_av⁻¹)·K_p
    *_legs("leg_force", "N"),  # tared load-cell force
    *_legs("leg_length", "m"),  # leg length from encoder, corrected for leg compression
    *_legs("fd", "N"),  # desired leg force, eq. (17)
    *_legs("leg_cmd", "m"),  # nut position set-point sent to the drive
    *_group("true", WRENCH_NAMES, _WRENCH_UNITS),  # simulated true wrench (NaN on real machines)
    *_group("true_disp", DOF_NAMES, _DOF_UNITS),  # simulated true displacement
    ("state", "code"),  # engine.states.STATE_CODES
]

NAMES: Final = [c[0] for c in CHANNELS]
UNITS: Final = {name: unit for name, unit in CHANNELS}
INDEX: Final = {name: i for i, name in enumerate(NAMES)}
N_CHANNELS: Final = len(CHANNELS)


def span(prefix: str) -> slice:
    """Column slice of a six-wide group, e.g. ``span('cmd')`` → the cmd_Fx … cmd_Mz columns."""
    first = next(i for i, n in enumerate(NAMES) if n.startswith(prefix + "_"))
    return slice(first, first + 6)


def command_units(modes: Sequence[ControlMode]) -> dict[str, str]:
    """The unit of each ``cmd_*`` column of a run whose DOFs are in ``modes``."""
    return {
        f"cmd_{n}": command_unit(m, i)
        for i, (n, m) in enumerate(zip(WRENCH_NAMES, modes, strict=True))
    }
