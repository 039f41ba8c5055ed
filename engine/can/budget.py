"""Bus budget: how long one control cycle occupies the bus, and the highest rate that fits.

Frame lengths are worst case, with the most stuff bits the bit-stuffing rule allows, for 11-bit
identifiers (Davis, Burns, Bril & Lukkien, "Controller Area Network (CAN) schedulability analysis:
refuted, revisited and revised", Real-Time Systems 35, 2007, eq. 1):

    classic:  bits(s) = 47 + 8 s + ⌊(34 + 8 s − 1)/4⌋    (47: 34 header bits + 13 tail, the
              3-bit interframe space included)

so an 8-byte frame is 135 bits and a SYNC (no data) 55. CAN FD with bit-rate switching: the
arbitration field and the tail (CRC delimiter, ACK, EOF, interframe space) run at the nominal rate,
the rest at the data rate:

    nominal bits = 17 + ⌊16/4⌋ + 13 = 34
    data bits    = 5 + 8 s + ⌊(5 + 8 s − 1)/4⌋ + 4 + CRC + ⌈(4 + CRC)/4⌉,  CRC = 17 (s ≤ 16)

(ESI and DLC, data with worst-case dynamic stuffing, stuff count, CRC with its fixed stuff bits).
At 1/5 Mbit/s an 8-byte FD frame takes ~57 µs instead of 135 µs.

One cycle is a SYNC, every command RPDO and every synchronous feedback TPDO (drives and load-cell
nodes). Heartbeats and the event-driven TPDOs (a statusword: sent on change and at least every
event timer) are background load, counted against the same limit at their timer's rate; a state
change (enable, a fault) adds one frame per drive to one cycle, outside the steady budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError
from .config import CanConfig

SYNC_BYTES = 0
HEARTBEAT_BYTES = 1


def classic_frame_bits(data_bytes: int) -> int:
    """Worst-case length of a classic frame with an 11-bit ID, interframe space included."""
    s = data_bytes
    return 47 + 8 * s + (34 + 8 * s - 1) // 4


def fd_frame_bits(data_bytes: int) -> tuple[int, int]:
    """Worst-case (nominal-rate bits, data-rate bits) of a CAN FD frame with bit-rate switching."""
    s = data_bytes
    crc = 17 if s <= 16 else 21
    nominal = 17 + 16 // 4 + 13
    dynamic = 5 + 8 * s
    data = dynamic + (dynamic - 1) // 4 + 4 + crc + math.ceil((4 + crc) / 4)
    return nominal, data


def frame_time_s(data_bytes: int, can: CanConfig) -> float:
    """Worst-case bus time of one frame carrying ``data_bytes`` bytes."""
    if can.fd:
        nominal, data = fd_frame_bits(data_bytes)
        return nominal / can.bitrate + data / can.data_bitrate
    return classic_frame_bits(data_bytes) / can.bitrate


def cycle_frames(can: CanConfig) -> list[tuple[str, int]]:
    """(name, data bytes) of every frame in one control cycle, in bus order."""
    frames = [("SYNC", SYNC_BYTES)]
    for node in can.drives.node_ids:
        frames += [(f"RPDO{p.number} node {node}", p.data_bytes) for p in can.drives.rpdo]
    for node in can.drives.node_ids:
        frames += [
            (f"TPDO{p.number} node {node}", p.data_bytes)
            for p in can.drives.tpdo
            if p.transmission == "sync"
        ]
    lc = can.load_cells
    if lc.source == "nodes" and lc.node_ids is not None:
        for node in lc.node_ids:
            frames += [(f"TPDO{p.number} node {node}", p.data_bytes) for p in lc.tpdo]
    return frames


@dataclass(frozen=True)
class BusBudget:
    """The bus time of one cycle and what it allows."""

    cycle_s: float  # SYNC + RPDOs + TPDOs, worst case
    frames: int
    background_load: float  # heartbeats and event-timer TPDOs, as a fraction of the bus
    max_load: float
    bus: str  # "1 Mbit/s classic CAN" or "CAN FD 1/5 Mbit/s"

    def load(self, rate_hz: float) -> float:
        """Bus load at ``rate_hz``: cycle time × rate plus the background."""
        return self.cycle_s * rate_hz + self.background_load

    @property
    def max_rate_hz(self) -> float:
        """The highest control rate within the load limit."""
        return max(0.0, self.max_load - self.background_load) / self.cycle_s

    @property
    def default_rate_hz(self) -> float:
        """The highest rate whose period is a whole number of 10 µs (drives take 0x1006 in µs)."""
        period_us = 10 * math.ceil(1e5 / self.max_rate_hz)
        return 1e6 / period_us

    def describe(self) -> str:
        return (
            f"{self.frames} frames per cycle take {self.cycle_s * 1e3:.3f} ms on the {self.bus} "
            f"bus (worst-case bit stuffing)"
        )

    def check(self, rate_hz: float) -> None:
        """Raise ConfigError naming the rate, the load and the limit if ``rate_hz`` does not fit."""
        load = self.load(rate_hz)
        if load > self.max_load:
            raise ConfigError(
                f"control rate {rate_hz:g} Hz needs {100 * load:.1f} % of the bus, above the "
                f"{100 * self.max_load:.0f} % limit (max_bus_load): {self.describe()}, so at most "
                f"{self.max_rate_hz:.0f} Hz fits"
            )


def bus_budget(can: CanConfig) -> BusBudget:
    """The bus budget of a CAN configuration."""
    frames = cycle_frames(can)
    cycle = sum(frame_time_s(n, can) for _, n in frames)
    beat = frame_time_s(HEARTBEAT_BYTES, can) / (can.heartbeat.producer_ms / 1000.0)
    events = sum(
        frame_time_s(p.data_bytes, can) / (p.event_timer_ms / 1000.0)
        for p in can.drives.tpdo
        if p.transmission == "event"
    )
    if can.fd:
        bus = f"CAN FD {can.bitrate / 1e6:g}/{can.data_bitrate / 1e6:g} Mbit/s"
    else:
        bus = f"{can.bitrate / 1e6:g} Mbit/s classic CAN"
    return BusBudget(
        cycle_s=cycle,
        frames=len(frames),
        background_load=beat * len(can.node_ids) + events * len(can.drives.node_ids),
        max_load=can.max_bus_load,
        bus=bus,
    )


def control_rate_hz(can: CanConfig) -> float:
    """The CAN control rate: the configured one if it fits (else ConfigError), or the default."""
    budget = bus_budget(can)
    if can.control_rate_hz is None:
        return budget.default_rate_hz
    budget.check(can.control_rate_hz)
    return can.control_rate_hz
