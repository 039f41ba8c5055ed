"""Object dictionaries built from the CAN file, and the cyclic frame codec.

Master and emulator use the same generated dictionary, so the PDO mapping the master writes by
SDO at bring-up is one the emulated slave can take. A real installation can equally load the
drives' EDS/DCF into canopen; the cyclic path only needs the mapping (:class:`FrameCodec`).

The cyclic path packs and unpacks whole frames with one precompiled ``struct`` call per PDO
instead of canopen's per-variable PDO access (~5 µs per mapped object), because it runs twelve to
eighteen frames every 2 ms in Python.
"""

from __future__ import annotations

import struct

from canopen import objectdictionary as cod

from .config import CanConfig, PdoMapConfig, Role

_OD_TYPE = {
    "u8": cod.UNSIGNED8,
    "u16": cod.UNSIGNED16,
    "u32": cod.UNSIGNED32,
    "i8": cod.INTEGER8,
    "i16": cod.INTEGER16,
    "i32": cod.INTEGER32,
}

# CiA 402 objects the bring-up uses by SDO.
DEVICE_TYPE = 0x1000
ERROR_REGISTER = 0x1001
COMM_CYCLE_PERIOD = 0x1006  # µs
HEARTBEAT_PRODUCER = 0x1017  # ms
MODES_OF_OPERATION = 0x6060
MODES_DISPLAY = 0x6061
HOME_OFFSET = 0x607C
HOMING_METHOD = 0x6098
SUPPORTED_MODES = 0x6502
MODE_HOMING = 6
MODE_CSP = 8

# Statusword bits (CiA 402).
SW_FAULT = 1 << 3
SW_TARGET_REACHED = 1 << 10
SW_HOMING_ATTAINED = 1 << 12  # in homing mode; "following the command" in CSP
SW_HOMING_ERROR = 1 << 13
CW_FAULT_RESET = 1 << 7
CW_HOMING_START = 1 << 4


def _var(
    name: str, index: int, subindex: int, data_type: int, *, default: int = 0, access: str = "rw"
) -> cod.ODVariable:
    var = cod.ODVariable(name, index, subindex)
    var.data_type = data_type
    var.access_type = access
    var.default = default
    return var


def _pdo_records(od: cod.ObjectDictionary, com_index: int, map_index: int, name: str) -> None:
    com = cod.ODRecord(f"{name} communication parameter", com_index)
    com.add_member(
        _var("Highest sub-index supported", com_index, 0, cod.UNSIGNED8, default=6, access="ro")
    )
    com.add_member(_var("COB-ID", com_index, 1, cod.UNSIGNED32, default=1 << 31))
    com.add_member(_var("Transmission type", com_index, 2, cod.UNSIGNED8, default=1))
    com.add_member(_var("Inhibit time", com_index, 3, cod.UNSIGNED16))
    com.add_member(_var("Event timer", com_index, 5, cod.UNSIGNED16))
    com.add_member(_var("SYNC start value", com_index, 6, cod.UNSIGNED8))
    od.add_object(com)
    mapping = cod.ODRecord(f"{name} mapping parameter", map_index)
    mapping.add_member(_var("Number of mapped objects", map_index, 0, cod.UNSIGNED8))
    for sub in range(1, 9):
        mapping.add_member(_var(f"Mapped object {sub}", map_index, sub, cod.UNSIGNED32))
    od.add_object(mapping)


def _add_mapped(od: cod.ObjectDictionary, maps: list[PdoMapConfig]) -> None:
    for pdo in maps:
        for e in pdo.entries:
            if e.subindex == 0:
                if e.index not in od:
                    od.add_object(_var(e.role, e.index, 0, _OD_TYPE[e.type]))
                continue
            record = od.get(e.index) if e.index in od else None
            if record is None:
                record = cod.ODRecord(e.role, e.index)
                record.add_member(
                    _var("Highest sub-index", e.index, 0, cod.UNSIGNED8, default=8, access="ro")
                )
                od.add_object(record)
            if isinstance(record, cod.ODRecord) and e.subindex not in record:
                record.add_member(_var(e.role, e.index, e.subindex, _OD_TYPE[e.type]))


def _common(od: cod.ObjectDictionary, rx: list[PdoMapConfig], tx: list[PdoMapConfig]) -> None:
    od.add_object(_var("Device type", DEVICE_TYPE, 0, cod.UNSIGNED32, default=0, access="ro"))
    od.add_object(_var("Error register", ERROR_REGISTER, 0, cod.UNSIGNED8, default=0, access="ro"))
    od.add_object(_var("Communication cycle period", COMM_CYCLE_PERIOD, 0, cod.UNSIGNED32))
    od.add_object(_var("Producer heartbeat time", HEARTBEAT_PRODUCER, 0, cod.UNSIGNED16))
    for p in rx:
        _pdo_records(od, 0x1400 + p.number - 1, 0x1600 + p.number - 1, f"RPDO{p.number}")
    for p in tx:
        _pdo_records(od, 0x1800 + p.number - 1, 0x1A00 + p.number - 1, f"TPDO{p.number}")
    _add_mapped(od, rx)
    _add_mapped(od, tx)


def drive_dictionary(can: CanConfig) -> cod.ObjectDictionary:
    """The object dictionary of one leg drive (CiA 402 with the configured PDO maps)."""
    od = cod.ObjectDictionary()
    _common(od, can.drives.rpdo, can.drives.tpdo)
    od.add_object(_var("Modes of operation", MODES_OF_OPERATION, 0, cod.INTEGER8))
    od.add_object(
        _var("Modes of operation display", MODES_DISPLAY, 0, cod.INTEGER8, default=0, access="ro")
    )
    od.add_object(_var("Home offset", HOME_OFFSET, 0, cod.INTEGER32))
    od.add_object(_var("Homing method", HOMING_METHOD, 0, cod.INTEGER8))
    supported = (1 << (MODE_HOMING - 1)) | (1 << (MODE_CSP - 1))  # 0x6502 bit 5 and bit 7
    od.add_object(
        _var("Supported drive modes", SUPPORTED_MODES, 0, cod.UNSIGNED32, default=supported)
    )
    if can.filtered_cells and can.load_cells.source != "nodes":
        _lowpass_object(od, can)  # the analog input's amplifier
    return od


def _lowpass_object(od: cod.ObjectDictionary, can: CanConfig) -> None:
    """The amplifier's low-pass time constant (ns), written by the master at bring-up."""
    index = can.load_cells.lowpass_index
    od.add_object(_var("Force low-pass time constant", index, 0, cod.UNSIGNED32))


def load_cell_dictionary(can: CanConfig) -> cod.ObjectDictionary:
    """The object dictionary of one load-cell node (TPDOs only, plus the tare command)."""
    od = cod.ObjectDictionary()
    _common(od, [], can.load_cells.tpdo)
    od.add_object(_var("Tare", can.load_cells.tare_index, 0, cod.UNSIGNED8))
    if can.filtered_cells:
        _lowpass_object(od, can)
    return od


class FrameCodec:
    """Packs and unpacks one PDO's frame as raw counts in entry order."""

    __slots__ = ("_struct", "pdo", "roles", "units")

    def __init__(self, pdo: PdoMapConfig) -> None:
        self.pdo = pdo
        self._struct = struct.Struct(pdo.struct_format)
        self.roles: tuple[Role, ...] = tuple(e.role for e in pdo.entries)
        self.units: tuple[float, ...] = tuple(e.unit for e in pdo.entries)

    def unpack(self, data: bytes | bytearray) -> tuple[int, ...]:
        return tuple(self._struct.unpack_from(data))

    def pack(self, counts: tuple[int, ...] | list[int]) -> bytes:
        return self._struct.pack(*counts)

    def index(self, role: Role) -> int | None:
        """Position of ``role`` in the frame, or None when this PDO does not map it."""
        return self.roles.index(role) if role in self.roles else None
