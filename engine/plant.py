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
   :func:`engine.kernels_plant.implicit_step_ws`): the sampled forces and motion then satisfy
   eq. (4) to ~0.02 N·m.

Why implicit: with legs of ~2.6e8 N/m and the paper's 2e8 N/m specimen the platform modes sit
near 1 kHz, so an explicit scheme at the 1 ms control period would blow up and one that resolves
the modes needs ~20 µs steps. These modes are far above the force loop's bandwidth and are coupled
quasi-statically; implicit Euler keeps them stable and the test-relevant response converged
(tests/engine/test_plant.py halves the step and compares).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import kernels_plant as kp
from . import plant_periods
from .actuators import ActuatorBank
from .dynamics import PlatformDynamics
from .fatigue.specimen import FatigueSpecimen
from .kinematics import Hexapod, LegState, Pose
from .linalg import solve
from .machine_config import MachineConfig
from .records import tick_record
from .specimens import LinearSpecimen, Specimen

Array = NDArray[np.float64]


@tick_record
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


# Plant.period_constants: A, B, the unloaded pose's p and R, k_s, c_s, q_min, q_max, drive consts
PeriodConstants = tuple[Array, Array, Array, Array, float, float, Array, Array, Array]


class Evaluated(NamedTuple):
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
    _scratch: tuple[Array, Array, NDArray[np.int64]] | None = None  # implicit_step_ws's scratch
    _period_scratch: tuple[Array, NDArray[np.bool_], NDArray[np.int64]] | None = None
    _constants: tuple[Any, ...] | None = None  # period_constants() and what it was made from
    _law: tuple[Any, ...] | None = None  # linear_law() and what it was made from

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
        self._evaluated: Evaluated | None = None
        self._last_command: tuple[Array, Array] | None = None  # the drives' last set-point
        self._cell_samples = np.tile(f0, (self.substeps, 1))
        self._cell_next = 0  # the row the next substep writes (wraps every period)

    def start_test_clock(self) -> None:
        """The program starts now: the specimen's clock (its schedule) counts from here."""
        self.clock_origin_s = self.t
        self._evaluated = None

    @property
    def platform_joints(self) -> Array:
        """A_i (6, 3), C-ordered for the kernels."""
        return self._A

    @property
    def base_joints(self) -> Array:
        """B_i (6, 3), C-ordered for the kernels."""
        return self._B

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

    def leg_force_samples_now(self) -> Array | None:
        """:attr:`leg_force_samples_n` without the copy: the plant's own buffer, which the next
        period overwrites (the Python substeps write into it), for a reader that uses it at once
        (:meth:`engine.machine.SimMachine.read`: its load cells make their block from it)."""
        return self._cell_samples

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
        prev, enabled = self._last_command, self.actuators.enabled
        self._last_command = (q_cmd, qd_cmd) if enabled else None
        ramp_from = prev if self._interpolate and enabled else None  # None: hold the set-point
        n = self.substeps
        compiled = self._compiled_period() if n > 1 else None
        if compiled is not None:  # the ramp's points as the loop below; M and bias its own
            start = (q_cmd, qd_cmd) if ramp_from is None else ramp_from
            ramp = ramp_from is not None
            compiled(self, start, (q_cmd, qd_cmd), ramp=ramp)
            return
        mass, bias = self.dynamics.terms(self.pose, self.twist)
        if ramp_from is None:
            for _ in range(n):
                self._substep(q_cmd, qd_cmd, None, mass, bias)
            return
        q0, qd0 = ramp_from
        dq, dqd = q_cmd - q0, qd_cmd - qd0
        start = (q0, qd0)
        for j in range(1, n + 1):
            end = (q_cmd, qd_cmd) if j == n else (q0 + dq * (j / n), qd0 + dqd * (j / n))
            self._substep(end[0], end[1], start, mass, bias)
            start = end

    def _compiled_period(self) -> Callable[..., None] | None:
        """The compiled period for this specimen (:mod:`engine.plant_periods`: a linear one
        without a max-force criterion, or a fatigue specimen), or None: the Python substeps."""
        if self._compiled_specimen():
            return plant_periods.linear_period
        if self._compiled_fatigue():
            return plant_periods.fatigue_period
        return None

    def _compiled_specimen(self) -> bool:
        spec = self.specimen
        return isinstance(spec, LinearSpecimen) and not spec.watches_force

    def _compiled_fatigue(self) -> bool:
        spec = self.specimen
        return isinstance(spec, FatigueSpecimen) and spec.compiles

    def period_end(self) -> float:
        """The plant's clock at the end of this period, accumulated as the Python substeps
        accumulate it (t += h a substep, not t + n h: the same float bit for bit)."""
        t, h = self.t, self.h_s
        for _ in range(self.substeps):
            t += h
        return t

    def substep_test_times(self) -> list[float]:
        """The test's clock (the plant's less ``clock_origin_s``) at the end of each substep of
        this period, accumulated as :meth:`period_end`: what the fatigue specimen books its
        substeps at (:meth:`_substep` commits at ``test_time_s`` after its ``t += h``)."""
        t, h, origin = self.t, self.h_s, self.clock_origin_s
        times = []
        for _ in range(self.substeps):
            t += h
            times.append(t - origin)
        return times

    def period_work(self) -> plant_periods.PeriodWork:
        """The state a compiled period advances in place (the kernels' argument order): copies
        of what the plant hands out or keeps as its state (nut positions, velocities and
        forces, pose, twist, leg forces: a truth or a Pose taken before stays as it was), and
        the plant's own working arrays, which nothing outside it keeps: the legs' IK and, while
        the drives are enabled, their saturation and end-stop flags (re-derived every substep).
        """
        act, legs = self.actuators, self._legs
        on = act.enabled
        return (
            act.q.copy(),
            act.qd.copy(),
            act.motor_force_n.copy(),
            act.saturated if on else act.saturated.copy(),
            act.at_end_stop if on else act.at_end_stop.copy(),
            self.pose.p.copy(),
            self.pose.R.copy(),
            self.twist.copy(),
            legs.lengths,
            legs.units,
            legs.arms,
            legs.jacobian,
            self._leg_force.copy(),
        )

    def abandon_period(self) -> None:
        """A compiled period failed part way (a singular Jacobian): the plant's state is the
        period's start again, its legs' IK (advanced in place) made again from the pose."""
        self._legs = self.hexapod.legs(self.pose)

    def finish_period(
        self,
        w: plant_periods.PeriodWork,
        t_end: float,
        samples: Array,
        *,
        delta: Array,
        wrench: Array,
        tangent: Array,
    ) -> None:
        """The state a compiled period ended in becomes the plant's, with the specimen's
        deformation, wrench and tangent there (the next period starts from them)."""
        q, qd, motor, saturated, stop, p, rotation, twist, lengths, units, arms, jac, force = w
        act = self.actuators
        act.q, act.qd, act.motor_force_n = q, qd, motor
        if act.enabled:
            act.saturated, act.at_end_stop = saturated, stop
        self.t = t_end
        self.pose = Pose(p, rotation)
        self.twist = twist
        if self._legs.lengths is not lengths:  # (the plant's own arrays, advanced in place)
            self._legs = LegState(lengths, units, arms, jac)
        self._leg_force = force
        self._cell_samples, self._cell_next = samples, 0
        self._wrench = wrench
        self._evaluated = Evaluated(
            self.t, self.pose, twist, self.unloaded_pose, delta, wrench, tangent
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
        present = self.present_evaluation()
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
        mats, vecs, piv = self._step_scratch()
        ok = kp.implicit_step_ws(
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
            mats,
            vecs,
            piv,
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
        self._evaluated = Evaluated(self.t, self.pose, v_new, self.unloaded_pose, delta, f_e, k_e)

    def _step_scratch(self) -> tuple[Array, Array, NDArray[np.int64]]:
        """The Python substeps' scratch for :func:`engine.kernels_plant.implicit_step_ws`, made
        once (a plant from a checkpoint taken before it existed makes it on first use)."""
        if self._scratch is None:
            self._scratch = kp.step_workspace()
        return self._scratch

    def period_scratch(self) -> tuple[Array, NDArray[np.bool_], NDArray[np.int64]]:
        """The compiled periods' scratch (:func:`engine.kernels_plant.period_workspace`), made
        once (a plant from a checkpoint taken before it existed makes it on first use)."""
        if self._period_scratch is None:
            self._period_scratch = kp.period_workspace()
        return self._period_scratch

    def period_constants(self) -> PeriodConstants:
        """The compiled periods' arguments that stay from period to period, in their order:
        the joints A and B, the unloaded pose's p and R, the legs' k_s and c_s, the drives'
        stroke limits and constants. Kept, and made again if the unloaded pose or the drives
        are other objects than they were made from."""
        ref, act = self.unloaded_pose, self.actuators
        kept = self._constants
        if kept is None or kept[0] is not ref or kept[1] is not act:
            made = (self._A, self._B, ref.p, ref.R, self.k_s, self.c_s, act.q_min, act.q_max)
            kept = self._constants = (ref, act, (*made, act._const))
        constants: PeriodConstants = kept[2]
        return constants

    def linear_law(self) -> tuple[float, Array, Array, float, Array, float]:
        """The linear period's platform body and specimen law, in its arguments' order:
        :attr:`engine.dynamics.PlatformDynamics.body` (M and C θ̇ + G: the kernel's own), the
        specimen's K0 and β. Kept, and made again for another specimen or dynamics."""
        spec, dyn = self.specimen, self.dynamics
        kept = self._law
        if kept is None or kept[0] is not spec or kept[1] is not dyn:
            assert isinstance(spec, LinearSpecimen)
            kept = self._law = (spec, dyn, (*dyn.body, spec.elastic_stiffness, spec.damping_s))
        law: tuple[float, Array, Array, float, Array, float] = kept[2]
        return law

    def present_evaluation(self) -> Evaluated | None:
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

    def present_deformation(self) -> Array:
        """δ of the present state (a new array): the last evaluation's where it is still the
        present one, else from the pose."""
        present = self.present_evaluation()
        if present is None:
            return self.pose.displacement_from(self.unloaded_pose)
        return present.delta.copy()

    def truth(self) -> PlantTruth:
        """The present state as a record whose arrays are the plant's own, as its pose always
        was: the plant never writes into an array of its state it has made (a period advances
        copies, :meth:`period_work`; a Python substep makes new arrays), so a truth keeps its
        instant's values while later periods run (tests/engine/test_plant_compiled.py holds the
        plant to it). Read-only by convention, as every tick record."""
        present = self.present_evaluation()
        if present is None:
            delta = self.pose.displacement_from(self.unloaded_pose)
        else:
            delta = present.delta
        act = self.actuators
        return PlantTruth(
            t=self.t,
            pose=self.pose,
            twist=self.twist,
            deformation=delta,
            wrench=self._wrench,
            leg_force_n=self._leg_force,
            nut_position_m=act.q,
            nut_velocity_m_s=act.qd,
            stiffness=self.specimen.true_stiffness(self.test_time_s),
        )
