"""Control modes per DOF: force, displacement or strain, and what a command means in each.

A program's channel ``i`` (named ``Fx .. Mz`` after the DOF index, see :mod:`engine.units`)
commands DOF ``i`` in one of three modes:

* ``force``: the wrench component, N or N·m (the paper's force control, eq. 17–20);
* ``displacement``: the platform pose component from its unloaded (tared) pose, m or rad
  (the same generalised coordinates as the recorded ``disp_*`` columns);
* ``strain``: deformation over the specimen's gauge length, δ/L (m/m), on a translational DOF;
  the controller holds the pose δ = ε·L, so strain control *is* displacement control with the
  command scaled by L (the platform displacement is the measured deformation of the specimen).

Mixed modes (ASTM E2207: axial strain with torsional force) hold the displacement DOFs at their
commanded pose while the force DOFs keep the force loop (:mod:`engine.control`). The recorded
``cmd_*`` columns hold the command in its channel's unit (:data:`COMMAND_UNITS`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigError
from .units import DOF_NAMES, N_DOF, WRENCH_NAMES, is_rotational

Array = NDArray[np.float64]
ControlMode = Literal["force", "displacement", "strain"]
CONTROL_MODES: tuple[ControlMode, ...] = get_args(ControlMode)
ALL_FORCE: tuple[ControlMode, ...] = ("force",) * N_DOF
# The kernel's per-DOF code (engine.kernels_control): strain is displacement scaled by L.
KERNEL_CODE = {"force": 0, "displacement": 1, "strain": 1}


def command_unit(mode: ControlMode, dof_index: int) -> str:
    """The unit of a command on DOF ``dof_index`` in ``mode`` (``"1"``: strain, m/m)."""
    rot = is_rotational(dof_index)
    if mode == "force":
        return "N·m" if rot else "N"
    if mode == "displacement":
        return "rad" if rot else "m"
    return "1"


COMMAND_UNITS = {mode: tuple(command_unit(mode, i) for i in range(N_DOF)) for mode in CONTROL_MODES}


def normalise_modes(
    modes: Mapping[str, ControlMode] | Mapping[int, ControlMode] | None,
) -> tuple[ControlMode, ...]:
    """Channel name (``"Fz"``) or DOF index → mode, as a (6,) tuple with ``force`` elsewhere.

    Raises:
        ValueError: an unknown channel or mode, or strain on a rotational DOF.
    """
    out = list(ALL_FORCE)
    for key, mode in (modes or {}).items():
        if isinstance(key, str):
            if key not in WRENCH_NAMES:
                raise ValueError(f"control: unknown channel {key!r} ({', '.join(WRENCH_NAMES)})")
            i = WRENCH_NAMES.index(key)
        else:
            i = int(key)
            if not 0 <= i < N_DOF:
                raise ValueError(f"control: channel index {i} outside 0..{N_DOF - 1}")
        if mode not in CONTROL_MODES:
            raise ValueError(
                f"control.{WRENCH_NAMES[i]}: {mode!r} is not a control mode "
                f"({', '.join(CONTROL_MODES)})"
            )
        if mode == "strain" and is_rotational(i):
            raise ValueError(
                f"control.{WRENCH_NAMES[i]}: strain control is axial (translational DOFs); "
                "command the rotation as displacement (rad)"
            )
        out[i] = mode
    return tuple(out)


@dataclass(frozen=True, slots=True)
class ControlModes:
    """The mode of each DOF and the scale from its command to a pose component (SI).

    Args:
        modes: (6,) modes in DOF order.
        gauge_length_m: L for strain channels (required when any DOF is in strain).

    Raises:
        ConfigError: strain control without a gauge length.
    """

    modes: tuple[ControlMode, ...] = ALL_FORCE
    gauge_length_m: float | None = None
    scale: Array = field(init=False, repr=False, compare=False)
    codes: NDArray[np.int64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        modes = normalise_modes(dict(enumerate(self.modes)))
        strain = [DOF_NAMES[i] for i, m in enumerate(modes) if m == "strain"]
        length = self.gauge_length_m
        if strain and not (length is not None and length > 0):
            raise ConfigError(
                f"strain control on {', '.join(strain)} needs the specimen's gauge length "
                "(geometry.gauge_length_m in the specimen file)"
            )
        scale = np.array([length if m == "strain" else 1.0 for m in modes], dtype=np.float64)
        scale.setflags(write=False)
        codes = np.array([KERNEL_CODE[m] for m in modes], dtype=np.int64)
        codes.setflags(write=False)
        object.__setattr__(self, "modes", modes)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "codes", codes)

    @classmethod
    def of(
        cls, modes: Sequence[ControlMode] | None, gauge_length_m: float | None = None
    ) -> ControlModes:
        return cls(tuple(modes) if modes is not None else ALL_FORCE, gauge_length_m)

    @property
    def all_force(self) -> bool:
        return self.modes == ALL_FORCE  # modes is normalised to six (read every tick)

    @property
    def force_controlled(self) -> tuple[bool, ...]:
        return tuple(m == "force" for m in self.modes)

    def units(self) -> tuple[str, ...]:
        """The command unit of each DOF (the recorded ``cmd_*`` columns)."""
        return tuple(command_unit(m, i) for i, m in enumerate(self.modes))

    def pose(self, command: Array) -> Array:
        """The pose components (m, rad) of the displacement/strain DOFs of a command (force
        DOFs: 0)."""
        return np.where(self.codes != 0, np.asarray(command) * self.scale, 0.0)

    def measured(self, wrench: Array, deformation: Array) -> Array:
        """The measured value of each DOF in its command's unit: the wrench on force DOFs, the
        deformation (over L for strain) elsewhere. ``wrench`` itself when all are force."""
        if self.all_force:
            return wrench
        return np.where(self.codes != 0, deformation / self.scale, wrench)
