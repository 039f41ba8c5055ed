"""Specimen models: what the platform pushes against (paper eq. (6), F_e = K_e δ).

Public names live here so the modules behind them can move. See :mod:`.base` for the sign
convention and the integrator contract.
"""

from __future__ import annotations

from .base import Array, ArrayIn, FractureCriterion, Specimen, SpecimenBase
from .config import (
    FractureConfig,
    GeometryInfo,
    PlasticConfig,
    ScheduleEntry,
    SpecimenConfig,
)
from .linear import LinearSpecimen, check_stiffness_matrix
from .loader import (
    available_specimens,
    build_specimen,
    find_specimen,
    load_specimen,
    specimen_from_dict,
)
from .plastic import ElastoPlasticSpecimen
from .schedule import StiffnessSchedule

__all__ = [
    "Array",
    "ArrayIn",
    "ElastoPlasticSpecimen",
    "FractureConfig",
    "FractureCriterion",
    "GeometryInfo",
    "LinearSpecimen",
    "PlasticConfig",
    "ScheduleEntry",
    "Specimen",
    "SpecimenBase",
    "SpecimenConfig",
    "StiffnessSchedule",
    "available_specimens",
    "build_specimen",
    "check_stiffness_matrix",
    "find_specimen",
    "load_specimen",
    "specimen_from_dict",
]
