"""The controller's settings: which controller, its gains, the nominal specimen and the
stiffness estimator's settings. Small on purpose: a profile carries them (its recommended
controller, :class:`engine.profile.Profile`) without importing the machine's builder."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from .control import PidGains
from .stiffness.common import DEFAULT_CHANGE_FORGETTING, DEFAULT_PEAK_DECAY, DETECTOR_DECAY
from .stiffness.unloading import DEFAULT_FRACTION

ControllerKind = Literal["pid", "adaptive"]

# The paper's specimen (section 5.1), on which the PID gains are tuned once for both controllers.
PAPER_STIFFNESS = (2.0e8, 2.0e8, 2.0e8, 2.0e4, 2.0e4, 2.0e4)


class EstimatorSettings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    forgetting: float = Field(0.98, gt=0.5, le=1.0, description="RLS forgetting factor λ")
    affine: bool = Field(False, description="estimate an offset too (tangent compliance)")
    adaptation: Literal["rls", "unloading"] = Field(
        "rls",
        description="what the adaptive law follows: 'rls', the RLS's stiffness (the paper's); "
        "'unloading', on every cycled DOF the chord stiffness of its elastic unloading branches, "
        "once per half cycle (engine.stiffness.unloading): for specimens that yield in every "
        "cycle (LCF, the first cycles of HCF), where the RLS's tangent jumps at each reversal",
    )
    unloading_fraction: float = Field(
        DEFAULT_FRACTION,
        gt=0.0,
        lt=1.0,
        description="with adaptation 'unloading': the chord's length, a fraction of the last "
        "half cycle's force range from the reversal",
    )
    # The RLS's other per-sample constants (engine.stiffness.common); settings_for_rate carries
    # them to another rate with their time constants, as λ.
    change_forgetting: float = Field(
        DEFAULT_CHANGE_FORGETTING, gt=0.0, le=1.0, description="λ while a change is detected"
    )
    detector_decay: float = Field(
        DETECTOR_DECAY, gt=0.0, lt=1.0, description="per-sample decay of the change detector"
    )
    peak_decay: float = Field(
        DEFAULT_PEAK_DECAY, gt=0.0, le=1.0, description="per-sample decay of the gate's peak |F|"
    )
    state_timing: Literal["auto", "present", "previous"] = Field(
        "auto",
        description="'previous' evaluates eq. (4) and the whole state at the previous tick "
        "(central difference; see engine.estimator and docs/step-halving.md); 'auto' takes it "
        "where the machine oversamples its load cells (the simulator with plant substeps) or "
        "its amplifiers filter them (the CAN drives' filtered layout), else 'present'",
    )
    oversampled_cells: bool = Field(
        True,
        description="with state_timing 'previous': where the machine oversamples its load cells "
        "(the simulator with plant substeps) or its amplifiers filter them (the CAN drives' "
        "filtered layout), the strut law and eq. (4) use every sample",
    )


class ControllerSettings(BaseModel):
    """Which controller, its gains, and the nominal specimen both start from."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: ControllerKind = "adaptive"
    gains: PidGains = PidGains()
    nominal_stiffness: tuple[float, float, float, float, float, float] = PAPER_STIFFNESS
    estimator: EstimatorSettings = EstimatorSettings()
