"""Can the machine run this program on this specimen? Checked before a profile is accepted.

A force program asks the legs for force (statics, eq. 5: F = J_lᵀ f, so f = J_l⁻ᵀ F) and, through
the specimen's compliance, for motion (δ = K_e⁻¹ F, leg length change J_l δ). Both are checked at
the sampled command against the actuator force limit, the stroke (±stroke/2 about home) and the
joint cones. Displacement uses the specimen's softest scheduled state (the largest motion).

Displacement- and strain-controlled DOFs (``Program.control``, :mod:`engine.modes`) command the
motion directly (strain: ε·L, L the specimen's ``geometry.gauge_length_m``); the force DOFs'
deflection then follows from the partitioned model, δ_f = K_ff⁻¹ (F_f − K_fh x_h), and the held
DOFs' wrench, F_h = K_hh x_h + K_hf δ_f, is taken on the specimen's stiffest scheduled state
(the largest force) — on a fatigue specimen's axis capped by its cyclic stress–strain curve,
A·σ(ε), since plastic flow limits the force a strain command can raise.
Each violation names the profile field that causes it — the channel contributing most to the
worst leg — and the limit, so an API can answer 422 with both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .commands import Program
from .kinematics import Hexapod
from .linalg import solve
from .machine_config import MachineConfig
from .modes import ControlModes
from .specimens import SpecimenConfig
from .units import WRENCH_NAMES

Array = NDArray[np.float64]
MAX_SAMPLES = 40_000
SAMPLES_PER_CYCLE = 64
WINDOW_S = 2.0  # dense sampling at each segment start (see _sample_times)


@dataclass(frozen=True, slots=True)
class Violation:
    field: str  # e.g. "channels.Fz" (the caller prefixes the variant's location)
    message: str
    value: float  # SI
    limit: float  # SI


def _sample_times(program: Program) -> Array:
    """Times at which to check the command: spread over the program, and dense at each segment.

    A long program (an HCF test of 10^7 cycles) spread over MAX_SAMPLES points is sampled every
    so many whole cycles, always at the same phase, and would never see a peak. So each segment
    is also sampled at SAMPLES_PER_CYCLE per cycle for its first WINDOW_S (and the program's
    last WINDOW_S): a periodic segment repeats itself, so its first cycles show its extremes.
    """
    freqs = [i.frequency_hz for i in program.channel_info() if i.frequency_hz]
    rate = SAMPLES_PER_CYCLE * max(freqs) if freqs else 100.0
    duration = program.duration_s
    n = int(min(MAX_SAMPLES, max(200, duration * rate)))
    parts = [np.linspace(0.0, duration, n)]
    window = min(WINDOW_S, duration)
    starts = {0.0, max(0.0, duration - window)}
    for info in program.channel_info():
        starts.update(program.segment_starts(info.dof_index))
    m = int(min(MAX_SAMPLES, max(2, window * rate)))
    for t0 in sorted(starts):
        parts.append(np.linspace(t0, min(t0 + window, duration), m))
    return np.concatenate(parts)


def _blame(contrib: Array) -> str:
    """The channel with the largest share of a leg's demand."""
    return f"channels.{WRENCH_NAMES[int(np.argmax(np.abs(contrib)))]}"


def check_program(
    machine: MachineConfig, hexapod: Hexapod, program: Program, specimen: SpecimenConfig
) -> list[Violation]:
    """Every way in which ``program`` on ``specimen`` exceeds ``machine`` (empty: feasible).

    Raises:
        ConfigError: a strain-controlled program on a specimen without a gauge length.
    """
    command = program.sample_many(_sample_times(program))  # (n, 6) in each channel's unit
    modes = ControlModes(program.control, specimen.geometry.gauge_length_m)
    factors = [e.factor for e in specimen.schedule]
    softest = min([1.0, *factors])
    k_nominal = specimen.stiffness_matrix
    if modes.all_force:
        wrench = command
        compliance = solve(k_nominal * softest, np.eye(6))
        deform = wrench @ compliance.T  # δ (n, 6) m, rad
    else:
        deform = _held_response(k_nominal * softest, command, modes)[1]
        wrench = _held_response(k_nominal * max([1.0, *factors]), command, modes)[0]
        wrench = _cap_by_material(wrench, command, modes, specimen)
    jac = hexapod.jacobian(hexapod.home)
    jt_inv = solve(jac.T, np.eye(6))  # f = J_l⁻ᵀ F (eq. 5)
    out: list[Violation] = []

    leg_force = wrench @ jt_inv.T  # (n, 6)
    limit_n = machine.actuator.force_limit_n
    k, leg = np.unravel_index(int(np.argmax(np.abs(leg_force))), leg_force.shape)
    peak = float(abs(leg_force[k, leg]))
    if peak > limit_n:
        out.append(
            Violation(
                _blame(jt_inv[leg] * wrench[k]),
                f"needs {peak / 1e3:.1f} kN in leg {leg + 1}; the actuator force limit is "
                f"{limit_n / 1e3:.1f} kN",
                peak,
                limit_n,
            )
        )

    dl = deform @ jac.T  # leg length change ≈ J_l δ
    half = hexapod.stroke_m / 2
    k, leg = np.unravel_index(int(np.argmax(np.abs(dl))), dl.shape)
    need = float(abs(dl[k, leg]))
    if need > half:
        out.append(
            Violation(
                _blame(jac[leg] * deform[k]),
                f"moves leg {leg + 1} by {need * 1e3:.1f} mm on this specimen "
                f"(softest stiffness ×{softest:g}); the stroke is ±{half * 1e3:.0f} mm",
                need,
                half,
            )
        )
    else:
        worst = int(np.argmax(np.linalg.norm(deform, axis=1)))
        pose = hexapod.home.displaced(deform[worst])
        for problem in hexapod.workspace_violations(pose):
            out.append(Violation(_blame(deform[worst]), problem, 0.0, 0.0))
    return out


def _held_response(k: Array, command: Array, modes: ControlModes) -> tuple[Array, Array]:
    """(wrench, δ) of a mixed command on the linear specimen K: the held DOFs at x_h, the force
    DOFs loaded by F_f (partitioned statics, see the module docstring)."""
    held = np.array([m != "force" for m in modes.modes])
    free = ~held
    x = command * modes.scale
    deform = np.where(held, x, 0.0)
    wrench = np.where(free, command, 0.0)
    if free.any():
        k_ff = k[np.ix_(free, free)]
        rhs = command[:, free] - x[:, held] @ k[np.ix_(free, held)].T
        deform[:, free] = np.linalg.solve(k_ff, rhs.T).T
    wrench[:, held] = deform @ k[held].T
    return wrench, deform


def _cap_by_material(
    wrench: Array, command: Array, modes: ControlModes, specimen: SpecimenConfig
) -> Array:
    """A fatigue specimen's axis carries at most A·σ(ε) on its cyclic curve under strain or
    displacement control (ε = δ/L)."""
    fatigue, length = specimen.fatigue, specimen.geometry.gauge_length_m
    if fatigue is None or length is None:
        return wrench
    axis = fatigue.axis_index
    if modes.modes[axis] == "force":
        return wrench
    material = fatigue.material.build()
    curve = material.curve()
    area = float(specimen.stiffness_matrix[axis, axis]) * length / material.youngs_modulus_pa
    strain = np.abs(command[:, axis] * modes.scale[axis]) / length
    grid = np.linspace(0.0, float(strain.max(initial=0.0)), 257)  # σ(ε) is monotonic
    sigma = np.array([curve.stress(float(e)) if e > 0 else 0.0 for e in grid])
    cap = area * np.interp(strain, grid, sigma)
    out = wrench.copy()
    out[:, axis] = np.clip(wrench[:, axis], -cap, cap)
    return out
