"""Fault injection in the emulator: each fault ends in the safe state within two cycles."""

from __future__ import annotations

import time

import numpy as np
import pytest

from engine.can import CanFault
from engine.can.emulator import FAULT, QUICK_STOP_ACTIVE
from engine.can.factory import EmulatedCanMachine
from engine.machine import LegCommand


def _cycles_until_fault(m: EmulatedCanMachine, limit: int = 10) -> tuple[int, CanFault]:
    """Run hold cycles (write, read) until the machine faults; count the calls it took."""
    hold = LegCommand(m.read().nut_position_m, np.zeros(6))
    for k in range(1, limit + 1):
        try:
            m.write(hold)
            m.read()
        except CanFault as fault:
            return k, fault
    raise AssertionError(f"no fault within {limit} cycles")


def _assert_safe(m: EmulatedCanMachine) -> None:
    """Held (quick stop) by the machine; the run loop's disable then powers the drives off."""
    states = {d.state for d in m.emulator.drives}
    assert states <= {QUICK_STOP_ACTIVE, FAULT}
    m.disable()
    assert not m.emulator.plant.actuators.enabled


def test_drive_fault_with_emcy(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    emulated.read()
    emulated.emulator.inject_fault(2, 0x2310)
    cycles, fault = _cycles_until_fault(emulated)
    assert cycles <= 2
    assert fault.node_id == 3
    assert fault.cause in ("emcy", "drive-fault")
    assert "0x2310" in str(fault)
    _assert_safe(emulated)


def test_emcy_alone_trips(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    emulated.read()
    emulated.emulator.send_emcy(4, 0x4310)  # temperature
    cycles, fault = _cycles_until_fault(emulated)
    assert cycles <= 2
    assert (fault.cause, fault.node_id) == ("emcy", 5)
    assert "Temperature" in str(fault)
    _assert_safe(emulated)


def test_missing_feedback_pdo_for_n_cycles(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    emulated.read()
    emulated.emulator.drop_tpdo(6)
    cycles, fault = _cycles_until_fault(emulated)
    assert cycles == emulated.can.missing_pdo_cycles
    assert (fault.cause, fault.node_id) == ("missing-pdo", 6)
    _assert_safe(emulated)


def test_single_missing_pdo_is_tolerated(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    r = emulated.read()
    emulated.emulator.drop_tpdo(1, cycles=1)
    hold = LegCommand(r.nut_position_m, np.zeros(6))
    for _ in range(5):
        emulated.write(hold)
        emulated.read()
    assert emulated.late_cycles == 1


def test_lost_heartbeat(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    emulated.read()
    emulated.emulator.stop_heartbeat(4)
    time.sleep(emulated.can.heartbeat.consumer_timeout_ms / 1000.0 + 0.1)
    with pytest.raises(CanFault) as err:
        emulated.read()  # the first call after the consumer timeout expired
    fault = err.value
    assert (fault.cause, fault.node_id) == ("heartbeat", 4)
    assert "no heartbeat" in str(fault)
    _assert_safe(emulated)


def test_lost_event_driven_statusword(emulated: EmulatedCanMachine) -> None:
    """The statusword's TPDO2 comes on change and every 500 ms: a drive whose TPDO2 stops while
    its cycle goes on is lost like a heartbeat, after 3 event timers (or the heartbeat timeout
    if that is longer), and the machine faults naming it."""
    emulated.enable()
    emulated.read()
    emulated.emulator.stop_event_tpdo(4)
    hold = LegCommand(emulated.read().nut_position_m, np.zeros(6))
    deadline = time.monotonic() + 3.0
    fault = None
    while time.monotonic() < deadline and fault is None:
        try:
            emulated.write(hold)
            emulated.read()
        except CanFault as err:
            fault = err
    assert fault is not None, "no fault within 3 s"
    assert (fault.cause, fault.node_id) == ("missing-pdo", 4)
    assert "0x284 (event-driven)" in str(fault) and "timeout 1500 ms" in str(fault)
    _assert_safe(emulated)


def test_an_idle_master_keeps_the_statusword(emulated: EmulatedCanMachine) -> None:
    """The drives' event timer runs without SYNCs (a console idle between runs, a master held
    up): after 2 s without a cycle, longer than the 1.5 s the master allows, it goes on."""
    emulated.enable()
    hold = LegCommand(emulated.read().nut_position_m, np.zeros(6))
    time.sleep(2.0)
    emulated.write(hold)
    assert emulated.read().enabled


def test_a_trip_inside_read_waits_for_the_cycle_in_flight(emulated: EmulatedCanMachine) -> None:
    """A fault raised in read() before it collected the cycle (an EMCY that came meanwhile)
    leaves that cycle's TPDOs in flight. They must not be taken for the answers to the quick
    stop and the disable that follow: when disable() returns, the drives are off. The drives
    here take 20 ms to answer a SYNC, so every answer is still in flight when the next cycle
    starts (before the fix the disable returned with the drives in QUICK STOP ACTIVE)."""
    emulated.enable()
    hold = LegCommand(emulated.read().nut_position_m, np.zeros(6))
    emu = emulated.emulator
    apply = emu._apply_commands

    def slow() -> None:
        time.sleep(0.02)
        apply()

    emu._apply_commands = slow  # type: ignore[method-assign]
    emulated.write(hold)
    emu.send_emcy(4, 0x4310)
    time.sleep(0.005)  # the EMCY is pending in the master: read() raises before it collects
    with pytest.raises(CanFault, match="EMCY 0x4310"):
        emulated.read()
    emulated.disable()
    assert not emu.plant.actuators.enabled
    assert all(d.state == 0x40 for d in emu.drives)  # SWITCH ON DISABLED


def test_bus_error_frame(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    emulated.read()
    emulated.emulator.send_error_frame()
    time.sleep(0.05)  # the notifier thread sees it
    with pytest.raises(CanFault, match="CAN bus: error frame") as err:
        emulated.read()  # the next call after it arrived
    assert err.value.cause == "bus"
    _assert_safe(emulated)


def test_bus_off_send_failure(
    emulated: EmulatedCanMachine, monkeypatch: pytest.MonkeyPatch
) -> None:
    import can

    emulated.enable()
    hold = LegCommand(emulated.read().nut_position_m, np.zeros(6))

    def bus_off(msg: can.Message, timeout: float | None = None) -> None:
        raise can.CanOperationError("bus-off")

    monkeypatch.setattr(emulated.master_bus, "send", bus_off)
    with pytest.raises(CanFault, match="bus"):
        emulated.write(hold)
    emulated.disable()  # must not raise with the bus gone


def test_fault_latches_until_enable_and_operator_recovers(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    emulated.read()
    emulated.emulator.inject_fault(0)
    _cycles_until_fault(emulated)
    with pytest.raises(CanFault):
        emulated.read()  # latched
    emulated.disable()
    emulated.enable()  # fault reset (controlword bit 7) and back to OPERATION ENABLED
    r = emulated.read()
    assert r.enabled
    hold = LegCommand(r.nut_position_m, np.zeros(6))
    for _ in range(5):
        emulated.write(hold)
        emulated.read()
    assert all(d.state == 0x27 for d in emulated.emulator.drives)


def test_persistent_fault_is_refused_on_enable(emulated: EmulatedCanMachine) -> None:
    emulated.enable()
    emulated.read()
    emulated.emulator.inject_fault(1, clearable=False)
    _cycles_until_fault(emulated)
    emulated.disable()
    with pytest.raises(CanFault, match=r"\(2, 'FAULT'\)|node 2"):
        emulated.enable()


def test_run_loop_moves_to_fault_and_disables(emulated: EmulatedCanMachine) -> None:
    from engine.build import ControllerSettings, build_run
    from engine.commands import Program
    from engine.states import RunState
    from engine.waveforms import Hold

    program = Program({"Fz": [Hold(duration_s=1.0, value=1000.0)]}, duration_s=1.0)
    injected: list[int] = []

    def on_tick(tick: int, state: RunState) -> None:
        if tick == 20:
            emulated.emulator.inject_fault(3, 0x7121)  # motor blocked
            injected.append(tick)

    loop = build_run(emulated, program, ControllerSettings(), on_tick=on_tick)
    loop.submit("start")
    summary = loop.run()
    assert summary.end_state is RunState.FAULT
    assert injected and summary.ticks <= injected[0] + 3  # within two cycles of the injection
    events = []
    while not loop.events.empty():
        events.append(loop.events.get())
    faults = [e for e in events if e.kind == "fault"]
    assert faults and "node 4" in faults[0].message and "0x7121" in faults[0].message
    assert not emulated.emulator.plant.actuators.enabled
