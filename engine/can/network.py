"""The canopen network both ends use: a short notifier cycle, and CAN FD frames when configured.

canopen 2.x has no CAN FD; :meth:`canopen.Network.send_message` is documented as the place to
override for another backend, so FD (with bit-rate switching) is set there. Frames stay at most
8 bytes: on an FD bus that only shortens their data phase, which is what the budget assumes.
"""

from __future__ import annotations

from typing import Any

import can
import canopen


def node_id(node: Any) -> int:
    """A node's ID as an int (canopen types it ``int | None`` for dictionary-defined IDs)."""
    return int(node.id)


class CanNetwork(canopen.Network):
    """A canopen network on an injected python-can bus.

    Args:
        bus: any python-can bus (socketcan in production, ``virtual`` in tests).
        fd: send every frame as CAN FD with bit-rate switching.
    """

    # The notifier thread polls the bus this often; canopen's 1 s makes every close wait ~1 s.
    NOTIFIER_CYCLE = 0.05
    NOTIFIER_SHUTDOWN_TIMEOUT = 1.0

    def __init__(self, bus: can.BusABC, *, fd: bool = False) -> None:
        super().__init__(bus)
        self.fd = fd

    def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
        msg = can.Message(
            arbitration_id=can_id,
            data=data,
            is_extended_id=can_id > 0x7FF,
            is_remote_frame=remote,
            is_fd=self.fd,
            bitrate_switch=self.fd,
        )
        bus = self.bus
        if bus is None:
            raise can.CanOperationError("not connected to a CAN bus")
        with self.send_lock:
            bus.send(msg)

    def close(self) -> None:
        """Stop heartbeats, PDO tasks and the notifier; the bus stays open (its creator owns it)."""
        for node in self.nodes.values():
            stop = getattr(getattr(node, "nmt", None), "stop_heartbeat", None)
            if stop is not None:
                stop()
            node.pdo.stop()
        if self.notifier is not None:
            self.notifier.stop(self.NOTIFIER_SHUTDOWN_TIMEOUT)
            self.notifier = None
