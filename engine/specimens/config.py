"""The specimen file, validated by pydantic: stiffness, damping, schedule, plasticity, fracture,
and an optional ``fatigue`` section (:mod:`engine.fatigue.config`).

Units are SI (N/m, N·m/rad, N, N·m, m, rad, s). Per-DOF lists are in the order
``[x, y, z, rx, ry, rz]``; ``null`` in ``plastic.yield`` / ``fracture.*`` means "not on this DOF".
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from ..fatigue.config import FatigueConfig
from ..units import DOF_NAMES, N_DOF
from .base import Array
from .linear import check_stiffness_matrix

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
PerDof = Annotated[tuple[Positive | None, ...], Field(min_length=N_DOF, max_length=N_DOF)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _per_dof(values: tuple[float | None, ...]) -> Array:
    """A per-DOF list with None → inf (no yield / no limit on that DOF)."""
    return np.array([np.inf if v is None else v for v in values], dtype=np.float64)


class GeometryInfo(BaseModel):
    """Geometry carried into reports. ``gauge_length_m`` is also the L of strain control
    (ε = δ/L, :mod:`engine.modes`) and, with ``diameter_m``, the fatigue law's; the rest is
    descriptive. Extra keys allowed."""

    model_config = ConfigDict(extra="allow", frozen=True, allow_inf_nan=False)

    gauge_length_m: Positive | None = None
    diameter_m: Positive | None = None
    free_length_m: Positive | None = None


class ScheduleEntry(_Model):
    """Between start and end the whole stiffness ramps linearly to ``factor`` × its start value."""

    start_s: NonNegative
    end_s: NonNegative
    factor: Positive

    @field_validator("end_s")
    @classmethod
    def _after_start(cls, end: float, info: ValidationInfo) -> float:
        start = info.data.get("start_s")
        if start is not None and not end > start:
            raise ValueError(f"end_s={end} must be after start_s={start}")
        return end


class PlasticConfig(_Model):
    """Bilinear kinematic hardening per DOF (diagonal stiffness only)."""

    model_config = ConfigDict(populate_by_name=True)

    yield_: PerDof = Field(alias="yield")
    hardening_ratio: Annotated[float, Field(ge=0, lt=1)] = 0.0

    @field_validator("yield_")
    @classmethod
    def _some_dof_yields(cls, v: tuple[float | None, ...]) -> tuple[float | None, ...]:
        if all(x is None for x in v):
            raise ValueError("at least one DOF needs a yield force (all six are null)")
        return v

    @property
    def yield_force(self) -> Array:
        return _per_dof(self.yield_)


class FractureConfig(_Model):
    """A crack through the section: all stiffness falls to ``residual_factor`` × K."""

    plastic_strain_limit: PerDof | None = None  # accumulated plastic deformation Σ|Δδp|, m / rad
    max_force: PerDof | None = None  # |F| per DOF, N / N·m
    residual_factor: Annotated[float, Field(gt=0, lt=1)] = 1e-4
    duration_s: NonNegative = 0.002

    @model_validator(mode="after")
    def _some_criterion(self) -> FractureConfig:
        limits = (self.plastic_strain_limit, self.max_force)
        if all(lim is None or all(x is None for x in lim) for lim in limits):
            raise ValueError(
                "needs a criterion: plastic_strain_limit or max_force with a value on some DOF"
            )
        return self

    @property
    def plastic_limit_array(self) -> Array | None:
        """(6,) with inf where null, or None."""
        return None if self.plastic_strain_limit is None else _per_dof(self.plastic_strain_limit)

    @property
    def max_force_array(self) -> Array | None:
        return None if self.max_force is None else _per_dof(self.max_force)


class SpecimenConfig(_Model):
    """The whole specimen file."""

    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    material: str = ""
    geometry: GeometryInfo = GeometryInfo()
    stiffness: tuple[float, ...] | tuple[tuple[float, ...], ...]
    damping_s: NonNegative = 2e-5
    schedule: tuple[ScheduleEntry, ...] = ()
    plastic: PlasticConfig | None = None
    fracture: FractureConfig | None = None
    fatigue: FatigueConfig | None = None  # None: no fatigue law (the specimen is unchanged)

    @field_validator("stiffness", mode="before")
    @classmethod
    def _is_a_list(cls, v: Any) -> Any:
        if not isinstance(v, list | tuple):
            raise ValueError(f"6 numbers [kx, ky, kz, krx, kry, krz] or a 6×6 matrix, got {v!r}")
        return v

    @field_validator("stiffness")
    @classmethod
    def _check_stiffness(
        cls, v: tuple[float, ...] | tuple[tuple[float, ...], ...]
    ) -> tuple[float, ...] | tuple[tuple[float, ...], ...]:
        try:
            k = np.array(v, dtype=np.float64)
        except ValueError:
            k = np.empty((0, 0))  # ragged rows
        if k.ndim == 1:
            if k.shape != (N_DOF,):
                raise ValueError(
                    f"6 numbers [kx, ky, kz, krx, kry, krz] or a 6×6 matrix, got {k.size} numbers"
                )
            bad = [f"{DOF_NAMES[i]}={x:g}" for i, x in enumerate(k) if not x > 0]
            if bad:
                raise ValueError(f"diagonal stiffnesses must be > 0: {', '.join(bad)}")
        elif k.shape == (N_DOF, N_DOF):
            check_stiffness_matrix(k)
        else:
            rows = [len(r) for r in v if isinstance(r, tuple)]
            raise ValueError(f"a coupled stiffness must be 6 rows of 6 numbers, got rows {rows}")
        return v

    @field_validator("schedule")
    @classmethod
    def _in_time_order(cls, v: tuple[ScheduleEntry, ...]) -> tuple[ScheduleEntry, ...]:
        for i in range(1, len(v)):
            if v[i].start_s < v[i - 1].end_s:
                raise ValueError(
                    f"entry {i} starts at {v[i].start_s} s before entry {i - 1} ends at "
                    f"{v[i - 1].end_s} s: entries must be in time order and must not overlap"
                )
        return v

    @field_validator("plastic")
    @classmethod
    def _diagonal_only(cls, v: PlasticConfig | None, info: ValidationInfo) -> PlasticConfig | None:
        stiffness = info.data.get("stiffness")
        if v is None or stiffness is None:
            return v
        k = _matrix(stiffness)
        off = k - np.diag(np.diag(k))
        if np.any(off != 0.0):
            i, j = np.unravel_index(int(np.argmax(np.abs(off))), off.shape)
            raise ValueError(
                "per-DOF plasticity needs a diagonal stiffness, but `stiffness` is a coupled 6×6 "
                f"matrix (K[{i}][{j}]={k[i, j]:.6g}); give 6 numbers or remove `plastic`"
            )
        return v

    @field_validator("fracture")
    @classmethod
    def _limits_need_yield(
        cls, v: FractureConfig | None, info: ValidationInfo
    ) -> FractureConfig | None:
        if v is None or v.plastic_strain_limit is None:
            return v
        if "plastic" not in info.data:
            return v  # plastic failed its own validation; that error is already reported
        plastic: PlasticConfig | None = info.data.get("plastic")
        if plastic is None:
            raise ValueError("plastic_strain_limit needs a `plastic` section (nothing can yield)")
        for i, (lim, fy) in enumerate(zip(v.plastic_strain_limit, plastic.yield_, strict=True)):
            if lim is not None and fy is None:
                raise ValueError(
                    f"plastic_strain_limit on {DOF_NAMES[i]} but plastic.yield on {DOF_NAMES[i]} "
                    "is null: that DOF never deforms plastically"
                )
        return v

    @model_validator(mode="after")
    def _fatigue_fits(self) -> SpecimenConfig:
        """A fatigue law needs a diagonal stiffness, no bilinear plasticity, the gauge length and
        diameter, and the file's stiffness on the axis equal to E·A/L."""
        f = self.fatigue
        if f is None:
            return self
        if self.plastic is not None:
            raise ValueError("`fatigue` and `plastic` exclude each other: remove one")
        if self.is_coupled:
            raise ValueError("a fatigue specimen needs a diagonal stiffness (6 numbers)")
        if self.fracture is not None and self.fracture.plastic_strain_limit is not None:
            raise ValueError("a fatigue specimen breaks by damage: remove plastic_strain_limit")
        g = self.geometry
        if g.gauge_length_m is None or g.diameter_m is None:
            raise ValueError("`fatigue` needs geometry.gauge_length_m and geometry.diameter_m")
        e = f.material.youngs_modulus_pa
        k_axis = float(np.diag(self.stiffness_matrix)[f.axis_index])
        k_material = e * np.pi * g.diameter_m**2 / 4.0 / g.gauge_length_m
        if abs(k_axis - k_material) > f.stiffness_rtol * k_material:
            raise ValueError(
                f"stiffness on {f.axis} is {k_axis:.6g} N/m but E·A/L = {k_material:.6g} N/m "
                f"(E={e:.4g} Pa, d={g.diameter_m:g} m, L={g.gauge_length_m:g} m); make them "
                f"agree within {f.stiffness_rtol:.0%}"
            )
        return self

    @property
    def stiffness_matrix(self) -> Array:
        """K0 as a (6, 6) array (a fresh copy)."""
        return _matrix(self.stiffness)

    @property
    def is_coupled(self) -> bool:
        k = self.stiffness_matrix
        return bool(np.any(k - np.diag(np.diag(k)) != 0.0))


def _matrix(stiffness: Any) -> Array:
    k = np.array(stiffness, dtype=np.float64)
    return np.diag(k) if k.ndim == 1 else k
