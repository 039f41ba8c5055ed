"""CAN faults: a :class:`engine.errors.MachineFault` that also says which node and why."""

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
