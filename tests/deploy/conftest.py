"""Fixtures for the deployment files: the compose model, its schema, the Dockerfile, the CLI."""

from __future__ import annotations

import argparse
import json
from typing import Any

import pytest

from server.cli import build_parser

from .deployfiles import COMPOSE_FILE, DOCKERFILE, SCHEMA_FILE, Instruction, load_yaml
from .deployfiles import parse_dockerfile as _parse_dockerfile


@pytest.fixture(scope="session")
def compose() -> dict[str, Any]:
    """docker-compose.yml as Compose reads it: anchors and merge keys resolved, not interpolated."""
    return load_yaml(COMPOSE_FILE.read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def compose_schema() -> dict[str, Any]:
    return json.loads(SCHEMA_FILE.read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def dockerfile() -> list[Instruction]:
    return _parse_dockerfile(DOCKERFILE.read_text(encoding="utf-8"))


@pytest.fixture
def cli() -> argparse.ArgumentParser:
    """The real ``hexatest`` parser (server/cli.py), built fresh for each test."""
    return build_parser()
