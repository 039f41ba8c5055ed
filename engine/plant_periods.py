"""The plant's compiled periods: a control period's substeps in one kernel call.

:class:`engine.plant.Plant` integrates a period substep by substep in Python
(:meth:`~engine.plant.Plant._substep`). For the specimens whose law is compiled the same
arithmetic runs in one call, chosen by :meth:`~engine.plant.Plant._compiled_period`:

- :func:`linear_period`: a linear specimen without a max-force criterion
  (:func:`engine.kernels_plant.linear_substeps`);
- :func:`fatigue_period`: a fatigue specimen
  (:func:`engine.kernels_plant_fatigue.fatigue_substeps`), one call, or one more after each
  reversal the specimen books, whose damage reaches the next substep exactly as in Python.

Both advance copies of the plant's state (:meth:`~engine.plant.Plant.period_work`: snapshots
already handed out stay as they were; the legs' IK, which nothing outside keeps, in place) and
hand the end state back
(:meth:`~engine.plant.Plant.finish_period`). Tests run them against the Python substeps bit for
bit (tests/engine/test_plant_compiled.py, test_plant_fatigue_compiled.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

import numpy as np
from numpy.typing import NDArray

from . import kernels_plant as kp
from . import kernels_plant_fatigue as kpf
from .fatigue.specimen import FatigueSpecimen
from .specimens import LinearSpecimen

if TYPE_CHECKING:
    from .plant import Plant

Array = NDArray[np.float64]

# The state a compiled period advances in place, in the kernels' argument order: q, qd, motor
# force, saturated, at end stop, p, R, twist, leg lengths, units, arms, Jacobian, leg forces. A
# plain tuple (a NamedTuple's construction cost ~0.5 µs a period): Plant.finish_period unpacks it.
PeriodWork = tuple[
    Array, Array, Array, NDArray[np.bool_], NDArray[np.bool_], Array, Array, Array, Array,
    Array, Array, Array, Array,
]  # fmt: skip
TWIST: Final = 7  # PeriodWork's index of the twist


def linear_period(
    plant: Plant,
    start: tuple[Array, Array],
    end: tuple[Array, Array],
    *,
    ramp: bool,
) -> None:
    """The period's substeps in one compiled call (a linear specimen; see
    :meth:`engine.plant.Plant.advance`): the drives' set-point ramps from ``start`` to ``end``
    (the last command and this one), or holds ``end`` if ``ramp`` is False. The kernel takes
    M(θ) and C θ̇ + G at the period's start itself (``PlatformDynamics.terms``)."""
    spec = plant.specimen
    assert isinstance(spec, LinearSpecimen)
    n, h = plant.substeps, plant.h_s
    t0 = plant.test_time_s
    factors = spec.stiffness_factors(t0, h, n)
    delta = plant.present_deformation()
    act = plant.actuators
    w = plant.period_work()
    samples, f_end = np.empty((n, 6)), np.empty(6)
    t_end = plant.period_end()
    m_end = spec.stiffness_factor(t_end - plant.clock_origin_s)  # the end's evaluation
    ok = kp.linear_substeps(*(
        n, h, act.enabled, start[0], start[1], end[0], end[1], ramp, factors,
        *plant.linear_law(), *plant.period_constants(), *w, delta, samples, m_end, f_end,
        *plant.period_scratch(),
    ))  # fmt: skip
    if not ok:
        plant.abandon_period()
        raise np.linalg.LinAlgError("Singular matrix")
    # spec.commit is a no-op here (no max-force criterion armed: Plant._compiled_specimen),
    # and f_end is spec.evaluate(t, δ, θ̇) computed in the kernel; the tangent is m K0 (cached):
    # true_stiffness(test_time_s), m_end its factor
    plant.finish_period(
        w, t_end, samples, delta=delta, wrench=f_end, tangent=spec.scaled_stiffness(m_end)
    )


def fatigue_period(
    plant: Plant,
    start: tuple[Array, Array],
    end: tuple[Array, Array],
    *,
    ramp: bool,
) -> None:
    """The period's substeps for a fatigue specimen, compiled
    (:func:`engine.kernels_plant_fatigue.fatigue_substeps`, the arithmetic of
    :meth:`engine.plant.Plant._substep`): one call, or one more after each reversal the
    specimen books."""
    mass, bias = plant.dynamics.terms(plant.pose, plant.twist)  # once for the period
    spec = plant.specimen
    assert isinstance(spec, FatigueSpecimen)
    n, h = plant.substeps, plant.h_s
    present = plant.present_evaluation()
    if present is None:
        delta = plant.pose.displacement_from(plant.unloaded_pose)
        f_start, k_start = spec.evaluate(plant.test_time_s, delta, plant.twist)
    else:
        delta, f_start, k_start = present.delta.copy(), present.wrench, present.tangent
    m_start = spec.stiffness_factor(plant.test_time_s)
    t_end, times = plant.period_end(), plant.substep_test_times()
    act = plant.actuators
    w = plant.period_work()
    samples = np.empty((n, 6))
    f_end, k_end, m_end = np.empty(6), np.empty((6, 6)), np.empty(n)
    j = 0
    while True:
        gate = spec.prepare_substeps(n - j)
        kd, bk, beta, axis, area, length, ea_l, curve, masing = spec.axial_law()
        spec.stiffness_factors_at(times[j:], m_end[j:])  # the damage changes only at a reversal
        code, done = kpf.fatigue_substeps(*(
            j, n, h, plant.t, plant.clock_origin_s, act.enabled, start[0], start[1], end[0],
            end[1], ramp, mass, bias, kd, bk, beta, axis, area, length, ea_l, curve, masing,
            gate, m_end, m_start, f_start, k_start, *plant.period_constants(), *w, delta,
            samples, f_end, k_end, *plant.period_scratch(),
        ))  # fmt: skip
        if code == kpf.SINGULAR:
            plant.abandon_period()
            raise np.linalg.LinAlgError("Singular matrix")
        if code == kpf.FULL:
            plant.abandon_period()
            raise RuntimeError("the Masing memory was not made room for")
        spec.book_substeps(gate, times[done - 1] if code == kpf.REVERSAL else None)
        if code == kpf.DONE:
            break
        # a reversal was booked after substep done − 1: the end evaluation with its damage
        t_rev = times[done - 1]
        f_start, k_start = spec.evaluate(t_rev, delta, w[TWIST])
        m_start = spec.stiffness_factor(t_rev)
        if done == n:
            f_end, k_end = f_start, k_start
            break
        j = done
    plant.finish_period(w, t_end, samples, delta=delta, wrench=f_end, tangent=k_end)
