"""The unloading stiffness of a cycled specimen: the chord of each elastic unloading branch.

The paper's RLS (:class:`~engine.stiffness.DiagonalStiffnessEstimator`) tracks the specimen's
tangent. On a specimen that yields in every cycle the tangent jumps at each reversal, from the
plastic branch (on the 4340 bar of the fatigue profiles ~20× softer than elastic) back to the
elastic unloading: no forgetting factor follows that, and the adaptive law, which scales its gain
and its feed-forward δ* = K̂⁻¹ F_d by the estimate, chatters with it (tests/engine/
test_fatigue_closed_loop.py: a 43 % residual on a 5 Hz sine where the fixed PID has 6 %).

What a fatigue test watches instead is the unloading (elastic) stiffness: it stays put while the
loop is stable and falls as a crack grows, which is when the loop gain has to rise. This
estimator measures it once per half cycle, per DOF, as testing standards measure a chord
modulus:

1. a reversal of F_i is confirmed once F_i has come back from its extreme by the hysteresis
   h_i = max(floor_i, ``hysteresis`` · running peak |F_i|); the extreme (F_r, δ_r) is the
   reversal point;
2. when F_i has then moved ``fraction`` of the last half cycle's range from F_r, still on the
   elastic part of the unloading branch (a Masing branch stays elastic for twice the yield
   range), the chord k = (F − F_r)/(δ − δ_r) is one sample;
3. the estimate is the first sample, then the running mean of the samples with weight ½ (the
   tension and compression branches of the last cycle, exponentially), clamped to
   [k0 / bound, k0 · bound]; a sample above 1.25× the estimate is not taken (a break: the
   force falls and δ barely moves; an elastic stiffness does not rise).

A DOF that does not cycle (a range below 4 h; h is at least 1 kN or 20 N·m) never gets a
sample: :attr:`measured` stays False there and the caller keeps its other estimate. One compiled
call per tick.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from ..units import N_DOF
from .common import (
    DEFAULT_BOUND_RATIO,
    DEFAULT_PEAK_DECAY,
    SHAPE,
    positive6,
)

Array = NDArray[np.float64]

# Rows of the state: the direction of the branch (+1 rising, −1 falling, 0 before the first
# load), its running extreme (F, δ), the last reversal point (F, δ), the last half cycle's range,
# the running peak |F|, whether a chord is still to be taken on this branch, the estimate and
# whether it has a sample yet (0/1).
DIR, EXT_F, EXT_D, REV_F, REV_D, RANGE, PEAK, PENDING, STIFFNESS, MEASURED = range(10)
N_ROWS = 10
# Rows of the constants: the hysteresis floor and the clamp.
FLOOR, K_LO, K_HI = range(3)

DEFAULT_FRACTION = 0.25  # of the last half cycle's range: the chord's end on the branch
# A specimen's elastic stiffness does not rise: a chord above this multiple of the estimate is a
# break (the force falls with nothing elastic to unload, δ barely moves), not an unloading.
MAX_RISE = 1.25
DEFAULT_HYSTERESIS = 0.05  # of the running peak |F|: a reversal is confirmed this far back
# The hysteresis's floor, N and N·m: 20× the RLS's information floor (~300 σ of the wrench
# estimate's noise), so that a DOF commanded to zero, which carries noise and the small
# following errors of the others, never looks cycled (a branch must span 4 floors).
DEFAULT_UNLOADING_FLOOR = (1e3, 1e3, 1e3, 20.0, 20.0, 20.0)


@njit(cache=True)
def _unloading_step(  # noqa: PLR0917 - numba kernels take positional arguments
    force: Array,
    deformation: Array,
    state: Array,
    const: Array,
    fraction: float,
    hysteresis: float,
    peak_decay: float,
) -> None:
    """One tick of the per-DOF reversal detector and chord (see the module notes), in place."""
    for i in range(force.shape[0]):
        f, d = force[i], deformation[i]
        if not (np.isfinite(f) and np.isfinite(d)):
            continue
        peak = max(state[PEAK, i] * peak_decay, abs(f))
        state[PEAK, i] = peak
        h = max(const[FLOOR, i], hysteresis * peak)
        direction = state[DIR, i]
        if direction == 0.0:  # before the first load: wait for |F| to leave the floor
            if abs(f) > abs(state[EXT_F, i]):
                state[EXT_F, i], state[EXT_D, i] = f, d
            if abs(f) > h:
                state[DIR, i] = 1.0 if f > 0.0 else -1.0
            continue
        if (direction > 0.0 and f > state[EXT_F, i]) or (direction < 0.0 and f < state[EXT_F, i]):
            state[EXT_F, i], state[EXT_D, i] = f, d  # still on the branch: a new extreme
        elif abs(f - state[EXT_F, i]) > h:  # reversed at the extreme
            if state[PENDING, i] >= 0.0:  # a reversal before: the half cycle's range
                state[RANGE, i] = abs(state[EXT_F, i] - state[REV_F, i])
            else:  # the first one: the first loading's range, from zero
                state[RANGE, i] = abs(state[EXT_F, i])
            state[REV_F, i], state[REV_D, i] = state[EXT_F, i], state[EXT_D, i]
            state[EXT_F, i], state[EXT_D, i] = f, d
            state[DIR, i] = -direction
            state[PENDING, i] = 1.0
        if state[PENDING, i] == 1.0 and state[RANGE, i] > 4.0 * h:
            df, dd = f - state[REV_F, i], d - state[REV_D, i]
            if abs(df) >= fraction * state[RANGE, i]:
                state[PENDING, i] = 0.0
                if df * dd > 0.0:  # a stiffness: force and deformation move together
                    k = min(max(df / dd, const[K_LO, i]), const[K_HI, i])
                    if state[MEASURED, i] == 0.0:
                        state[STIFFNESS, i] = k
                        state[MEASURED, i] = 1.0
                    elif k <= MAX_RISE * state[STIFFNESS, i]:  # else a break, not an unloading
                        state[STIFFNESS, i] += 0.5 * (k - state[STIFFNESS, i])


class UnloadingStiffness:
    """Per DOF, the chord stiffness of each elastic unloading branch (module notes).

    Args:
        initial_stiffness: nominal stiffness (6,) in N/m and N·m/rad: the estimate before a
            sample, and the centre of the clamp.
        min_force: the hysteresis floor (6,) or scalar, N and N·m.
        fraction: the chord's length, a fraction of the last half cycle's range (0 < f < 1).
        hysteresis: a reversal is confirmed this fraction of the running peak back (0 < h < 1).
        peak_decay: per-sample decay of the running peak |F_i|.
        bound_ratio: the estimate is clamped to [k0 / bound_ratio, k0 · bound_ratio].

    Raises:
        ConfigError: a parameter out of range.
    """

    def __init__(
        self,
        initial_stiffness: ArrayLike,
        *,
        min_force: ArrayLike = DEFAULT_UNLOADING_FLOOR,
        fraction: float = DEFAULT_FRACTION,
        hysteresis: float = DEFAULT_HYSTERESIS,
        peak_decay: float = DEFAULT_PEAK_DECAY,
        bound_ratio: float = DEFAULT_BOUND_RATIO,
    ) -> None:
        self._k0 = positive6(initial_stiffness, "initial_stiffness")
        if not 0.0 < fraction < 1.0:
            raise ConfigError(f"fraction must be in (0, 1), got {fraction}")
        if not 0.0 < hysteresis < 1.0:
            raise ConfigError(f"hysteresis must be in (0, 1), got {hysteresis}")
        if not 0.0 < peak_decay <= 1.0:
            raise ConfigError(f"peak_decay must be in (0, 1], got {peak_decay}")
        if bound_ratio <= 1.0:
            raise ConfigError(f"bound_ratio must exceed 1, got {bound_ratio}")
        self._fraction, self._hysteresis, self._peak_decay = fraction, hysteresis, peak_decay
        self._const = np.empty((3, N_DOF))
        self._const[FLOOR] = positive6(min_force, "min_force")
        self._const[K_LO] = self._k0 / bound_ratio
        self._const[K_HI] = self._k0 * bound_ratio
        self._state = np.zeros((N_ROWS, N_DOF))
        self.reset()

    def reset(self) -> None:
        """Back to the nominal stiffness, no reversal seen."""
        self._state[:] = 0.0
        self._state[PENDING] = -1.0  # no reversal yet
        self._state[STIFFNESS] = self._k0

    def update(self, force: Array, deformation: Array) -> None:
        """One tick with the wrench F_e (6,) and the deformation δ (6,)."""
        if force.shape != SHAPE or deformation.shape != SHAPE:
            raise ValueError(
                f"force and deformation must have shape (6,), got {force.shape}, "
                f"{deformation.shape}"
            )
        _unloading_step(
            force, deformation, self._state, self._const, self._fraction, self._hysteresis,
            self._peak_decay,
        )  # fmt: skip

    @property
    def stiffness(self) -> Array:
        """The unloading stiffness (6,), N/m and N·m/rad (nominal where not measured)."""
        return self._state[STIFFNESS].copy()

    @property
    def measured(self) -> NDArray[np.bool_]:
        """Which DOFs have had a chord (their estimate is measured, not nominal)."""
        return self._state[MEASURED] != 0.0
