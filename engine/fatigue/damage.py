"""Miner's rule and the end-of-life stiffness loss.

Palmgren–Miner: each counted cycle i with life N_f,i adds count_i / N_f,i to the damage D; the
specimen fractures when D reaches 1. Below the endurance limit N_f = ∞ and a cycle adds nothing.

Stiffness (continuum-damage reading σ = s(D)·σ_eff, applied to the whole specimen response):

    s(D) = 1                                         for D ≤ D0
    s(D) = 1 − k ((D − D0)/(1 − D0))^m               for D0 < D < 1

so the stiffness starts to fall at D0 (a macro-crack forming; D0 = 0.9 by default) and has lost the
fraction k when D reaches 1, where the fracture ramp of :mod:`engine.specimens.base` takes over.
The power m shapes the drop like the late, accelerating part of crack growth (m = 2 by default).
Under force control the softening raises the effective stress and so the damage rate, which
brings fracture forward (by ~6 % of life with the defaults; ~13 % with D0 = 0.8); under strain
control it shows up as the falling load the end-of-test criterion watches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .counting import CountedCycle
from .life import LifeModel


@dataclass(frozen=True, slots=True)
class Softening:
    """s(D) above; ``onset_damage`` D0 in [0, 1), ``loss_at_failure`` k in [0, 1), m > 0."""

    onset_damage: float = 0.9
    loss_at_failure: float = 0.5
    exponent: float = 2.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.onset_damage < 1.0:
            raise ValueError(f"onset_damage={self.onset_damage} must be in [0, 1)")
        if not 0.0 <= self.loss_at_failure < 1.0:
            raise ValueError(f"loss_at_failure={self.loss_at_failure} must be in [0, 1)")
        if not self.exponent > 0:
            raise ValueError(f"exponent={self.exponent} must be > 0")

    def factor(self, damage: float) -> float:
        d0 = self.onset_damage
        if damage <= d0:
            return 1.0
        u = min(1.0, (damage - d0) / (1.0 - d0))
        return 1.0 - self.loss_at_failure * u**self.exponent


@dataclass(frozen=True, slots=True)
class CycleDamage:
    """One counted cycle in strain and stress, its life and the damage it did."""

    count: float
    strain_amplitude: float
    mean_strain: float
    stress_amplitude_pa: float
    mean_stress_pa: float
    cycles_to_failure: float
    damage: float


class MinerDamage:
    """D = Σ count / N_f over counted cycles (effective stresses, see :mod:`.damage`)."""

    def __init__(self, life: LifeModel) -> None:
        self.life = life
        self.reset()

    def reset(self) -> None:
        self.damage = 0.0
        self.cycles = 0.0  # counted cycles, halves included
        self.last: CycleDamage | None = None

    def add(self, cycle: CountedCycle) -> CycleDamage:
        ea = 0.5 * cycle.range
        sa, sm = cycle.stress_amplitude_pa, cycle.mean_stress_pa
        nf = self.life.cycles_to_failure(strain_amplitude=ea, stress_amplitude=sa, mean_stress=sm)
        dd = 0.0 if math.isinf(nf) else cycle.count / nf
        self.damage += dd
        self.cycles += cycle.count
        rec = CycleDamage(cycle.count, ea, cycle.mean, sa, sm, nf, dd)
        self.last = rec
        return rec
