"""Drive emulator: the six leg drives and the load cells as canopen ``LocalNode`` slaves.

The emulator sits on its own bus object on the same (usually ``virtual``) channel as the master
and is backed by the simulated plant (:class:`engine.plant.Plant` with the sensor models of
:mod:`engine.machine`). It behaves as the slaves would:

- SDO server with the generated object dictionary; the master writes the heartbeat time and the
  PDO mapping at bring-up, and the emulator takes that mapping when NMT starts it;
- a CiA 402 state machine per drive driven by the controlword of its synchronous RPDO;
- on every SYNC: apply the set-points received since the last SYNC, advance the plant one
  control period, then sample the sensors and send the TPDOs (an event-driven one first, when
  its data changed or its event timer ran out). The master's next read sees the plant one
  period later, the same one-tick delay :class:`engine.machine.SimMachine` has;
- the load cells on the drives' analog inputs: one sample a cycle (``force``), or with the
  filtered map the amplifier's two filters (:class:`engine.machine.CellAmplifier`) over the
  plant's substep samples, the converter oversampling at the plant's substep rate, the
  low-pass time constant as the master wrote it at bring-up;
- CSP with linear interpolation between set-points (the plant's ``setpoint_interpolation``);
  without a mapped velocity offset the velocity feed-forward is the set-point difference over
  the period, as drives do when 0x60B1 is not mapped;
- homing (mode 6, method 35): the position actual becomes the home offset 0x607C;
- the drives share one power stage enable (an STO chain): the plant's actuators are enabled only
  while all six drives are in OPERATION ENABLED or QUICK STOP ACTIVE (holding); a drive that drops
  out brakes all six.

Fault injection for tests: :meth:`inject_fault`, :meth:`stop_heartbeat`, :meth:`drop_tpdo`,
:meth:`stop_event_tpdo`, :meth:`send_error_frame`.
"""

from __future__ import annotations

import copy
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import can
import canopen
import numpy as np
from numpy.typing import NDArray

from ..machine import CellAmplifier, LoadCells
from ..machine_config import MachineConfig
from ..plant import Plant
from .config import CanConfig, PdoMapConfig
from .network import CanNetwork, node_id
from .od import (
    CW_FAULT_RESET,
    CW_HOMING_START,
    HOME_OFFSET,
    MODE_CSP,
    MODE_HOMING,
    MODES_DISPLAY,
    MODES_OF_OPERATION,
    SW_FAULT,
    SW_HOMING_ATTAINED,
    SW_TARGET_REACHED,
    FrameCodec,
    drive_dictionary,
    load_cell_dictionary,
)

Array = NDArray[np.float64]

# CiA 402 states and their statusword (bits 0-6).
SWITCH_ON_DISABLED = 0x40
READY_TO_SWITCH_ON = 0x21
SWITCHED_ON = 0x23
OPERATION_ENABLED = 0x27
QUICK_STOP_ACTIVE = 0x07
FAULT = 0x08
_POWERED = (OPERATION_ENABLED, QUICK_STOP_ACTIVE)
_LIMITS = {"u8": (0, 255), "u16": (0, 65535), "u32": (0, 2**32 - 1), "i8": (-128, 127)}
_LIMITS |= {"i16": (-(2**15), 2**15 - 1), "i32": (-(2**31), 2**31 - 1)}


def next_state(state: int, controlword: int, previous: int, fault_cleared: bool) -> int:
    """The CiA 402 state after a controlword (device control commands, CiA 402 table 27)."""
    if state == FAULT:
        rising = controlword & CW_FAULT_RESET and not previous & CW_FAULT_RESET
        return SWITCH_ON_DISABLED if rising and fault_cleared else FAULT
    if not controlword & 0x02:  # disable voltage
        return SWITCH_ON_DISABLED
    if not controlword & 0x04:  # quick stop
        return QUICK_STOP_ACTIVE if state == OPERATION_ENABLED else SWITCH_ON_DISABLED
    command = controlword & 0x0F
    if command == 0x06 and state in (SWITCH_ON_DISABLED, SWITCHED_ON, OPERATION_ENABLED):
        return READY_TO_SWITCH_ON  # shutdown
    if command == 0x07 and state in (READY_TO_SWITCH_ON, OPERATION_ENABLED):
        return SWITCHED_ON  # switch on / disable operation
    if command == 0x0F and state in (SWITCHED_ON, QUICK_STOP_ACTIVE):
        return OPERATION_ENABLED  # enable operation
    if command == 0x0F and state == READY_TO_SWITCH_ON:
        return SWITCHED_ON  # switch on first (transition 3), operation on the next command
    return state


def _clip(count: float, type_: str) -> int:
    lo, hi = _LIMITS[type_]
    return int(min(max(round(count), lo), hi))


@dataclass
class _Slave:
    """Per-node emulation state."""

    node: canopen.LocalNode
    rpdo: list[tuple[PdoMapConfig, FrameCodec]]
    tpdo: list[tuple[PdoMapConfig, FrameCodec]]
    configured: bool = False
    drop_tpdo: int = 0  # cycles of TPDOs still to swallow (-1: forever)
    mute_events: bool = False  # swallow the event-driven TPDOs (fault injection)
    # drives only
    state: int = SWITCH_ON_DISABLED
    controlword: int = 0
    mode: int = 0
    fault_code: int = 0
    fault_clearable: bool = True
    position_offset: int = 0  # counts added to round(q / unit)
    homed: bool = False
    tare_n: float = 0.0  # load-cell nodes: subtracted after a tare command
    lowpass_tau_s: float = 0.0  # the cells' amplifiers (filtered map): as written at bring-up
    # event-driven TPDOs: number → (counts last sent, monotonic time sent)
    events: dict[int, tuple[list[int], float]] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)


class DriveEmulator:
    """Six CiA 402 drives (and six load-cell nodes if so wired) backed by a simulated plant.

    Args:
        bus: the emulator's own bus on the master's channel.
        can_config: the CAN file (the same the master uses).
        machine: the machine file, at the CAN control rate.
        plant: the simulated plant.
        seed: sensor-noise seed (the load-cell model of :class:`engine.machine.SimMachine`).
    """

    def __init__(
        self,
        bus: can.BusABC,
        can_config: CanConfig,
        machine: MachineConfig,
        plant: Plant,
        *,
        seed: int = 0,
    ) -> None:
        self.can = can_config
        self.machine = machine
        self.plant = plant
        self.dt_s = machine.dt_s
        rng = np.random.default_rng(seed)
        self.load_cells = LoadCells(machine.sensors, rng)
        # An incremental position origin until homed: the encoders power up somewhere.
        power_up = rng.integers(-(2**20), 2**20, 6)
        self.network = CanNetwork(bus, fd=can_config.fd)
        self.drives = [self._add(n, True) for n in can_config.drives.node_ids]
        for d, offset in zip(self.drives, power_up.tolist(), strict=True):
            d.position_offset = offset
        lc = can_config.load_cells
        self.cells = (
            [self._add(n, False) for n in lc.node_ids or ()] if lc.source == "nodes" else []
        )
        self._previous_cmd: Array | None = None
        self._force_n = np.zeros(6)
        self.filtered = can_config.filtered_cells
        if self.filtered and plant.substeps < 2:
            raise ValueError(
                "the filtered force map needs the cells oversampled: the emulator's plant has "
                f"plant_substeps {plant.substeps}, at least 2 needed (MachineConfig.resolved_plant)"
            )
        self.amplifier: CellAmplifier | None = None  # made when the drives are configured
        self._lowpass_n = np.zeros(6)
        self._sinc2_n = np.zeros(6)
        self.syncs = 0
        self.lock = threading.Lock()
        self._warm_up()
        # One braked period at power-up moves nothing.
        self.plant.advance(self.plant.actuators.q.copy(), np.zeros(6))
        self._force_n = self.load_cells.measure(self.plant.leg_force_n)
        self.network.subscribe(0, self._on_nmt)
        self.network.subscribe(can_config.sync_cob_id, self._on_sync)
        self.network.connect()
        for slave in self.drives + self.cells:  # power-up: boot-up message, then PRE-OPERATIONAL
            slave.node.nmt.state = "INITIALISING"
            slave.node.nmt.state = "PRE-OPERATIONAL"
        # A drive's event timer runs whether or not SYNCs come (the master may be idle between
        # runs, or late): a thread of the emulator's own, as the heartbeats are.
        timers = [p.event_timer_ms for p in can_config.drives.tpdo if p.transmission == "event"]
        self._closed = threading.Event()
        if timers:
            threading.Thread(
                target=self._event_timers,
                args=(min(timers) / 4000.0,),
                name="can-emulator-event-timers",
                daemon=True,
            ).start()

    def _warm_up(self) -> None:
        """Take every compiled kernel's first call before the bus starts: on a fresh install it
        compiles (seconds), which inside a SYNC would look like a dead bus to the master. A
        scratch copy of the plant runs a few periods braked, then enabled and moving, with the
        cells sampled and filtered; the emulator's own plant and cells are untouched."""
        plant = copy.deepcopy(self.plant)
        cells = LoadCells(self.machine.sensors, np.random.default_rng(0))
        amplifier = CellAmplifier(max(plant.substeps, 2), self.dt_s, np.full(6, 1e-4))
        q = plant.actuators.q.copy()
        for k in range(4):
            plant.actuators.enabled = k > 0
            plant.advance(q + 1e-7 * k, np.full(6, 1e-7 * k / self.dt_s))
            samples = plant.leg_force_samples_n
            if samples is not None:
                block = cells.measure_oversampled(samples)
                if samples.shape[0] >= 2:
                    amplifier.filter(block)
            cells.measure(plant.leg_force_n)

    def _add(self, node_id: int, drive: bool) -> _Slave:
        od = drive_dictionary(self.can) if drive else load_cell_dictionary(self.can)
        node = canopen.LocalNode(node_id, od)
        self.network.add_node(node)
        rx = self.can.drives.rpdo if drive else []
        tx = self.can.drives.tpdo if drive else self.can.load_cells.tpdo
        # event-driven TPDOs first: a new statusword reaches the master before the cycle's feedback
        tx = sorted(tx, key=lambda p: p.transmission != "event")
        slave = _Slave(node, [(p, FrameCodec(p)) for p in rx], [(p, FrameCodec(p)) for p in tx])
        if drive:
            node.add_write_callback(lambda **kw: self._on_drive_write(slave, **kw))
            node.add_read_callback(lambda **kw: self._on_drive_read(slave, **kw))
        else:
            node.add_write_callback(lambda **kw: self._on_cell_write(slave, **kw))
        return slave

    # -- SDO hooks -----------------------------------------------------------------------------
    def _on_drive_write(self, slave: _Slave, *, index: int, data: bytes, **_: Any) -> None:
        if index == MODES_OF_OPERATION:
            slave.mode = int.from_bytes(data, "little", signed=True)

    def _on_drive_read(self, slave: _Slave, *, index: int, **_: Any) -> int | None:
        return slave.mode if index == MODES_DISPLAY else None

    def _on_cell_write(self, slave: _Slave, *, index: int, data: bytes, **_: Any) -> None:
        if index == self.can.load_cells.tare_index and data[0] == 1:
            i = self.cells.index(slave)
            slave.tare_n = float(self._force_n[i])

    # -- NMT: take the mapping the master wrote when started -----------------------------------
    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        for slave in self.drives + self.cells:
            if slave.node.nmt.state == "OPERATIONAL" and not slave.configured:
                self._take_mapping(slave)

    def _take_mapping(self, slave: _Slave) -> None:
        node = slave.node
        for maps, expected in ((node.rpdo, slave.rpdo), (node.tpdo, slave.tpdo)):
            for pdo, _codec in expected:
                m = maps[pdo.number]
                m.read()  # from the node's own data store, as the master wrote it by SDO
                got = [(v.index, v.subindex, v.length) for v in m.map]
                want = [(e.index, e.subindex, e.bits) for e in pdo.entries]
                trans = 1 if pdo.transmission == "sync" else 255
                if got != want or m.cob_id != pdo.cob_id(node_id(node)) or not m.enabled:
                    return  # an unexpected mapping: stay unconfigured (the master sees no PDOs)
                if maps is node.tpdo and m.trans_type != trans:
                    return
        amplifiers = self.cells or self.drives  # where the cells' amplifiers are
        if self.filtered and slave in amplifiers:
            data = node.get_data(self.can.load_cells.lowpass_index, 0)
            slave.lowpass_tau_s = int.from_bytes(data, "little") * 1e-9
        slave.events.clear()  # every event-driven TPDO goes out at the next SYNC
        slave.configured = True
        if self.filtered and all(a.configured for a in amplifiers):
            taus = np.array([a.lowpass_tau_s for a in amplifiers])
            self.amplifier = CellAmplifier(self.plant.substeps, self.dt_s, taus)

    # -- the cycle -----------------------------------------------------------------------------
    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self.lock:
            self.syncs += 1
            self._apply_commands()
            self._send_feedback()

    def _apply_commands(self) -> None:
        q_now = self.plant.actuators.q
        q_cmd = q_now.copy()
        csp = True
        for i, d in enumerate(self.drives):
            if not d.configured:
                csp = False
                continue
            counts = self._received(d)
            cw = counts.get("controlword", d.controlword)
            d.state = next_state(d.state, cw, d.controlword, d.fault_code == 0 or d.fault_clearable)
            if d.state != FAULT and d.fault_code and d.fault_clearable:
                d.fault_code = 0
            start = cw & CW_HOMING_START and not d.controlword & CW_HOMING_START
            if d.mode == MODE_HOMING and d.state == OPERATION_ENABLED and start:
                self._home(i, d)
            d.controlword = cw
            unit = self._unit(d, "target_position")
            if "target_position" in counts and d.mode == MODE_CSP:
                q_cmd[i] = (counts["target_position"] - d.position_offset) * unit
            csp = csp and d.mode == MODE_CSP and d.state == OPERATION_ENABLED
        powered = all(d.state in _POWERED for d in self.drives)
        self.plant.actuators.enabled = powered
        if powered and csp:
            qd_cmd = self._velocity(q_cmd)
            self._previous_cmd = q_cmd
            self.plant.advance(q_cmd, qd_cmd)
        else:  # holding (quick stop, homing) or braked: the drives keep the present position
            self._previous_cmd = None
            self.plant.advance(q_now.copy(), np.zeros(6))

    def _received(self, d: _Slave) -> dict[str, int]:
        """The counts of every RPDO of drive ``d`` as last received, by role."""
        counts: dict[str, int] = {}
        for pdo, codec in d.rpdo:
            data = d.node.rpdo[pdo.number].data
            counts.update(zip(codec.roles, codec.unpack(data), strict=True))
        return counts

    def _velocity(self, q_cmd: Array) -> Array:
        if any("velocity_offset" in codec.roles for _, codec in self.drives[0].rpdo):
            unit = self._unit(self.drives[0], "velocity_offset")
            return np.array([self._received(d)["velocity_offset"] * unit for d in self.drives])
        if self._previous_cmd is None:
            return np.zeros(6)
        return (q_cmd - self._previous_cmd) / self.dt_s

    def _home(self, i: int, d: _Slave) -> None:
        unit = self._unit(d, "position_actual")
        home = int.from_bytes(d.node.get_data(HOME_OFFSET, 0), "little", signed=True)
        d.position_offset = home - round(float(self.plant.actuators.q[i]) / unit)
        d.homed = True

    def _unit(self, d: _Slave, role: str) -> float:
        for pdo, _ in d.rpdo + d.tpdo:
            for e in pdo.entries:
                if e.role == role:
                    return e.unit
        raise KeyError(role)

    def _statusword(self, d: _Slave) -> int:
        sw = d.state | 0x0200  # bit 9: remote
        if d.state == OPERATION_ENABLED:
            if d.mode == MODE_HOMING and d.homed:
                sw |= SW_HOMING_ATTAINED | SW_TARGET_REACHED
            elif d.mode == MODE_CSP:
                sw |= SW_HOMING_ATTAINED  # bit 12 in CSP: the drive follows the set-point
        return sw | (SW_FAULT if d.state == FAULT else 0)

    def _send_feedback(self) -> None:
        a = self.plant.actuators
        samples = self.plant.leg_force_samples_n
        if self.filtered and samples is not None:
            block = self.load_cells.measure_oversampled(samples)
            self._force_n = block[-1].copy()
            if self.amplifier is not None:
                self._lowpass_n, self._sinc2_n = self.amplifier.filter(block)
        else:
            self._force_n = self.load_cells.measure(self.plant.leg_force_n)
        q, qd = a.q, a.qd
        for i, d in enumerate(self.drives):
            values = {
                "statusword": self._statusword(d),
                "position_actual": None,
                "velocity_actual": None,
                "force": None,
            }
            self._transmit(d, i, values, q, qd)
        for i, c in enumerate(self.cells):
            self._transmit(c, i, {"force": None}, q, qd)

    def _event_timers(self, period_s: float) -> None:
        """Every ``period_s``: each drive's event-driven TPDOs whose data changed or whose event
        timer ran out, between SYNCs too."""
        while not self._closed.wait(period_s):
            with self.lock:
                if self._closed.is_set():
                    return
                a = self.plant.actuators
                for i, d in enumerate(self.drives):
                    fixed = {"statusword": self._statusword(d)}
                    self._transmit(d, i, fixed, a.q, a.qd, events_only=True)

    def _transmit(
        self,
        s: _Slave,
        i: int,
        fixed: dict[str, Any],
        q: Array,
        qd: Array,
        *,
        events_only: bool = False,
    ) -> None:
        if not s.configured:
            return
        if s.drop_tpdo:
            if s.drop_tpdo > 0 and not events_only:
                s.drop_tpdo -= 1
            return
        forces = {"force": self._force_n, "force_lowpass": self._lowpass_n}
        forces["force_sinc2"] = self._sinc2_n
        for pdo, codec in s.tpdo:  # event-driven first (_add)
            if events_only and pdo.transmission != "event":
                continue
            counts = []
            for e in pdo.entries:
                if e.role == "statusword":
                    counts.append(fixed["statusword"])
                elif e.role == "position_actual":
                    counts.append(_clip(round(float(q[i]) / e.unit) + s.position_offset, e.type))
                elif e.role == "velocity_actual":
                    counts.append(_clip(float(qd[i]) / e.unit, e.type))
                else:  # a force
                    value = float(forces[e.role][i]) - s.tare_n
                    counts.append(_clip(value / e.unit, e.type))
            event = pdo.transmission == "event"
            if event and (s.mute_events or not self._event_due(s, pdo, counts)):
                continue
            self.network.send_message(pdo.cob_id(node_id(s.node)), codec.pack(counts))

    @staticmethod
    def _event_due(s: _Slave, pdo: PdoMapConfig, counts: list[int]) -> bool:
        """An event-driven TPDO goes out when its data changed or its event timer ran out."""
        now = time.monotonic()
        last = s.events.get(pdo.number)
        if last is not None and last[0] == counts and now - last[1] < pdo.event_timer_ms / 1e3:
            return False
        s.events[pdo.number] = (counts, now)
        return True

    # -- fault injection -----------------------------------------------------------------------
    def inject_fault(self, leg: int, code: int = 0x2310, *, clearable: bool = True) -> None:
        """Drive ``leg`` faults (default: continuous over-current) and sends its EMCY."""
        with self.lock:
            d = self.drives[leg]
            d.state, d.fault_code, d.fault_clearable = FAULT, code, clearable
        d.node.emcy.send(code, 0x01)

    def send_emcy(self, leg: int, code: int = 0x4310) -> None:
        """An EMCY without a state change (e.g. a temperature warning the drive reports)."""
        self.drives[leg].node.emcy.send(code, 0x08)

    def stop_heartbeat(self, node_id: int) -> None:
        self._slave(node_id).node.nmt.stop_heartbeat()

    def resume_heartbeat(self, node_id: int) -> None:
        self._slave(node_id).node.nmt.start_heartbeat(self.can.heartbeat.producer_ms)

    def drop_tpdo(self, node_id: int, cycles: int = -1) -> None:
        """Swallow the TPDOs of ``node_id`` for ``cycles`` SYNCs (-1: until told otherwise)."""
        self._slave(node_id).drop_tpdo = cycles

    def stop_event_tpdo(self, node_id: int) -> None:
        """``node_id`` sends no more event-driven TPDOs (its statusword), its cycle goes on."""
        self._slave(node_id).mute_events = True

    def send_error_frame(self) -> None:
        if self.network.bus is not None:
            self.network.bus.send(can.Message(is_error_frame=True, arbitration_id=0x4, dlc=8))

    def _slave(self, nid: int) -> _Slave:
        for s in self.drives + self.cells:
            if node_id(s.node) == nid:
                return s
        raise KeyError(nid)

    def close(self) -> None:
        self._closed.set()
        with self.lock:  # the event timers send nothing more
            self.network.close()
