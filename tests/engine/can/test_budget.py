"""Bus budget: worst-case frame lengths, the default rate, refusing a rate the bus cannot carry."""

from __future__ import annotations

import pytest

from engine.can import CanConfig, bus_budget, can_machine_config, classic_frame_bits, fd_frame_bits
from engine.can.config import PdoEntry, load_can_config
from engine.errors import ConfigError
from engine.machine_config import MachineConfig


def test_classic_frame_lengths_worst_case_stuffing() -> None:
    # Davis et al. (2007): 135 bits for 8 data bytes, 55 for a SYNC, with the interframe space.
    assert classic_frame_bits(8) == 135
    assert classic_frame_bits(0) == 55
    assert classic_frame_bits(6) == 115


def test_fd_frame_is_shorter_at_5_mbit() -> None:
    nominal, data = fd_frame_bits(8)
    assert nominal == 34
    t = nominal / 1e6 + data / 5e6
    assert 50e-6 < t < 60e-6  # vs 135 µs classic


def test_default_budget_fits_about_510_hz(can_default: CanConfig) -> None:
    b = bus_budget(can_default)
    assert b.frames == 13  # SYNC + 6 commands + 6 feedback
    assert b.cycle_s == pytest.approx(1.555e-3, abs=1e-6)
    assert 505 < b.max_rate_hz < 515
    assert b.load(b.default_rate_hz) <= 0.8
    assert b.default_rate_hz == pytest.approx(1e6 / 1960)  # a whole number of 10 µs


def test_an_event_driven_statusword_is_background_load(can_default: CanConfig) -> None:
    """The default map's TPDO2 (the statusword, on change and every 500 ms) is not part of the
    cycle: six 2-byte frames (75 bits) every 0.5 s, 0.09 % of the bus beside the heartbeats'
    0.39 %. Sent every SYNC instead it would be six more frames a cycle."""
    b = bus_budget(can_default)
    heartbeats = 6 * 65e-6 / 0.1
    assert b.background_load == pytest.approx(heartbeats + 6 * 75e-6 / 0.5, rel=1e-9)
    tpdo = [p.model_copy(update={"transmission": "sync"}) for p in can_default.drives.tpdo]
    drives = can_default.drives.model_copy(update={"tpdo": tpdo})
    every_sync = bus_budget(can_default.model_copy(update={"drives": drives}))
    assert every_sync.frames == 19
    assert every_sync.background_load == pytest.approx(heartbeats, rel=1e-9)
    assert every_sync.max_rate_hz < 0.8 * b.max_rate_hz


def test_load_cell_nodes_cost_six_more_frames() -> None:
    """Their two filtered 32-bit forces make 8-byte frames: 335 Hz; one sample, 4 bytes: 372."""
    can = load_can_config("engine/data/can-loadcell-nodes.yaml")
    b = bus_budget(can)
    assert b.frames == 19
    assert 330 < b.max_rate_hz < 340
    force = PdoEntry(role="force", index=0x6130, subindex=1, type="i32", unit=0.01)
    one = can.load_cells.tpdo[0].model_copy(update={"entries": [force]})
    cells = can.load_cells.model_copy(update={"tpdo": [one]})
    single = bus_budget(can.model_copy(update={"load_cells": cells}))
    assert single.frames == 19
    assert 360 < single.max_rate_hz < 380


def test_fd_lifts_the_limit(can_default: CanConfig) -> None:
    b = bus_budget(can_default.model_copy(update={"fd": True}))
    assert 1100 < b.max_rate_hz < 1200


def test_rate_above_budget_is_refused_naming_rate_load_and_limit(
    can_default: CanConfig, machine_config: MachineConfig
) -> None:
    with pytest.raises(ConfigError) as err:
        can_machine_config(machine_config, can_default, rate_hz=1000.0)
    msg = str(err.value)
    assert "1000 Hz" in msg
    assert "156.0 %" in msg  # 1.555 ms × 1 kHz + heartbeats (0.39 %) + statuswords (0.09 %)
    assert "80 % limit" in msg
    assert "1 Mbit/s classic CAN" in msg


def test_default_can_machine_config_carries_the_rate(
    can_default: CanConfig, machine_config: MachineConfig
) -> None:
    cfg = can_machine_config(machine_config, can_default)
    assert cfg.rates.control_rate_hz == pytest.approx(510.204, abs=1e-3)
    assert cfg.geometry == machine_config.geometry


def test_configured_rate_within_budget_is_kept(
    can_default: CanConfig, machine_config: MachineConfig
) -> None:
    can = can_default.model_copy(update={"control_rate_hz": 400.0})
    assert can_machine_config(machine_config, can).rates.control_rate_hz == 400.0
