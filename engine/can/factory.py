"""Building CAN machines: the rate the bus allows, the real machine, and the emulated one.

:func:`engine.build.build_machine` calls these for the kinds ``can`` and ``can-emulated``.
"""

from __future__ import annotations

import uuid

import can

from ..dynamics import PlatformDynamics
from ..kinematics import Hexapod
from ..machine_config import MachineConfig
from ..plant import Plant, PlantTruth
from ..specimens import SpecimenConfig, build_specimen
from .budget import control_rate_hz
from .config import CanConfig, load_can_config
from .emulator import DriveEmulator
from .machine import CanMachine

# The virtual bus has no timing: the emulator answers when the scheduler lets its thread run, and
# the CPU is shared. Waiting longer for feedback before counting a miss keeps a busy test machine
# from faulting a healthy loop; the real bus keeps the CAN file's value.
# Likewise the emulated heartbeats come from python-can's cyclic-send threads, which a loaded CPU
# can starve for a few hundred ms; real drives time theirs in hardware.
EMULATED_FEEDBACK_TIMEOUT_MS = 100.0
EMULATED_HEARTBEAT_TIMEOUT_MS = 1500


def can_machine_config(
    machine: MachineConfig, can_config: CanConfig, *, rate_hz: float | None = None
) -> MachineConfig:
    """The machine file at the CAN control rate.

    The rate is ``rate_hz`` if given, else the CAN file's ``control_rate_hz``, else the highest
    the bus budget allows; a rate that does not fit raises ConfigError naming the load and the
    limit. (The machine file's own rate is the simulator's and is not used for CAN.)
    """
    if rate_hz is not None:
        can_config = can_config.model_copy(update={"control_rate_hz": rate_hz})
    rate = control_rate_hz(can_config)
    return machine.model_copy(
        update={"rates": machine.rates.model_copy(update={"control_rate_hz": rate})}
    )


def build_can(
    machine: MachineConfig, *, can_config: CanConfig | None = None, bus: can.BusABC | None = None
) -> CanMachine:
    """The real machine: a python-can bus of the configured interface (or the one given)."""
    cfg = can_config or load_can_config()
    at_rate = can_machine_config(machine, cfg)
    if bus is None:
        bus = can.Bus(interface=cfg.interface, channel=cfg.channel, bitrate=cfg.bitrate, fd=cfg.fd)
    hexapod = Hexapod(at_rate.geometry, at_rate.actuator.stroke_m)
    return CanMachine(bus, cfg, at_rate, home_lengths_m=hexapod.home_lengths)


class EmulatedCanMachine(CanMachine):
    """A :class:`CanMachine` with the drive emulator on a private virtual channel.

    Also a ``TruthSource``: the emulator's plant gives the ground truth for checking results.

    With the filtered force map (the default CAN file) the drives' converters oversample the
    cells, which the emulator takes from the plant's substeps: a machine file with one substep
    (:meth:`MachineConfig.one_substep_plant`, whose implicit Euler damps the leg modes
    numerically) is emulated on its resolved plant (:meth:`MachineConfig.resolved_plant`, 8
    substeps, linear CSP interpolation, the default machine file's since session 15), as a real
    machine's modes are not damped. A machine file that already has substeps is taken as it is.
    """

    kind = "can-emulated"

    def __init__(
        self,
        can_config: CanConfig,
        machine: MachineConfig,
        specimen: SpecimenConfig,
        *,
        seed: int = 0,
        channel: str | None = None,
    ) -> None:
        channel = channel or f"hexatest-{uuid.uuid4().hex[:12]}"
        self.emulator_bus = can.Bus(interface="virtual", channel=channel)
        self.master_bus = can.Bus(interface="virtual", channel=channel)
        hexapod = Hexapod(machine.geometry, machine.actuator.stroke_m)
        plant_cfg = emulated_plant_config(machine, can_config)
        dynamics = PlatformDynamics(plant_cfg.inertia, hexapod)
        plant = Plant(plant_cfg, hexapod, dynamics, build_specimen(specimen))
        self.emulator = DriveEmulator(self.emulator_bus, can_config, plant_cfg, plant, seed=seed)
        super().__init__(self.master_bus, can_config, machine, home_lengths_m=hexapod.home_lengths)

    def truth(self) -> PlantTruth:
        return self.emulator.plant.truth()

    def start_test_clock(self) -> None:
        # between two cycles: the emulator has answered the last SYNC and waits for the next
        self.emulator.plant.start_test_clock()

    def close(self) -> None:
        super().close()
        self.emulator.close()
        self.master_bus.shutdown()
        self.emulator_bus.shutdown()


def emulated_plant_config(machine: MachineConfig, can_config: CanConfig) -> MachineConfig:
    """The machine file the emulated drives' plant runs (:class:`EmulatedCanMachine`)."""
    if can_config.filtered_cells and machine.rates.plant_substeps < 2:
        return machine.resolved_plant()
    return machine


def emulated_can_config(cfg: CanConfig) -> CanConfig:
    """The CAN file with the emulation's longer timeouts (never shorter than configured)."""
    beat = cfg.heartbeat.model_copy(
        update={
            "consumer_timeout_ms": max(
                cfg.heartbeat.consumer_timeout_ms, EMULATED_HEARTBEAT_TIMEOUT_MS
            )
        }
    )
    timeout = max(cfg.feedback_timeout_ms, EMULATED_FEEDBACK_TIMEOUT_MS)
    return cfg.model_copy(update={"feedback_timeout_ms": timeout, "heartbeat": beat})


def build_can_emulated(
    machine: MachineConfig,
    *,
    specimen: SpecimenConfig,
    seed: int = 0,
    can_config: CanConfig | None = None,
) -> EmulatedCanMachine:
    """The whole CAN path in-process: master, virtual bus, emulated drives, simulated plant."""
    cfg = can_config or load_can_config()
    cfg = emulated_can_config(cfg)
    return EmulatedCanMachine(cfg, can_machine_config(machine, cfg), specimen, seed=seed)
