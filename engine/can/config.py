"""The CAN file: bus, node IDs, PDO maps, scaling, heartbeats and fault thresholds (pydantic).

Kept apart from the machine file (:mod:`engine.machine_config`): the machine file says what the
machine *is* (geometry, drives, sensors), this one how it is *wired* (which node answers for which
leg, what each PDO carries in which unit). ``engine/data/can-default.yaml`` is the default; a
real installation ships its own. Every scale factor is "SI units per count" of the mapped object,
so a value on the wire is ``round(si / unit)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..config_files import load_config, validate_config

DataType = Literal["u8", "u16", "u32", "i8", "i16", "i32"]
BITS: dict[str, int] = {"u8": 8, "u16": 16, "u32": 32, "i8": 8, "i16": 16, "i32": 32}
STRUCT: dict[str, str] = {"u8": "B", "u16": "H", "u32": "I", "i8": "b", "i16": "h", "i32": "i"}

# What a mapped object means to the machine. Drive commands (RPDO): controlword, target_position,
# velocity_offset (optional feed-forward). Drive feedback (TPDO): statusword, position_actual,
# velocity_actual (optional: else the encoder difference), and with the load cells on the
# drives' analog inputs either force (one sample a cycle) or force_lowpass and force_sinc2 (the
# amplifier's two filters over its oversampled converter, engine.machine.CellAmplifier: what the
# estimator needs on a machine whose leg modes lie above the control rate). Load-cell node
# feedback: force.
Role = Literal[
    "controlword",
    "target_position",
    "velocity_offset",
    "statusword",
    "position_actual",
    "velocity_actual",
    "force",
    "force_lowpass",
    "force_sinc2",
]
FILTERED_FORCE: frozenset[str] = frozenset({"force_lowpass", "force_sinc2"})
FORCE_ROLES: frozenset[str] = FILTERED_FORCE | {"force"}
NodeId = Annotated[int, Field(ge=1, le=127)]
Positive = Annotated[float, Field(gt=0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PdoEntry(_Model):
    """One mapped object: what it is, where it lives in the object dictionary, its scale."""

    role: Role
    index: Annotated[int, Field(ge=0x1000, le=0xFFFF)]
    subindex: Annotated[int, Field(ge=0, le=255)] = 0
    type: DataType
    unit: Positive = Field(1.0, description="SI units per count (m, m/s, N); 1 for words")

    @property
    def bits(self) -> int:
        return BITS[self.type]


class PdoMapConfig(_Model):
    """One PDO of a node: COB-ID = ``cob_id_base`` + node ID; entries in frame order.

    ``transmission``: ``sync`` (CiA 301 type 1, every SYNC: the cyclic feedback and commands) or
    ``event`` (a TPDO sent on change of its data and at least every ``event_timer_ms``, type
    255: a statusword, which changes only with the drive's state)."""

    number: Annotated[int, Field(ge=1, le=4)] = 1
    cob_id_base: Annotated[int, Field(ge=0x80, le=0x7FF)]
    entries: list[PdoEntry] = Field(min_length=1)
    transmission: Literal["sync", "event"] = "sync"
    event_timer_ms: Annotated[int, Field(ge=1, le=65535)] = 500

    @property
    def data_bytes(self) -> int:
        return sum(e.bits for e in self.entries) // 8

    @property
    def struct_format(self) -> str:
        return "<" + "".join(STRUCT[e.type] for e in self.entries)

    @model_validator(mode="after")
    def _fits_a_frame(self) -> PdoMapConfig:
        # canopen has no CAN FD: a PDO is at most 8 bytes even when the bus runs FD.
        if self.data_bytes > 8:
            raise ValueError(f"PDO {self.number} maps {self.data_bytes} bytes (at most 8)")
        roles = [e.role for e in self.entries]
        if len(set(roles)) != len(roles):
            raise ValueError(f"PDO {self.number} maps a role twice: {roles}")
        return self

    def cob_id(self, node_id: int) -> int:
        return self.cob_id_base + node_id


class HomingConfig(_Model):
    """CiA 402 homing (mode 6) run once after power-up, before the first enable."""

    required: bool = True
    method: int = Field(35, description="0x6098; 35 = on the present position (absolute encoder)")
    timeout_s: Positive = 5.0


class DriveConfig(_Model):
    """The six leg servo drives (CiA 402, cyclic synchronous position)."""

    node_ids: tuple[NodeId, NodeId, NodeId, NodeId, NodeId, NodeId] = (1, 2, 3, 4, 5, 6)
    mode: Literal["csp"] = "csp"
    rpdo: list[PdoMapConfig] = Field(min_length=1)
    tpdo: list[PdoMapConfig] = Field(min_length=1)
    homing: HomingConfig = HomingConfig()

    @model_validator(mode="after")
    def _required_roles(self) -> DriveConfig:
        rx = {e.role for p in self.rpdo for e in p.entries}
        tx = {e.role for p in self.tpdo for e in p.entries}
        for need in ("controlword", "target_position"):
            if need not in rx:
                raise ValueError(f"drives.rpdo must map {need}")
        for need in ("statusword", "position_actual"):
            if need not in tx:
                raise ValueError(f"drives.tpdo must map {need}")
        if rx - {"controlword", "target_position", "velocity_offset"}:
            raise ValueError(f"drives.rpdo maps feedback roles: {sorted(rx)}")
        if tx & {"controlword", "target_position", "velocity_offset"}:
            raise ValueError(f"drives.tpdo maps command roles: {sorted(tx)}")
        for p in self.rpdo:
            if p.transmission != "sync":
                raise ValueError(f"drives.rpdo {p.number}: commands travel every SYNC")
        for p in self.tpdo:
            cyclic = {e.role for e in p.entries} - {"statusword"}
            if p.transmission == "event" and cyclic:
                raise ValueError(
                    f"drives.tpdo {p.number} is event-driven: only the statusword may be, "
                    f"{sorted(cyclic)} must travel every SYNC"
                )
        filtered = tx & FILTERED_FORCE
        if filtered and filtered != FILTERED_FORCE:
            raise ValueError(f"drives.tpdo maps {sorted(filtered)}: map both filtered forces")
        if filtered and "force" in tx:
            raise ValueError("drives.tpdo maps force and the filtered forces: map one or the other")
        return self


class LoadCellConfig(_Model):
    """The six leg load cells: their own CAN nodes, or the drives' analog inputs."""

    source: Literal["nodes", "drive-analog-input"] = "drive-analog-input"
    node_ids: tuple[NodeId, NodeId, NodeId, NodeId, NodeId, NodeId] | None = None
    tpdo: list[PdoMapConfig] = Field(default_factory=list)
    tare_index: Annotated[int, Field(ge=0x2000, le=0x5FFF)] = Field(
        0x2100, description="load-cell node object; writing 1 zeroes the cell (manufacturer area)"
    )
    lowpass_index: Annotated[int, Field(ge=0x2000, le=0x5FFF)] = Field(
        0x2402,
        description="object (u32, ns) of the drives' analog inputs, or of the load-cell nodes: "
        "the time constant of the amplifier's low-pass filter behind force_lowpass, written at "
        "bring-up as c_s/k_s from the machine file",
    )


class HeartbeatConfig(_Model):
    producer_ms: Annotated[int, Field(ge=1, le=65535)] = 100
    consumer_timeout_ms: Annotated[int, Field(ge=1, le=65535)] = 300

    @model_validator(mode="after")
    def _timeout_above_period(self) -> HeartbeatConfig:
        if self.consumer_timeout_ms <= self.producer_ms:
            raise ValueError("heartbeat.consumer_timeout_ms must exceed producer_ms")
        return self


class CanConfig(_Model):
    """The whole CAN file."""

    name: str = "hexatest-can"
    interface: str = Field("socketcan", description="python-can interface name (edge only)")
    channel: str = "can0"
    bitrate: Annotated[int, Field(ge=10_000, le=1_000_000)] = 1_000_000
    fd: bool = False
    data_bitrate: Annotated[int, Field(ge=10_000, le=8_000_000)] = 5_000_000
    max_bus_load: Annotated[float, Field(gt=0, le=1)] = 0.8
    control_rate_hz: Positive | None = Field(
        None, description="None: the highest rate that fits the bus budget"
    )
    sync_cob_id: Annotated[int, Field(ge=0x01, le=0x7FF)] = 0x80
    master_node_id: NodeId = 127
    heartbeat: HeartbeatConfig = HeartbeatConfig()
    missing_pdo_cycles: Annotated[int, Field(ge=1, le=100)] = 3
    feedback_timeout_ms: Positive = Field(
        10.0, description="longest wait in read() for one cycle's TPDOs before counting a miss"
    )
    sdo_timeout_s: Positive = 0.5
    drives: DriveConfig
    load_cells: LoadCellConfig = LoadCellConfig()

    @model_validator(mode="after")
    def _consistent(self) -> CanConfig:
        drive_force = any(e.role in FORCE_ROLES for p in self.drives.tpdo for e in p.entries)
        lc = self.load_cells
        if lc.source == "drive-analog-input":
            if not drive_force:
                raise ValueError(
                    "load_cells.source is drive-analog-input: map force (or force_lowpass and "
                    "force_sinc2) on drives.tpdo"
                )
        else:
            if drive_force:
                raise ValueError("load_cells.source is nodes: do not map force on drives.tpdo")
            if lc.node_ids is None or not lc.tpdo:
                raise ValueError("load_cells.source is nodes: give node_ids and tpdo")
            roles = {e.role for p in lc.tpdo for e in p.entries}
            if roles not in ({"force"}, set(FILTERED_FORCE)):
                raise ValueError(
                    "load_cells.tpdo must map force, or force_lowpass and force_sinc2, and "
                    f"nothing else: got {sorted(roles)}"
                )
            if any(p.transmission != "sync" for p in lc.tpdo):
                raise ValueError("load_cells.tpdo: the force travels every SYNC")
        if self.filtered_cells:
            pdos = self.drives.rpdo + self.drives.tpdo if lc.source != "nodes" else lc.tpdo
            mapped = {e.index for p in pdos for e in p.entries}
            if lc.lowpass_index in mapped:
                raise ValueError(
                    f"load_cells.lowpass_index 0x{lc.lowpass_index:04X} is a mapped object: the "
                    "low-pass time constant needs an object of its own"
                )
        ids = [*self.node_ids, self.master_node_id]
        if len(set(ids)) != len(ids):
            raise ValueError(f"node IDs must be unique (drives, load cells, master): {ids}")
        return self

    @property
    def filtered_cells(self) -> bool:
        """The load cells come as their amplifiers' filtered forces (force_lowpass and
        force_sinc2): from the drives' analog inputs, or from the load-cell nodes."""
        pdos = self.load_cells.tpdo if self.load_cells.source == "nodes" else self.drives.tpdo
        return any(e.role in FILTERED_FORCE for p in pdos for e in p.entries)

    @property
    def node_ids(self) -> list[int]:
        """Every slave on the bus: the drives, then the load-cell nodes."""
        ids = list(self.drives.node_ids)
        if self.load_cells.source == "nodes" and self.load_cells.node_ids is not None:
            ids += list(self.load_cells.node_ids)
        return ids


def can_from_dict(data: dict[str, Any], source: str = "<dict>") -> CanConfig:
    """Validate a parsed CAN file; raises ConfigError naming the field."""
    return validate_config(CanConfig, data, source, "CAN file")


def load_can_config(path: str | Path | None = None) -> CanConfig:
    """Load a CAN file, or the default shipped with the package when ``path`` is None."""
    return load_config(CanConfig, path, "can-default.yaml", "CAN file")
