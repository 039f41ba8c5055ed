"""The machine interface and the simulated machine.

Everything above this module (estimator, controllers, run loop) talks to a :class:`Machine`: read
the sensors, write a leg command, enable or disable the drives. The simulator and the CAN machine
implement it; which one is chosen once, in a factory (:func:`engine.build.build_machine`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from . import kernels_sensing as ks
from .machine_config import MachineConfig, SensorConfig
from .plant import Plant, PlantTruth
from .records import tick_record

Array = NDArray[np.float64]


@tick_record
class Reading:
    """One sample of every sensor, taken at the start of a control tick."""

    t: float
    leg_force_n: Array  # load cells, raw (offset included; tare is the estimator's business)
    nut_position_m: Array  # motor encoders as leg length at the nut
    nut_velocity_m_s: Array  # the drive's velocity actual value at the sample
    enabled: bool
    fault: str | None = None
    # The same cells oversampled: N samples over the period just ended, oldest first (N × 6,
    # the last row is leg_force_n), as an oversampling terminal delivers them per bus cycle;
    # None where the hardware gives only the sample (the CAN drives).
    leg_force_oversampled_n: Array | None = None
    # The cells through their amplifier's filters (:class:`CellAmplifier`), raw, where the
    # amplifier filters its own oversampled converter (the CAN drives' analog inputs with the
    # filtered PDO layout): a first-order low-pass with the strut's τ = c_s/k_s, and the
    # triangle (sinc²) mean over the last two control periods. None elsewhere.
    leg_force_lowpass_n: Array | None = None
    leg_force_sinc2_n: Array | None = None


def mean_reading(readings: Sequence[Reading]) -> Reading:
    """The mean forces, positions and velocities of readings taken at rest, with the last one's
    time and drive state (a tare averages the cells' noise this way)."""
    if not readings:
        raise ValueError("mean_reading needs at least one reading")
    last = readings[-1]
    if len(readings) == 1:
        return last
    blocks = [r.leg_force_oversampled_n for r in readings if r.leg_force_oversampled_n is not None]
    same = len(blocks) == len(readings) and len({b.shape for b in blocks}) == 1
    lowpass = [r.leg_force_lowpass_n for r in readings if r.leg_force_lowpass_n is not None]
    sinc2 = [r.leg_force_sinc2_n for r in readings if r.leg_force_sinc2_n is not None]
    filtered = len(lowpass) == len(sinc2) == len(readings)
    return Reading(
        t=last.t,
        leg_force_n=np.mean([r.leg_force_n for r in readings], axis=0),
        nut_position_m=np.mean([r.nut_position_m for r in readings], axis=0),
        nut_velocity_m_s=np.mean([r.nut_velocity_m_s for r in readings], axis=0),
        enabled=last.enabled,
        fault=last.fault,
        leg_force_oversampled_n=np.mean(blocks, axis=0) if same else None,
        leg_force_lowpass_n=np.mean(lowpass, axis=0) if filtered else None,
        leg_force_sinc2_n=np.mean(sinc2, axis=0) if filtered else None,
    )


@tick_record
class LegCommand:
    """Leg position set-points with velocity feed-forward (cyclic synchronous position)."""

    position_m: Array
    velocity_m_s: Array


@runtime_checkable
class Machine(Protocol):
    """The narrow interface every machine implements."""

    kind: str
    config: MachineConfig

    def read(self) -> Reading: ...
    def write(self, command: LegCommand) -> None: ...
    def enable(self) -> None: ...
    def disable(self) -> None: ...
    def close(self) -> None: ...
    def start_test_clock(self) -> None:
        """The program starts now (after the tare): a simulated specimen counts its schedule
        from here; a real machine has nothing to do."""


@runtime_checkable
class TruthSource(Protocol):
    """Implemented by simulated machines only: ground truth for checking results."""

    def truth(self) -> PlantTruth: ...


class LoadCells:
    """Strain-gauge load cells: offset, white noise and ADC quantisation."""

    BLOCK = 4096

    def __init__(self, config: SensorConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self.offset_n = rng.uniform(
            -config.load_cell_offset_max_n, config.load_cell_offset_max_n, 6
        )
        self._q = config.load_cell_quantum_n
        self._lim = config.load_cell_range_n
        self._noise = np.empty((0, 6))
        self._i = 0
        self._drawn_from: Mapping[str, Any] | None = None  # the RNG's state before this block

    def measure(self, force_n: Array) -> Array:
        """One sample: (f + offset + noise) quantised and clipped."""
        return self.measure_oversampled(force_n[np.newaxis])[-1]

    def measure_oversampled(self, forces_n: Array) -> Array:
        """N samples over one period (N × 6, oldest first; with one row, exactly
        :meth:`measure`). The noise is drawn once per period and carried by every sample: the
        amplifier's noise lies below the tick rate, and a run's noise is then the same whatever
        the plant's substep count, so halving the step compares like with like."""
        out = np.empty_like(forces_n)
        # Quantised (np.rint, as np.round for 0 decimals) and clipped in one compiled call.
        ks.load_cell_block(forces_n, *self.block_arguments(), out)
        return out

    def block_arguments(self) -> tuple[Array, Array, float, float]:
        """The next period's (offset, noise, quantum, range) for the compiled block
        (:func:`engine.kernels_sensing.load_cell_block`): the period's noise drawn."""
        if self._i >= len(self._noise):
            self._drawn_from = self._rng.bit_generator.state
            self._noise = self._rng.standard_normal((self.BLOCK, 6)) * self.config.load_cell_noise_n
            self._i = 0
        noise = self._noise[self._i]
        self._i += 1
        return self.offset_n, noise, self._q, self._lim

    def __getstate__(self) -> dict[str, object]:
        """Pickled (a run's checkpoint) without the pre-drawn noise block (196 kB): the RNG's
        state before the block is kept, and the same block is drawn again on unpickling."""
        state = dict(self.__dict__)
        if self._drawn_from is not None:
            state["_noise"] = None
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        if self._noise is None:
            rng = np.random.Generator(type(self._rng.bit_generator)())
            rng.bit_generator.state = self._drawn_from
            self._noise = rng.standard_normal((self.BLOCK, 6)) * self.config.load_cell_noise_n


def sinc2_weights(n: int) -> Array:
    """The triangle (sinc²) weights of the last 2N − 1 samples, newest first: two moving
    averages of N cascaded, min(m + 1, 2N − 1 − m)/N² (the central second difference's own)."""
    return np.array([min(m + 1, 2 * n - 1 - m) for m in range(2 * n - 1)], dtype=np.float64) / n**2


class CellAmplifier:
    """A load-cell amplifier that filters its own oversampled converter: N samples per control
    period (synchronised to it, as a drive's analog input is to the SYNC) through

    - a first-order low-pass of time constant ``tau_s``: with τ = c_s/k_s, k_s times the strut
      deflection (the leg is a spring and a damper, f = k_s s + c_s ṡ), from which the master
      takes the leg length l = q − s;
    - the triangle (sinc²) mean of the last 2N − 1 samples, i.e. two moving averages of one
      period cascaded, the usual decimation filter of an oversampling converter: the weights of
      the central second difference, so eq. (4) balances with θ̈ by differences at the leg modes
      (:mod:`engine.estimator`).

    The same arithmetic as the estimator's use of an oversampled block
    (:func:`engine.kernels_sensing.cell_filters`), in raw units (the tare is the master's).
    """

    def __init__(self, samples_per_period: int, period_s: float, tau_s: Array) -> None:
        n = samples_per_period
        if n < 2:
            raise ValueError(f"a sinc² amplifier needs 2 or more samples a period, not {n}")
        self.samples_per_period = n
        self.tau_s = np.asarray(tau_s, dtype=np.float64).copy()  # each leg's, as configured
        self._weights = sinc2_weights(n)
        self._a = self.tau_s / (period_s / n)
        self._tail = np.zeros((n - 1, 6))
        self._lowpass = np.zeros(6)
        self._started = False
        self._zero = np.zeros(6)

    def filter(self, block: Array) -> tuple[Array, Array]:
        """(low-pass, triangle mean) after the period's N samples (N × 6, oldest first)."""
        mean = np.empty(6)
        ok = ks.cell_filters(
            block, self._zero, self._tail, self._lowpass, self._weights, self._a,
            self._started, mean,
        )  # fmt: skip
        if not ok:  # the converter's value is passed on: the master's watchdog judges it
            mean[:] = np.nan
            self._lowpass[:] = np.nan
            self._started = False
        else:
            self._started = True
        return self._lowpass.copy(), mean


class Encoders:
    """Absolute motor encoders read as nut position (counts × lead / counts per rev), and the
    drive's velocity actual value (CiA 402 0x606C, in counts per second).

    A servo drive estimates its velocity in its own loops at tens of kHz, so the velocity it
    reports is the nut's at the sample, not the mean over the control period (the position
    difference): the estimator's strut law (:func:`engine.kernels_sensing.leg_lengths`) needs
    that instantaneous value where the nut accelerates.
    """

    def __init__(self, counts_per_rev: int, lead_m: float) -> None:
        self.quantum_m = lead_m / counts_per_rev

    def measure(self, nut_position_m: Array, nut_velocity_m_s: Array) -> tuple[Array, Array]:
        pos, vel = np.empty(6), np.empty(6)
        ks.encoders(nut_position_m, nut_velocity_m_s, self.quantum_m, pos, vel)
        return pos, vel


class SimMachine:
    """The simulated machine: the plant behind sensor and drive models.

    ``write`` holds the command for one control period and integrates the plant over it, so the
    next ``read`` sees the plant one period later — the same one-tick delay as a real bus.
    """

    kind = "sim"

    def __init__(self, config: MachineConfig, plant: Plant, *, seed: int = 0) -> None:
        self.config = config
        self.plant = plant
        rng = np.random.default_rng(seed)
        self.load_cells = LoadCells(config.sensors, rng)
        self.encoders = Encoders(
            config.sensors.encoder_counts_per_rev, config.actuator.screw_lead_m
        )

    def read(self) -> Reading:
        p, act = self.plant, self.plant.actuators
        samples = p.leg_force_samples_now()  # made into a new block at once
        if samples is None:
            pos, vel = self.encoders.measure(act.q, act.qd)
            force, block = self.load_cells.measure(p.leg_force_n), None
        else:  # the encoders and the cells' block in one call
            pos, vel, block = np.empty(6), np.empty(6), np.empty_like(samples)
            ks.sensor_block(
                act.q, act.qd, self.encoders.quantum_m, samples,
                *self.load_cells.block_arguments(), pos, vel, block,
            )  # fmt: skip
            force = block[-1]  # the block's newest sample (the block is the reading's own)
        return Reading(
            t=p.t,
            leg_force_n=force,
            leg_force_oversampled_n=block,
            nut_position_m=pos,
            nut_velocity_m_s=vel,
            enabled=p.actuators.enabled,
        )

    def write(self, command: LegCommand) -> None:
        self.plant.advance(command.position_m, command.velocity_m_s)

    def hold(self) -> None:
        """Advance one period with the drives holding their present position (pacing while idle)."""
        a = self.plant.actuators
        self.plant.advance(a.q.copy(), np.zeros(6))

    def enable(self) -> None:
        self.plant.actuators.enabled = True

    def disable(self) -> None:
        self.plant.actuators.enabled = False

    def close(self) -> None:
        self.disable()

    def start_test_clock(self) -> None:
        self.plant.start_test_clock()

    def truth(self) -> PlantTruth:
        return self.plant.truth()
