"""The CAN machine: six CiA 402 drives and the leg load cells behind the :class:`Machine` protocol.

**Mode: cyclic synchronous position (CSP, mode 8), not torque (CST).** The force controller's
output is a nut *position* set-point with its rate (:class:`engine.machine.LegCommand`): it turns
the force error into a leg-length change through the specimen compliance (eq. 19–20). In CSP the
drive closes its own position, velocity and current loops at tens of kHz around that set-point
and rejects the leg load itself, which is exactly the drive model the simulator integrates
(:mod:`engine.actuators`). CST would move the position loop into this 500 Hz Python loop across a
one-cycle bus delay, and the ~200 kg reflected screw mass against the 3e8 N/m legs would then have
to be stabilised at a tenth of the bandwidth the drive manages on its own.

One control cycle, master-driven: ``write`` packs one RPDO per drive (controlword, target position
and, if mapped, a velocity offset) and sends a SYNC; the drives apply the set-points at the SYNC
and answer with their synchronous TPDOs (position actual, velocity actual if mapped, the load
cell on the analog input if so wired, the statusword unless it travels in an event-driven TPDO;
load-cell nodes answer with theirs). ``read`` waits for those TPDOs and decodes them: the
following ``read`` sees the machine one period after the ``write``, as
:class:`engine.machine.SimMachine` does. An event-driven TPDO (the default map's statusword) is
decoded when it arrives, on change and at least every event timer; one not seen for 3 event
timers (or the heartbeat timeout, if that is longer) faults the machine like a missing heartbeat.

**Filtered load cells** (the default map): the drives' analog inputs oversample the cells and
send two filtered values instead of one sample, the low-pass with the strut's τ = c_s/k_s
(written at bring-up) and the triangle (sinc²) mean over the last two periods
(:class:`engine.machine.CellAmplifier`). On a machine whose leg modes lie above the control rate
one sample a cycle aliases them, and the estimator fed with it fails the paper's cases or goes
unstable (docs/step-halving.md); with the filtered values it has what the simulator's oversampled
cells give it (``filtered_cells``: the run's builder then takes the estimator's previous timing).

What the default maps leave out (the velocity feed-forward, the velocity actual value) the master
supplies from the machine file's model of the drives' position loop:
:mod:`engine.can.drive_model`.

Faults and the safe reaction to each: :mod:`engine.can.errors`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import can
import canopen
import numpy as np
from canopen.profiles.p402 import BaseNode402
from numpy.typing import NDArray

from ..machine import LegCommand, Reading
from ..machine_config import MachineConfig
from .budget import BusBudget, bus_budget
from .cia402 import (
    CW_DISABLE_VOLTAGE,
    CW_ENABLE_OPERATION,
    CW_QUICK_STOP,
    NMT_OPERATIONAL,
    BusErrors,
    sdo_write,
    state_name,
    step_towards,
)
from .config import CanConfig, PdoMapConfig, Role
from .drive_model import DriveModel
from .errors import CanFault
from .network import CanNetwork, node_id
from .od import (
    SW_FAULT,
    FrameCodec,
    drive_dictionary,
    load_cell_dictionary,
)
from .startup import bring_up, home

Array = NDArray[np.float64]


class CanMachine:
    """The real machine over CANopen.

    Args:
        bus: a python-can bus (socketcan in production; ``virtual`` with the emulator in tests).
        can_config: the CAN file: node IDs, PDO maps, scaling, heartbeats, fault thresholds.
        machine: the machine file at the CAN control rate (refused if the bus cannot carry it).
        home_lengths_m: leg lengths at the home pose, written as the drives' home offset.
        clock: monotonic seconds (heartbeat timeouts); injectable for tests.
    """

    kind = "can"

    def __init__(
        self,
        bus: can.BusABC,
        can_config: CanConfig,
        machine: MachineConfig,
        *,
        home_lengths_m: Array,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.budget: BusBudget = bus_budget(can_config)
        self.budget.check(machine.rates.control_rate_hz)
        self.config = machine
        self.can = can_config
        self.dt_s = machine.dt_s
        self._home_m = np.asarray(home_lengths_m, dtype=float)
        self._clock = clock
        self.network = CanNetwork(bus, fd=can_config.fd)
        listeners: list[can.Listener] = self.network.listeners  # type: ignore[assignment]
        listeners.append(BusErrors(self._report))
        self._cv = threading.Condition()
        self._pending: list[CanFault] = []
        self._fault: CanFault | None = None
        self._cycle = 0
        self._read_cycle = -1
        self._arrived = 0
        self._up = False
        self._homed = False
        self._enabled = False
        self.cycles = 0  # cycles whose feedback was collected
        self.late_cycles = 0  # ... of which some feedback PDO was missing at the timeout
        self._heartbeat_at: dict[int, float] = {}
        self._nmt: dict[int, int] = {}
        self._rx = [FrameCodec(p) for p in can_config.drives.rpdo]
        self.drives: list[BaseNode402] = []
        self.cells: list[canopen.RemoteNode] = []
        # Feedback slots: one per (node, TPDO); each knows its leg and its codec.
        self._slot_of: dict[int, int] = {}
        self._slots: list[tuple[bool, int, FrameCodec]] = []
        # Event-driven TPDOs: COB-ID → (leg, codec), and when each was last seen (clock).
        self._event_of: dict[int, tuple[int, FrameCodec]] = {}
        self._event_at: dict[int, float] = {}
        self.filtered_cells = can_config.filtered_cells
        for leg, nid in enumerate(can_config.drives.node_ids):
            node = BaseNode402(nid, drive_dictionary(can_config))
            self._add_node(node, can_config.drives.rpdo, can_config.drives.tpdo, True, leg)
            self.drives.append(node)
        lc = can_config.load_cells
        if lc.source == "nodes" and lc.node_ids is not None:
            for leg, nid in enumerate(lc.node_ids):
                cell = canopen.RemoteNode(nid, load_cell_dictionary(can_config))
                self._add_node(cell, [], lc.tpdo, False, leg)
                self.cells.append(cell)
        n = len(self._slots)
        self._slot_data: list[bytes] = [b""] * n
        self._slot_cycle = [-1] * n
        self._misses = [0] * n
        self._unit_pos = self._unit("position_actual")
        self._unit_target = self._unit("target_position")
        self._statusword = [0] * 6
        self._controlword = [0] * 6
        self._target = [0] * 6
        self._pos = np.zeros(6)
        self._last_pos: Array | None = None
        self._vel = np.zeros(6)
        self._force_raw = np.zeros(6)
        self._sinc2_raw = np.zeros(6)
        self._zero_n = np.zeros(6)
        mapped = {
            e.role for p in can_config.drives.rpdo + can_config.drives.tpdo for e in p.entries
        }
        self._velocity_read = "velocity_actual" in mapped
        self.drive_model = DriveModel(machine, velocity_sent="velocity_offset" in mapped)
        self.network.connect()

    # -- wiring --------------------------------------------------------------------------------
    def _add_node(
        self,
        node: canopen.RemoteNode,
        rx: list[PdoMapConfig],
        tx: list[PdoMapConfig],
        drive: bool,
        leg: int,
    ) -> None:
        self.network.add_node(node)
        node.sdo.RESPONSE_TIMEOUT = self.can.sdo_timeout_s
        for maps, pdos in ((node.rpdo, rx), (node.tpdo, tx)):
            for p in pdos:
                m = maps[p.number]
                m.clear()
                for e in p.entries:
                    m.add_variable(e.index, e.subindex)
                m.cob_id = p.cob_id(node_id(node))
                if p.transmission == "sync":
                    m.trans_type = 1  # synchronous, every SYNC
                else:
                    m.trans_type = 255  # event-driven (on change), device profile
                    m.event_timer = p.event_timer_ms
                m.enabled = True
        for p in tx:
            if p.transmission == "event":
                self._event_of[p.cob_id(node_id(node))] = (leg, FrameCodec(p))
                node.tpdo[p.number].add_callback(self._on_event_tpdo)
                continue
            self._slot_of[p.cob_id(node_id(node))] = len(self._slots)
            self._slots.append((drive, leg, FrameCodec(p)))
            node.tpdo[p.number].add_callback(self._on_tpdo)
        nid = node_id(node)
        node.nmt.add_heartbeat_callback(lambda state: self._on_heartbeat(nid, state))
        node.emcy.add_callback(lambda e: self._on_emcy(nid, e))

    def _unit(self, role: Role) -> float:
        for p in self.can.drives.rpdo + self.can.drives.tpdo:
            for e in p.entries:
                if e.role == role:
                    return e.unit
        raise KeyError(role)

    def _all_nodes(self) -> list[canopen.RemoteNode]:
        return [*self.drives, *self.cells]

    @property
    def amplifiers(self) -> list[canopen.RemoteNode]:
        """The nodes whose amplifiers condition the load cells: the load-cell nodes, or the
        drives with the cells on their analog inputs."""
        return list(self.cells) if self.cells else list(self.drives)

    # -- callbacks (the notifier thread) -------------------------------------------------------
    def _report(self, fault: CanFault) -> None:
        self._pending.append(fault)

    def _on_heartbeat(self, node_id: int, state: int) -> None:
        self._heartbeat_at[node_id] = self._clock()
        self._nmt[node_id] = state

    def _on_emcy(self, node_id: int, err: Any) -> None:
        if err.code & 0xFF00:  # 0x00xx is "error reset / no error"
            desc = err.get_desc() or "unknown"
            msg = f"EMCY 0x{err.code:04X} ({desc}), error register 0x{err.register:02X}"
            self._report(CanFault("emcy", msg, node_id))

    def _on_event_tpdo(self, pdo_map: Any) -> None:
        leg, codec = self._event_of[pdo_map.cob_id]
        with self._cv:
            self._decode(leg, codec, bytes(pdo_map.data))
            self._event_at[pdo_map.cob_id] = self._clock()

    def _on_tpdo(self, pdo_map: Any) -> None:
        slot = self._slot_of[pdo_map.cob_id]
        with self._cv:
            self._slot_data[slot] = bytes(pdo_map.data)
            if self._slot_cycle[slot] != self._cycle:
                self._slot_cycle[slot] = self._cycle
                self._arrived += 1
                if self._arrived >= len(self._slots):
                    self._cv.notify_all()

    # -- the cycle -----------------------------------------------------------------------------
    def _send_cycle(
        self, controlwords: Sequence[int], targets: Sequence[int], velocity_m_s: Array | None
    ) -> None:
        """One RPDO per drive, then the SYNC that applies them and triggers the TPDOs.

        A cycle whose answers were not collected (a fault raised inside :meth:`read`, before it
        waited) is first waited for, bounded by the feedback timeout: its TPDOs still in flight
        would otherwise count as this cycle's, and this cycle's answer (a quick stop's, a
        disable's) would be taken before the drives gave it."""
        if self._cycle > 0 and self._read_cycle != self._cycle:
            self._await_answer()
        send = self.network.send_message
        try:
            for i, node in enumerate(self.drives):
                for codec in self._rx:
                    counts: list[int] = []
                    for role, unit in zip(codec.roles, codec.units, strict=True):
                        if role == "controlword":
                            counts.append(controlwords[i])
                        elif role == "target_position":
                            counts.append(targets[i])
                        else:  # velocity_offset
                            v = 0.0 if velocity_m_s is None else float(velocity_m_s[i])
                            counts.append(round(v / unit))
                    send(codec.pdo.cob_id(node_id(node)), codec.pack(counts))
            with self._cv:
                self._cycle += 1
                self._arrived = 0
            self.network.sync.cob_id = self.can.sync_cob_id
            self.network.sync.transmit()
        except (can.CanError, OSError) as err:
            fault = CanFault("bus", f"send failed (bus-off?): {err}")
            raise self._trip(fault, quick_stop=False) from err
        self._controlword = list(controlwords)

    def _collect(self) -> None:
        """Wait for this cycle's TPDOs; count misses; decode what arrived."""
        if self._read_cycle == self._cycle:
            return
        timeout = self.can.feedback_timeout_ms / 1000.0
        n = len(self._slots)
        with self._cv:
            self._cv.wait_for(lambda: self._arrived >= n, timeout)
            data = list(self._slot_data)
            fresh = [c == self._cycle for c in self._slot_cycle]
        self._read_cycle = self._cycle
        self.cycles += 1
        if not all(fresh):
            self.late_cycles += 1
        for slot, (drive, leg, codec) in enumerate(self._slots):
            if not fresh[slot]:
                self._misses[slot] += 1
                if self._misses[slot] >= self.can.missing_pdo_cycles:
                    node = node_id((self.drives if drive else self.cells)[leg])
                    msg = (
                        f"no TPDO 0x{codec.pdo.cob_id(node):03X} for {self._misses[slot]} cycles "
                        f"(limit {self.can.missing_pdo_cycles})"
                    )
                    raise self._trip(CanFault("missing-pdo", msg, node))
                continue
            self._misses[slot] = 0
            self._decode(leg, codec, data[slot])

    def _decode(self, leg: int, codec: FrameCodec, data: bytes) -> None:
        for role, unit, count in zip(codec.roles, codec.units, codec.unpack(data), strict=True):
            if role == "statusword":
                self._statusword[leg] = count
            elif role == "position_actual":
                self._pos[leg] = count * unit
            elif role == "velocity_actual":
                self._vel[leg] = count * unit
            elif role in ("force", "force_lowpass"):  # the low-pass is the freshest value
                self._force_raw[leg] = count * unit
            elif role == "force_sinc2":
                self._sinc2_raw[leg] = count * unit

    def _service_cycle(self, controlwords: Sequence[int]) -> None:
        """A cycle outside the control loop: hold the present position, read the answer."""
        self.drive_model.reset()
        self._target = [round(p / self._unit_target) for p in self._pos]
        self._send_cycle(controlwords, self._target, None)
        self._collect()

    # -- fault handling ------------------------------------------------------------------------
    def _trip(self, fault: CanFault, *, quick_stop: bool = True) -> CanFault:
        """Latch ``fault``, quick-stop every drive (best effort) and hand the fault back."""
        if self._fault is None:
            self._fault = fault
        self._enabled = False
        self.drive_model.reset()
        if quick_stop:
            try:
                self._send_cycle([CW_QUICK_STOP] * 6, self._target, None)
                self._await_answer()
            except CanFault:
                pass
        return self._fault

    def _await_answer(self) -> None:
        """Wait (bounded) for the drives to answer the last SYNC, without judging the answer."""
        n = len(self._slots)
        with self._cv:
            self._cv.wait_for(lambda: self._arrived >= n, self.can.feedback_timeout_ms / 1000.0)

    def _check(self) -> None:
        """Raise the first pending fault: latched, reported by a callback, or timed out."""
        if self._fault is not None:
            raise self._fault
        if self._pending:
            raise self._trip(self._pending.pop(0))
        notifier = self.network.notifier
        if notifier is not None and notifier.exception is not None:
            raise self._trip(CanFault("bus", f"receive thread died: {notifier.exception}"))
        if self.network.bus is not None and self.network.bus.state is can.BusState.ERROR:
            raise self._trip(CanFault("bus", "controller is bus-off"), quick_stop=False)
        if not self._up:
            return
        now = self._clock()
        limit = self.can.heartbeat.consumer_timeout_ms / 1000.0
        for node in self._all_nodes():
            age = now - self._heartbeat_at.get(node_id(node), -np.inf)
            if age > limit:
                msg = f"no heartbeat for {age * 1e3:.0f} ms (timeout {limit * 1e3:.0f} ms)"
                raise self._trip(CanFault("heartbeat", msg, node_id(node)))
            if self._nmt.get(node_id(node)) != NMT_OPERATIONAL:
                msg = f"left OPERATIONAL (NMT state {self._nmt.get(node_id(node))})"
                raise self._trip(CanFault("heartbeat", msg, node_id(node)))
        for cob_id, (leg, codec) in self._event_of.items():
            # judged like a heartbeat: its timer, or the heartbeat timeout if that is longer
            wait = max(limit, self.can.missing_pdo_cycles * codec.pdo.event_timer_ms / 1000.0)
            age = now - self._event_at.get(cob_id, -np.inf)
            if age > wait:
                nid = node_id(self.drives[leg])
                msg = (
                    f"no TPDO 0x{cob_id:03X} (event-driven) for {age * 1e3:.0f} ms "
                    f"(timeout {wait * 1e3:.0f} ms)"
                )
                raise self._trip(CanFault("missing-pdo", msg, nid))

    def _check_drives(self) -> None:
        for node, sw in zip(self.drives, self._statusword, strict=True):
            if sw & SW_FAULT:
                emcy = node.emcy.active[-1] if node.emcy.active else None
                code = f", EMCY 0x{emcy.code:04X}" if emcy is not None else ""
                raise self._trip(
                    CanFault("drive-fault", f"statusword 0x{sw:04X}{code}", node_id(node))
                )
            if self._enabled and state_name(sw) != "OPERATION ENABLED":
                msg = f"left OPERATION ENABLED: {state_name(sw)} (statusword 0x{sw:04X})"
                raise self._trip(CanFault("drive-fault", msg, node_id(node)))

    # -- the CiA 402 state walk (bring-up and homing: engine.can.startup) ---------------------
    def _walk_to(self, target: str, timeout_s: float = 1.0, extra_cw: int = 0) -> None:
        """Service cycles until every drive shows ``target`` (canopen's CiA 402 tables)."""
        deadline = self._clock() + timeout_s
        while True:
            states = [state_name(sw) for sw in self._statusword]
            if all(s == target for s in states) and self._read_cycle >= 0:
                return
            if self._clock() > deadline:
                bad = [
                    (node_id(n), s) for n, s in zip(self.drives, states, strict=True) if s != target
                ]
                raise CanFault("drive-fault", f"drives {bad} did not reach {target}")
            cws = [
                (CW_ENABLE_OPERATION | extra_cw)
                if s == target
                else step_towards(s, target, self._controlword[i])
                for i, s in enumerate(states)
            ]
            self._service_cycle(cws)

    # -- the Machine protocol ------------------------------------------------------------------
    def enable(self) -> None:
        """Recover from any latched fault, bring the bus up if needed, home once, enable."""
        self._fault = None
        self._pending.clear()
        self._misses = [0] * len(self._slots)
        for node in self._all_nodes():
            node.emcy.reset()
        if not self._up or any(
            self._nmt.get(node_id(n)) != NMT_OPERATIONAL for n in self._all_nodes()
        ):
            bring_up(self)
        if self.can.drives.homing.required and not self._homed:
            home(self)
        self._walk_to("OPERATION ENABLED")
        self._check()
        self.drive_model.reset()
        self._enabled = True

    def disable(self) -> None:
        """Disable Voltage to every drive (power stage off, brake on). Never raises."""
        self._enabled = False
        self.drive_model.reset()
        try:
            self._send_cycle([CW_DISABLE_VOLTAGE] * 6, self._target, None)
            self._await_answer()
        except CanFault:
            pass

    def write(self, command: LegCommand) -> None:
        self._check()
        unit = self._unit_target
        model = self.drive_model
        if not self._enabled:
            model.reset()
        self._target = [round(float(q) / unit) for q in model.setpoint(command)]
        cw = CW_ENABLE_OPERATION if self._enabled else CW_DISABLE_VOLTAGE
        self._send_cycle([cw] * 6, self._target, command.velocity_m_s)
        if self._enabled:
            model.sent(np.array(self._target, dtype=np.float64) * unit, command.velocity_m_s)

    def read(self) -> Reading:
        self._check()
        self._collect()
        self._check_drives()
        pos = self._pos.copy()
        if not self._velocity_read:
            last = self._last_pos
            difference = np.zeros(6) if last is None else (pos - last) / self.dt_s
            self._vel = self.drive_model.velocity(pos, difference)
        self._last_pos = pos
        force = self._force_raw - self._zero_n
        return Reading(
            t=self._cycle * self.dt_s,
            leg_force_n=force,
            nut_position_m=pos,
            nut_velocity_m_s=self._vel.copy(),
            enabled=self._enabled,
            leg_force_lowpass_n=force.copy() if self.filtered_cells else None,
            leg_force_sinc2_n=self._sinc2_raw - self._zero_n if self.filtered_cells else None,
        )

    def zero_load_cells(self) -> None:
        """Tare the load cells: the nodes' tare command, or an offset for analog inputs."""
        if self.cells:
            for cell in self.cells:
                sdo_write(cell, self.can.load_cells.tare_index, 1)
        else:
            self._zero_n = self._force_raw.copy()

    def start_test_clock(self) -> None:
        """Nothing to do on the real machine (the specimen keeps its own time)."""

    def close(self) -> None:
        self.disable()
        self.network.close()
