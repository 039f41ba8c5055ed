"""The master's side of CiA 402: controlword constants, the state a statusword shows, the next
controlword towards a target state, and bus errors as pending faults (canopen's tables)."""

from __future__ import annotations

from collections.abc import Callable

import can
import canopen
from canopen.profiles.p402 import State402

from .errors import CanFault
from .network import node_id
from .od import CW_FAULT_RESET

__all__ = [
    "CW_DISABLE_VOLTAGE",
    "CW_ENABLE_OPERATION",
    "CW_FAULT_RESET",
    "CW_QUICK_STOP",
    "NMT_OPERATIONAL",
    "SDO_ERRORS",
    "BusErrors",
    "sdo_write",
    "state_name",
    "step_towards",
]

NMT_OPERATIONAL = 5
CW_ENABLE_OPERATION = State402.CW_OPERATION_ENABLED  # 0x000F
CW_QUICK_STOP = State402.CW_QUICK_STOP  # 0x0002
CW_DISABLE_VOLTAGE = State402.CW_DISABLE_VOLTAGE  # 0x0000


def state_name(statusword: int) -> str:
    """The CiA 402 state a statusword shows (canopen's table)."""
    for name, (mask, bits) in State402.SW_MASK.items():
        if statusword & mask == bits:
            return str(name)
    return "UNKNOWN"


def step_towards(state: str, target: str, previous_cw: int) -> int:
    """The controlword that takes a drive one transition towards ``target`` (canopen's table)."""
    if state == "FAULT":  # fault reset needs a rising edge of bit 7
        return CW_DISABLE_VOLTAGE if previous_cw & CW_FAULT_RESET else CW_FAULT_RESET
    nxt = target if (state, target) in State402.TRANSITIONTABLE else None
    nxt = nxt or State402.next_state_indirect(state)
    return int(State402.TRANSITIONTABLE.get((state, nxt), CW_DISABLE_VOLTAGE))


class BusErrors(can.Listener):
    """Error frames and receive-thread errors become a pending bus fault."""

    def __init__(self, report: Callable[[CanFault], None]) -> None:
        self._report = report

    def on_message_received(self, msg: can.Message) -> None:
        if msg.is_error_frame:
            self._report(CanFault("bus", f"error frame (id 0x{msg.arbitration_id:X})"))

    def on_error(self, exc: Exception) -> None:
        self._report(CanFault("bus", f"receive error: {exc}"))


SDO_ERRORS = (canopen.SdoCommunicationError, canopen.SdoAbortedError)


def sdo_write(node: canopen.RemoteNode, index: int, value: int) -> None:
    """One SDO download during bring-up; a refusal is a bring-up fault naming the object."""
    try:
        node.sdo[index].raw = value
    except SDO_ERRORS as err:
        raise CanFault("bring-up", f"SDO write 0x{index:04X} failed: {err}", node_id(node)) from err
