"""The specimen interface the plant integrator uses, and the machinery every specimen shares.

Sign convention (paper eq. (6)): δ is the platform pose displacement from the unloaded pose,
``[Δx, Δy, Δz, Δrx, Δry, Δrz]`` (m, rad), and F_e is the wrench the platform exerts on the
specimen, ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N·m) about P in base axes. The specimen's reaction on
the platform is −F_e. Positive δz / Fz is tension.

Every specimen's response is ``F_e = m(t)·F_eff(δ) + D(t)·δ̇`` with ``m(t) = s(t)·g(t)``: s is the
stiffness schedule, g the fracture multiplier (1 until a crack starts, then a linear ramp down to
``residual_factor`` over ``duration_s``) and ``D(t) = β·m(t)·K0`` stiffness-proportional damping
on the elastic stiffness K0. Scaling the whole response, not only K, is the continuum-damage
reading (σ = (1 − D)·σ_eff): it reduces to F = K(t)·δ for a linear specimen.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..units import DOF_NAMES
from .schedule import StiffnessSchedule

Array = NDArray[np.float64]
ArrayIn = NDArray[np.floating[Any]]  # accepted inputs (any float dtype; float64 is fastest)


@runtime_checkable
class Specimen(Protocol):
    """What the plant integrator calls each tick: ``evaluate`` (any number of times), ``commit``."""

    def evaluate(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> tuple[Array, Array]:
        """Wrench F_e (6,) for a trial state (no side effects) and its tangent dF_e/dδ (6, 6)."""
        ...

    def damping(self, t: float) -> Array:
        """(6, 6) damping matrix D; F_e includes D·δ̇."""
        ...

    def commit(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> None:
        """Accept the step: update plastic state, damage, fracture."""
        ...

    def true_stiffness(self, t: float) -> Array:
        """(6, 6) current true tangent stiffness (the simulator's 'truth')."""
        ...

    @property
    def broken(self) -> bool: ...

    @property
    def events(self) -> list[str]: ...

    def pop_events(self) -> list[str]: ...

    def reset(self) -> None: ...


@dataclass(frozen=True, slots=True)
class FractureCriterion:
    """When the section cracks, and how fast the stiffness falls afterwards.

    Attributes:
        plastic_limit: (6,) accumulated plastic deformation (m, rad) per DOF; ``inf`` = no limit.
        max_force: (6,) |F| per DOF (N, N·m) on the rate-independent part m(t)·F_eff;
            ``inf`` = no limit.
        residual_factor: stiffness multiplier once broken (0 < r < 1).
        duration_s: time over which the multiplier ramps from 1 to ``residual_factor``.
    """

    plastic_limit: Array | None = None
    max_force: Array | None = None
    residual_factor: float = 1e-4
    duration_s: float = 0.002


_NO_SCHEDULE = (-math.inf, math.inf, 1.0)  # s(t) = 1 everywhere


def _frozen(a: Array) -> Array:
    a.setflags(write=False)
    return a


class SpecimenBase(ABC):
    """Schedule, fracture multiplier, damping, events; subclasses supply the elastic law."""

    # stiffness_factor's last (t, fracture time, m), and the flat stretch [a, b) of the schedule
    # its last search found with its value; class defaults for checkpoints from before
    _m_memo: tuple[float, float | None, float] | None = None
    _flat_span: tuple[float, float, float] | None = None

    def __init__(
        self,
        k0: Array,
        *,
        damping_s: float,
        schedule: StiffnessSchedule | None,
        fracture: FractureCriterion | None,
    ) -> None:
        if damping_s < 0:
            raise ValueError(f"damping_s={damping_s} must be >= 0")
        self._k0 = _frozen(np.array(k0, dtype=np.float64))
        self._beta = float(damping_s)
        self._schedule = schedule if schedule else None
        self._fracture = fracture
        self._t_fracture: float | None = None
        self._events: list[str] = []
        self._m_cached = 1.0
        self._k_cached = self._k0
        self._d_cached = _frozen(self._beta * self._k0)

    # -- the time-dependent multiplier -------------------------------------------------------

    def stiffness_factor(self, t: float) -> float:
        """m(t) = s(t)·g(t): schedule times fracture multiplier (1 for a pristine specimen).

        The schedule is a Python search, and a tick asks for m two to four times. Before any
        fracture, a t inside the flat stretch the last search found
        (:meth:`StiffnessSchedule.flat_span`; the whole of a test without a schedule) takes its
        value; otherwise the last value is kept with its time and fracture time (the same
        instant asked again)."""
        if self._t_fracture is None:
            span = self._flat_span
            if span is not None and span[0] <= t < span[1]:
                return span[2]
        memo = self._m_memo
        if memo is not None and memo[0] == t and memo[1] == self._t_fracture:
            return memo[2]
        schedule = self._schedule
        m = 1.0 if schedule is None else schedule.factor(t)
        if self._t_fracture is not None and self._fracture is not None:
            m *= _crack_multiplier(t - self._t_fracture, self._fracture)
        else:  # s(t) alone: remember the flat stretch t is in, if it is in one
            self._flat_span = _NO_SCHEDULE if schedule is None else schedule.flat_span(t)
        self._m_memo = (t, self._t_fracture, m)
        return m

    def _flat_schedule(self, start: float, end: float) -> float | None:
        """s on [start, end] if the schedule is flat there and the specimen has not fractured
        (from the stretch :meth:`stiffness_factor` last found), else None: ask point by point.
        The schedule's part of m only: a subclass with its own multiplier applies it."""
        span = self._flat_span
        if self._t_fracture is None and span is not None and span[0] <= start and end < span[1]:
            return span[2]
        return None

    def _scaled(self, m: float) -> tuple[Array, Array]:
        """(m·K0, β·m·K0), read-only and cached on m (recomputed only while m changes)."""
        if m != self._m_cached:
            self._m_cached = m
            self._k_cached = _frozen(m * self._k0)
            self._d_cached = _frozen(self._beta * self._k_cached)
        return self._k_cached, self._d_cached

    def scaled_stiffness(self, m: float) -> Array:
        """m·K0 (read-only, cached): the stiffness at a factor already known, e.g. from
        :meth:`stiffness_factor` (for a linear specimen, ``true_stiffness(t)`` at m = m(t))."""
        return self._scaled(m)[0]

    def damping(self, t: float) -> Array:
        """(6, 6) D(t) = β·m(t)·K0 (read-only; copy before modifying)."""
        return self._scaled(self.stiffness_factor(t))[1]

    @property
    def elastic_stiffness(self) -> Array:
        """(6, 6) K0, the undamaged elastic stiffness (read-only)."""
        return self._k0

    # -- fracture and events -----------------------------------------------------------------

    def _check_max_force(self, t: float, force: Array) -> None:
        """Crack the section if |F| (spring part, no damping) exceeds ``max_force`` on any DOF."""
        limit = None if self._fracture is None else self._fracture.max_force
        if limit is None or self._t_fracture is not None:
            return
        over = np.abs(force) > limit
        if over.any():
            i = int(np.argmax(over))
            self._crack(t, f"|F| on {_dof(i)} {abs(force[i]):.6g} > max_force {limit[i]:.6g}")

    def _crack(self, t: float, reason: str) -> None:
        self._t_fracture = t
        self._events.append(f"fracture at t={t:.6f} s ({reason})")

    @property
    def broken(self) -> bool:
        """True from the tick the fracture criterion was met (the stiffness then ramps down)."""
        return self._t_fracture is not None

    @property
    def fracture_time_s(self) -> float | None:
        return self._t_fracture

    @property
    def events(self) -> list[str]:
        """Pending events (a copy); :meth:`pop_events` drains them."""
        return list(self._events)

    def pop_events(self) -> list[str]:
        out, self._events = self._events, []
        return out

    def reset(self) -> None:
        """Back to the virgin, unbroken specimen with no pending events."""
        self._t_fracture = None
        self._events = []
        self._reset_state()

    def _reset_state(self) -> None:  # noqa: B027 - optional hook, the linear specimen has no state
        """Subclasses with internal state (plasticity) clear it here."""

    @abstractmethod
    def evaluate(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> tuple[Array, Array]: ...

    @abstractmethod
    def commit(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> None: ...

    @abstractmethod
    def true_stiffness(self, t: float) -> Array: ...


def _crack_multiplier(since_s: float, fracture: FractureCriterion) -> float:
    """g: linear ramp from 1 to ``residual_factor`` over ``duration_s`` after the crack starts."""
    r = fracture.residual_factor
    if fracture.duration_s <= 0.0:
        return r
    u = since_s / fracture.duration_s
    return 1.0 if u <= 0.0 else r if u >= 1.0 else 1.0 - (1.0 - r) * u


def _dof(i: int) -> str:
    return DOF_NAMES[i]
