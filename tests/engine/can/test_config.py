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
    entries = data["drives"]["tpdo"][0]["entries"]
    entries[:] = [e for e in entries if not e["role"].startswith("force")]
    with pytest.raises(ConfigError, match=r"map force \(or force_lowpass and force_sinc2\)"):
        can_from_dict(data)


def test_the_default_map_carries_the_filtered_forces(can_default: CanConfig) -> None:
    """TPDO1 every SYNC: position and both filtered forces in 8 bytes; the statusword on change."""
    tpdo1, tpdo2 = can_default.drives.tpdo
    assert [e.role for e in tpdo1.entries] == ["position_actual", "force_lowpass", "force_sinc2"]
    assert (tpdo1.transmission, tpdo1.data_bytes) == ("sync", 8)
    assert [e.role for e in tpdo2.entries] == ["statusword"]
    assert (tpdo2.transmission, tpdo2.event_timer_ms) == ("event", 500)
    assert can_default.filtered_cells


def test_one_filtered_force_alone_is_refused(can_default: CanConfig) -> None:
    data = can_default.model_dump()
    data["drives"]["tpdo"][0]["entries"].pop()  # force_sinc2
    with pytest.raises(ConfigError, match=r"force_lowpass'\]: map both filtered forces"):
        can_from_dict(data)


def test_a_force_sample_beside_the_filtered_forces_is_refused(can_default: CanConfig) -> None:
    data = can_default.model_dump()
    force = {"role": "force", "index": 0x2401, "subindex": 1, "type": "i16"}
    data["drives"]["tpdo"].append({"number": 3, "cob_id_base": 0x380, "entries": [force]})
    with pytest.raises(ConfigError, match="map one or the other"):
        can_from_dict(data)


def test_the_low_pass_object_must_not_be_a_mapped_one(can_default: CanConfig) -> None:
    data = can_default.model_dump()
    data["load_cells"]["lowpass_index"] = 0x2401  # where the filtered forces are mapped
    with pytest.raises(ConfigError, match=r"lowpass_index 0x2401 is a mapped object"):
        can_from_dict(data)


def _nodes() -> dict:
    from engine.can import load_can_config

    return load_can_config("engine/data/can-loadcell-nodes.yaml").model_dump()


def test_load_cell_nodes_carry_the_filtered_forces() -> None:
    can = can_from_dict(_nodes())
    assert can.load_cells.source == "nodes"
    assert [e.role for e in can.load_cells.tpdo[0].entries] == ["force_lowpass", "force_sinc2"]
    assert can.filtered_cells


@pytest.mark.parametrize(
    "roles",
    [["force_lowpass"], ["force", "force_lowpass", "force_sinc2"], ["force_sinc2", "statusword"]],
)
def test_load_cell_nodes_map_one_force_or_both_filtered(roles: list[str]) -> None:
    data = _nodes()
    entry = data["load_cells"]["tpdo"][0]["entries"][0]
    data["load_cells"]["tpdo"][0]["entries"] = [
        {**entry, "role": r, "subindex": k + 1, "type": "i16"} for k, r in enumerate(roles)
    ]
    with pytest.raises(ConfigError, match=r"must map force, or force_lowpass and force_sinc2"):
        can_from_dict(data)


def test_a_nodes_low_pass_object_must_not_be_a_mapped_one() -> None:
    data = _nodes()
    for e in data["load_cells"]["tpdo"][0]["entries"]:
        e["index"] = 0x2500  # the nodes' filtered forces in the manufacturer area
    data["load_cells"]["lowpass_index"] = 0x2500
    with pytest.raises(ConfigError, match=r"lowpass_index 0x2500 is a mapped object"):
        can_from_dict(data)


@pytest.mark.parametrize("pdo", [0, 1])
def test_only_the_statusword_may_travel_on_change(can_default: CanConfig, pdo: int) -> None:
    """Feedback the controller needs every cycle cannot be event-driven, nor can a command."""
    data = can_default.model_dump()
    if pdo == 0:
        data["drives"]["tpdo"][0]["transmission"] = "event"
        match = r"tpdo 1 is event-driven: only the statusword may be, \['force_lowpass'"
    else:
        data["drives"]["rpdo"][0]["transmission"] = "event"
        match = r"rpdo 1: commands travel every SYNC"
    with pytest.raises(ConfigError, match=match):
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
