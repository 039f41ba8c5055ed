"""Reading the engine's YAML files (machine, specimen, profile) and reporting what is wrong.

Each loader validates with its own pydantic model and reports its errors its own way; what they
share is here: the file is read, and it must be YAML and a mapping, or :class:`ConfigError` says
which of the three it is not.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError


def parse_yaml_mapping(text: str, source: str, what: str) -> dict[str, Any]:
    """The YAML ``text`` as a mapping; ConfigError if it is not YAML or not a mapping."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{source}: not valid YAML: {err}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a {what} is a mapping")
    return data


def read_yaml_mapping(path: str | Path, what: str) -> dict[str, Any]:
    """Read ``path`` and parse it as a YAML mapping (see :func:`parse_yaml_mapping`)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{path}: cannot read {what} ({err.strerror})") from err
    return parse_yaml_mapping(text, str(path), what)
