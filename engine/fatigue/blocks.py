"""Block loading and load spectra: constant-amplitude levels played as a repeating block program,
and the Miner life of that program predicted offline.

A *block* is ``cycles`` whole cycles of one level (amplitude and mean, N or N·m under force
control, m/m under strain control) at one frequency; a *pass* is the sequence of blocks, and the
program repeats it (``repeat`` passes, or until failure or runout), as the block or program
editor of a commercial console does (MTS TestSuite, Instron WaveMatrix). Each block starts at
a cycle boundary (the upward mean crossing, θ ≡ 0) and its first quarter period rises from the
previous block's end value to its own peak (:class:`engine.waveforms.SineBlock`), so the
command has no step where two levels meet and a block of n cycles is exactly n cycles.

A *spectrum* is a table of levels with the cycles each has per pass, played as a block program
in one of these orders (``order``):

* ``low-high-low`` (default): the levels from the lowest to the highest and back, each level's
  cycles split in two halves (the highest level once, in the middle) — the sequence of the
  Gassner block-program test (8-step program, DIN 50100 / LBF practice). It is the usual choice
  because it is symmetric: no pass starts or ends on its largest level, so the sequence effects
  of a one-sided order (an overload's crack-growth retardation after a high–low step, the
  acceleration of low–high) are not built into every pass, and it is deterministic, so a
  repeated test is the same test;
* ``as-given`` (the table's order), ``low-high``, ``high-low``;
* ``random``: the table's rows shuffled once with ``seed`` (numpy's PCG64) and that order
  repeated every pass — random in the order of levels, yet one pass long and reproducible (a
  fresh shuffle per pass would make the program as long as the test).

Levels are ordered by their peak (ties: by the valley).

Offline life (:func:`predict_block_life`): one pass as its sequence of turning points
(peak, valley per cycle), rearranged to start and end at its largest peak — the repeating
history of ASTM E1049 §X1, so that the largest cycle, which closes across passes, is counted
whole — counted by rainflow (:func:`.counting.count_block`, the maintained ``rainflow``
package), and Miner's sum D_pass = Σ count/N_f with the material's life model. The program then
fails after 1/D_pass passes. The largest rainflow cycle of a two-level program runs from the
high level's peak to the low level's valley, once a pass: rainflow counts it, a plain
Σ n_i/N_i over the blocks (:attr:`BlockLifePrediction.block_damage_per_pass`) does not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..commands import PeriodicSegment, Program
from ..waveforms import SineBlock, TriangleBlock
from .counting import count_block
from .life import LifeModel

Array = NDArray[np.float64]
BlockShape = Literal["sine", "triangle"]
BlockOrder = Literal["low-high-low", "as-given", "low-high", "high-low", "random"]
BLOCK_ORDERS: tuple[BlockOrder, ...] = (
    "low-high-low",
    "as-given",
    "low-high",
    "high-low",
    "random",
)


@dataclass(frozen=True, slots=True)
class BlockLevel:
    """One block: ``cycles`` whole cycles of ``mean ± amplitude`` at ``frequency_hz``."""

    amplitude: float
    mean: float
    cycles: int
    frequency_hz: float

    def __post_init__(self) -> None:
        if not (self.amplitude > 0 and math.isfinite(self.amplitude)):
            raise ValueError(f"block amplitude={self.amplitude} must be a finite number > 0")
        if self.cycles < 1:
            raise ValueError(f"block cycles={self.cycles} must be >= 1")
        if not self.frequency_hz > 0:
            raise ValueError(f"block frequency_hz={self.frequency_hz} must be > 0")

    @property
    def peak(self) -> float:
        return self.mean + self.amplitude

    @property
    def valley(self) -> float:
        return self.mean - self.amplitude

    @property
    def duration_s(self) -> float:
        return self.cycles / self.frequency_hz


def order_levels(
    levels: Sequence[BlockLevel], order: BlockOrder, seed: int | None = None
) -> list[BlockLevel]:
    """One pass of a spectrum table in the given order (see the module docstring)."""
    rows = list(levels)
    by_size = sorted(rows, key=lambda b: (b.peak, -b.valley))
    if order == "as-given":
        return rows
    if order == "low-high":
        return by_size
    if order == "high-low":
        return by_size[::-1]
    if order == "random":
        perm = np.random.default_rng(seed).permutation(len(rows))
        return [rows[int(i)] for i in perm]
    *lower, top = by_size
    up = [(b, b.cycles // 2) for b in lower]  # a level of 1 cycle has no half on the way up
    down = [(b, b.cycles - b.cycles // 2) for b in reversed(lower)]
    return [_with_cycles(b, n) for b, n in (*up, (top, top.cycles), *down) if n > 0]


def _with_cycles(b: BlockLevel, n: int) -> BlockLevel:
    return BlockLevel(b.amplitude, b.mean, n, b.frequency_hz)


def block_segments(
    levels: Sequence[BlockLevel], shape: BlockShape = "sine"
) -> list[PeriodicSegment]:
    """The command segments of one pass (their lead-ins resolved by the channel)."""
    cls = SineBlock if shape == "sine" else TriangleBlock
    return [
        cls(amplitude=b.amplitude, mean=b.mean, frequency_hz=b.frequency_hz, cycles=b.cycles)
        for b in levels
    ]


def program_levels(program: Program, channel: str) -> list[BlockLevel]:
    """The blocks of one pass of a channel's block program: its repeated periodic segments
    (as they run from the second pass on), or without a repeat all its periodic segments.

    Raises:
        ValueError: a periodic segment without a whole number of cycles, or none at all.
    """
    r = program.repeat_layout(channel)
    segs = program.resolved(channel) if r is None else r.again
    out: list[BlockLevel] = []
    for seg in segs:
        if isinstance(seg, PeriodicSegment) and seg.amplitude > 0.0:
            if seg.cycles is None or seg.cycles != int(seg.cycles):
                raise ValueError(f"{channel}: a {seg.kind} of {seg.cycles} cycles is no block")
            out.append(BlockLevel(seg.amplitude, seg.mean, int(seg.cycles), seg.frequency_hz))
    if not out:
        raise ValueError(f"{channel}: no block to count")
    return out


def pass_turning_points(levels: Sequence[BlockLevel]) -> Array:
    """One pass as turning points: peak, valley of every cycle of every block, in order."""
    return np.concatenate([np.tile([b.peak, b.valley], b.cycles) for b in levels])


@dataclass(frozen=True, slots=True)
class CountedBin:
    """Identical rainflow cycles of one pass (count summed) and the damage they do."""

    range: float  # of the counted quantity (N or N·m; m/m under strain control)
    mean: float
    count: float
    strain_amplitude: float
    stress_amplitude_pa: float
    mean_stress_pa: float
    cycles_to_failure: float
    damage: float


@dataclass(frozen=True, slots=True)
class BlockLifePrediction:
    """Miner's rule for a block program (see the module docstring).

    Attributes:
        cycles_per_pass: cycles of one pass.
        damage_per_pass: D of one pass, rainflow cycles of the repeating history.
        block_damage_per_pass: Σ n_i/N_f,i over the blocks (no cycles across blocks).
        counted: the rainflow cycles of one pass, largest range first.
    """

    cycles_per_pass: int
    damage_per_pass: float
    block_damage_per_pass: float
    counted: tuple[CountedBin, ...]

    @property
    def passes_to_failure(self) -> float:
        """1/D_pass (inf when no cycle does damage)."""
        return math.inf if self.damage_per_pass == 0.0 else 1.0 / self.damage_per_pass

    @property
    def cycles_to_failure(self) -> float:
        return self.cycles_per_pass * self.passes_to_failure

    def damage_after(self, passes: float) -> float:
        """D after a number of passes (Miner's sum is linear in the passes)."""
        return passes * self.damage_per_pass


def predict_block_life(
    levels: Sequence[BlockLevel],
    life: LifeModel,
    *,
    area_m2: float | None = None,
    control: Literal["force", "strain"] = "force",
) -> BlockLifePrediction:
    """The Miner life of a block program (one pass, repeated).

    Args:
        levels: one pass (:func:`order_levels`, :func:`program_levels`).
        life: the material's life model (the specimen's, :class:`.life.LifeModel`).
        area_m2: the stress area; needed under force control (σ = F/A).
        control: ``force``: levels in N, stress amplitude and mean from F/A and the strain
            amplitude on the stable cyclic curve, ε_a = ε(σ_a) (Masing loops); ``strain``:
            levels in m/m, σ_a = σ(ε_a) on the cyclic curve and the mean stress taken as 0
            (strain control lets a mean stress relax).

    Raises:
        ValueError: force control without ``area_m2``.
    """
    if control == "force" and not (area_m2 is not None and area_m2 > 0):
        raise ValueError("force control needs the stress area area_m2 > 0")
    curve = life.material.curve()

    def damage(rng: float, mean: float, count: float) -> CountedBin:
        if control == "force":
            assert area_m2 is not None
            sa, sm = 0.5 * rng / area_m2, mean / area_m2
            ea = curve.strain(sa)
        else:
            ea, sm = 0.5 * rng, 0.0
            sa = curve.stress(ea)
        nf = life.cycles_to_failure(strain_amplitude=ea, stress_amplitude=sa, mean_stress=sm)
        d = 0.0 if math.isinf(nf) else count / nf
        return CountedBin(rng, mean, count, ea, sa, sm, nf, d)

    pts = pass_turning_points(levels)
    k = int(np.argmax(pts))
    history = np.concatenate([pts[k:], pts[:k], pts[k : k + 1]])
    merged: dict[tuple[float, float], float] = {}
    for rng, mean, count in count_block(history):
        key = (float(rng), float(mean))
        merged[key] = merged.get(key, 0.0) + count
    counted = sorted(
        (damage(rng, mean, n) for (rng, mean), n in merged.items()), key=lambda c: -c.range
    )
    per_block = sum(damage(2.0 * b.amplitude, b.mean, b.cycles).damage for b in levels)
    return BlockLifePrediction(
        cycles_per_pass=sum(b.cycles for b in levels),
        damage_per_pass=sum(c.damage for c in counted),
        block_damage_per_pass=per_block,
        counted=tuple(counted),
    )
