"""The CAN file: validation with the field named, and the λ carried to the CAN rate."""

from __future__ import annotations

import pytest

from engine.can import CanConfig, can_from_dict, forgetting_for_rate
from engine.errors import ConfigError


def test_default_file_loads(can_default: CanConfig) -> None:
    assert can_default.drives.node_ids == (1, 2, 3, 4, 5, 6)
    assert can_default.load_cells.source == "drive-analog-input"
    assert can_default.max_bus_load == 0.8


def test_pdo_over_eight_bytes_is_refused(can_default: CanConfig) -> None:
    data = can_default.model_dump()
    data["drives"]["rpdo"][0]["entries"].append(
        {"role": "velocity_offset", "index": 0x60B1, "type": "i32", "unit": 1e-9}
    )
    with pytest.raises(ConfigError, match=r"drives\.rpdo\.0.*10 bytes"):
        can_from_dict(data)


def test_missing_force_for_analog_wiring_is_refused(can_default: CanConfig) -> None:
    data = can_default.model_dump()
    data["drives"]["tpdo"][0]["entries"].pop()
    with pytest.raises(ConfigError, match=r"map force on drives\.tpdo"):
        can_from_dict(data)


def test_duplicate_node_ids_are_refused(can_default: CanConfig) -> None:
    data = can_default.model_dump()
    data["drives"]["node_ids"] = [1, 2, 3, 4, 5, 5]
    with pytest.raises(ConfigError, match="unique"):
        can_from_dict(data)


def test_forgetting_keeps_its_memory_time() -> None:
    lam = forgetting_for_rate(0.98, 500.0)
    assert lam == pytest.approx(0.98**2)
    # memory 1/(1 − λ) samples: ~50 at 1 kHz, ~25 at 500 Hz, i.e. 50 ms both
    assert 1 / (1 - lam) / 500.0 == pytest.approx(1 / (1 - 0.98) / 1000.0, rel=0.02)
    assert forgetting_for_rate(0.98, 1000.0) == 0.98
