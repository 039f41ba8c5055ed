"""Fixtures for the CAN tests: CAN files, the machine file at the CAN rate, emulated machines."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from engine.can import CanConfig, can_machine_config, load_can_config
from engine.can.factory import EmulatedCanMachine
from engine.machine_config import MachineConfig
from engine.specimens import SpecimenConfig

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="session")
def can_default() -> CanConfig:
    return load_can_config()


@pytest.fixture(scope="session")
def can_exact() -> CanConfig:
    return load_can_config(HERE / "can-exact.yaml")


@pytest.fixture
def fault_can(can_default: CanConfig) -> CanConfig:
    """Short heartbeat timeout and a generous feedback wait (the test machine is shared)."""
    beat = can_default.heartbeat.model_copy(update={"producer_ms": 50, "consumer_timeout_ms": 400})
    return can_default.model_copy(update={"heartbeat": beat, "feedback_timeout_ms": 400.0})


@pytest.fixture
def emulated(
    fault_can: CanConfig, machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> Iterator[EmulatedCanMachine]:
    cfg = can_machine_config(machine_config, fault_can)
    m = EmulatedCanMachine(fault_can, cfg, paper_steel, channel=f"test-{uuid.uuid4().hex}")
    yield m
    m.close()
