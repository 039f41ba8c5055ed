"""Fixtures shared by the engine tests: the default machine, the paper's specimen, the hexapod."""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.kinematics import Hexapod
from engine.machine_config import MachineConfig, load_machine
from engine.specimens import SpecimenConfig, load_specimen

PROFILES = Path(__file__).resolve().parents[2] / "profiles"


@pytest.fixture(scope="session")
def machine_config() -> MachineConfig:
    return load_machine()


@pytest.fixture(scope="session")
def paper_steel() -> SpecimenConfig:
    return load_specimen(PROFILES / "specimens" / "paper-steel.yaml")


@pytest.fixture(scope="session")
def hexapod(machine_config: MachineConfig) -> Hexapod:
    return Hexapod(machine_config.geometry, machine_config.actuator.stroke_m)
