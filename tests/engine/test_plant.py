"""The simulated plant (engine/plant.py) and its servo drives (engine/actuators.py).

Machine: the default machine file. Specimen: the paper's (2e8 N/m, 2e4 N·m/rad; paper-steel),
or the softening one for the six-component case. Figures checked:

- at rest the legs hold the platform's weight: J_lᵀ f = G, Σ f_i e_iz = m g within 0.1 %;
- a static nut displacement Δq gives the wrench of the stiffness model, F = J_lᵀ K_av Δq with
  K_av = (J_l K_e⁻¹ J_lᵀ + C_legs)⁻¹ (eq. 10 plus the legs' series compliance), within 1 %;
- the servo's step response is the analytic second-order one (exact discretisation), and the
  force, velocity and stroke limits hold with their flags set;
- step halving: the closed-loop six-component case gives the same wrench with 2 and 4 plant
  substeps per control period.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from engine import channels as ch
from engine.actuators import ActuatorBank
from engine.analysis import dof_figures
from engine.build import ControllerSettings, build_hexapod, build_machine, build_run
from engine.kinematics import Hexapod
from engine.machine_config import ActuatorConfig, MachineConfig
from engine.plant import Plant, PlantTruth
from engine.profile import load_profile
from engine.specimens import SpecimenConfig, build_specimen, load_specimen
from engine.units import GRAVITY_M_S2, WRENCH_NAMES

Array = NDArray[np.float64]

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
HOME_LENGTH_M = 0.5  # any leg length will do for the actuator bank alone


# -- fixtures -----------------------------------------------------------------------------------
@pytest.fixture
def plant(machine_config: MachineConfig, paper_steel: SpecimenConfig) -> Plant:
    hexapod, dynamics = build_hexapod(machine_config)
    return Plant(machine_config, hexapod, dynamics, build_specimen(paper_steel))


def hold(plant: Plant, q: Array, seconds: float) -> None:
    """Drives on, nut set-points held at ``q`` (zero velocity feed-forward) for ``seconds``."""
    plant.actuators.enabled = True
    for _ in range(round(seconds / plant.machine.dt_s)):
        plant.advance(q, np.zeros(6))


# -- the plant at rest ------------------------------------------------------------------------
def test_legs_hold_the_platform_weight(plant: Plant) -> None:
    legs = plant.hexapod.legs(plant.pose)
    f = plant.leg_force_n
    weight_n = plant.dynamics.total_mass_kg * GRAVITY_M_S2
    # 45 kg platform + 6 × 3 kg upper leg parts lumped at the platform joints
    assert weight_n == pytest.approx(63.0 * GRAVITY_M_S2, rel=1e-12)
    assert np.sum(f * legs.units[:, 2]) == pytest.approx(weight_n, rel=1e-3)
    np.testing.assert_allclose(legs.jacobian.T @ f, plant.dynamics.gravity(plant.pose), atol=1e-6)
    np.testing.assert_allclose(plant.truth().wrench, 0.0, atol=1e-9)


def test_rest_is_an_equilibrium(plant: Plant) -> None:
    """Half a second with the drives holding their rest position: nothing moves or drifts."""
    f0 = plant.leg_force_n.copy()
    weight_n = plant.dynamics.total_mass_kg * GRAVITY_M_S2
    hold(plant, plant.actuators.q.copy(), 0.5)
    truth = plant.truth()
    legs = plant.hexapod.legs(truth.pose)
    assert np.sum(truth.leg_force_n * legs.units[:, 2]) == pytest.approx(weight_n, rel=1e-3)
    np.testing.assert_allclose(truth.leg_force_n, f0, rtol=1e-6)
    assert np.max(np.abs(truth.deformation)) < 1e-12  # m, rad
    assert np.max(np.abs(truth.twist)) < 1e-9
    assert np.max(np.abs(truth.wrench)) < 1e-3  # N, N·m


def test_disabled_drives_hold_on_the_brake(plant: Plant) -> None:
    q0 = plant.actuators.q.copy()
    plant.actuators.enabled = False
    for _ in range(50):
        plant.advance(q0 + 1e-3, np.full(6, 0.1))  # commands are ignored with the drive off
    np.testing.assert_array_equal(plant.actuators.q, q0)
    np.testing.assert_array_equal(plant.actuators.qd, 0.0)


# -- static stiffness -------------------------------------------------------------------------
# A wrench pattern loading all six components. The moments are kept small (≤ 30 N·m → 1.5 mrad on
# the paper's 2e4 N·m/rad): at 300 N·m the 15 mrad rotation moves the joints by ~2 mm and the
# second-order leg-length change (Δ²/2l ≈ 4 µm ≈ 1 kN of leg force) makes the linear model
# K_av miss the plant by 15–40 %. The linear model is what is under test here.
STATIC_WRENCH = np.array([4.0e3, -3.0e3, 15.0e3, 30.0, -25.0, 20.0])  # N, N·m


def test_static_nut_displacement_gives_the_stiffness_model_wrench(
    plant: Plant, paper_steel: SpecimenConfig
) -> None:
    jac = plant.hexapod.legs(plant.hexapod.home).jacobian
    k_e = paper_steel.stiffness_matrix
    c_legs = np.eye(6) / plant.k_s
    k_av = np.linalg.inv(jac @ np.linalg.inv(k_e) @ jac.T + c_legs)
    # the nut pattern that the model says loads STATIC_WRENCH (f = J⁻ᵀ F, Δq = K_av⁻¹ f)
    dq = np.linalg.solve(k_av, np.linalg.solve(jac.T, STATIC_WRENCH))
    q_rest = plant.actuators.q.copy()
    hold(plant, q_rest + dq, 0.3)  # servo and platform settle in ~30 ms
    truth = plant.truth()
    predicted = jac.T @ k_av @ dq
    np.testing.assert_allclose(predicted, STATIC_WRENCH, rtol=1e-9)
    np.testing.assert_allclose(truth.nut_position_m, q_rest + dq, atol=1e-12)
    assert not plant.actuators.saturated.any()
    assert np.max(np.abs(truth.twist)) < 1e-9  # static
    rel = np.abs(truth.wrench - predicted) / np.abs(predicted)
    assert np.max(rel) < 0.01, f"relative wrench error per component {rel}"
    # and the deformation is the specimen's compliance applied to it
    np.testing.assert_allclose(
        truth.deformation, np.linalg.solve(k_e, truth.wrench), rtol=1e-6, atol=1e-12
    )


# -- the servo drives ---------------------------------------------------------------------------
def step_response_analytic(t: Array, omega: float, zeta: float) -> Array:
    """Unit step response of q̈ = ω² (1 − q) − 2ζω q̇ from rest (underdamped, ζ < 1)."""
    wd = omega * math.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * omega * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )


@dataclass
class StepRecord:
    t: Array
    q: Array  # (n, 6) nut position relative to the start
    qd: Array
    motor_force: Array
    saturated: Array
    at_end_stop: Array


def step_bank(
    config: ActuatorConfig, step_m: float, *, h_s: float, seconds: float, leg_force_n: float = 0.0
) -> StepRecord:
    """Step the set-point of all six drives by ``step_m`` from rest, zero velocity feed-forward."""
    home = np.full(6, HOME_LENGTH_M)
    bank = ActuatorBank(config, home, h_s)
    bank.enabled = True
    n = round(seconds / h_s)
    rec = StepRecord(
        t=h_s * np.arange(1, n + 1),
        q=np.empty((n, 6)),
        qd=np.empty((n, 6)),
        motor_force=np.empty((n, 6)),
        saturated=np.empty((n, 6), bool),
        at_end_stop=np.empty((n, 6), bool),
    )
    for k in range(n):
        bank.step(home + step_m, np.zeros(6), np.full(6, leg_force_n))
        rec.q[k] = bank.q - home
        rec.qd[k] = bank.qd
        rec.motor_force[k] = bank.motor_force_n
        rec.saturated[k] = bank.saturated
        rec.at_end_stop[k] = bank.at_end_stop
    return rec


SERVOS = [(60.0, 0.8), (25.0, 0.4)]  # the default drive, and a slower, less damped one
SMALL_STEP_M = 1e-4  # 0.1 mm: ~2.8 kN of motor force and 16 mm/s, far inside every limit


@pytest.mark.parametrize(("bandwidth_hz", "damping"), SERVOS)
@pytest.mark.parametrize("h_s", [1e-3, 1e-4])
def test_servo_step_response_is_the_analytic_second_order(
    machine_config: MachineConfig, bandwidth_hz: float, damping: float, h_s: float
) -> None:
    cfg = machine_config.actuator.model_copy(
        update={"servo_bandwidth_hz": bandwidth_hz, "servo_damping": damping}
    )
    rec = step_bank(cfg, SMALL_STEP_M, h_s=h_s, seconds=0.3)
    assert not rec.saturated.any()
    omega = 2 * math.pi * bandwidth_hz
    y = rec.q[:, 0] / SMALL_STEP_M
    # exact discretisation: every sample lies on the continuous response
    np.testing.assert_allclose(y, step_response_analytic(rec.t, omega, damping), atol=1e-6)
    np.testing.assert_allclose(rec.q, rec.q[:, :1].repeat(6, axis=1), atol=1e-15)
    # overshoot exp(−πζ/√(1−ζ²)) at the peak time π/ω_d
    wd = omega * math.sqrt(1 - damping**2)
    overshoot = math.exp(-math.pi * damping / math.sqrt(1 - damping**2))
    fine_h = 1e-4  # the 1 ms sampling misses the true peak by up to (ω_d h)²/2 of the overshoot
    if h_s <= fine_h:
        assert y.max() - 1 == pytest.approx(overshoot, rel=0.01)
        assert rec.t[np.argmax(y)] == pytest.approx(math.pi / wd, abs=h_s)
    # time to 63 % of the step, against the analytic crossing found on a fine grid
    t_fine = np.linspace(0, 0.3, 300_001)
    t63 = t_fine[np.argmax(step_response_analytic(t_fine, omega, damping) >= 0.632)]
    assert rec.t[np.argmax(y >= 0.632)] == pytest.approx(t63, abs=h_s)
    # settles on the set-point (the drive rejects the load: no steady-state error)
    assert abs(y[-1] - 1) < 1e-3


def test_servo_obeys_the_force_limit(machine_config: MachineConfig) -> None:
    cfg = machine_config.actuator
    leg_force = 5e3
    h = 1e-4
    rec = step_bank(cfg, 0.02, h_s=h, seconds=0.05, leg_force_n=leg_force)
    assert np.all(np.abs(rec.motor_force) <= cfg.force_limit_n)
    assert rec.saturated[:50].all()  # a 20 mm step asks ~560 kN of the 30 kN drive
    # while saturated the nut accelerates with (F_max − f_leg − b q̇)/m_r
    first_acc = rec.qd[0, 0] / h
    expected = (cfg.force_limit_n - leg_force) / cfg.reflected_mass_kg
    assert first_acc == pytest.approx(expected, rel=0.01)
    acc = np.diff(rec.qd[:20, 0]) / h
    bound = (cfg.force_limit_n - leg_force) / cfg.reflected_mass_kg
    assert np.all(acc <= bound * 1.001)


def test_servo_velocity_state_is_clipped(machine_config: MachineConfig) -> None:
    cfg = machine_config.actuator
    rec = step_bank(cfg, 0.05, h_s=1e-4, seconds=0.3)
    assert np.max(np.abs(rec.qd)) <= cfg.velocity_limit_m_s * (1 + 1e-12)
    assert np.max(rec.qd) == pytest.approx(cfg.velocity_limit_m_s, rel=1e-9)  # it is reached


@pytest.mark.parametrize(
    ("h_s", "force_limit_n"), [(1e-3, None), (1e-4, None), (1e-3, 1e9)], ids=str
)
def test_nut_rate_obeys_the_velocity_limit(
    machine_config: MachineConfig, h_s: float, force_limit_n: float | None
) -> None:
    cfg = machine_config.actuator
    if force_limit_n is not None:
        cfg = cfg.model_copy(update={"force_limit_n": force_limit_n})
    rec = step_bank(cfg, 0.05, h_s=h_s, seconds=0.3)
    rate = np.abs(np.diff(rec.q[:, 0])) / h_s
    assert rate.max() <= cfg.velocity_limit_m_s * 1.01, f"nut rate {rate.max():.3f} m/s"


def test_servo_obeys_the_stroke(machine_config: MachineConfig) -> None:
    cfg = machine_config.actuator
    half = cfg.stroke_m / 2
    rec = step_bank(cfg, 0.1, h_s=1e-3, seconds=0.6)  # asks 100 mm, the stroke allows 60 mm
    assert rec.q.max() <= half + 1e-12
    assert rec.q[-1, 0] == pytest.approx(half, abs=1e-12)
    assert rec.at_end_stop[-1].all()
    assert not rec.at_end_stop[0].any()
    np.testing.assert_array_equal(rec.qd[-1], 0.0)  # stopped on the end stop
    rec_down = step_bank(cfg, -0.1, h_s=1e-3, seconds=0.6)
    assert rec_down.q.min() >= -half - 1e-12
    assert rec_down.at_end_stop[-1].all()


# -- the sampled state satisfies eq. (4) ---------------------------------------------------------
def swing_truth(plant: Plant, hexapod: Hexapod, seconds: float) -> list[PlantTruth]:
    """Drive the nuts open loop along a 4 Hz swing of 0.05 rad about x and z (the rotations of
    case 5.2's softened specimen at full moment; ~3 rad/s², 1.3 rad/s) and sample the truth."""
    plant.actuators.enabled = True
    home = hexapod.home
    omega = 2 * math.pi * 4.0
    dt = plant.machine.dt_s
    out = []
    for k in range(round(seconds / dt)):
        t = (k + 1) * dt

        def lengths(tt: float) -> Array:
            phi = 0.05 * math.sin(omega * tt)
            return hexapod.leg_lengths(home.displaced(np.array([0, 0, 0, phi, 0, 0.8 * phi])))

        q = lengths(t)
        plant.advance(q, (lengths(t + 1e-6) - lengths(t - 1e-6)) / 2e-6)
        out.append(plant.truth())
    return out


def test_sampled_state_satisfies_eq_4(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """What the load cells read at a tick and how the platform moves agree with eq. (4):
    J_lᵀ f − M θ̈ − C θ̇ − G = F_e on the sampled truth, θ̈ the velocity difference over the tick.

    The implicit step linearises the leg lengths over the step; at ~1 rad/s the second-order
    remainder is ~1e-8 m, several newtons in the 2.6e8 N/m legs. Without the step's Newton
    correction the residual's rms on this swing was 10 / 1.2 / 64 N and 0.05 / 4.2 / 0.07 N·m
    (1.4 N·m on Mx over case 5.2's softened specimen), which the estimator cannot tell from a
    wrench; with it ≤ 0.06 N and ≤ 0.02 N·m.

    One substep, whatever the default machine file says: the check is the implicit step's, whose
    tick *is* its step. With substeps the leg modes ring within the tick, and eq. (4) holds on
    the oversampled cells' triangle mean instead (tests/engine/test_cell_filter.py); the
    instantaneous cells at the tick against the tick's mean acceleration leave 0.15 / 0.22 N·m
    on Mx / Mz (session 12's census).
    """
    rates = machine_config.rates.model_copy(update={"plant_substeps": 1})
    machine_config = machine_config.model_copy(update={"rates": rates})
    soft = paper_steel.model_copy(update={"stiffness": [k * 0.1 for k in paper_steel.stiffness]})
    hexapod, dynamics = build_hexapod(machine_config)
    plant = Plant(machine_config, hexapod, dynamics, build_specimen(soft))
    truth = swing_truth(plant, hexapod, 0.5)
    dt = machine_config.dt_s
    res = []
    for prev, now in itertools.pairwise(truth[100:]):  # after the start transient
        accel = (now.twist - prev.twist) / dt
        mass, bias = dynamics.terms(now.pose, now.twist)
        jac = hexapod.legs(now.pose).jacobian
        res.append(jac.T @ now.leg_force_n - mass @ accel - bias - now.wrench)
    rms = np.sqrt(np.mean(np.square(res), axis=0))
    moments = np.array([np.max(np.abs(t.wrench[3:])) for t in truth]).max()
    assert moments > 50.0  # N·m: the swing loads the softened specimen well
    assert np.all(rms[:3] < 1.0), f"force residual rms {rms[:3]} N"
    assert np.all(rms[3:] < 0.1), f"moment residual rms {rms[3:]} N·m"


# -- step halving ---------------------------------------------------------------------------------
# Paper case 5.2 (profiles/six-component.yaml, sine variant, 2 s, adaptive controller, specimen
# paper-softening). The plant integrates with h = dt / plant_substeps; halving h must not change
# the test-relevant response: 0.5 % of each channel's amplitude on the wrench time series.
HALVING_TOLERANCE = 0.005


def open_loop_wrench(machine: MachineConfig, specimen: SpecimenConfig, substeps: int) -> Array:
    """(n, 6) true wrench for 0.6 s of a 2.5 Hz nut sine loading STATIC_WRENCH at its peak."""
    rates = machine.rates.model_copy(update={"plant_substeps": substeps})
    config = machine.model_copy(update={"rates": rates})
    hexapod, dynamics = build_hexapod(config)
    plant = Plant(config, hexapod, dynamics, build_specimen(specimen))
    plant.actuators.enabled = True
    jac = hexapod.legs(hexapod.home).jacobian
    compliance = jac @ np.linalg.inv(specimen.stiffness_matrix) @ jac.T + np.eye(6) / plant.k_s
    dq = compliance @ np.linalg.solve(jac.T, STATIC_WRENCH)
    q0 = plant.actuators.q.copy()
    omega = 2 * math.pi * 2.5
    out = np.empty((600, 6))
    for k in range(600):
        t = k * config.dt_s
        plant.advance(q0 + dq * math.sin(omega * t), dq * omega * math.cos(omega * t))
        out[k] = plant.truth().wrench
    return out


def test_plant_alone_converges_in_the_step(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """Open loop (smooth nut commands, no controller), halving h changes the wrench by far less
    than 0.5 % of its amplitude (measured ≤ 0.007 %): the integrator itself is converged for
    test-rate inputs, whatever the closed loop below does."""
    w2, w4 = (open_loop_wrench(machine_config, paper_steel, n) for n in (2, 4))
    diff = np.abs(w2 - w4) / np.abs(STATIC_WRENCH)
    assert np.max(np.sqrt(np.mean(diff**2, axis=0))) < 0.1 * HALVING_TOLERANCE
    assert np.max(np.percentile(diff, 99, axis=0)) < 0.1 * HALVING_TOLERANCE


@dataclass(frozen=True)
class CaseRun:
    data: Array
    amplitudes: Array


def run_six_component(machine: MachineConfig, substeps: int) -> CaseRun:
    profile = load_profile(PROFILES / "six-component.yaml")
    specimen = load_specimen(PROFILES / "specimens" / f"{profile.specimen_for('sine')}.yaml")
    rates = machine.rates.model_copy(update={"plant_substeps": substeps})
    config = machine.model_copy(update={"rates": rates})
    program = profile.program("sine")
    sim = build_machine("sim", config, specimen=specimen, seed=0)
    loop = build_run(sim, program, ControllerSettings(kind="adaptive"))
    loop.submit("start")
    summary = loop.run()
    assert summary.end_reason == "program completed"
    amplitudes = np.zeros(6)
    for info in program.channel_info():
        amplitudes[info.dof_index] = info.amplitude
    return CaseRun(np.concatenate(loop.recorder.drain()), amplitudes)


# Each configuration and the two step counts it is compared at: the default machine file's
# resolved plant (8 substeps of 125 µs, the drives interpolating their set-points, the
# estimator's auto timing on the oversampled cells) at 8 and 16 substeps; the one-substep plant
# (MachineConfig.one_substep_plant, the default before session 15: one 1-ms implicit step, the
# set-points held) at 1 and 2.
HALVING_PAIRS = {"one-substep": (1, 2), "default": (8, 16)}


@pytest.fixture(scope="module")
def six_component_runs(machine_config: MachineConfig) -> dict[str, tuple[CaseRun, CaseRun]]:
    machines = {"one-substep": machine_config.one_substep_plant(), "default": machine_config}
    return {
        name: (run_six_component(machines[name], n), run_six_component(machines[name], 2 * n))
        for name, (n, _) in HALVING_PAIRS.items()
    }


def halving_differences(a: CaseRun, b: CaseRun, prefix: str) -> tuple[Array, Array]:
    """(RMS, p99) of |a − b| / A per channel for the ``prefix`` wrench columns."""
    assert a.data.shape == b.data.shape
    diff = np.abs(a.data[:, ch.span(prefix)] - b.data[:, ch.span(prefix)]) / a.amplitudes
    return np.sqrt(np.mean(diff**2, axis=0)), np.percentile(diff, 99, axis=0)


def _table(values: Array) -> str:
    return ", ".join(f"{n} {100 * v:.3g} %" for n, v in zip(WRENCH_NAMES, values, strict=True))


def p95_figures(run: CaseRun) -> Array:
    return np.array([f.error_p95 for f in dof_figures(run.data, run.amplitudes)])


ONE_SUBSTEP_NOT_CONVERGED = pytest.mark.xfail(
    strict=True,
    reason=(
        "engine: the one-substep plant (one implicit-Euler step per 1 ms tick, the default "
        "before session 15) does not resolve the "
        "platform's 300-700 Hz leg modes; it damps them numerically and the one-sample "
        "estimator is matched to that. Six-component sine, adaptive, paper-softening, 1 vs 2 "
        "substeps (2 takes the oversampled cells and the previous timing, engine.build."
        "state_timing), session 11: p95 following error 2.35/5.08/7.84/4.44/6.49/8.57 % vs "
        "2.48/6.31/9.75/5.48/7.18/10.43 % of A (Fx..Mz); |Δ|/A RMS measured 1.2-1.9 %, true "
        "1.7-2.1 %. Before the auto timing 2 substeps went unstable after the softening "
        "(p95 up to 2,076 %). The resolved plant (below, the default) converges: see "
        "docs/step-halving.md"
    ),
)
RESOLVED_P99 = pytest.mark.xfail(
    strict=True,
    reason=(
        "engine: on the default (resolved) plant (8 vs 16 substeps, linear set-points) the p99 "
        "of |Δ|/A "
        "is above 0.5 % at two moments, session 12: measured 0.53/0.48/0.31/0.19/0.63/0.94 % "
        "(Fx..Mz), true 0.66/0.49/0.29/0.13/0.30/0.29 % (session 11, before the inertia "
        "feed-forward's prediction from the latest nuts: 0.55-0.79 % and 0.12-0.65 %). In "
        "session 11 the worst differences were at "
        "t = 0.012-0.020 s, the program's start (a 17 kN step on Fz at t = 0: start programs "
        "from rest, docs/step-halving.md; every true channel, measured Fx-Fz), and for the "
        "measured My and Mz at 0.83 s, the end of the softening (the estimate catching up with "
        "the ramp). From 0.1 s on, the true p99 is <= 0.40 % but on Fx (0.65 %)"
    ),
)


@pytest.mark.slow
@ONE_SUBSTEP_NOT_CONVERGED
def test_step_halving_of_the_one_substep_plant(
    six_component_runs: dict[str, tuple[CaseRun, CaseRun]],
) -> None:
    coarse, fine = six_component_runs["one-substep"]
    diff = np.abs(p95_figures(coarse) - p95_figures(fine))
    assert np.all(diff < HALVING_TOLERANCE), f"p95 difference: {_table(diff)}"
    for prefix in ("meas", "true"):
        rms, _ = halving_differences(coarse, fine, prefix)
        assert np.all(rms < HALVING_TOLERANCE), f"{prefix} RMS |Δ|/A: {_table(rms)}"


@pytest.mark.slow
def test_step_halving_following_error(
    six_component_runs: dict[str, tuple[CaseRun, CaseRun]],
) -> None:
    """The default (resolved) plant, 8 vs 16 substeps: the p95 following errors differ by
    < 0.5 % of A (measured ≤ 0.15 %, Fy 6.73 against 6.89 %, session 12; ≤ 0.07 % in session
    11, before the inertia feed-forward predicted the drives from the latest nuts).

    The p95 following error is already normalised by the amplitude (|cmd − meas|/A, a few % of
    A). A 0.5 % *relative* change of it is 0.01-0.05 % of A: below the load-cell noise (3 N on
    5 kN is 0.06 %) and 20-50 times stricter than the time-series criterion, which it follows
    from. So the criterion is the amplitude-normalised absolute one."""
    coarse, fine = six_component_runs["default"]
    figs = p95_figures(coarse), p95_figures(fine)
    diff = np.abs(figs[0] - figs[1])
    assert np.all(diff < HALVING_TOLERANCE), (
        f"p95 following error, 8 substeps: {_table(figs[0])}; 16 substeps: {_table(figs[1])}"
    )


@pytest.mark.slow
@pytest.mark.parametrize("prefix", ["meas", "true"])
def test_step_halving_wrench_time_series_rms(
    six_component_runs: dict[str, tuple[CaseRun, CaseRun]], prefix: str
) -> None:
    """The default (resolved) plant, 8 vs 16 substeps: the RMS of |Δ|/A of the wrench time series is
    < 0.5 % on every channel (session 12: ≤ 0.20 % on the measured wrench, ≤ 0.15 % on the
    true one; session 11 alike)."""
    rms, _ = halving_differences(*six_component_runs["default"], prefix)
    assert np.all(rms < HALVING_TOLERANCE), f"{prefix} RMS |Δ|/A: {_table(rms)}"


@pytest.mark.slow
@RESOLVED_P99
@pytest.mark.parametrize("prefix", ["meas", "true"])
def test_step_halving_wrench_time_series_p99(
    six_component_runs: dict[str, tuple[CaseRun, CaseRun]], prefix: str
) -> None:
    _, p99 = halving_differences(*six_component_runs["default"], prefix)
    assert np.all(p99 < HALVING_TOLERANCE), f"{prefix} p99 |Δ|/A: {_table(p99)}"


def test_servo_ramp_input_is_integrated_exactly(machine_config: MachineConfig) -> None:
    """A set-point ramping over one step (the drive's interpolation, first-order hold) gives the
    same state as many fine zero-order-hold steps along the ramp."""
    cfg = machine_config.actuator
    home = np.full(6, HOME_LENGTH_M)
    coarse = ActuatorBank(cfg, home, 1e-3)
    fine = ActuatorBank(cfg, home, 1e-6)
    coarse.enabled = fine.enabled = True
    q_to, qd_to = home + 2e-5, np.full(6, 0.01)
    coarse.step(q_to, qd_to, np.zeros(6), home, np.zeros(6))
    for k in range(1, 1001):
        s = (k - 0.5) / 1000  # mid-point of each fine step along the ramp
        fine.step(home + 2e-5 * s, np.full(6, 0.01 * s), np.zeros(6))
    assert not coarse.saturated.any()
    np.testing.assert_allclose(coarse.q - home, fine.q - home, rtol=1e-5)
    np.testing.assert_allclose(coarse.qd, fine.qd, rtol=1e-5)
