"""The real machine over CAN: CANopen drives and load cells, the bus budget, a drive emulator."""

from .budget import BusBudget, bus_budget, classic_frame_bits, control_rate_hz, fd_frame_bits
from .config import CanConfig, can_from_dict, load_can_config
from .emulator import DriveEmulator
from .errors import CanFault
from .factory import EmulatedCanMachine, build_can, build_can_emulated, can_machine_config
from .machine import CanMachine
from .rates import forgetting_for_rate

__all__ = [
    "BusBudget",
    "CanConfig",
    "CanFault",
    "CanMachine",
    "DriveEmulator",
    "EmulatedCanMachine",
    "build_can",
    "build_can_emulated",
    "bus_budget",
    "can_from_dict",
    "can_machine_config",
    "classic_frame_bits",
    "control_rate_hz",
    "fd_frame_bits",
    "forgetting_for_rate",
    "load_can_config",
]
