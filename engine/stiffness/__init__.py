"""Online estimation of the specimen's stiffness from wrench and deformation (section 3.2).

The paper estimates, per DOF, the compliance θ_i in δ_i = θ_i F_ei + e_i (eq. 13) by
forgetting-factor recursive least squares (eqs. 14–16). Compliance rather than stiffness is the
parameter because the deformation δ (from the state estimator) is much noisier than the wrench
F_e, and least squares assumes the noise is on the left-hand side.

Two estimators, both pure numpy with preallocated buffers, called once per control tick:

* :class:`DiagonalStiffnessEstimator` — the paper's six scalar estimators, vectorised, on
  same-tick samples, with an information gate (Clarke & Hinton: freeze an estimator when its
  signal carries no information), information-weighted forgetting, a change detector that shortens
  the memory when the specimen changes, a covariance bound, a positive compliance clamp and an
  optional affine (slope + offset) model.
* :class:`CoupledStiffnessEstimator` — the full 6×6 compliance by multivariate RLS with a shared
  covariance and directional forgetting, for specimens whose axes couple.

Units are SI (:mod:`engine.units`): forces in N, moments in N·m, deformation in m and rad,
compliance in m/N or rad/(N·m), stiffness in N/m or N·m/rad.
"""

from .common import (
    DEFAULT_BOUND_RATIO,
    DEFAULT_CHANGE_FORGETTING,
    DEFAULT_CHANGE_THRESHOLD,
    DEFAULT_MIN_FORCE,
    DEFAULT_MIN_FORCE_RATIO,
    DEFAULT_PEAK_DECAY,
)
from .coupled import CoupledStiffnessEstimator
from .diagonal import DiagonalStiffnessEstimator

__all__ = [
    "DEFAULT_BOUND_RATIO",
    "DEFAULT_CHANGE_FORGETTING",
    "DEFAULT_CHANGE_THRESHOLD",
    "DEFAULT_MIN_FORCE",
    "DEFAULT_MIN_FORCE_RATIO",
    "DEFAULT_PEAK_DECAY",
    "CoupledStiffnessEstimator",
    "DiagonalStiffnessEstimator",
]
