"""Joint-space force controllers: the classic PID (eq. 17–18) and the adaptive PID (eq. 19–20),
with displacement/strain control per DOF (see *Control modes* below).

Both controllers compute the desired leg forces from the commanded wrench (eq. 17),

    f_d = J_l⁻ᵀ (F_d + Ĉ θ̇ + Ĝ),

compare them with the load cells, e = f_d − f_a, and turn the PID action on e into a change of
the leg (nut) position set-point through a compliance matrix, eq. (19)–(20):

    u = K̂_av⁻¹ (K_p e + K_i ∫e dt + K_d ė),   K̂_av⁻¹ = J_l K̂_e⁻¹ J_lᵀ + C_legs.

The *classic* controller uses a fixed K̂_e (the nominal specimen it was tuned on); the *adaptive*
one uses the online estimate (:mod:`engine.stiffness`). At the nominal stiffness the two laws are
identical, so the gains are tuned once. Because the compliance scales the action, K_p is
dimensionless, K_i is in 1/s and K_d in s; the loop gain stays constant when the specimen softens.
C_legs (the legs' own series compliance, known from the machine file) is added because the nut
must also take up the legs' deflection; the paper's rigid-leg law omits it.

Refinements over the paper (each switchable in :class:`PidGains`):

- model feed-forward: the nuts go where the estimated specimen model says the load needs them
  (exact IK of the deflected pose, see :meth:`ForceController._feedforward`) before any error
  appears, so the PID only corrects what the model gets wrong;
- the integral is accumulated in length units (∑ K̂_av⁻¹ K_i e Δt) so a change of the estimate
  does not make the integral jump (bumpless gain scheduling); and while the command is held, what
  a new estimate adds to the feed-forward is taken out of the integral where it already holds
  it (``retune_transfer``, :func:`engine.kernels_target.retune_transfer`): an estimate that
  catches up with a softening specimen would otherwise add its deflection twice;
- two-degree-of-freedom structure: the PID acts on F_ref − F̂_e, where F_ref is the response
  the feed-forward should produce by now. By default it comes from the measured nut positions,
  F_ref = F_d − J_lᵀ K̂_av (q_ff + ∫ − q): the wrench the model expects where the nuts are, so
  whatever the drives do on the way (lag, velocity or force saturation) the feedback sees only
  what the model gets wrong (``reference_from_nuts``; the paper's square wave overshot 11 % with
  the alternative, the command passed through a second-order model of the drives, which cannot
  know when they saturate). A square-wave step does not wind up the integral or kick the P term;
- set-point shaping: a command jump that would need a nut faster than half the drives' velocity
  limit (a square-wave edge) is slowed down along its path, all nuts in proportion, so the
  platform moves on a straight line in wrench space; unshaped, each drive slews on its own and,
  on the softened specimen, the detour loads the shear axes several times their amplitude;
- the fed-back wrench error passes a low-pass (80 Hz): the platform's leg modes (300–700 Hz,
  lightly damped) and the inertia compensation's one-tick lag would otherwise close an unstable
  loop once the specimen softens and M̂ω²/K grows tenfold;
- inertia compression: the legs also carry the platform's own inertia force M̂θ̈, and their
  task-space compliance is not diagonal, so the feed-forward adds C_legs J_l⁻ᵀ M̂ θ̈ for the
  acceleration the drive model expects over the coming tick (not a measured one, which would
  be positive feedback; ``inertia_feedforward``, see
  :func:`engine.kernels_control.inertia_compression`);
- derivative on the filtered measurement (no kick at square-wave edges);
- anti-windup by conditional integration when a set-point hits the stroke;
- bumpless start: the set-point starts at the present nut position.

Control modes (:mod:`engine.modes`). Each DOF is force- or displacement-controlled (strain is
displacement with the command scaled by the gauge length). The drives are position-controlled,
so holding a pose needs no force loop: the feed-forward's pose target δ* is the commanded pose
on the displacement DOFs and the model deflection on the force DOFs (partitioned, see
:func:`engine.kernels_target.task_target`), its nut positions the exact IK of that pose (eq. 1)
plus the legs' compression C_legs f, where f carries the *measured* wrench on the held DOFs.
Pure displacement control is thus IK + C_legs·f. In task-space coordinates the DOFs separate:
the force loop feeds back only the force DOFs' wrench error, through the force DOFs' compliance
(J_l S_f K̂_e⁻¹ S_f J_lᵀ + C_legs), and the held DOFs get an integral correction on their
measured deformation (``displacement_ki``; against the pose the model expects where the nuts
are, so the drives' lag is not integrated). The derivative term (``kd``, off by default) acts
on the leg forces as before.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from . import kernels_control as kc
from . import kernels_layout as kl
from . import kernels_target as kt
from .actuators import ramp_input_matrix, second_order_discretization
from .estimator import MachineState
from .kinematics import Hexapod
from .linalg import solve
from .machine import LegCommand
from .machine_config import MachineConfig
from .modes import ControlModes
from .observer import Biquad
from .records import tick_record

Array = NDArray[np.float64]
# Returns the specimen compliance K̂_e⁻¹ (6×6), C-ordered float64 as the control kernel takes it
# (another layout or type would compile the kernel again): the observer's and FixedCompliance.
ComplianceSource = Callable[[], Array]


class PidGains(BaseModel):
    """PID gains on the compliance-scaled leg-force error (see module docstring for units)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kp: float = Field(0.35, ge=0, le=10, description="proportional gain, dimensionless")
    ki: float = Field(120.0, ge=0, le=5000, description="integral gain, 1/s")
    kd: float = Field(0.0, ge=0, le=0.1, description="derivative gain, s")
    derivative_cutoff_hz: float = Field(100.0, gt=0, le=1000)
    feedforward: bool = Field(True, description="model feed-forward of the leg motion")
    velocity_feedforward: bool = Field(True, description="send the set-point rate to the drives")
    feedback_filter_hz: float = Field(
        80.0, gt=0, le=500, description="low-pass on the wrench error fed back (0 = off)"
    )
    bandwidth_ratio: float = Field(
        0.0,
        ge=0,
        le=10,
        description="cap each DOF's feedback crossover at this fraction of √(K̂/M) (0 = off)",
    )
    reference_model: bool = Field(
        True, description="feed back the error against the modelled response (2-DOF PID)"
    )
    setpoint_shaping: float = Field(
        0.5,
        ge=0,
        le=1,
        description="cap the feed-forward nut speed at this fraction of the drives' velocity "
        "limit by slowing command jumps along their path (0 = off)",
    )
    reference_from_nuts: bool = Field(
        True,
        description="take the modelled response from the measured nut positions rather than "
        "from a model of the drives (needs feedforward)",
    )
    setpoint_accel_m_s2: float = Field(
        15.0,
        ge=0,
        le=1000,
        description="acceleration limit of the fastest nut on a shaped command jump, m/s² "
        "(0 = off: the shaped move starts and stops at full speed)",
    )
    setpoint_rate_limit: float = Field(
        1.0,
        ge=0,
        le=1,
        description="cap the set-point's move per tick at this fraction of the drives' velocity "
        "limit, all legs in proportion, integration paused meanwhile (0 = off)",
    )
    inertia_feedforward: bool = Field(
        True,
        description="add the legs' compression under the platform's expected inertia force "
        "to the feed-forward (needs feedforward)",
    )
    retune_transfer: bool = Field(
        True,
        description="while the command is held, take out of the integral what a new stiffness "
        "estimate adds to the feed-forward, so the correction is not applied twice (needs "
        "feedforward)",
    )
    displacement_ki: float = Field(
        20.0,
        ge=0,
        le=1000,
        description="integral gain of the displacement-controlled DOFs' correction on the "
        "measured deformation, 1/s (0 = off: IK and leg compression only)",
    )


@tick_record
class ControlOutput:
    command: LegCommand
    desired_leg_force_n: Array  # f_d
    error_n: Array  # e = f_d − f_a
    kp_effective_m_n: Array  # diag(K̂_av⁻¹) K_p: the proportional gain each leg actually applies


class ForceController:
    """The joint-space PID force controller; classic or adaptive by its compliance source.

    ``modes`` makes some DOFs displacement- or strain-controlled (default: all force); the
    command a DOF takes is then in its mode's unit (:mod:`engine.modes`).
    """

    def __init__(
        self,
        machine: MachineConfig,
        gains: PidGains,
        compliance: ComplianceSource,
        hexapod: Hexapod,
        *,
        name: str,
        inertia_diag: Array | None = None,
        modes: ControlModes | None = None,
    ) -> None:
        self.name = name
        self.modes = modes or ControlModes()
        self._mode = np.ascontiguousarray(self.modes.codes, dtype=np.int64)
        self._scale = np.ascontiguousarray(self.modes.scale, dtype=np.float64)
        self.hexapod = hexapod
        self.inertia_diag = np.ones(6) if inertia_diag is None else np.asarray(inertia_diag)
        self.gains = gains
        self._compliance = compliance
        self.dt_s = machine.dt_s
        self.c_legs = 1.0 / machine.stiffness.series_stiffness_n_m
        self.v_max = machine.actuator.velocity_limit_m_s
        self._a_d = 1.0 - math.exp(-2 * math.pi * gains.derivative_cutoff_hz * self.dt_s)
        act = machine.actuator
        self._phi, self._gamma = second_order_discretization(
            2 * math.pi * act.servo_bandwidth_hz, act.servo_damping, self.dt_s
        )
        # Python floats: numpy scalar × array costs more than float × array.
        self._phi_f = tuple(float(v) for v in self._phi.ravel())
        self._gamma_f = tuple(float(v) for v in self._gamma.ravel())
        self._started = False
        self.q_min = np.full(6, -np.inf)
        self.q_max = np.full(6, np.inf)
        # The compiled tick (engine.kernels_control) takes the geometry, constants and switches
        # as arrays.
        self._A = np.array(hexapod.A, dtype=np.float64, order="C")
        self._B = np.array(hexapod.B, dtype=np.float64, order="C")
        par = np.zeros(kl.N_PAR)
        par[kl.DT], par[kl.C_LEGS], par[kl.V_MAX] = self.dt_s, self.c_legs, self.v_max
        par[kl.A_D], par[kl.KP], par[kl.KI], par[kl.KD] = self._a_d, gains.kp, gains.ki, gains.kd
        par[kl.BW_RATIO] = gains.bandwidth_ratio
        par[kl.SHAPE_RATIO] = gains.setpoint_shaping
        par[kl.KX] = gains.displacement_ki
        par[kl.SHAPE_ACCEL] = gains.setpoint_accel_m_s2
        par[kl.RATE_RATIO] = gains.setpoint_rate_limit
        par[kl.PHI : kl.PHI + 4] = self._phi_f
        par[kl.GAMMA : kl.GAMMA + 4] = self._gamma_f
        omega = 2 * math.pi * act.servo_bandwidth_hz
        par[kl.GAMMA1 : kl.GAMMA1 + 4] = ramp_input_matrix(
            omega, act.servo_damping, self.dt_s
        ).ravel()
        self._par = par
        self._flags = np.zeros(kl.N_FLAGS, dtype=np.int64)
        self._flags[kl.REFERENCE_MODEL] = gains.reference_model
        self._flags[kl.VELOCITY_FF] = gains.velocity_feedforward
        self._flags[kl.FEEDFORWARD] = gains.feedforward
        self._flags[kl.BANDWIDTH] = gains.bandwidth_ratio > 0 and gains.ki > 0
        self._flags[kl.REF_NUTS] = gains.reference_from_nuts and gains.feedforward
        self._flags[kl.SHAPING] = gains.setpoint_shaping > 0 and gains.feedforward
        self._flags[kl.INERTIA_FF] = gains.inertia_feedforward and gains.feedforward
        self._flags[kl.LINEAR_SETPOINT] = machine.actuator.setpoint_interpolation == "linear"
        self._flags[kl.RETUNE_TRANSFER] = gains.retune_transfer and gains.feedforward

    def set_stroke(self, q_min: Array, q_max: Array) -> None:
        """Nut positions the set-point may not leave (the limits layer is behind this)."""
        self.q_min, self.q_max = q_min.copy(), q_max.copy()

    def compliance_matrix(self, state: MachineState, c_e: Array | None = None) -> Array:
        """K̂_av⁻¹ = J_l K̂_e⁻¹ J_lᵀ + C_legs, eq. (10) inverted plus the legs' own compliance.

        ``c_e`` is the specimen compliance K̂_e⁻¹ when the caller has already read it this tick.
        """
        jac = state.legs.jacobian
        c = jac @ (self._compliance() if c_e is None else c_e) @ jac.T
        c.flat[::7] += self.c_legs
        return c

    def desired_leg_force(self, wrench_cmd: Array, state: MachineState) -> Array:
        """Eq. (17): f_d = J_l⁻ᵀ (F_d + Ĉθ̇ + Ĝ), the leg forces that put F_d on the specimen.

        The M̂θ̈ term of eq. (17) is not fed forward from the *measured* acceleration: the
        feed-forward moves the nuts in proportion to f_d, and a measured-acceleration term
        there is positive feedback of acceleration. It enters through the error instead.
        """
        return solve(state.legs.jacobian.T, wrench_cmd + state.bias)

    def force_error(
        self, wrench_cmd: Array, state: MachineState, c_e: Array | None = None
    ) -> Array:
        """e = J_l⁻ᵀ (F_d − F̂_e) = f_d − (f_a − J_l⁻ᵀ M̂θ̈): the leg-force error with inertia removed.

        With the paper's torsional stiffness (2e4 N·m/rad) and the platform's ~0.7 kg·m²,
        nut motion → raw leg force has an anti-resonance near 26 Hz (√(K/I)), above which the
        raw force answers with the wrong sign; an integral loop on it goes unstable. The
        estimator's F̂_e (eq. 4) subtracts M̂θ̈, so the loop regulates the specimen's wrench.
        """
        scale = self.bandwidth_scale(self._compliance() if c_e is None else c_e)
        err = self._error_filter(wrench_cmd - state.wrench) * scale
        return solve(state.legs.jacobian.T, err)

    def bandwidth_scale(self, c_e: Array) -> Array:
        """Per-DOF factor ≤ 1 that keeps the feedback crossover below the specimen–platform
        anti-resonance √(K̂_i/M_ii).

        Above it the platform's inertia, not the specimen, carries the leg forces, and F̂_e then
        depends on an acceleration estimate that is half a tick late: on the softened torsion
        axis (2e3 N·m/rad, ~1 kg·m²) the anti-resonance is at 43 rad/s, below the 120 rad/s the
        integral gain aims for. The scale lowers K_p and K_i of that DOF together (the
        feed-forward still carries the command); the paper's law keeps the loop gain, this keeps
        it only where the physics allows.
        """
        ratio = self.gains.bandwidth_ratio
        if ratio <= 0 or self.gains.ki <= 0:
            return np.ones(6)
        k_hat = 1.0 / np.diag(c_e)
        omega_max = ratio * np.sqrt(k_hat / self.inertia_diag)
        return np.minimum(1.0, omega_max / self.gains.ki)

    def start(self, state: MachineState) -> None:
        """Bumpless start from the present nut positions and leg forces.

        The controller's state lives in one array (rows ``engine.kernels_control.REF_X`` …):
        the reference model [F_ref, Ḟ_ref] in wrench space, the running peak |F_d| per channel
        (the scale for step detection), the last command, the integral (in length units), the
        filtered measurement derivative, the last leg forces and smooth set-point, the start
        position q0 and the feed-forward offset.
        """
        st = np.zeros((kl.N_STATE_ROWS, 6))
        st[kl.Q0] = state.nut_position_m
        st[kl.F_PREV] = state.leg_force_n
        st[kl.SMOOTH_PREV] = state.nut_position_m
        st[kl.Q_OUT_PREV] = state.nut_position_m
        st[kl.INERTIA] = self.inertia_diag
        st[kl.C_PREV : kl.C_PREV + 6] = self._compliance()
        self._st = st
        self._flags[kl.HAS_PREV] = 0
        self.slewing = False
        self._step = False
        self._pose0 = state.pose
        # _feedforward adds the offset: zero while it is measured.
        st[kl.FF_OFFSET] = st[kl.Q0] - self._feedforward(np.zeros(6), state, self._compliance())
        st[kl.W_PREV] = state.wrench
        st[kl.Q_SHAPED] = st[kl.Q0]  # shaping starts from the unloaded command, fed forward to q0
        self._error_filter = Biquad(self.gains.feedback_filter_hz, 1.0 / self.dt_s)
        self._started = True

    def update(self, wrench_cmd: Array, state: MachineState) -> ControlOutput:
        """One control step: eq. (17), then eq. (18) (classic) or (19)–(20) (adaptive).

        One compiled call (:func:`engine.kernels_control.control_step`).
        """
        if not self._started:
            self.start(state)
        c_e = self._compliance()  # K̂_e⁻¹, read once per tick: C-ordered float64 (its sources')
        out = np.empty((kl.N_OUT, 6))
        f = self._error_filter
        status = kc.control_step(
            np.asarray(wrench_cmd, dtype=np.float64),
            state.legs.jacobian,
            state.bias,
            state.wrench,
            state.leg_force_n,
            state.nut_position_m,
            state.nut_velocity_m_s,
            state.latest_nut_position_m,
            state.latest_nut_velocity_m_s,
            state.mass,
            state.deformation,
            c_e,
            self._mode,
            self._scale,
            self.q_min,
            self.q_max,
            self._A,
            self._B,
            self._pose0.p,
            self._pose0.R,
            f.coef,
            f.z,
            self._st,
            self._par,
            self._flags,
            out,
        )
        if status & kl.SINGULAR:
            raise np.linalg.LinAlgError("Singular matrix")
        f.primed = True
        self.slewing = bool(status & kl.SLEWING)
        self._step = bool(status & kl.STEP)
        return ControlOutput(
            command=LegCommand(out[kl.OUT_Q], out[kl.OUT_QD]),
            desired_leg_force_n=out[kl.OUT_FD],
            error_n=out[kl.OUT_E],
            kp_effective_m_n=out[kl.OUT_KP],
        )

    def measured(self, state: MachineState) -> Array:
        """The measured value of each DOF in its command's unit (the wrench when all force)."""
        return self.modes.measured(state.wrench, state.deformation)

    def _feedforward(self, command: Array, state: MachineState, c_e: Array) -> Array:
        """Nut positions that put ``command`` on the specimen if the model were exact.

        The specimen deflects by δ_d = K̂_e⁻¹ F_d (eq. 6 inverted) from its unloaded pose (a
        displacement DOF: by its commanded pose); the leg lengths for that pose come from the
        exact IK (eq. 1), not from J_l δ: after a stiffness drop the rotations reach ~0.05 rad,
        where the linear J_l δ is wrong by ~0.4 mm of leg length — 8 kN on a 2e7 N/m shear
        axis. The nuts add the legs' own compression C_legs f_d. (The compiled step calls the
        same kernels.)
        """
        q_ff, delta, force = np.empty(6), np.empty(6), np.empty(6)
        ok = kt.command_feedforward(
            np.asarray(command, dtype=np.float64),
            self._mode,
            self._scale,
            np.ascontiguousarray(c_e, dtype=np.float64),
            state.wrench,
            state.bias,
            self._A,
            self._B,
            self._pose0.p,
            self._pose0.R,
            self.c_legs,
            self._st[kl.FF_OFFSET],
            delta,
            force,
            q_ff,
        )
        if not ok:
            raise np.linalg.LinAlgError("Singular matrix")
        return q_ff


def nominal_compliance(stiffness: Array) -> Array:
    """Specimen compliance K_e⁻¹ from a 6 vector (diagonal) or a 6×6 stiffness matrix."""
    k = np.asarray(stiffness, dtype=float)
    return np.diag(1.0 / k) if k.ndim == 1 else np.linalg.inv(k)
