"""CAN faults: a :class:`engine.errors.MachineFault` that also says which node and why.

Faults (each raises :class:`engine.can.errors.CanFault`, a ``MachineFault``, from the next
``read`` or ``write``, so the run loop moves to FAULT within two cycles and disables):

- a heartbeat consumer for every node: no heartbeat for ``consumer_timeout_ms``, or a node that
  left OPERATIONAL;
- an EMCY from any node (error codes other than 0x00xx "no error");
- a drive fault (statusword bit 3), or a drive that left OPERATION ENABLED while enabled;
- a feedback PDO missing for ``missing_pdo_cycles`` consecutive cycles (a single miss reuses the
  last value);
- bus-off or a bus error: a send that fails, an error frame, the notifier thread dying.

Safe reaction: in the cycle the fault is seen every reachable drive gets Quick Stop (controlword
0x0002: it brakes on its quick-stop ramp and holds); the run loop's ``disable`` then sends Disable
Voltage (0x0000: power stage off, holding brake on). The fault stays latched until the next
``enable``, which is the operator's recovery: it clears the latch, redoes the NMT bring-up if a
node has left OPERATIONAL, resets drive faults (controlword bit 7 rising edge) and walks every
drive to OPERATION ENABLED again; a cause that persists raises again.
"""

from __future__ import annotations

from typing import Literal

from ..errors import MachineFault

Cause = Literal["heartbeat", "emcy", "drive-fault", "missing-pdo", "bus", "bring-up", "homing"]


class CanFault(MachineFault):
    """A fault seen on the CAN bus; the run loop moves to FAULT and disables the drives.

    Attributes:
        cause: what tripped (heartbeat, emcy, drive-fault, missing-pdo, bus, bring-up, homing).
        node_id: the node concerned, or None for the bus as a whole.
    """

    def __init__(self, cause: Cause, message: str, node_id: int | None = None) -> None:
        where = f" node {node_id}" if node_id is not None else ""
        super().__init__(f"CAN {cause}{where}: {message}")
        self.cause: Cause = cause
        self.node_id = node_id
