"""The simulated plant: platform rigid body on six compliant legs, with the specimen beneath it.

Per integration step h (the control period divided by ``plant_substeps``):

1. the drives move the nuts (:class:`engine.actuators.ActuatorBank`, exact for the linear servo);
2. the platform takes a linearly implicit Euler step of eq. (4),

       M (v⁺ − v)/h = J_lᵀ f⁺ − F_e⁺ − (C θ̇ + G),
       f⁺   = k_s (q⁺ − l(θ) − h J_l v⁺) + c_s (q̇⁺ − J_l v⁺),
       F_e⁺ = F_e(δ, θ̇) + h K_t v⁺ + D (v⁺ − θ̇),   (F_e includes the damping D θ̇)

   i.e. one 6×6 solve of (M/h + J_lᵀ(h k_s + c_s)J_l + h K_t + D) v⁺ = rhs, and one Newton
   correction with the same matrix for what linearising l(θ) left out (the step is second
   order in the leg lengths, but the stiff legs make that newtons; see
   :func:`engine.kernels_plant.implicit_step`): the sampled forces and motion then satisfy
   eq. (4) to ~0.02 N·m.

Why implicit: with legs of ~2.6e8 N/m and the paper's 2e8 N/m specimen the platform modes sit
near 1 kHz, so an explicit scheme at the 1 ms control period would blow up and one that resolves
the modes needs ~20 µs steps. These modes are far above the force loop's bandwidth and are coupled
quasi-statically; implicit Euler keeps them stable and the test-relevant response converged
(tests/engine/test_plant.py halves the step and compares).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import kernels_plant as kp
from . import kernels_plant_fatigue as kpf
from .actuators import ActuatorBank
from .dynamics import PlatformDynamics
from .fatigue.specimen import FatigueSpecimen
from .kinematics import Hexapod, LegState, Pose
from .linalg import solve
from .machine_config import MachineConfig
from .specimens import LinearSpecimen, Specimen

Array = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PlantTruth:
    """The simulator's ground truth at one instant (for checking results, never for control)."""

    t: float
    pose: Pose
    twist: Array
    deformation: Array
    wrench: Array  # F_e on the specimen
    leg_force_n: Array  # true force through each leg (what an ideal load cell reads)
    nut_position_m: Array
    nut_velocity_m_s: Array
    stiffness: Array  # (6, 6) true specimen tangent stiffness


class _Work(NamedTuple):
    """The state a compiled period advances in place, in the kernels' argument order."""

    q: Array
    qd: Array
    motor: Array
    saturated: NDArray[np.bool_]
    stop: NDArray[np.bool_]
    p: Array
    rotation: Array
    twist: Array
    lengths: Array
    units: Array
    arms: Array
    jac: Array
    leg_force: Array


class _Evaluated(NamedTuple):
    """The specimen evaluated at one plant state: ``evaluate`` has no side effects, so the
    result at the end of a substep is also the one the next substep starts from."""

    t: float
    pose: Pose
    twist: Array
    unloaded_pose: Pose
    delta: Array
    wrench: Array
    tangent: Array


class Plant:
    """Platform, legs, actuators and specimen integrated together.

    ``t`` is the plant's clock; the specimen sees the test's clock, ``t − clock_origin_s``: its
    schedule counts from the program's start (:meth:`start_test_clock`), not from before the tare.
    """

    clock_origin_s = 0.0  # a class default: checkpoints from before it existed restore at 0
    _cell_samples: Array | None = None  # the same, for the oversampled cells (None: not kept)
    _cell_next = 0

    def __init__(
        self,
        machine: MachineConfig,
        hexapod: Hexapod,
        dynamics: PlatformDynamics,
        specimen: Specimen,
    ) -> None:
        self.machine = machine
        self.hexapod = hexapod
        self.dynamics = dynamics
        self.specimen = specimen
        self.substeps = machine.rates.plant_substeps
        self.h_s = machine.dt_s / self.substeps
        st = machine.stiffness
        self.k_s = st.series_stiffness_n_m
        self.c_s = st.leg_damping_n_s_m
        self.actuators = ActuatorBank(machine.actuator, hexapod.home_lengths, self.h_s)
        self._interpolate = machine.actuator.setpoint_interpolation == "linear"
        self._A = np.array(hexapod.A, dtype=np.float64, order="C")  # for the compiled step
        self._B = np.array(hexapod.B, dtype=np.float64, order="C")
        self.reset()

    # -- state --------------------------------------------------------------------------------
    def reset(self) -> None:
        """Specimen mounted stress-free at the home pose; the legs carry the platform's weight."""
        self.t = 0.0
        self.clock_origin_s = 0.0
        self.pose = self.hexapod.home
        self.unloaded_pose = self.hexapod.home
        self.twist = np.zeros(6)
        self.specimen.reset()
        self._legs: LegState = self.hexapod.legs(self.pose)
        # Static equilibrium with F_e = 0: J_lᵀ f0 = G (eq. 5 with the gravity term of eq. 4).
        g = self.dynamics.gravity(self.pose)
        f0 = solve(self._legs.jacobian.T, g)
        self.actuators.reset(self._legs.lengths + f0 / self.k_s)
        self._leg_force = f0
        self._wrench = np.zeros(6)
        self._evaluated: _Evaluated | None = None
        self._last_command: tuple[Array, Array] | None = None  # the drives' last set-point
        self._cell_samples = np.tile(f0, (self.substeps, 1))
        self._cell_next = 0  # the row the next substep writes (wraps every period)

    def start_test_clock(self) -> None:
        """The program starts now: the specimen's clock (its schedule) counts from here."""
        self.clock_origin_s = self.t
        self._evaluated = None

    @property
    def test_time_s(self) -> float:
        return self.t - self.clock_origin_s

    @property
    def leg_force_n(self) -> Array:
        return self._leg_force

    @property
    def leg_force_samples_n(self) -> Array | None:
        """The leg forces at the end of each substep of the period just ended, oldest first
        (N × 6; the last row is :attr:`leg_force_n`): what an oversampling converter delivers
        per control period (engine.machine.Reading.leg_force_oversampled_n). None in a plant
        restored from a checkpoint taken before it existed."""
        samples = self._cell_samples
        return None if samples is None else samples.copy()

    def leg_force(self, legs: LegState, twist: Array) -> Array:
        act = self.actuators
        return self.k_s * (act.q - legs.lengths) + self.c_s * (act.qd - legs.jacobian @ twist)

    # -- integration --------------------------------------------------------------------------
    def advance(self, q_cmd: Array, qd_cmd: Array) -> None:
        """Advance one control period towards the new set-point.

        With ``setpoint_interpolation: linear`` the drives ramp their set-point from the last
        command to this one over the period (CSP interpolation); with ``hold`` they hold it.
        M(θ) and C θ̇ + G are taken once for the period: within 1 ms the pose changes by
        ~1e-4 rad at the fastest, and M with it by far less than the 0.5 % step halving
        resolves. A linear specimen without a fracture criterion runs the period's substeps in
        one compiled call (:func:`engine.kernels_plant.linear_substeps`, the same arithmetic).
        """
        prev = self._last_command
        interpolate = self._interpolate and prev is not None and self.actuators.enabled
        self._last_command = (q_cmd, qd_cmd) if self.actuators.enabled else None
        n = self.substeps
        mass, bias = self.dynamics.terms(self.pose, self.twist)
        ramp = interpolate and prev is not None
        compiled = self._compiled_period() if n > 1 else None
        if compiled is not None:  # the ramp's points as the loop below
            start = prev if ramp and prev is not None else (q_cmd, qd_cmd)
            compiled(start, (q_cmd, qd_cmd), ramp, mass, bias)
            return
        if not ramp or prev is None:
            for _ in range(n):
                self._substep(q_cmd, qd_cmd, None, mass, bias)
            return
        q0, qd0 = prev
        dq, dqd = q_cmd - q0, qd_cmd - qd0
        start = (q0, qd0)
        for j in range(1, n + 1):
            end = (q_cmd, qd_cmd) if j == n else (q0 + dq * (j / n), qd0 + dqd * (j / n))
            self._substep(end[0], end[1], start, mass, bias)
            start = end

    def _compiled_period(self) -> Callable[..., None] | None:
        """The compiled period for this specimen (a linear one without a max-force criterion,
        or a fatigue specimen), or None: the Python substeps."""
        if self._compiled_specimen():
            return self._advance_compiled
        if self._compiled_fatigue():
            return self._advance_fatigue
        return None

    def _compiled_specimen(self) -> bool:
        spec = self.specimen
        return isinstance(spec, LinearSpecimen) and not spec.watches_force

    def _compiled_fatigue(self) -> bool:
        spec = self.specimen
        return isinstance(spec, FatigueSpecimen) and spec.compiles

    def _substep_ends(self) -> Array:
        """The plant's clock at the end of each substep of the period, accumulated as the
        Python substeps accumulate it (t += h)."""
        ends, t, h = np.empty(self.substeps), self.t, self.h_s
        for j in range(self.substeps):
            t += h
            ends[j] = t
        return ends

    def _work_copies(self) -> _Work:
        """Copies of the state a compiled period advances in place (the kernels' argument
        order): the snapshots already handed out (a Pose, a truth) stay as they were."""
        act, legs = self.actuators, self._legs
        return _Work(
            act.q.copy(),
            act.qd.copy(),
            act.motor_force_n.copy(),
            act.saturated.copy(),
            act.at_end_stop.copy(),
            self.pose.p.copy(),
            self.pose.R.copy(),
            self.twist.copy(),
            legs.lengths.copy(),
            legs.units.copy(),
            legs.arms.copy(),
            legs.jacobian.copy(),
            self._leg_force.copy(),
        )

    def _store(self, w: _Work, t_end: float, samples: Array) -> None:
        """The state a compiled period ended in becomes the plant's."""
        act = self.actuators
        act.q, act.qd, act.motor_force_n = w.q, w.qd, w.motor
        if act.enabled:
            act.saturated, act.at_end_stop = w.saturated, w.stop
        self.t = t_end
        self.pose = Pose(w.p, w.rotation)
        self.twist = w.twist
        self._legs = LegState(w.lengths, w.units, w.arms, w.jac)
        self._leg_force = w.leg_force
        self._cell_samples, self._cell_next = samples, 0

    def _advance_compiled(
        self,
        start: tuple[Array, Array],
        end: tuple[Array, Array],
        ramp: bool,
        mass: Array,
        bias: Array,
    ) -> None:
        """The period's substeps in one compiled call (a linear specimen; see :meth:`advance`):
        the drives' set-point ramps from ``start`` to ``end`` (the last command and this one), or
        holds ``end`` if ``ramp`` is False."""
        spec = self.specimen
        assert isinstance(spec, LinearSpecimen)
        n, h = self.substeps, self.h_s
        t0 = self.test_time_s
        factors = spec.stiffness_factors(t0, h, n)
        present = self._present_evaluation()
        delta = (
            self.pose.displacement_from(self.unloaded_pose)
            if present is None
            else present.delta.copy()
        )
        act = self.actuators
        w = self._work_copies()
        samples, f_end = np.empty((n, 6)), np.empty(6)
        t_end = float(self._substep_ends()[-1])
        m_end = spec.stiffness_factor(t_end - self.clock_origin_s)  # the end's evaluation
        ref = self.unloaded_pose
        ok = kp.linear_substeps(
            n, h, act.enabled, start[0], start[1], end[0], end[1], ramp, mass, bias,
            spec.elastic_stiffness, spec.damping_s, factors, self._A, self._B, ref.p, ref.R,
            self.k_s, self.c_s, act.q_min, act.q_max, act._const, *w, delta, samples, m_end, f_end,
        )  # fmt: skip
        if not ok:
            raise np.linalg.LinAlgError("Singular matrix")
        self._store(w, t_end, samples)
        # spec.commit is a no-op here (no max-force criterion armed: _compiled_specimen), and
        # f_end is spec.evaluate(t, δ, θ̇) computed in the kernel; the tangent is m K0 (cached)
        self._wrench = f_end
        k_e = spec.true_stiffness(self.test_time_s)
        self._evaluated = _Evaluated(
            self.t, self.pose, w.twist, self.unloaded_pose, delta, f_end, k_e
        )

    def _advance_fatigue(
        self,
        start: tuple[Array, Array],
        end: tuple[Array, Array],
        ramp: bool,
        mass: Array,
        bias: Array,
    ) -> None:
        """The period's substeps for a fatigue specimen, compiled
        (:func:`engine.kernels_plant_fatigue.fatigue_substeps`, the arithmetic of
        :meth:`_substep`): one call, or one more after each reversal the specimen books."""
        spec = self.specimen
        assert isinstance(spec, FatigueSpecimen)
        n, h = self.substeps, self.h_s
        present = self._present_evaluation()
        if present is None:
            delta = self.pose.displacement_from(self.unloaded_pose)
            f_start, k_start = spec.evaluate(self.test_time_s, delta, self.twist)
        else:
            delta, f_start, k_start = present.delta.copy(), present.wrench, present.tangent
        m_start = spec.stiffness_factor(self.test_time_s)
        ends = self._substep_ends()
        times = ends - self.clock_origin_s
        act = self.actuators
        w = self._work_copies()
        samples, strains, stresses = np.empty((n, 6)), np.empty(n), np.empty(n)
        f_end, k_end, m_end = np.empty(6), np.empty((6, 6)), np.empty(n)
        ref, j = self.unloaded_pose, 0
        while True:
            gate = spec.prepare_substeps(n - j)
            kd, bk, beta, axis, area, length, ea_l, curve, masing = spec.axial_law()
            for k in range(j, n):  # the damage, and with it m, changes only at a reversal
                m_end[k] = spec.stiffness_factor(float(times[k]))
            code, done = kpf.fatigue_substeps(
                j, n, h, act.enabled, start[0], start[1], end[0], end[1], ramp, mass, bias, kd,
                bk, beta, axis, area, length, ea_l, curve, masing, gate, m_end, m_start, f_start,
                k_start, self._A, self._B, ref.p, ref.R, self.k_s, self.c_s, act.q_min,
                act.q_max, act._const, *w, delta, samples, strains, stresses, f_end, k_end,
            )  # fmt: skip
            if code == kpf.SINGULAR:
                raise np.linalg.LinAlgError("Singular matrix")
            if code == kpf.FULL:
                raise RuntimeError("the Masing memory was not made room for")
            spec.book_substeps(times[j:done], strains[j:done], stresses[j:done])
            if code == kpf.DONE:
                break
            # a reversal was booked after substep done − 1: the end evaluation with its damage
            t_rev = float(times[done - 1])
            f_start, k_start = spec.evaluate(t_rev, delta, w.twist)
            m_start = spec.stiffness_factor(t_rev)
            if done == n:
                f_end, k_end = f_start, k_start
                break
            j = done
        self._store(w, float(ends[-1]), samples)
        self._wrench = f_end
        self._evaluated = _Evaluated(
            self.t, self.pose, w.twist, self.unloaded_pose, delta, f_end, k_end
        )

    def _substep(
        self,
        q_cmd: Array,
        qd_cmd: Array,
        start: tuple[Array, Array] | None,
        mass: Array,
        bias: Array,
    ) -> None:
        h = self.h_s
        legs = self._legs
        pose, twist = self.pose, self.twist
        if start is None:
            self.actuators.step(q_cmd, qd_cmd, self._leg_force)
        else:
            self.actuators.step(q_cmd, qd_cmd, self._leg_force, start[0], start[1])
        act = self.actuators
        present = self._present_evaluation()
        if present is None:
            delta = pose.displacement_from(self.unloaded_pose)
            f_spec, k_tan = self.specimen.evaluate(self.test_time_s, delta, twist)
        else:
            f_spec, k_tan = present.wrench, present.tangent
        d_spec = self.specimen.damping(self.test_time_s)
        # The step, the new pose, its IK and leg forces and δ in one compiled call.
        v_new, p, rotation = np.empty(6), np.empty(3), np.empty((3, 3))
        lengths, units, arms, jac = (
            np.empty(6),
            np.empty((6, 3)),
            np.empty((6, 3)),
            np.empty((6, 6)),
        )
        leg_force, delta = np.empty(6), np.empty(6)
        ref = self.unloaded_pose
        ok = kp.implicit_step(
            mass,
            bias,
            legs.jacobian,
            legs.lengths,
            act.q,
            act.qd,
            twist,
            f_spec,
            k_tan,
            d_spec,
            pose.p,
            pose.R,
            self._A,
            self._B,
            ref.p,
            ref.R,
            h,
            self.k_s,
            self.c_s,
            v_new,
            p,
            rotation,
            lengths,
            units,
            arms,
            jac,
            leg_force,
            delta,
        )
        if not ok:
            raise np.linalg.LinAlgError("Singular matrix")
        self.pose = Pose(p, rotation)
        self.twist = v_new
        self.t += h
        self._legs = LegState(lengths, units, arms, jac)
        self._leg_force = leg_force
        if self._cell_samples is not None:
            self._cell_samples[self._cell_next] = leg_force
            self._cell_next = (self._cell_next + 1) % self.substeps
        self.specimen.commit(self.test_time_s, delta, v_new)
        f_e, k_e = self.specimen.evaluate(self.test_time_s, delta, v_new)
        self._wrench = f_e
        self._evaluated = _Evaluated(self.t, self.pose, v_new, self.unloaded_pose, delta, f_e, k_e)

    def _present_evaluation(self) -> _Evaluated | None:
        """The last substep's specimen evaluation if the state has not changed since (the usual
        case: it is where the next substep starts), else None."""
        e = self._evaluated
        if (
            e is not None
            and e.t == self.t
            and e.pose is self.pose
            and e.twist is self.twist
            and e.unloaded_pose is self.unloaded_pose
        ):
            return e
        return None

    def truth(self) -> PlantTruth:
        present = self._present_evaluation()
        if present is None:
            delta = self.pose.displacement_from(self.unloaded_pose)
        else:
            delta = present.delta.copy()
        return PlantTruth(
            t=self.t,
            pose=self.pose,
            twist=self.twist.copy(),
            deformation=delta,
            wrench=self._wrench.copy(),
            leg_force_n=self._leg_force.copy(),
            nut_position_m=self.actuators.q.copy(),
            nut_velocity_m_s=self.actuators.qd.copy(),
            stiffness=self.specimen.true_stiffness(self.test_time_s),
        )
