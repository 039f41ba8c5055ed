"""The CANopen start sequence of :class:`engine.can.machine.CanMachine`: NMT bring-up (heartbeats,
PDO maps, OPERATIONAL) and CiA 402 homing, then CSP."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from ..machine_config import MachineConfig
from .cia402 import CW_ENABLE_OPERATION, NMT_OPERATIONAL, SDO_ERRORS, sdo_write
from .errors import CanFault
from .network import node_id
from .od import (
    COMM_CYCLE_PERIOD,
    CW_HOMING_START,
    HEARTBEAT_PRODUCER,
    HOME_OFFSET,
    HOMING_METHOD,
    MODE_CSP,
    MODE_HOMING,
    MODES_DISPLAY,
    MODES_OF_OPERATION,
    SW_HOMING_ATTAINED,
    SW_HOMING_ERROR,
    SW_TARGET_REACHED,
)

if TYPE_CHECKING:
    from .machine import CanMachine


def bring_up(m: CanMachine) -> None:
    """NMT bring-up: heartbeats and PDO maps by SDO in PRE-OPERATIONAL, then start all."""
    m._up = False
    m.network.nmt.state = "PRE-OPERATIONAL"
    period_us = round(m.dt_s * 1e6)
    for node in m._all_nodes():
        sdo_write(node, HEARTBEAT_PRODUCER, m.can.heartbeat.producer_ms)
        if node in m.drives:
            sdo_write(node, COMM_CYCLE_PERIOD, period_us)
            sdo_write(node, MODES_OF_OPERATION, MODE_CSP)
        if m.filtered_cells and node in m.amplifiers:  # the low-pass: the strut's τ = c_s/k_s
            sdo_write(node, m.can.load_cells.lowpass_index, lowpass_tau_ns(m.config))
        try:
            node.rpdo.save()
            node.tpdo.save()
        except SDO_ERRORS as err:
            raise CanFault("bring-up", f"PDO mapping refused: {err}", node_id(node)) from err
    m._heartbeat_at.clear()
    m._nmt.clear()
    m.network.nmt.state = "OPERATIONAL"
    deadline = m._clock() + 2 * m.can.heartbeat.consumer_timeout_ms / 1000.0
    ids = [node_id(n) for n in m._all_nodes()]
    while any(m._nmt.get(i) != NMT_OPERATIONAL for i in ids):
        if m._clock() > deadline:
            missing = [i for i in ids if m._nmt.get(i) != NMT_OPERATIONAL]
            raise CanFault("heartbeat", f"nodes {missing} not OPERATIONAL after start")
        time.sleep(0.002)
    # the event-driven TPDOs come when each node starts; from now on they are judged by age
    m._event_at = dict.fromkeys(m._event_of, m._clock())
    m._up = True
    m._homed = False


def lowpass_tau_ns(machine: MachineConfig) -> int:
    """The time constant of the cells' amplifiers' low-pass, in ns: the strut's c_s/k_s."""
    st = machine.stiffness
    return round(st.leg_damping_n_s_m / st.series_stiffness_n_m * 1e9)


def home(m: CanMachine) -> None:
    """CiA 402 homing (mode 6) with the configured method; the home offset is the leg
    length at the home pose, so position actual reads leg length at the nut."""
    homing = m.can.drives.homing
    for leg, node in enumerate(m.drives):
        sdo_write(node, HOMING_METHOD, homing.method)
        sdo_write(node, HOME_OFFSET, round(float(m._home_m[leg]) / m._unit_pos))
        sdo_write(node, MODES_OF_OPERATION, MODE_HOMING)
    m._walk_to("OPERATION ENABLED")
    deadline = m._clock() + homing.timeout_s
    done = SW_HOMING_ATTAINED | SW_TARGET_REACHED
    while not all(sw & done == done for sw in m._statusword):
        bad = [
            node_id(n)
            for n, sw in zip(m.drives, m._statusword, strict=True)
            if sw & SW_HOMING_ERROR
        ]
        if bad or m._clock() > deadline:
            why = f"homing error on {bad}" if bad else f"not homed in {homing.timeout_s} s"
            raise CanFault("homing", why)
        m._service_cycle([CW_ENABLE_OPERATION | CW_HOMING_START] * 6)
    m._service_cycle([CW_ENABLE_OPERATION] * 6)  # the new position actual, held
    for node in m.drives:
        sdo_write(node, MODES_OF_OPERATION, MODE_CSP)
        if int(node.sdo[MODES_DISPLAY].raw) != MODE_CSP:
            raise CanFault("homing", "drive did not switch to CSP after homing", node_id(node))
    m._service_cycle([CW_ENABLE_OPERATION] * 6)
    m._homed = True
