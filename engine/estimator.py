"""State estimator: task-space state and the external wrench from joint-space sensors.

The machine has no sensor on the platform (paper, section 4): everything comes from the six leg
load cells and the six motor encoders.

- Leg length: the encoder gives the nut position; the leg between nut and platform joint is
  compressed by f/k_s, so statically l = q − f/k_s (strut-compliance correction; genhexkins does
  the same for its screw actuators). The leg is a spring with a damper, f = k_s (q − l) +
  c_s (q̇ − l̇), so in motion the estimator solves that law with the drive's velocity q̇ and the
  backward difference of l (:func:`engine.kernels_sensing.leg_lengths`): ignoring the damper
  put ~0.4 µm of leg length error, twice differenced into M̂θ̈, wherever a nut accelerated.
- Pose θ: Newton–Raphson forward kinematics, eq. (3), warm-started from the previous tick.
- Velocity θ̇: eq. (2) inverted, θ̇ = J_l⁻¹ l̇, low-pass filtered.
- Acceleration θ̈ (``accel_source``): ``"difference"`` (default) differentiates θ̇ once more;
  ``"drive-model"`` takes it from the drives' own motion law instead of differentiating twice.
  The legs are stiff, so below the leg modes the platform moves with the nuts: θ̈ ≈ J_l⁻¹ q̈.
  The nut acceleration is what the drive's position loop commands, q̈ = ω_s²(q_c − q) +
  2ζω_s(q̇_c − q̇), known at the tick without delay from the last set-point (``note_command``)
  and a model of the drive corrected by the encoder. A double difference at 1 kHz is 1–1.5 ticks
  late and aliases the 300–700 Hz leg modes; on a softened torsion specimen (2e3 N·m/rad against
  ~1 kg·m²) the inertia moment exceeds the specimen's above ~7 Hz, so that lag made F̂_e useless
  for feedback. With the plant resolved (``plant_substeps`` ≥ 4) the drive model tracks the
  true acceleration within ~4 % and halves the torsion error on the paper's specimen; it is not
  the default yet because the present PID tuning (done at one plant sub-step) is not stable with
  it after the case-5.2 stiffness drop — see the closing notes of issue #2.
- External wrench: eq. (4), F_e = J_lᵀ f − M θ̈ − C θ̇ − G, with M, C, G from Pinocchio.
- Timing (``timing``): ``"present"`` (the class's default) pairs the forces of this tick with θ̈ from
  backward differences, which is centred a tick earlier. That pairing is the implicit-Euler
  plant's own step relation at one substep (M (v_k − v_{k−1})/h = Q(x_k)), and it works there
  and nowhere else. ``"previous"`` returns the state of the previous tick, every quantity of that
  instant: its forces, nuts, pose and Jacobian, θ̇ the mean of the two backward differences
  around it and θ̈ their difference (the central second difference). It is one tick late and
  consistent; on a plant whose modes are resolved it halves the residual of M̂θ̈ (see
  docs/step-halving.md). The run's builder chooses between them by the machine's cells
  (``EstimatorSettings.state_timing: auto``, :func:`engine.build.state_timing`): "previous"
  with oversampled cells, "present" with one sample a tick.
- Oversampled cells (``oversampled_cells``, with ``"previous"``): where the reading carries N
  samples of each cell per period (``Reading.leg_force_oversampled_n``), two things that one
  sample per period cannot give at the leg modes (220-1,000 Hz against the 1 kHz tick):
  the strut deflection s by integrating f = k_s s + c_s ṡ over the samples (instead of the
  tick's backward difference of l), and eq. (4)'s forces as the triangle (sinc²) mean of the
  last 2N − 1 samples. That mean carries the central second difference's own weights:
  implicit Euler advances the platform by M (v⁺ − v)/h = Q⁺ per substep, so
  (θ_k − 2θ_(k−1) + θ_(k−2))/T² is exactly the mean of M⁻¹Q over the substep ends with weights
  min(m+1, 2N−1−m)/N² (m = 0 the newest), and eq. (4) balances at every frequency. With 8-16
  substeps the Mz residual falls from 9.5 to 0.4 N·m RMS (docs/step-halving.md).
- Filtered cells (``Reading.leg_force_lowpass_n`` and ``leg_force_sinc2_n``, with
  ``"previous"``): the same two quantities where the load-cell amplifier computed them from its
  own oversampled converter (the CAN drives' analog inputs, :class:`engine.machine.CellAmplifier`,
  the same arithmetic): the low-pass with τ = c_s/k_s is k_s s, and the triangle mean is taken as
  it comes, tared here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from . import kernels_sensing as ks
from .actuators import second_order_discretization
from .dynamics import PlatformDynamics
from .errors import MachineFault
from .kinematics import (
    FK_MAX_ITERATIONS,
    FK_MAX_STEP,
    FK_TOLERANCE_M,
    FkResult,
    Hexapod,
    LegState,
    Pose,
    fk_result,
)
from .linalg import solve
from .machine import LegCommand, Reading, mean_reading, sinc2_weights
from .machine_config import MachineConfig
from .records import tick_record

Array = NDArray[np.float64]


@tick_record
class MachineState:
    """The estimated state at one tick (immutable)."""

    t: float
    pose: Pose
    legs: LegState  # IK at the estimated pose: lengths, units, Jacobian J_l
    twist: Array  # θ̇
    accel: Array  # θ̈
    leg_force_n: Array  # tared load-cell forces f_a
    nut_position_m: Array
    wrench: Array  # F_e, the wrench on the specimen
    deformation: Array  # δ, pose displacement from the unloaded (tared) pose
    bias: Array  # C θ̇ + G
    platform_wrench: Array  # M θ̈ + C θ̇ + G: what the legs spend on the platform itself
    mass: Array  # M(θ), the platform's generalised mass matrix at the pose (6×6)
    nut_velocity_m_s: Array  # the drives' velocity q̇
    # The drives at the reading just taken: with the previous timing a tick after the state's
    # instant (what a prediction over the coming tick starts from), else nut_position_m's.
    latest_nut_position_m: Array
    latest_nut_velocity_m_s: Array


@tick_record
class _Sample:
    """One tick's reading with what the estimator made of it (for ``timing='previous'``)."""

    reading: Reading
    force: Array  # tared
    fk: FkResult
    twist: Array  # the backward difference ending at this tick


def _alpha(cutoff_hz: float, dt_s: float) -> float:
    """First-order low-pass coefficient for a discrete filter y += α (x − y)."""
    return 1.0 - math.exp(-2 * math.pi * cutoff_hz * dt_s)


class StateEstimator:
    """From :class:`Reading` to :class:`MachineState`."""

    # Class defaults: an estimator restored from a checkpoint taken before they existed.
    timing = "present"
    oversampled_cells = False
    _filters: tuple[Array, Array, Array, Array] | None = None  # tail, low-pass, weights, a
    _previous: _Sample | None = None
    _mean_is_present = False  # the last reading's triangle mean was its own sample (N = 1)

    def __init__(
        self,
        machine: MachineConfig,
        hexapod: Hexapod,
        dynamics: PlatformDynamics,
        *,
        velocity_cutoff_hz: float = 1000.0,
        accel_cutoff_hz: float = 1000.0,
        accel_source: str = "difference",
        timing: str = "present",
        oversampled_cells: bool = True,
    ) -> None:
        if accel_source not in ("drive-model", "difference"):
            raise ValueError(
                f"accel_source must be 'drive-model' or 'difference', not {accel_source!r}"
            )
        if timing not in ("present", "previous"):
            raise ValueError(f"timing must be 'present' or 'previous', not {timing!r}")
        if timing == "previous" and accel_source != "difference":
            raise ValueError("timing 'previous' needs accel_source 'difference'")
        self.accel_source = accel_source
        self.timing = timing
        self.oversampled_cells = oversampled_cells and timing == "previous"
        act = machine.actuator
        omega = 2 * math.pi * act.servo_bandwidth_hz
        self._omega2 = omega**2
        self._two_zeta_omega = 2 * act.servo_damping * omega
        self._phi, self._gamma = second_order_discretization(omega, act.servo_damping, machine.dt_s)
        self.hexapod = hexapod
        self.dynamics = dynamics
        self.dt_s = machine.dt_s
        self.k_s = machine.stiffness.series_stiffness_n_m
        self.c_s = machine.stiffness.leg_damping_n_s_m
        self._a_v = _alpha(velocity_cutoff_hz, self.dt_s)
        self._a_a = _alpha(accel_cutoff_hz, self.dt_s)
        self.reset()

    def reset(self) -> None:
        self.pose = self.hexapod.home
        self.unloaded_pose = self.hexapod.home
        self.offset_n = np.zeros(6)
        self._twist = np.zeros(6)
        self._accel = np.zeros(6)
        self._prev_lengths: Array | None = None
        self._last_fk: FkResult | None = None
        self._command: LegCommand | None = None
        self._q_hat: Array | None = None
        self._qd_hat = np.zeros(6)
        self._previous: _Sample | None = None
        self._filters = None
        self._mean_is_present = False

    def note_command(self, command: LegCommand) -> None:
        """The set-point just written to the drives (held until the next tick)."""
        self._command = command

    def _drive_acceleration(self, q_meas: Array, enabled: bool) -> Array:
        """Nut acceleration at this tick from the drive model, corrected by the encoder."""
        cmd = self._command
        if self._q_hat is None or cmd is None or not enabled:
            self._q_hat = q_meas.copy()
            self._qd_hat = np.zeros(6)
            return np.zeros(6)
        phi, gam = self._phi, self._gamma
        q, qd = self._q_hat, self._qd_hat
        q_pred = (
            phi[0, 0] * q
            + phi[0, 1] * qd
            + gam[0, 0] * cmd.position_m
            + gam[0, 1] * cmd.velocity_m_s
        )
        qd_pred = (
            phi[1, 0] * q
            + phi[1, 1] * qd
            + gam[1, 0] * cmd.position_m
            + gam[1, 1] * cmd.velocity_m_s
        )
        # The encoder is exact to a count: take its position, and let the residual nudge the
        # velocity (a fixed-gain observer; the model is the drive's own law).
        residual = q_meas - q_pred
        self._q_hat = q_meas.copy()
        self._qd_hat = qd_pred + 0.2 * residual / self.dt_s
        # The mean acceleration over the tick just ended: with the set-point held (zero-order
        # hold) the drive's instantaneous acceleration is a saw-tooth within the tick; the
        # platform, behind the legs, follows its mean.
        return (self._qd_hat - qd) / self.dt_s

    @property
    def lag_ticks(self) -> int:
        """How many ticks before the reading the returned wrench is of: 0 for the present
        timing; 1 for the previous one, except with one oversampled cell sample per period,
        where the triangle mean is the present sample (implicit Euler's own pairing) and the
        wrench is of the present instant (its pose, δ, still of the previous one)."""
        if self.timing != "previous":
            return 0
        return 0 if self._mean_is_present else 1

    def _cell_buffers(self, n: int) -> tuple[Array, Array, Array, Array]:
        """New filter state for the oversampled cells at N samples per period (on first use, or
        after a change of N): it starts from the block."""
        a = np.full(6, self.c_s / (self.k_s * self.dt_s / n))  # τ/h, τ = c_s/k_s
        self._filters = (np.zeros((n - 1, 6)), np.zeros(6), sinc2_weights(n), a)
        return self._filters

    def _forward(self, lengths: Array) -> FkResult:
        """FK warm-started from ``self.pose``, reusing the IK of the last solution when it is
        that pose (the usual case): the first Newton iterate then costs no IK."""
        last = self._last_fk
        guess_state = last.state if last is not None and last.pose is self.pose else None
        return self._solved(self.hexapod.forward(lengths, self.pose, guess_state=guess_state))

    def _solved(self, fk: FkResult) -> FkResult:
        self._last_fk = fk
        self.pose = fk.pose
        return fk

    def _forward_motion(
        self, lengths: Array, prev: Array | None, difference: bool, out: tuple[Array, Array, Array]
    ) -> FkResult:
        """:meth:`_forward`, then θ̇ = J_l⁻¹ l̇ (eq. 2 inverted) and, with ``difference``, θ̈
        into ``out`` = (twist, accel, twist_mid): one compiled call
        (:func:`engine.kernels_sensing.forward_motion`), the two calls' arithmetic."""
        last, guess = self._last_fk, self.pose
        guess_state = last.state if last is not None and last.pose is guess else None
        p, rotation, info = np.empty(3), np.empty((3, 3)), np.empty(3)
        ik = np.empty(6), np.empty((6, 3)), np.empty((6, 3)), np.empty((6, 6))
        status = ks.forward_motion(
            *self.hexapod.joint_arrays, lengths, guess.p, guess.R, FK_TOLERANCE_M,
            FK_MAX_ITERATIONS, FK_MAX_STEP, p, rotation, *ik, info,
            lengths if prev is None else prev, prev is not None, self._twist, self._accel,
            self.dt_s, self._a_v, self._a_a, difference, *out,
        )  # fmt: skip
        if status == ks.MOTION_SINGULAR:
            raise np.linalg.LinAlgError("Singular matrix")
        return self._solved(
            fk_result(status, info, guess, guess_state, p, rotation, ik, FK_MAX_ITERATIONS)
        )

    def _leg_lengths(self, reading: Reading, force: Array) -> Array:
        return reading.nut_position_m - force / self.k_s

    def tare(self, readings: Reading | Sequence[Reading]) -> None:
        """Zero the load with the specimen mounted and unloaded, from one reading or the mean
        of several taken at rest (the run loop averages 0.1 s: the cells' noise then leaves a
        bias of σ/√n instead of σ).

        The legs still carry the platform's weight, so the offset is what each cell reads above
        the force that holds the platform still: f_offset = f_raw − J_l⁻ᵀ G(θ).
        """
        reading = mean_reading([readings] if isinstance(readings, Reading) else readings)
        for _ in range(3):  # the length correction depends on the force, iterate to a fixed point
            lengths = self._leg_lengths(reading, reading.leg_force_n - self.offset_n)
            fk = self._forward(lengths)
            g = self.dynamics.gravity(fk.pose)
            self.offset_n = reading.leg_force_n - np.linalg.solve(fk.state.jacobian.T, g)
        self.unloaded_pose = self.pose
        self._twist = np.zeros(6)
        self._accel = np.zeros(6)
        self._prev_lengths = None
        self._q_hat = None
        self._previous = None

    def update(self, reading: Reading) -> MachineState:
        """One tick: tared forces and leg lengths, FK, filtered θ̇ and θ̈, then eq. (4).

        The arithmetic around FK and the dynamics terms is compiled
        (:mod:`engine.kernels_sensing`): three calls instead of ~25 numpy calls.

        Raises:
            MachineFault: a load cell or encoder value is not finite.
        """
        nut = reading.nut_position_m
        latest_qd = reading.nut_velocity_m_s
        prev = self._prev_lengths
        force, lengths = np.empty(6), np.empty(6)
        filtered = reading.leg_force_sinc2_n if self.oversampled_cells else None
        block = reading.leg_force_oversampled_n if self.oversampled_cells else None
        force_mean: Array | None = None
        if filtered is not None and reading.leg_force_lowpass_n is not None:
            # the amplifier filtered the cells (the CAN drives): its triangle mean is centred a
            # tick back whatever its sample rate
            force_mean = np.empty(6)
            self._mean_is_present = False
            ok = ks.filtered_cells(
                reading.leg_force_lowpass_n, filtered, reading.leg_force_n, self.offset_n, nut,
                latest_qd, self.k_s, force, force_mean, lengths,
            )  # fmt: skip
        elif block is not None:
            force_mean = np.empty(6)
            filters, fresh = self._filters, False
            if filters is None or filters[0].shape[0] != block.shape[0] - 1:
                filters, fresh = self._cell_buffers(block.shape[0]), True
            tail, lowpass, weights, a = filters
            self._mean_is_present = block.shape[0] == 1
            ok = ks.oversampled_cells(
                block, self.offset_n, nut, latest_qd, tail, lowpass, weights, self.k_s, a,
                prev is not None and not fresh, force, force_mean, lengths,
            )  # fmt: skip
        else:
            ok = ks.leg_lengths(
                reading.leg_force_n,
                nut,
                reading.nut_velocity_m_s,
                self.offset_n,
                lengths if prev is None else prev,
                prev is not None,
                self.k_s,
                self.c_s,
                self.dt_s,
                force,
                lengths,
            )
        if not ok:
            raise MachineFault("non-finite sensor value")
        twist, accel, twist_mid = np.empty(6), np.empty(6), np.empty(6)
        difference = self.accel_source == "difference"
        twist_prev = self._twist
        # FK, eq. (3); θ̇ = J_l⁻¹ l̇, eq. (2) inverted; θ̈ by difference
        fk = self._forward_motion(lengths, prev, difference, (twist, accel, twist_mid))
        legs = fk.state
        jac = legs.jacobian
        self._prev_lengths = lengths
        self._twist = twist
        if not difference:
            nut_accel = self._drive_acceleration(nut, reading.enabled)
            accel = solve(jac, nut_accel)  # θ̈ ≈ J_l⁻¹ q̈ (J̇θ̇ and leg compression neglected)
        self._accel = accel
        pose = fk.pose
        if self.timing == "previous":
            now = _Sample(reading, force, fk, twist)
            at, self._previous = self._previous or now, now
            if at is not now:  # the previous instant; θ̇ the mean of the differences around it
                twist = twist_mid if at.twist is twist_prev else 0.5 * (at.twist + now.twist)
                reading, force, pose, legs = at.reading, at.force, at.fk.pose, at.fk.state
                jac = legs.jacobian
                if force_mean is not None:  # centred on that instant (plus one sample)
                    force = force_mean
        mass, bias = np.empty((6, 6)), np.empty(6)
        platform, wrench, deformation = np.empty(6), np.empty(6), np.empty(6)
        ref = self.unloaded_pose
        ks.estimate_wrench(
            twist,
            *self.dynamics.body,
            accel,
            jac,
            force,
            pose.p,
            pose.R,
            ref.p,
            ref.R,
            mass,
            bias,
            platform,
            wrench,
            deformation,
        )  # M and C θ̇ + G as PlatformDynamics.terms; eq. (4): F_e = J_lᵀ f − M θ̈ − C θ̇ − G
        return MachineState(
            t=reading.t,
            pose=pose,
            legs=legs,
            twist=twist,
            accel=accel,
            leg_force_n=force,
            nut_position_m=reading.nut_position_m,
            wrench=wrench,
            deformation=deformation,
            bias=bias,
            platform_wrench=platform,
            mass=mass,
            nut_velocity_m_s=reading.nut_velocity_m_s,
            latest_nut_position_m=nut,
            latest_nut_velocity_m_s=latest_qd,
        )


def warm_up_filtered_cells() -> None:
    """Take the first call of the filtered-cells kernel (the CAN drives' amplifiers), for a host
    that warms its kernels before a paced run: a scratch run on the simulator, whose cells come
    as samples, does not reach it (server.host.child)."""
    z, out = np.zeros(6), np.empty((3, 6))
    ks.filtered_cells(z, z, z, z, np.ones(6), z, 1.0, out[0], out[1], out[2])
