"""Factories: the one place where a machine kind and a controller kind are chosen.

Everything is assembled from plain config objects; nothing here reads the environment.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .commands import Program
from .control import ForceController, nominal_compliance
from .dynamics import PlatformDynamics
from .errors import ConfigError
from .estimator import StateEstimator
from .kinematics import Hexapod
from .limits import LimitMonitor, MachineLimits, RunLimits, Watchdog, load_limits
from .machine import Machine, SimMachine
from .machine_config import MachineConfig
from .modes import ControlModes
from .observer import StiffnessObserver
from .pacing import Pacer
from .plant import Plant
from .recorder import SampleRecorder
from .runloop import Compensation, EndOfTestMonitor, RunLoop

# The settings live in engine.settings (a profile carries them); imported from here as before.
from .settings import ControllerSettings, EstimatorSettings
from .specimens import SpecimenConfig, build_specimen
from .states import RunState
from .stiffness import DiagonalStiffnessEstimator
from .stiffness.unloading import UnloadingStiffness

if TYPE_CHECKING:
    from .can import CanConfig

MACHINE_KINDS = ("sim", "can-emulated", "can")


def build_hexapod(machine: MachineConfig) -> tuple[Hexapod, PlatformDynamics]:
    hexapod = Hexapod(machine.geometry, machine.actuator.stroke_m)
    return hexapod, PlatformDynamics(machine.inertia, hexapod)


def build_machine(
    kind: str,
    machine: MachineConfig,
    *,
    specimen: SpecimenConfig,
    seed: int = 0,
    can: CanConfig | None = None,
) -> Machine:
    """The machine factory: ``sim``, ``can-emulated`` (the CAN path against emulated drives on
    a virtual bus) or ``can`` (the real drives; the CAN file's interface and channel). The CAN
    kinds run at the CAN control rate (:func:`engine.can.can_machine_config`) and take the CAN
    file ``can`` (default: ``engine/data/can-default.yaml``)."""
    if kind == "sim":
        hexapod, dynamics = build_hexapod(machine)
        plant = Plant(machine, hexapod, dynamics, build_specimen(specimen))
        return SimMachine(machine, plant, seed=seed)
    if kind in ("can-emulated", "can"):
        from .can import build_can, build_can_emulated  # python-can only when a CAN kind is used

        if kind == "can":
            return build_can(machine, can_config=can)
        return build_can_emulated(machine, specimen=specimen, seed=seed, can_config=can)
    raise ConfigError(f"machine kind '{kind}' is not available (known: {', '.join(MACHINE_KINDS)})")


class FixedCompliance:
    """The classic controller's compliance source: the nominal K̂_e⁻¹, always (a class, not a
    closure, so a run's state can be checkpointed: engine.checkpoint pickles it)."""

    def __init__(self, compliance: NDArray[np.float64]) -> None:
        self.compliance = np.ascontiguousarray(compliance, dtype=np.float64)  # as the kernel's

    def __call__(self) -> NDArray[np.float64]:
        return self.compliance


def build_controller(
    machine: MachineConfig,
    settings: ControllerSettings,
    stiffness: StiffnessObserver,
    hexapod: Hexapod,
    dynamics: PlatformDynamics,
    *,
    modes: ControlModes | None = None,
) -> ForceController:
    """Classic PID (fixed nominal compliance) or adaptive PID (estimated compliance)."""
    inertia = np.diag(dynamics.mass_matrix(hexapod.home)).copy()
    if settings.kind == "pid":
        fixed = nominal_compliance(np.array(settings.nominal_stiffness))
        return ForceController(
            machine,
            settings.gains,
            FixedCompliance(fixed),
            hexapod,
            name="pid",
            inertia_diag=inertia,
            modes=modes,
        )
    return ForceController(
        machine,
        settings.gains,
        stiffness.compliance_matrix_now,  # read once a tick, in the control kernel
        hexapod,
        name="adaptive",
        inertia_diag=inertia,
        modes=modes,
    )


def state_timing(machine: Machine, settings: EstimatorSettings) -> str:
    """The estimator's timing for this machine: the setting, or for ``auto`` 'previous' where
    the machine delivers its load cells oversampled (the simulator with ``plant_substeps`` > 1:
    the resolved plant needs it, docs/step-halving.md) or filtered by their amplifiers (the CAN
    drives with the filtered PDO layout, ``filtered_cells``), and 'present' where it delivers one
    sample a tick (one substep, whose implicit Euler the present timing is matched to; the CAN
    drives with one force sample)."""
    if settings.state_timing != "auto":
        return settings.state_timing
    oversampled = machine.kind == "sim" and machine.config.rates.plant_substeps > 1
    oversampled = oversampled or bool(getattr(machine, "filtered_cells", False))
    return "previous" if oversampled and settings.oversampled_cells else "present"


def build_run(
    machine: Machine,
    program: Program,
    settings: ControllerSettings,
    *,
    pacer: Pacer | None = None,
    recorder: SampleRecorder | None = None,
    on_tick: Callable[[int, RunState], None] | None = None,
    machine_limits: MachineLimits | None = None,
    limits: RunLimits | None = None,
    compensation: Compensation | None = None,
    end_of_test: EndOfTestMonitor | None = None,
    gauge_length_m: float | None = None,
) -> RunLoop:
    """Assemble estimator, stiffness estimator, controller, limits and loop around a machine.

    ``machine_limits`` is the machine's (outer) layer with the watchdog (default: the packaged
    ``engine/data/limits-default.yaml``; ``engine.limits.MACHINE_OFF`` for none); ``limits`` the
    run's (inner, specimen) layer. ``compensation`` and ``end_of_test`` are the profile's
    (:meth:`engine.profile.Profile.compensation`, :meth:`~engine.profile.Profile.end_of_test`).
    The program's control modes (``Program.control``) go to the controller and the limits;
    ``gauge_length_m`` (the specimen file's ``geometry.gauge_length_m``) is needed for strain.

    Raises:
        ConfigError: a strain-controlled program without ``gauge_length_m``.
    """
    modes = ControlModes(program.control, gauge_length_m)
    cfg = machine.config
    hexapod, dynamics = build_hexapod(cfg)
    est = settings.estimator
    estimator = StateEstimator(
        cfg,
        hexapod,
        dynamics,
        timing=state_timing(machine, est),
        oversampled_cells=est.oversampled_cells,
    )
    rls = DiagonalStiffnessEstimator(
        np.array(settings.nominal_stiffness),
        forgetting=est.forgetting,
        affine=est.affine,
        change_forgetting=est.change_forgetting,
        detector_decay=est.detector_decay,
        peak_decay=est.peak_decay,
    )
    unloading = None
    if est.adaptation == "unloading":
        unloading = UnloadingStiffness(
            np.array(settings.nominal_stiffness),
            fraction=est.unloading_fraction,
            peak_decay=est.peak_decay,
        )
    stiffness = StiffnessObserver(rls, rate_hz=cfg.rates.control_rate_hz, unloading=unloading)
    controller = build_controller(cfg, settings, stiffness, hexapod, dynamics, modes=modes)
    half = cfg.actuator.stroke_m / 2
    controller.set_stroke(hexapod.home_lengths - half, hexapod.home_lengths + half)
    outer = load_limits(None) if machine_limits is None else machine_limits
    monitor = LimitMonitor(
        outer,
        limits,
        home_nut_m=hexapod.home_lengths,
        stroke_m=cfg.actuator.stroke_m,
        non_finite_action=outer.watchdog.non_finite.action,
        force_controlled=modes.force_controlled,
    )
    return RunLoop(
        machine,
        estimator,
        stiffness,
        controller,
        program,
        pacer=pacer,
        recorder=recorder,
        on_tick=on_tick,
        limits=monitor,
        watchdog=Watchdog(outer.watchdog, cfg.dt_s),
        compensation=compensation,
        end_of_test=end_of_test,
    )


def settings_for_rate(settings: ControllerSettings, rate_hz: float) -> ControllerSettings:
    """The controller settings carried to ``rate_hz`` from the 1 kHz they were tuned at.

    λ keeps its memory *time* (it is per sample, see :mod:`engine.can.rates`), and so do the
    RLS's other per-sample constants: the forgetting while a change is detected, the change
    detector's window and the gate's peak decay (at 510 Hz with their 1 kHz values the estimate
    took twice as long after the case-5.2 softening: Fz and Mz 20 % off at 0.1 s after it,
    ≤ 2.2 % with them carried). Below the tuned
    rate the feedback keeps its shape per tick: K_i keeps its step per tick, K_i Δt, and the
    wrench-error low-pass its cutoff per tick. The loop's margin is set by the integral and the
    filter against the one-tick delays, which grow with the period: at the CAN machine's 510 Hz
    the 1 kHz K_i = 120 /s and 80 Hz filter go unstable after the case-5.2 softening (error
    9–92× its pre-drop level), 61 /s and 41 Hz are stable (1.04–1.5× over the emulated bus).
    The shaping's acceleration limit keeps the change of the position step per tick, a·Δt²
    (the one-tick delays of the estimate and of the drives' interpolation then cost a shaped
    move the same per tick): 3.9 m/s² at 510 Hz. On the resolved plant at 510 Hz the
    rectangular case 5.2 on the 5× stiffer specimen overshot 5.9 % after the drop (Mx) with
    7.7 m/s² (a·Δt kept), ≤ 2.1 % with 3.9, and the paper's specimen's before/after ≤ 3.3 /
    2.0 % → ≤ 1.6 / 1.3 %; the plateaus that straddle the softening, which neither window
    judges, then reach 6.7 % (Fy, true) against 5.9 %. (15 m/s² overshot 5.7 % after the drop
    on the one-substep plant.) Unchanged at the tuned rate.
    """
    from .can.rates import TUNED_AT_HZ, forgetting_for_rate

    if rate_hz == TUNED_AT_HZ:
        return settings
    est = settings.estimator
    estimator = est.model_copy(
        update={
            name: forgetting_for_rate(getattr(est, name), rate_hz)
            for name in ("forgetting", "change_forgetting", "detector_decay", "peak_decay")
        }
    )
    update: dict[str, object] = {"estimator": estimator}
    if rate_hz < TUNED_AT_HZ:
        scale = rate_hz / TUNED_AT_HZ
        g = settings.gains
        update["gains"] = g.model_copy(
            update={
                "ki": g.ki * scale,
                "feedback_filter_hz": g.feedback_filter_hz * scale,
                "setpoint_accel_m_s2": g.setpoint_accel_m_s2 * scale**2,
            }
        )
    return settings.model_copy(update=update)
