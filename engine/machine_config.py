"""The machine file: geometry, inertia, actuators, sensors and rates, validated by pydantic.

Table 1 of the paper gives only the joint circles and layout angles; every other number in the
default file (``engine/data/machine-default.yaml``) is an engineering assumption and says so.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .config_files import load_config, validate_config

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class GeometryConfig(_Model):
    """Joint layout (paper Table 1) and home pose."""

    platform_radius_m: Positive = 0.125
    base_radius_m: Positive = 0.425
    platform_layout_angle_deg: Annotated[float, Field(gt=0, lt=120)] = 22.0
    base_layout_angle_deg: Annotated[float, Field(gt=0, lt=120)] = 40.0
    home_height_m: Positive = 0.40
    spherical_cone_max_deg: Annotated[float, Field(gt=0, lt=90)] = 30.0
    hooke_cone_max_deg: Annotated[float, Field(gt=0, lt=90)] = 40.0


class InertiaConfig(_Model):
    """Moving platform (with grip) and the legs' moving parts."""

    platform_mass_kg: Positive = 45.0
    platform_com_m: tuple[float, float, float] = (0.0, 0.0, 0.03)
    platform_inertia_kg_m2: tuple[Positive, Positive, Positive] = (0.45, 0.45, 0.80)
    leg_upper_mass_kg: NonNegative = 3.0
    leg_upper_com_from_platform_joint_m: NonNegative = 0.12
    leg_lower_mass_kg: NonNegative = 9.0
    leg_lower_com_from_base_joint_m: NonNegative = 0.15


class ActuatorConfig(_Model):
    """Ball-screw actuator and its servo drive (position loop with velocity feed-forward)."""

    screw_lead_m: Positive = 0.010
    motor_inertia_kg_m2: Positive = 5.0e-4
    force_limit_n: Positive = 30e3
    velocity_limit_m_s: Positive = 0.25
    stroke_m: Positive = 0.120
    servo_bandwidth_hz: Positive = 60.0
    servo_damping: Positive = 0.8
    viscous_friction_n_s_m: NonNegative = 2.0e3
    setpoint_interpolation: Literal["hold", "linear"] = "linear"

    @property
    def reflected_mass_kg(self) -> float:
        """Motor inertia seen at the screw nut: J_m (2π/lead)²."""
        return self.motor_inertia_kg_m2 * (2 * math.pi / self.screw_lead_m) ** 2


class StiffnessConfig(_Model):
    """Leg structure and load cell in series between screw nut and platform joint."""

    leg_stiffness_n_m: Positive = 3.0e8
    load_cell_stiffness_n_m: Positive = 2.0e9
    leg_damping_n_s_m: NonNegative = 2.0e4

    @property
    def series_stiffness_n_m(self) -> float:
        """k_leg and k_cell in series: what the platform feels per leg."""
        return 1.0 / (1.0 / self.leg_stiffness_n_m + 1.0 / self.load_cell_stiffness_n_m)


class SensorConfig(_Model):
    """Leg load cells and motor encoders."""

    load_cell_range_n: Positive = 50e3
    load_cell_noise_n: NonNegative = 3.0
    load_cell_offset_max_n: NonNegative = 20.0
    load_cell_bits: Annotated[int, Field(ge=8, le=32)] = 20
    encoder_counts_per_rev: Annotated[int, Field(ge=16)] = 2**20

    @property
    def load_cell_quantum_n(self) -> float:
        return 2 * self.load_cell_range_n / 2**self.load_cell_bits


class RatesConfig(_Model):
    """Control rate and plant integration."""

    control_rate_hz: Annotated[float, Field(gt=0, le=20_000)] = 1000.0
    plant_substeps: Annotated[int, Field(ge=1, le=64)] = 8


class MachineConfig(_Model):
    """The whole machine file."""

    name: str = "hexatest-sim-1"
    description: str = ""
    geometry: GeometryConfig = GeometryConfig()
    inertia: InertiaConfig = InertiaConfig()
    actuator: ActuatorConfig = ActuatorConfig()
    stiffness: StiffnessConfig = StiffnessConfig()
    sensors: SensorConfig = SensorConfig()
    rates: RatesConfig = RatesConfig()
    assumptions: list[str] = Field(default_factory=list)

    @model_validator(mode="after")
    def _servo_below_nyquist(self) -> MachineConfig:
        if self.actuator.servo_bandwidth_hz >= self.rates.control_rate_hz / 2:
            raise ValueError(
                f"actuator.servo_bandwidth_hz={self.actuator.servo_bandwidth_hz} must be below "
                f"half the control rate ({self.rates.control_rate_hz / 2} Hz)"
            )
        return self

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rates.control_rate_hz

    def resolved_plant(self, substeps: int = 8) -> MachineConfig:
        """This machine with its plant resolved (docs/step-halving.md): ``substeps`` plant
        substeps a tick, the drives interpolating their set-points linearly (CiA 402 CSP). The
        estimator's ``auto`` timing then takes the oversampled cells (engine.build.state_timing).
        The default machine file's plant is this one at 8 substeps (since session 15).
        """
        return self._with_plant(substeps, "linear")

    def one_substep_plant(self) -> MachineConfig:
        """This machine with the coarse plant that was the default before session 15: one
        implicit-Euler step a tick, the set-points held. It damps the 300-700 Hz leg modes
        numerically and does not converge in the step (docs/step-halving.md); kept for
        comparison, and as the cheaper plant where speed matters more than convergence."""
        return self._with_plant(1, "hold")

    def _with_plant(self, substeps: int, interpolation: str) -> MachineConfig:
        actuator = self.actuator.model_copy(update={"setpoint_interpolation": interpolation})
        rates = self.rates.model_copy(update={"plant_substeps": substeps})
        return self.model_copy(update={"actuator": actuator, "rates": rates})


def machine_from_dict(data: dict[str, Any], source: str = "<dict>") -> MachineConfig:
    """Validate a parsed machine file; raises ConfigError naming the field."""
    return validate_config(MachineConfig, data, source, "machine file")


def load_machine(path: str | Path | None = None) -> MachineConfig:
    """Load a machine file, or the default one shipped with the package when ``path`` is None."""
    return load_config(MachineConfig, path, "machine-default.yaml", "machine file")
